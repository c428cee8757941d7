//! Motion-capture recordings: reading OptiTrack Motive CSV exports and C3D files into raw
//! tracks ([`RawRecording`]), then into the scene's frame with the person and the ten
//! objects identified, spikes removed and gaps filled ([`Recording`]).
//!
//! Units and axes are mapped explicitly: Motive CSV is Y-up and right-handed, so its floor
//! plane `(X, −Z)` becomes the scene's `(x, y)` and `Y` the height; C3D is Z-up unless its
//! `POINT:Y_SCREEN` says `+Y`. Lengths are converted to metres from the file's declared unit.
//! The scene's [`Capture`](crate::Capture) says where the capture frame's origin lies.

mod c3d;
mod motive;

pub use c3d::parse_c3d;
pub use motive::parse_motive_csv;

use crate::error::SceneError;
use crate::geometry::Point3;
use crate::scene::{Scene, UpAxis};
use crate::vocab::Object;
use std::fmt;

/// What a track is in its file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// A Motive rigid body.
    RigidBody,
    /// A bone of a Motive skeleton.
    Bone,
    /// A labelled C3D point.
    Point,
}

impl fmt::Display for BodyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BodyKind::RigidBody => "rigid body",
            BodyKind::Bone => "bone",
            BodyKind::Point => "point",
        })
    }
}

/// Which file format a recording came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceFormat {
    /// A Motive CSV export.
    MotiveCsv {
        /// The `Format Version` of the header.
        version: String,
        /// The `Rotation Type` of the header.
        rotation: String,
    },
    /// A C3D file.
    C3d {
        /// Float (rather than integer) point data.
        float: bool,
        /// The processor type of the parameter section.
        processor: &'static str,
    },
}

/// One tracked body of a file, in the capture frame, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct RawTrack {
    /// Its name in the file.
    pub name: String,
    /// What it is.
    pub kind: BodyKind,
    /// One-based column (CSV) or point number (C3D) where it starts.
    pub column: usize,
    /// Position per frame, `None` where it was not seen.
    pub positions: Vec<Option<[f64; 3]>>,
}

/// A recording as read from its file: the frame rate and times, and every rigid body, bone
/// or labelled point as a track in the file's own frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct RawRecording {
    /// The source format.
    pub format: SourceFormat,
    /// The take's name, if the file has one.
    pub take: Option<String>,
    /// Frames per second.
    pub rate_hz: f64,
    /// The file's vertical axis.
    pub up: UpAxis,
    /// Time of every frame, seconds, strictly increasing.
    pub times: Vec<f64>,
    /// The tracks, in file order.
    pub tracks: Vec<RawTrack>,
    /// What the reader repaired or assumed.
    pub warnings: Vec<Warning>,
}

impl RawRecording {
    /// Reads a recording from its bytes: C3D when the second byte is the C3D key `0x50`,
    /// a Motive CSV export otherwise.
    ///
    /// # Errors
    /// [`SceneError::UnknownFormat`] for text that is not UTF-8, and the errors of
    /// [`parse_c3d`] and [`parse_motive_csv`].
    pub fn parse(data: &[u8]) -> Result<RawRecording, SceneError> {
        if data.len() >= 2 && data[1] == 0x50 && data[0] != 0 && data[0] < 0x20 {
            return parse_c3d(data);
        }
        let text = std::str::from_utf8(data).map_err(|e| SceneError::UnknownFormat {
            reason: format!("neither C3D nor UTF-8 text (invalid byte at {})", e.valid_up_to()),
        })?;
        parse_motive_csv(text.strip_prefix('\u{feff}').unwrap_or(text))
    }
}

/// Something the reader repaired, assumed or could not resolve, with where it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// The file does not say its length unit.
    NoUnits {
        /// The unit assumed.
        assumed: &'static str,
    },
    /// The rows' times are at another rate than the header's (a file without `Export Frame
    /// Rate` gives its capture rate): the rows' rate is used.
    RateFromTimes {
        /// The header's rate, Hz.
        stated: f64,
        /// The rate of the rows' times, Hz.
        measured: f64,
    },
    /// More frames than the header announces.
    ExtraFrames {
        /// Announced.
        declared: usize,
        /// Read.
        found: usize,
    },
    /// Isolated samples far off the track, dropped and filled like a gap.
    Spike {
        /// The body.
        body: String,
        /// First frame of the spike.
        frame: usize,
        /// Its length in frames.
        frames: usize,
        /// How far off it was, metres.
        distance: f64,
    },
    /// A gap longer than the interpolation limit: held at the last seen position.
    LongGap {
        /// The body.
        body: String,
        /// First missing frame.
        start: usize,
        /// Last missing frame.
        end: usize,
        /// The limit, frames.
        limit: usize,
    },
    /// A tracked piece of furniture away from where the scene puts it.
    FurnitureMoved {
        /// Its body.
        body: String,
        /// Horizontal distance, metres.
        distance: f64,
    },
    /// A grasp or release outside the zone of its surface.
    OutsideZone {
        /// Frame.
        frame: usize,
        /// The object.
        object: Object,
        /// `"grasp"` or `"release"`.
        action: &'static str,
        /// The zone the person was in.
        zone: crate::vocab::Zone,
        /// The surface.
        surface: crate::vocab::Location,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::NoUnits { assumed } => write!(f, "the file does not say its length unit; assumed {assumed}"),
            Warning::RateFromTimes { stated, measured } => write!(
                f,
                "the rows' times are {measured:.3} Hz apart, not the header's {stated} Hz: the rows' rate is used"
            ),
            Warning::ExtraFrames { declared, found } => {
                write!(f, "the header announces {declared} frames, the file holds {found}")
            }
            Warning::Spike {
                body,
                frame,
                frames,
                distance,
            } => write!(
                f,
                "frame {frame}, body {body}: {frames} frame(s) {distance:.3} m off the track dropped and interpolated"
            ),
            Warning::LongGap {
                body,
                start,
                end,
                limit,
            } => write!(
                f,
                "frames {start}-{end}, body {body}: gap of {} frames exceeds the interpolation limit of {limit}; held at the last seen position",
                end - start + 1
            ),
            Warning::FurnitureMoved { body, distance } => {
                write!(f, "body {body}: {distance:.3} m from where the scene puts it")
            }
            Warning::OutsideZone {
                frame,
                object,
                action,
                zone,
                surface,
            } => write!(
                f,
                "frame {frame}, body {object}: {action} on the {surface} while the person is in zone {zone}"
            ),
        }
    }
}

/// How raw tracks are cleaned.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadParams {
    /// Longest gap filled by interpolation, seconds; longer gaps are flagged.
    pub max_gap_s: f64,
    /// Fastest credible motion of any body, metres per second.
    pub max_speed: f64,
    /// Jump allowed on top of `max_speed` between two samples (marker noise), metres.
    pub jump_slack: f64,
    /// Longest run of off-track samples treated as a spike, seconds; a jump that lasts
    /// longer is a teleport.
    pub spike_s: f64,
    /// Largest distance of tracked furniture from the scene's placement before a warning.
    pub furniture_tolerance: f64,
    /// Speed, metres per second, below which one side of a gap counts as still when the
    /// gap is filled: its velocity is taken as 0 instead of the one its samples estimate,
    /// so that marker noise next to the gap of a body at rest does not bend the fill into
    /// a bulge of millimetres to centimetres.
    pub still_speed: f64,
}

impl Default for ReadParams {
    fn default() -> Self {
        ReadParams {
            max_gap_s: 0.5,
            max_speed: 5.0,
            jump_slack: 0.02,
            spike_s: 0.1,
            furniture_tolerance: 0.1,
            still_speed: 0.1,
        }
    }
}

impl ReadParams {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`SceneError::Parameter`] naming the first bad one.
    pub fn check(&self) -> Result<(), SceneError> {
        for (name, value) in [
            ("max_gap_s", self.max_gap_s),
            ("max_speed", self.max_speed),
            ("jump_slack", self.jump_slack),
            ("spike_s", self.spike_s),
            ("furniture_tolerance", self.furniture_tolerance),
            ("still_speed", self.still_speed),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SceneError::Parameter {
                    name,
                    value,
                    reason: "must be finite and not negative",
                });
            }
        }
        if self.max_speed <= 0.0 {
            return Err(SceneError::Parameter {
                name: "max_speed",
                value: self.max_speed,
                reason: "must be positive",
            });
        }
        Ok(())
    }
}

/// A cleaned track in the scene's frame: a position for every frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    name: String,
    positions: Vec<Point3>,
    seen: Vec<bool>,
}

impl Track {
    /// Its body's name in the file.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Position per frame (interpolated or held where it was not seen).
    pub fn positions(&self) -> &[Point3] {
        &self.positions
    }
    /// Whether each frame's position was measured (not filled).
    pub fn seen(&self) -> &[bool] {
        &self.seen
    }
}

/// A recording in the scene's frame: the person and the ten objects, one position per
/// frame, with spikes removed and gaps filled.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    rate_hz: f64,
    times: Vec<f64>,
    person: Track,
    objects: Vec<Track>,
    warnings: Vec<Warning>,
    format: SourceFormat,
}

impl Recording {
    /// Reads a recording (Motive CSV or C3D) of `scene`.
    ///
    /// # Errors
    /// Those of [`RawRecording::parse`] and [`Recording::from_raw`].
    pub fn parse(scene: &Scene, data: &[u8], params: &ReadParams) -> Result<Recording, SceneError> {
        Recording::from_raw(scene, RawRecording::parse(data)?, params)
    }

    /// Identifies the bodies of a raw recording, maps them to the scene's frame, drops
    /// spikes and fills gaps.
    ///
    /// The person is the first of the scene's person rigid bodies present, else the bone
    /// named `SKELETON_BONE`, `SKELETON:BONE` or `BONE` after the scene's bone. Every
    /// object's body must be present. Rigid bodies the scene does not know are an error
    /// (bones and markers other than the person's are ignored, C3D points too). A sample
    /// that jumps farther from the last accepted one than `max_speed` allows is dropped if
    /// the track returns within `spike_s` (a spike, with a warning), else it is a teleport.
    /// Gaps up to `max_gap_s` are filled by interpolation (a cubic Hermite curve through the
    /// positions and velocities on both sides where 21 seen samples flank the gap on
    /// each side, a straight line otherwise), longer ones by holding the last seen position,
    /// with a warning.
    ///
    /// # Errors
    /// [`SceneError::Parameter`], [`SceneError::NoFrames`], [`SceneError::UnknownBody`],
    /// [`SceneError::MissingBody`], [`SceneError::NoData`], [`SceneError::Teleport`].
    pub fn from_raw(scene: &Scene, raw: RawRecording, params: &ReadParams) -> Result<Recording, SceneError> {
        params.check()?;
        if raw.times.is_empty() {
            return Err(SceneError::NoFrames);
        }
        let known = scene.known_bodies();
        for t in &raw.tracks {
            if t.kind == BodyKind::RigidBody && !known.contains(&t.name.as_str()) {
                return Err(SceneError::UnknownBody {
                    name: t.name.clone(),
                    known: known.join(", "),
                });
            }
        }
        let body = |name: &str| {
            raw.tracks
                .iter()
                .find(|t| t.name == name && matches!(t.kind, BodyKind::RigidBody | BodyKind::Point))
        };
        let person_raw = scene
            .person()
            .bodies
            .iter()
            .find_map(|n| body(n))
            .or_else(|| {
                let bone = scene.person().bone.as_deref()?;
                raw.tracks.iter().find(|t| {
                    t.kind == BodyKind::Bone
                        && (t.name == bone
                            || t.name
                                .strip_suffix(bone)
                                .is_some_and(|p| p.ends_with('_') || p.ends_with(':')))
                })
            })
            .ok_or_else(|| SceneError::MissingBody {
                name: scene.person().bodies.join(" or "),
                what: match &scene.person().bone {
                    Some(b) => format!("the person, nor a skeleton bone {b}"),
                    None => "the person".to_owned(),
                },
            })?;
        let mut warnings = raw.warnings.clone();
        let convert = |t: &RawTrack| -> Vec<Option<Point3>> {
            t.positions
                .iter()
                .map(|p| p.map(|v| scene.capture().to_scene(v, raw.up)))
                .collect()
        };
        let clean = |t: &RawTrack, warnings: &mut Vec<Warning>| -> Result<Track, SceneError> {
            let mut positions = convert(t);
            drop_spikes(&t.name, &mut positions, &raw.times, params, warnings)?;
            fill_gaps(&t.name, positions, raw.rate_hz, params, warnings)
        };
        let person = clean(person_raw, &mut warnings)?;
        let mut objects = Vec::with_capacity(10);
        for o in scene.objects() {
            let t = body(o.body()).ok_or_else(|| SceneError::MissingBody {
                name: o.body().to_owned(),
                what: format!("the {}", o.object()),
            })?;
            objects.push(clean(t, &mut warnings)?);
        }
        for f in scene.furniture() {
            let Some(name) = f.body() else { continue };
            let Some(t) = body(name) else { continue };
            let mut seen: Vec<Point3> = convert(t).into_iter().flatten().collect();
            if seen.is_empty() {
                continue;
            }
            let mid = seen.len() / 2;
            seen.select_nth_unstable_by(mid, |a, b| a.x.total_cmp(&b.x));
            let mx = seen[mid].x;
            seen.select_nth_unstable_by(mid, |a, b| a.y.total_cmp(&b.y));
            let my = seen[mid].y;
            let distance = f.footprint().center().distance(crate::geometry::Point::new(mx, my));
            if distance > params.furniture_tolerance {
                warnings.push(Warning::FurnitureMoved {
                    body: name.to_owned(),
                    distance,
                });
            }
        }
        Ok(Recording {
            rate_hz: raw.rate_hz,
            times: raw.times,
            person,
            objects,
            warnings,
            format: raw.format,
        })
    }

    /// Frames per second.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }
    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        self.times.len()
    }
    /// Time of every frame, seconds.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
    /// The person's track (hip or head, in the scene's frame).
    pub fn person(&self) -> &Track {
        &self.person
    }
    /// The track of an object.
    pub fn object(&self, object: Object) -> &Track {
        &self.objects[object.index()]
    }
    /// What the reader repaired or assumed.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }
    /// The source format.
    pub fn format(&self) -> &SourceFormat {
        &self.format
    }
}

/// Removes spikes and refuses teleports.
///
/// The seen samples are cut into *pieces*: runs of consecutive frames in which no sample
/// jumps farther from the one before than `max_speed` allows (plus `jump_slack`); a gap
/// always starts a new piece. Two pieces are *consistent* when the last sample of one and
/// the first of the other are no farther apart than `max_speed` allows over the time
/// between them. A group of consecutive short pieces (at most `spike_s` worth of samples in
/// all) that is inconsistent with a neighbouring piece, while its two neighbours are
/// consistent with each other (or it has only one), is a spike: dropped, with a warning, and
/// left to the gap filling. At the ends of a track, where a short piece has a long piece on
/// one side only, the few samples of the long piece next to it are the spike instead when
/// they are off the short piece's motion and the long piece comes back to it right after
/// them. A short piece that gaps (or a gap and an end of the track) cut off from every long
/// piece is a spike when the long pieces beside it rest at one place and it lies off that
/// place. Inconsistent pieces that remain are a teleport.
fn drop_spikes(
    name: &str,
    positions: &mut [Option<Point3>],
    times: &[f64],
    params: &ReadParams,
    warnings: &mut Vec<Warning>,
) -> Result<(), SceneError> {
    let n = positions.len();
    let seen: Vec<usize> = (0..n).filter(|k| positions[*k].is_some()).collect();
    if seen.is_empty() {
        return Err(SceneError::NoData { body: name.to_owned() });
    }
    let at = |positions: &[Option<Point3>], k: usize| match positions[k] {
        Some(p) => p,
        None => unreachable!("pieces hold seen samples only"),
    };
    let allowed = |a: usize, b: usize| params.max_speed * (times[b] - times[a]).abs() + params.jump_slack;
    let dt = if n > 1 {
        (times[n - 1] - times[0]) / (n - 1) as f64
    } else {
        1.0
    };
    let max_run = ((params.spike_s / dt).round() as usize).max(1);
    // the longest gap the gap filling interpolates, frames
    let fill_limit = (params.max_gap_s / dt + 1e-9).floor() as usize;
    // pieces as (first frame, last frame, samples)
    let mut pieces: Vec<(usize, usize, usize)> = Vec::new();
    for (i, &k) in seen.iter().enumerate() {
        let joins = i > 0 && {
            let prev = seen[i - 1];
            prev + 1 == k && at(positions, prev).distance(at(positions, k)) <= allowed(prev, k)
        };
        match pieces.last_mut() {
            Some(last) if joins => {
                last.1 = k;
                last.2 += 1;
            }
            _ => pieces.push((k, k, 1)),
        }
    }
    // two pieces `(first, last)` agree when the medians of their few samples next to each
    // other are no farther apart than `max_speed` allows: one outlier at an end of a piece
    // does not decide
    let agree = |positions: &[Option<Point3>], p: (usize, usize), q: (usize, usize)| {
        let (ta, a) = anchor(positions, (p.0..=p.1).rev().take(ANCHOR));
        let (tb, b) = anchor(positions, (q.0..=q.1).take(ANCHOR));
        a.distance(b) <= allowed(ta, tb)
    };
    // the nearest long piece before piece `i`, and after piece `j` (indices found once, so
    // that tracks of many short pieces take linear time)
    let n_pieces = pieces.len();
    let is_long = |p: &(usize, usize, usize)| p.2 > max_run;
    let (prev_long, next_long) = nearest_marked(&pieces.iter().map(is_long).collect::<Vec<_>>());
    let long_before = |pieces: &[(usize, usize, usize)], i: usize| prev_long[i].map(|k| pieces[k]);
    let long_after = |pieces: &[(usize, usize, usize)], j: usize| next_long[j].map(|k| pieces[k]);
    // piece `b` follows piece `a` with no frame between them
    let touch = |a: (usize, usize, usize), b: (usize, usize, usize)| a.1 + 1 == b.0;
    // the run of pieces that touch one another around each piece, as its first and last
    // piece, and whether a long piece is among them
    let mut run_lo: Vec<usize> = (0..n_pieces).collect();
    let mut run_hi: Vec<usize> = (0..n_pieces).collect();
    for i in 1..n_pieces {
        if touch(pieces[i - 1], pieces[i]) {
            run_lo[i] = run_lo[i - 1];
        }
    }
    for i in (0..n_pieces.saturating_sub(1)).rev() {
        if touch(pieces[i], pieces[i + 1]) {
            run_hi[i] = run_hi[i + 1];
        }
    }
    let mut longs_before = vec![0usize; n_pieces + 1];
    for i in 0..n_pieces {
        longs_before[i + 1] = longs_before[i] + usize::from(is_long(&pieces[i]));
    }
    // whether the gaps between the long pieces around a run are all bridged, per run
    let bridged_of_run: std::cell::RefCell<Vec<Option<bool>>> = std::cell::RefCell::new(vec![None; n_pieces]);
    // A short piece between two long ones that agree (no more than `max_gap_s` apart, counted
    // in frames as the gap filling counts them) is a spike when
    // it lies off the line between them: farther than `jump_slack` plus what an acceleration
    // of ACCEL allows over the time to the nearer long piece. Otherwise a short piece is a
    // spike when it disagrees with the long piece nearer in time, or, without any long piece,
    // with a neighbour while its neighbours agree.
    const ACCEL: f64 = 20.0;
    // Whatever the long pieces say, a short piece entered and left by jumps (pieces split
    // only there or at gaps) is a spike when it is no longer than one of its neighbours and
    // their samples on either side of it are close enough to be consecutive (the track left
    // and came back), or when it ends the track right after a jump from a long piece whose
    // samples next to it it disagrees with. (The
    // tests against long pieces allow more the farther away those are, and miss such samples
    // near either end of a track.)
    //
    // A short piece entered by a jump from a longer piece on one side and cut off by a gap on
    // the other is a spike when that longer piece agrees with the nearest long piece beyond
    // the gap: the jump is faster than any body moves, and the track goes on from the
    // longer piece.
    let spike_by_neighbours = |pieces: &[(usize, usize, usize)], i: usize| {
        let (first, last, samples) = pieces[i];
        let span = |k: usize| (pieces[k].0, pieces[k].1);
        let left_jump = i > 0
            && i + 1 < pieces.len()
            && touch(pieces[i - 1], pieces[i])
            && !touch(pieces[i], pieces[i + 1])
            && pieces[i - 1].2 > samples
            && long_after(pieces, i).is_some_and(|b| agree(positions, span(i - 1), (b.0, b.1)));
        let right_jump = i > 0
            && i + 1 < pieces.len()
            && touch(pieces[i], pieces[i + 1])
            && !touch(pieces[i - 1], pieces[i])
            && pieces[i + 1].2 > samples
            && long_before(pieces, i).is_some_and(|b| agree(positions, (b.0, b.1), span(i + 1)));
        if left_jump || right_jump {
            return true;
        }
        match (i.checked_sub(1).map(|k| pieces[k]), pieces.get(i + 1)) {
            (Some(p), Some(&q)) => {
                p.1 + 1 == first
                    && last + 1 == q.0
                    && samples <= p.2.max(q.2)
                    && at(positions, p.1).distance(at(positions, q.0)) <= allowed(p.1, q.0)
            }
            (Some(p), None) => p.1 + 1 == first && p.2 > max_run && !agree(positions, (p.0, p.1), (first, last)),
            (None, Some(&q)) => last + 1 == q.0 && q.2 > max_run && !agree(positions, (first, last), (q.0, q.1)),
            (None, None) => false,
        }
    };
    // A short piece at an end of the track, entered from a long piece by a jump, where the
    // long piece's few samples next to the jump (at most `spike_s` worth) are off the
    // short piece's motion by more than `jump_slack` and the sample beyond them is on it:
    // the track returns to the short piece, so those few samples are the spike (their
    // jump away stayed under the threshold, the jump back did not), not the short piece.
    let edge_spike = |pieces: &[(usize, usize, usize)], i: usize| -> Option<(usize, usize)> {
        let (first, last, _) = pieces[i];
        let (long, toward_end) = if i + 1 == pieces.len() && i > 0 {
            (pieces[i - 1], false)
        } else if i == 0 && pieces.len() > 1 {
            (pieces[1], true)
        } else {
            return None;
        };
        let adjacent = if toward_end {
            last + 1 == long.0
        } else {
            long.1 + 1 == first
        };
        if !adjacent || long.2 <= max_run {
            return None;
        }
        // the short piece's motion, from its samples next to the long piece
        let mine: Vec<usize> = if toward_end {
            (first..=last).rev().collect()
        } else {
            (first..=last).collect()
        };
        let motion = Motion::of(positions, times, &mine);
        let on_motion =
            |k: usize| at(positions, k).distance(motion.at(times[k] - times[motion.frame])) <= params.jump_slack;
        let most = max_run.min(long.2.saturating_sub(ANCHOR));
        let edge = |d: usize| if toward_end { long.0 + d } else { long.1 - d };
        let d = (0..=most).find(|&d| on_motion(edge(d)))?;
        (d > 0).then(|| {
            if toward_end {
                (long.0, long.0 + d - 1)
            } else {
                (long.1 + 1 - d, long.1)
            }
        })
    };
    // the motion of piece `p` at its first frame (`from_start`) or its last: `Motion::of`
    // reads the 2 ANCHOR frames there
    let motion_at_end = |p: (usize, usize, usize), from_start: bool| {
        let frames: Vec<usize> = if from_start {
            (p.0..=p.1).take(2 * ANCHOR).collect()
        } else {
            (p.0..=p.1).rev().take(2 * ANCHOR).collect()
        };
        Motion::of(positions, times, &frames)
    };
    // A short piece that no long piece touches (a gap or an end of the track on either side
    // of it and of the short pieces it touches), beside long pieces at rest at one place:
    // the nearest long piece on each side, with no gap between them longer than the gap
    // filling bridges, or the only one. A body at rest that was lost for a moment has not
    // moved unless it is seen moving, and a few samples cut off by gaps cannot show that.
    // Such a piece is a spike when half of its samples or more are off the resting place by
    // more than `jump_slack` (where only one long piece is beside it, plus what `still_speed`
    // allows over the time from it). (The tests against a long piece's motion allow an
    // acceleration of ACCEL over a gap, and so take such a piece for the start of a motion.)
    let off_rest = |pieces: &[(usize, usize, usize)], i: usize| -> bool {
        let (lo, hi) = (run_lo[i], run_hi[i]);
        if longs_before[hi + 1] > longs_before[lo] {
            return false;
        }
        // the place where a long piece rests at its end next to the short piece, if it
        // rests: the anchor there, when its motion is slower than `still_speed`
        let rest = |p: (usize, usize, usize), from_start: bool| -> Option<(usize, Point3)> {
            let m = motion_at_end(p, from_start);
            let speed = m.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
            (speed < params.still_speed).then_some((m.frame, m.position))
        };
        let (left, right) = (long_before(pieces, lo), long_after(pieces, hi));
        let (first, last, samples) = pieces[i];
        // the resting place, the frame it is seen from, and how fast the allowance grows
        // from there
        let found = match (left, right) {
            (Some(l), Some(r)) => {
                // every gap between them one that the gap filling bridges (the same for
                // every piece of the run)
                let memo = bridged_of_run.borrow()[lo];
                let bridged = memo.unwrap_or_else(|| {
                    let mut run = 0;
                    let b = (l.1 + 1..r.0).all(|k| {
                        run = if positions[k].is_none() { run + 1 } else { 0 };
                        run <= fill_limit
                    });
                    bridged_of_run.borrow_mut()[lo] = Some(b);
                    b
                });
                match (rest(l, false), rest(r, true)) {
                    (Some(a), Some(b))
                        if bridged
                            && a.1.distance(b.1)
                                <= params.jump_slack + params.still_speed * (times[b.0] - times[a.0]) =>
                    {
                        // at rest at one place on both sides: the body stayed there
                        Some((a.0, a.1.lerp(b.1, 0.5), 0.0))
                    }
                    _ => None,
                }
            }
            (Some(l), None) => rest(l, false).map(|(k, p)| (k, p, params.still_speed)),
            (None, Some(r)) => rest(r, true).map(|(k, p)| (k, p, params.still_speed)),
            (None, None) => None,
        };
        let Some((frame, place, grow)) = found else {
            return false;
        };
        let off = (first..=last)
            .filter(|&k| {
                let allowed = params.jump_slack + grow * (times[k] - times[frame]).abs();
                at(positions, k).distance(place) > allowed
            })
            .count();
        // half off is no evidence of motion either
        2 * off >= samples
    };
    let mut dropped: Vec<usize> = Vec::new();
    let mut is_dropped = vec![false; pieces.len()];
    // samples at the edge of a long piece found to be a spike, as (piece, first, last)
    let mut edges: Vec<(usize, usize, usize)> = Vec::new();
    // per short piece tested against one long piece's extrapolated motion: its largest
    // distance from the prediction over the tolerance there
    let mut score: Vec<Option<f64>> = vec![None; pieces.len()];
    // the long pieces as the edge trims found so far leave them: a piece with a short piece
    // on either side can be trimmed at both ends, never by overlapping trims
    let mut extent = pieces.clone();
    for i in 0..pieces.len() {
        if pieces[i].2 > max_run {
            continue;
        }
        if let Some((first, last)) = edge_spike(&pieces, i) {
            let k = if first > pieces[i].1 { i + 1 } else { i - 1 };
            let (from, to, samples) = extent[k];
            let at_an_end = first == from || last == to;
            if at_an_end && from <= first && last <= to && last + 1 - first < samples {
                trim(&mut extent[k], first, last);
                edges.push((k, first, last));
                continue;
            }
        }
        if spike_by_neighbours(&pieces, i) {
            dropped.push(i);
            continue;
        }
        if off_rest(&pieces, i) {
            dropped.push(i);
            continue;
        }
        let me = (pieces[i].0, pieces[i].1);
        let (long_left, long_right) = (long_before(&pieces, i), long_after(&pieces, i));
        if let (Some(l), Some(r)) = (long_left, long_right)
            && r.0 - l.1 <= fill_limit
        {
            if !agree(positions, (l.0, l.1), (r.0, r.1)) {
                continue;
            }
            let (ta, pa) = anchor(positions, (l.0..=l.1).rev().take(ANCHOR));
            let (tb, pb) = anchor(positions, (r.0..=r.1).take(ANCHOR));
            let span = times[tb] - times[ta];
            let mut off = 0;
            for k in me.0..=me.1 {
                let u = (times[k] - times[ta]) / span;
                let near = (times[k] - times[ta]).min(times[tb] - times[k]);
                let tolerance = params.jump_slack + 0.5 * ACCEL * near * near;
                if at(positions, k).distance(pa.lerp(pb, u)) > tolerance {
                    off += 1;
                }
            }
            if 2 * off > pieces[i].2 {
                dropped.push(i);
            }
            continue;
        }
        // one long piece on the side nearer in time, or on the only side: its motion
        // extrapolated (position and velocity from its samples next to the short piece)
        let nearest = match (long_left, long_right) {
            (Some(l), Some(r)) => Some(if times[me.0] - times[l.1] <= times[r.0] - times[me.1] {
                l
            } else {
                r
            }),
            (l, r) => l.or(r),
        };
        if let Some(x) = nearest {
            let motion = motion_at_end(x, x.0 > me.0);
            let (mut off, mut worst) = (0, 0.0f64);
            // the acceleration allowance grows from the long piece's sample next to the
            // short piece, where the body was last seen on its motion
            let edge = if x.0 < me.0 { x.1 } else { x.0 };
            for k in me.0..=me.1 {
                let h = times[k] - times[motion.frame];
                let pred = motion.at(h);
                let unseen = times[k] - times[edge];
                let tolerance = params.jump_slack + 0.5 * ACCEL * unseen * unseen;
                let d = at(positions, k).distance(pred);
                worst = worst.max(d / tolerance);
                if d > tolerance {
                    off += 1;
                }
            }
            if 2 * off > pieces[i].2 {
                dropped.push(i);
            } else {
                score[i] = Some(worst);
            }
            continue;
        }
        let left = i.checked_sub(1).map(|k| pieces[k]);
        let right = pieces.get(i + 1).copied();
        let off_left = left.is_some_and(|p| !agree(positions, (p.0, p.1), me));
        let off_right = right.is_some_and(|q| !agree(positions, me, (q.0, q.1)));
        let sides_agree = match (left, right) {
            (Some(p), Some(q)) => agree(positions, (p.0, p.1), (q.0, q.1)),
            (None, None) => false,
            _ => true,
        };
        if sides_agree && (off_left || off_right) {
            dropped.push(i);
        }
    }
    // two short pieces next to each other, with a jump between them, that both pass the test
    // against the extrapolated motion: one of them left the track, the one farther from it
    for &i in &dropped {
        is_dropped[i] = true;
    }
    for i in 1..pieces.len() {
        if let (Some(a), Some(b)) = (score[i - 1], score[i])
            && pieces[i - 1].1 + 1 == pieces[i].0
            && !is_dropped[i - 1]
            && !is_dropped[i]
        {
            let worse = if a > b { i - 1 } else { i };
            dropped.push(worse);
            is_dropped[worse] = true;
        }
    }
    dropped.sort_unstable();
    // each dropped piece's reference: the nearest kept piece before it, else after it
    let (kept_before, kept_after) = nearest_marked(&is_dropped.iter().map(|d| !d).collect::<Vec<_>>());
    for &i in &dropped {
        let (first, last, _) = pieces[i];
        let reference = kept_before[i].or(kept_after[i]).map(|k| at(positions, pieces[k].0));
        warnings.push(drop_spike(name, positions, first, last, reference));
    }
    for &(k, first, last) in &edges {
        let reference = at(positions, if first == pieces[k].0 { last + 1 } else { pieces[k].0 });
        warnings.push(drop_spike(name, positions, first, last, Some(reference)));
        trim(&mut pieces[k], first, last);
    }
    for &i in dropped.iter().rev() {
        pieces.remove(i);
    }
    // a jump between two long pieces may still be a spike at the edge of one of them, when
    // its jump in or out stayed under the threshold: look for the track's return within
    // `max_run` samples on either side
    let mut k = 1;
    while k < pieces.len() {
        let (a, b) = (pieces[k - 1], pieces[k]);
        if agree(positions, (a.0, a.1), (b.0, b.1)) {
            k += 1;
            continue;
        }
        let head = (1..=max_run.min(b.2 - 1)).find(|d| agree(positions, (a.0, a.1), (b.0 + d, b.1)));
        let tail = (1..=max_run.min(a.2 - 1)).find(|d| agree(positions, (a.0, a.1 - d), (b.0, b.1)));
        let (piece, first, last, reference) = match (head, tail) {
            (Some(d), t) if t.is_none_or(|t| d <= t) => (k, b.0, b.0 + d - 1, at(positions, a.1)),
            (_, Some(d)) => (k - 1, a.1 + 1 - d, a.1, at(positions, b.0)),
            _ => {
                k += 1;
                continue;
            }
        };
        trim(&mut pieces[piece], first, last);
        warnings.push(drop_spike(name, positions, first, last, Some(reference)));
    }
    for w in pieces.windows(2) {
        let (a, b) = (w[0].1, w[1].0);
        if !agree(positions, (w[0].0, w[0].1), (w[1].0, w[1].1)) {
            return Err(SceneError::Teleport {
                frame: b,
                body: name.to_owned(),
                distance: at(positions, a).distance(at(positions, b)),
                seconds: times[b] - times[a],
            });
        }
    }
    Ok(())
}

/// For each index `i`, the nearest index before it and the nearest after it whose `marked`
/// is true, in two passes.
fn nearest_marked(marked: &[bool]) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let n = marked.len();
    let (mut before, mut after) = (vec![None; n], vec![None; n]);
    for i in 1..n {
        before[i] = if marked[i - 1] { Some(i - 1) } else { before[i - 1] };
    }
    for i in (0..n.saturating_sub(1)).rev() {
        after[i] = if marked[i + 1] { Some(i + 1) } else { after[i + 1] };
    }
    (before, after)
}

/// Seen samples on each side of a gap that anchor its interpolation.
const EDGE: usize = 7;

/// Samples at the end of a piece that stand for it when pieces are compared.
const ANCHOR: usize = 5;

/// The anchor of one side of a gap: the frame of the middle of the run of seen samples
/// next to the gap (walked away from the gap, at most [`EDGE`]), and the per-coordinate
/// median of the run.
fn anchor(positions: &[Option<Point3>], away: impl Iterator<Item = usize>) -> (usize, Point3) {
    let run: Vec<(usize, Point3)> = away.map_while(|k| positions[k].map(|p| (k, p))).collect();
    let median = |f: &dyn Fn(&Point3) -> f64| {
        let mut v: Vec<f64> = run.iter().map(|(_, p)| f(p)).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mid = run[(run.len() - 1) / 2].0;
    (mid, Point3::new(median(&|p| p.x), median(&|p| p.y), median(&|p| p.z)))
}

/// Drops the samples `first..=last` as a spike, leaving them to the gap filling; the
/// warning gives their largest distance from `reference` (0 without one).
fn drop_spike(
    name: &str,
    positions: &mut [Option<Point3>],
    first: usize,
    last: usize,
    reference: Option<Point3>,
) -> Warning {
    let distance = reference.map_or(0.0, |r| {
        (first..=last)
            .filter_map(|k| positions[k])
            .map(|p| p.distance(r))
            .fold(0.0, f64::max)
    });
    for s in &mut positions[first..=last] {
        *s = None;
    }
    Warning::Spike {
        body: name.to_owned(),
        frame: first,
        frames: last + 1 - first,
        distance,
    }
}

/// Takes the samples `first..=last`, at one end of `piece` `(first, last, samples)`, out of it.
fn trim(piece: &mut (usize, usize, usize), first: usize, last: usize) {
    if first == piece.0 {
        piece.0 = last + 1;
    } else {
        piece.1 = first - 1;
    }
    piece.2 -= last + 1 - first;
}

/// The motion of a piece seen from one of its ends: the anchor of its samples next to that
/// end and the velocity from there to the anchor of the samples after them (0 when the
/// piece has fewer than two anchors' worth).
struct Motion {
    frame: usize,
    position: Point3,
    velocity: [f64; 3],
}

impl Motion {
    /// From the piece's `frames`, ordered away from the end it is seen from.
    fn of(positions: &[Option<Point3>], times: &[f64], frames: &[usize]) -> Self {
        let (frame, position) = anchor(positions, frames.iter().copied().take(ANCHOR));
        let velocity = if frames.len() >= 2 * ANCHOR {
            let far = anchor(positions, frames.iter().copied().skip(ANCHOR).take(ANCHOR));
            let dt = times[far.0] - times[frame];
            [
                (far.1.x - position.x) / dt,
                (far.1.y - position.y) / dt,
                (far.1.z - position.z) / dt,
            ]
        } else {
            [0.0; 3]
        };
        Self {
            frame,
            position,
            velocity,
        }
    }

    /// The position `h` seconds after the anchor's frame.
    fn at(&self, h: f64) -> Point3 {
        let (p, v) = (self.position, self.velocity);
        Point3::new(p.x + v[0] * h, p.y + v[1] * h, p.z + v[2] * h)
    }
}

/// Interpolation across gaps up to the limit (cubic Hermite where both sides give a
/// velocity, linear otherwise); longer gaps and the ends are held at the nearest seen
/// position, or, for a body at rest there, at the median of the seen samples next to the
/// gap (a few samples off its place next to the gap are not held for the whole gap), with
/// a warning beyond the limit.
fn fill_gaps(
    name: &str,
    positions: Vec<Option<Point3>>,
    rate_hz: f64,
    params: &ReadParams,
    warnings: &mut Vec<Warning>,
) -> Result<Track, SceneError> {
    let n = positions.len();
    let limit = (params.max_gap_s * rate_hz).floor() as usize;
    let seen: Vec<bool> = positions.iter().map(Option::is_some).collect();
    let Some(first) = seen.iter().position(|s| *s) else {
        return Err(SceneError::NoData { body: name.to_owned() });
    };
    // three runs of EDGE frames walking away from a gap: before a gap that starts at
    // `start`, after one that ends before `next`
    let runs_before = |start: usize| -> Vec<Vec<usize>> {
        (0..3)
            .map(|j| {
                (start.saturating_sub((j + 1) * EDGE)..start.saturating_sub(j * EDGE))
                    .rev()
                    .collect()
            })
            .collect()
    };
    let runs_after = |next: usize| -> Vec<Vec<usize>> {
        (0..3)
            .map(|j| ((next + j * EDGE).min(n)..(next + (j + 1) * EDGE).min(n)).collect())
            .collect()
    };
    let complete = |runs: &[Vec<usize>]| {
        runs.iter()
            .all(|r| r.len() == EDGE && r.iter().all(|k| positions[*k].is_some()))
    };
    // two anchors closer than `still_speed` allows over their distance in time: at rest
    let still = |(k0, p0): (usize, Point3), (k1, p1): (usize, Point3)| {
        p0.distance(p1) < params.still_speed * k0.abs_diff(k1) as f64 / rate_hz
    };
    // where a gap that is not interpolated holds a body at rest next to it: the anchor of
    // the run next to the gap, when it and the run beyond it are seen and at rest
    let held = |runs: &[Vec<usize>]| -> Option<Point3> {
        if !complete(&runs[..2]) {
            return None;
        }
        let (a0, a1) = (
            anchor(&positions, runs[0].iter().copied()),
            anchor(&positions, runs[1].iter().copied()),
        );
        still(a0, a1).then_some(a0.1)
    };
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    let mut prev: Option<(usize, Point3)> = None;
    while i < n {
        if let Some(p) = positions[i] {
            out.push(p);
            prev = Some((i, p));
            i += 1;
            continue;
        }
        let start = i;
        while i < n && positions[i].is_none() {
            i += 1;
        }
        let end = i - 1;
        let len = end - start + 1;
        if len > limit {
            warnings.push(Warning::LongGap {
                body: name.to_owned(),
                start,
                end,
                limit,
            });
        }
        match (prev, positions.get(i).copied().flatten()) {
            (Some(_), Some(_)) if len <= limit => {
                // anchor each side on the median of up to seven seen samples, so that an
                // outlier at the edge of the gap does not bend the whole fill; with two more
                // runs of seven seen beyond them, each side also gives a velocity (second
                // order, from the three medians) and the fill is a cubic Hermite curve (a
                // walk on a curve is not cut short by its chord)
                let (runs_a, runs_b) = (runs_before(start), runs_after(i));
                let (a, pa) = anchor(&positions, runs_a[0].iter().copied());
                let (b, pb) = anchor(&positions, runs_b[0].iter().copied());
                // d/dk at the first of three equally spaced anchors k0, k0 + h, k0 + 2h; 0
                // where the outer anchors are closer than `still_speed` allows over their
                // distance in time (the side is at rest)
                let velocity = |runs: &[Vec<usize>]| {
                    let [(k0, p0), (k1, p1), (k2, p2)] = [0, 1, 2].map(|j| anchor(&positions, runs[j].iter().copied()));
                    if still((k0, p0), (k2, p2)) {
                        return [0.0; 3];
                    }
                    let h = k1 as f64 - k0 as f64;
                    let d = |x0: f64, x1: f64, x2: f64| (-3.0 * x0 + 4.0 * x1 - x2) / (2.0 * h);
                    [d(p0.x, p1.x, p2.x), d(p0.y, p1.y, p2.y), d(p0.z, p1.z, p2.z)]
                };
                let span = (b - a) as f64;
                if complete(&runs_a) && complete(&runs_b) {
                    let (va, vb) = (velocity(&runs_a), velocity(&runs_b));
                    for k in start..=end {
                        let t = (k - a) as f64 / span;
                        let (t2, t3) = (t * t, t * t * t);
                        let (h00, h10, h01, h11) = (
                            2.0 * t3 - 3.0 * t2 + 1.0,
                            t3 - 2.0 * t2 + t,
                            3.0 * t2 - 2.0 * t3,
                            t3 - t2,
                        );
                        let c = |p0: f64, v0: f64, p1: f64, v1: f64| {
                            h00 * p0 + h10 * span * v0 + h01 * p1 + h11 * span * v1
                        };
                        out.push(Point3::new(
                            c(pa.x, va[0], pb.x, vb[0]),
                            c(pa.y, va[1], pb.y, vb[1]),
                            c(pa.z, va[2], pb.z, vb[2]),
                        ));
                    }
                } else {
                    for k in start..=end {
                        out.push(pa.lerp(pb, (k - a) as f64 / span));
                    }
                }
            }
            (Some((_, pa)), _) => {
                let p = held(&runs_before(start)).unwrap_or(pa);
                out.extend(std::iter::repeat_n(p, len));
            }
            (None, _) => {
                let Some(p) = positions[first] else {
                    unreachable!("first is seen")
                };
                let p = held(&runs_after(first)).unwrap_or(p);
                out.extend(std::iter::repeat_n(p, len));
            }
        }
    }
    Ok(Track {
        name: name.to_owned(),
        positions: out,
        seen,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|f| f as f64 / 120.0).collect()
    }

    /// The anchor is the middle frame of the seen run (the earlier of two middles) and the
    /// median of each coordinate; the run stops at the first unseen sample.
    #[test]
    fn an_anchor_is_the_middle_frame_and_the_median_of_its_run() {
        let mut positions: Vec<Option<Point3>> = (0..20)
            .map(|k| Some(Point3::new(k as f64, -(k as f64), (k % 3) as f64)))
            .collect();
        positions[14] = None;
        // four seen, walked forwards: frames 10..=13
        let (frame, p) = anchor(&positions, 10..20);
        assert_eq!((frame, p), (11, Point3::new(12.0, -11.0, 1.0)));
        // five, walked backwards from 9: frames 9, 8, 7, 6, 5
        let (frame, p) = anchor(&positions, (0..10).rev().take(5));
        assert_eq!((frame, p), (7, Point3::new(7.0, -7.0, 1.0)));
    }

    #[test]
    fn a_trim_takes_samples_off_either_end_of_a_piece() {
        let mut piece = (10, 20, 11);
        trim(&mut piece, 10, 12);
        assert_eq!(piece, (13, 20, 8));
        trim(&mut piece, 18, 20);
        assert_eq!(piece, (13, 17, 5));
    }

    /// A body moving at (0.5, −0.25, 0.1) m/s, seen at 120 Hz: two anchors' worth of frames
    /// give that velocity, fewer give none.
    #[test]
    fn a_motion_is_the_anchor_and_the_velocity_to_the_next_anchor() {
        let times = times(40);
        let at = |t: f64| Point3::new(1.0 + 0.5 * t, 2.0 - 0.25 * t, 0.8 + 0.1 * t);
        let positions: Vec<Option<Point3>> = times.iter().map(|&t| Some(at(t))).collect();
        let frames: Vec<usize> = (20..30).collect();
        let m = Motion::of(&positions, &times, &frames);
        assert_eq!((m.frame, m.position), (22, at(times[22])));
        for (v, expected) in m.velocity.iter().zip([0.5, -0.25, 0.1]) {
            assert!((v - expected).abs() < 1e-9, "{:?}", m.velocity);
        }
        let later = m.at(0.5);
        assert!(later.distance(at(times[22] + 0.5)) < 1e-9, "{later:?}");
        // seen from its end backwards, the same velocity
        let back: Vec<usize> = (10..=29).rev().collect();
        let m = Motion::of(&positions, &times, &back);
        assert_eq!(m.frame, 27);
        assert!((m.velocity[0] - 0.5).abs() < 1e-9, "{:?}", m.velocity);
        // nine frames are not two anchors' worth
        let m = Motion::of(&positions, &times, &frames[..9]);
        assert_eq!(m.velocity, [0.0; 3]);
        assert_eq!(m.at(1.0), m.position);
    }

    #[test]
    fn spikes_are_dropped_and_teleports_refused() {
        let p = |x: f64| Some(Point3::new(x, 1.0, 0.8));
        let params = ReadParams::default();
        let mut w = Vec::new();
        let mut track: Vec<Option<Point3>> = (0..40).map(|f| p(1.0 + 0.001 * f as f64)).collect();
        track[10] = p(1.5);
        track[11] = p(1.5);
        drop_spikes("b", &mut track, &times(40), &params, &mut w).unwrap();
        assert_eq!(track[10], None);
        assert_eq!(track[11], None);
        assert!(track[12].is_some());
        assert!(
            matches!(
                &w[0],
                Warning::Spike {
                    frame: 10,
                    frames: 2,
                    ..
                }
            ),
            "{w:?}"
        );
        let mut jump: Vec<Option<Point3>> = (0..40).map(|f| p(if f < 20 { 1.0 } else { 2.0 })).collect();
        let e = drop_spikes("cup", &mut jump, &times(40), &params, &mut w).unwrap_err();
        assert!(e.to_string().contains("frame 20, body cup: teleports"), "{e}");
        let mut start_spike: Vec<Option<Point3>> = (0..40).map(|_| p(1.0)).collect();
        start_spike[0] = p(3.0);
        drop_spikes("b", &mut start_spike, &times(40), &params, &mut w).unwrap();
        assert_eq!(start_spike[0], None);
    }

    #[test]
    fn a_spike_is_at_most_spike_s_long_wherever_the_times_start() {
        // 0.1 s at 120 Hz: 12 samples 2 m off the track are a spike, 13 a teleport (2 m
        // takes 0.4 s at `max_speed`, so no trim of at most 12 samples at either jump
        // makes it a motion)
        let p = |x: f64| Some(Point3::new(x, 1.0, 0.8));
        let params = ReadParams::default();
        for start in [0.0, 1000.0] {
            let times: Vec<f64> = times(60).iter().map(|t| t + start).collect();
            for (len, spike) in [(12, true), (13, false)] {
                let mut track: Vec<Option<Point3>> = (0..60).map(|f| p(1.0 + 0.001 * f as f64)).collect();
                for s in track.iter_mut().skip(20).take(len) {
                    *s = p(3.0);
                }
                let mut w = Vec::new();
                let result = drop_spikes("b", &mut track, &times, &params, &mut w);
                assert_eq!(result.is_ok(), spike, "from {start} s, {len} samples: {result:?}");
                if spike {
                    assert!(track[20..20 + len].iter().all(Option::is_none));
                    assert!(track[19].is_some() && track[20 + len].is_some());
                    assert!(
                        matches!(&w[..], [Warning::Spike { frame: 20, frames, .. }] if *frames == len),
                        "{w:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_few_samples_between_gaps_off_a_resting_place_are_a_spike() {
        // at rest at 0.75 m, lost for 10 frames, 3 samples, lost for 10 more, at rest again:
        // the 3 samples 8 cm up are dropped, 5 mm up kept; were the body moving on both
        // sides, 8 cm would be within what an acceleration over the gaps allows, and kept
        let params = ReadParams::default();
        for (moving, dz, dropped) in [(false, 0.08, true), (false, 0.005, false), (true, 0.08, false)] {
            let x = |f: usize| if moving { 1.0 + 0.5 * f as f64 / 120.0 } else { 1.0 };
            let mut track: Vec<Option<Point3>> = (0..400).map(|f| Some(Point3::new(x(f), 1.0, 0.75))).collect();
            for f in (200..210).chain(213..223) {
                track[f] = None;
            }
            for f in 210..213 {
                track[f] = Some(Point3::new(x(f), 1.0, 0.75 + dz));
            }
            let mut w = Vec::new();
            drop_spikes("cup", &mut track, &times(400), &params, &mut w).unwrap();
            let what = format!("moving {moving}, {dz} m up");
            assert_eq!(track[210..213].iter().all(Option::is_none), dropped, "{what}: {w:?}");
            assert_eq!(w.len(), usize::from(dropped), "{what}: {w:?}");
        }
    }

    #[test]
    fn spikes_near_the_ends_of_a_track_are_dropped() {
        let p = |z: f64| Some(Point3::new(1.0, 1.0, z));
        let params = ReadParams::default();
        // the second sample off by 8 cm: the nearest long piece is 11 frames away, but the
        // samples on either side of it meet
        let mut w = Vec::new();
        let mut early: Vec<Option<Point3>> = (0..600).map(|_| p(0.8)).collect();
        early[1] = p(0.88);
        for s in early.iter_mut().take(13).skip(10) {
            *s = p(0.66);
        }
        drop_spikes("Hip", &mut early, &times(600), &params, &mut w).unwrap();
        assert_eq!((early[1], early[10], early[0], early[2]), (None, None, p(0.8), p(0.8)));
        assert_eq!(w.len(), 2, "{w:?}");
        // the last two samples off after a dropout of 23 frames: only a long piece beyond
        // the gap sees them, but they end the track right after a jump from a longer piece
        let mut w = Vec::new();
        let mut late: Vec<Option<Point3>> = (0..600).map(|_| p(0.75)).collect();
        for s in late.iter_mut().take(587).skip(564) {
            *s = None;
        }
        late[598] = p(0.9);
        late[599] = p(0.9);
        drop_spikes("plate", &mut late, &times(600), &params, &mut w).unwrap();
        assert_eq!((late[597], late[598], late[599]), (p(0.75), None, None));
        assert!(
            matches!(
                &w[..],
                [Warning::Spike {
                    frame: 598,
                    frames: 2,
                    ..
                }]
            ),
            "{w:?}"
        );
    }

    #[test]
    fn of_two_short_pieces_after_a_gap_the_one_off_the_motion_is_the_spike() {
        // a dropout of 13 frames, then one sample 15 cm off and one back on the track, the
        // track's last two: both lie within what the long piece before the gap allows
        let p = |y: f64| Some(Point3::new(1.0, y, 0.75));
        let params = ReadParams::default();
        let mut w = Vec::new();
        let mut track: Vec<Option<Point3>> = (0..600).map(|_| p(2.26)).collect();
        for s in track.iter_mut().take(598).skip(585) {
            *s = None;
        }
        track[598] = p(2.11);
        drop_spikes("plate", &mut track, &times(600), &params, &mut w).unwrap();
        assert_eq!((track[598], track[599]), (None, p(2.26)));
        assert!(
            matches!(
                &w[..],
                [Warning::Spike {
                    frame: 598,
                    frames: 1,
                    ..
                }]
            ),
            "{w:?}"
        );
    }

    /// At 120 Hz and 0.5 s the limit is 60 frames: a gap of 60 is filled along the line,
    /// one of 61 is held and flagged.
    #[test]
    fn a_gap_of_exactly_the_limit_is_interpolated_without_a_warning() {
        let params = ReadParams::default();
        for (len, interpolated) in [(60, true), (61, false)] {
            let mut w = Vec::new();
            let mut v: Vec<Option<Point3>> = (0..200).map(|f| Some(Point3::new(f as f64, 0.0, 0.0))).collect();
            for s in &mut v[50..50 + len] {
                *s = None;
            }
            let t = fill_gaps("b", v, 120.0, &params, &mut w).unwrap();
            assert_eq!(
                t.positions()[80].x == 80.0,
                interpolated,
                "{len}: {:?}",
                t.positions()[80]
            );
            assert_eq!(w.is_empty(), interpolated, "{len}: {w:?}");
        }
    }

    #[test]
    fn gaps_are_interpolated_up_to_the_limit_and_flagged_beyond() {
        let params = ReadParams::default(); // 0.5 s = 60 frames at 120 Hz
        let mut w = Vec::new();
        let mut v: Vec<Option<Point3>> = (0..200).map(|f| Some(Point3::new(f as f64, 0.0, 0.0))).collect();
        for s in v.iter_mut().take(30).skip(10) {
            *s = None;
        }
        for s in v.iter_mut().take(170).skip(100) {
            *s = None;
        }
        v[0] = None;
        let t = fill_gaps("b", v, 120.0, &params, &mut w).unwrap();
        assert_eq!(t.positions()[20].x, 20.0, "interpolated");
        assert_eq!(t.positions()[0].x, 1.0, "the start holds the first seen");
        assert_eq!(t.positions()[150].x, 99.0, "a long gap holds the last seen");
        assert!(!t.seen()[150] && t.seen()[99]);
        assert_eq!(w.len(), 1);
        assert!(
            w[0].to_string().contains("frames 100-169, body b: gap of 70 frames"),
            "{}",
            w[0]
        );
    }

    #[test]
    fn a_gap_of_a_body_at_rest_is_filled_without_a_bulge() {
        // at rest with ±2 mm of noise; the noise on either side of a 0.4 s gap reads as a
        // slow drift, which a curve through it would carry far into the gap
        let params = ReadParams::default();
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut noise = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.004
        };
        let mut v: Vec<Option<Point3>> = (0..200).map(|_| Some(Point3::new(noise(), noise(), noise()))).collect();
        // a drift of 2 mm across the runs on each side, within the noise
        for (f, s) in v.iter_mut().enumerate() {
            if let Some(p) = s {
                let drift = if f < 100 { -0.002 } else { 0.002 } * (1.0 - (f as f64 - 100.0).abs() / 100.0);
                p.z += drift;
            }
        }
        for s in v.iter_mut().take(124).skip(76) {
            *s = None;
        }
        let worst = |still_speed: f64| {
            let p = ReadParams {
                still_speed,
                ..params.clone()
            };
            let t = fill_gaps("b", v.clone(), 120.0, &p, &mut Vec::new()).unwrap();
            t.positions()[76..124]
                .iter()
                .map(|q| q.distance(Point3::new(0.0, 0.0, 0.0)))
                .fold(0.0, f64::max)
        };
        let (flat, curved) = (worst(params.still_speed), worst(0.0));
        assert!(flat < 0.004, "{flat}");
        assert!(curved > 0.005, "without the rule the fill bulges: {curved}");
    }

    #[test]
    fn a_gap_at_the_end_holds_a_resting_body_at_its_place_and_a_moving_one_at_its_last_sample() {
        let params = ReadParams::default();
        // at rest at the origin, the three samples before a gap to the end 4 cm off
        let mut v: Vec<Option<Point3>> = (0..100).map(|_| Some(Point3::new(0.0, 0.0, 0.0))).collect();
        for s in v.iter_mut().take(70).skip(67) {
            *s = Some(Point3::new(0.04, 0.0, 0.0));
        }
        for s in v.iter_mut().skip(70) {
            *s = None;
        }
        let t = fill_gaps("b", v.clone(), 120.0, &params, &mut Vec::new()).unwrap();
        assert_eq!(t.positions()[99], Point3::new(0.0, 0.0, 0.0));
        // the same at the start
        v.reverse();
        let t = fill_gaps("b", v, 120.0, &params, &mut Vec::new()).unwrap();
        assert_eq!(t.positions()[0], Point3::new(0.0, 0.0, 0.0));
        // moving at 0.6 m/s: the last sample
        let w: Vec<Option<Point3>> = (0..100)
            .map(|f| (f < 70).then(|| Point3::new(0.005 * f as f64, 0.0, 0.0)))
            .collect();
        let t = fill_gaps("b", w, 120.0, &params, &mut Vec::new()).unwrap();
        assert_eq!(t.positions()[99], Point3::new(0.005 * 69.0, 0.0, 0.0));
    }

    #[test]
    fn a_gap_on_a_curved_walk_follows_the_curve_not_its_chord() {
        // a walk at 1 m/s on a circle of radius 1 m, 0.4 s (48 frames) unseen
        let params = ReadParams::default();
        let on_circle = |f: usize| {
            let a = f as f64 / 120.0;
            Point3::new(a.cos(), a.sin(), 1.0)
        };
        let mut v: Vec<Option<Point3>> = (0..200).map(|f| Some(on_circle(f))).collect();
        for s in v.iter_mut().take(124).skip(76) {
            *s = None;
        }
        let mut w = Vec::new();
        let t = fill_gaps("b", v, 120.0, &params, &mut w).unwrap();
        assert!(w.is_empty());
        let worst = (76..124)
            .map(|f| t.positions()[f].distance(on_circle(f)))
            .fold(0.0, f64::max);
        // the chord between the anchors (frames 72 and 127) misses the arc by
        // 1 - cos(55/240) = 26 mm at its middle
        let chord = on_circle(72).lerp(on_circle(127), 0.5).distance(on_circle(100));
        assert!(chord > 0.02, "{chord}");
        assert!(worst < 0.001, "the fill is {worst:.4} m off the arc");
    }

    #[test]
    fn parameters_are_checked() {
        let mut p = ReadParams::default();
        assert!(p.check().is_ok());
        p.max_speed = 0.0;
        assert!(p.check().unwrap_err().to_string().contains("max_speed"));
        p.max_speed = 1.0;
        p.max_gap_s = f64::NAN;
        assert!(p.check().unwrap_err().to_string().contains("max_gap_s"));
        p.max_gap_s = 0.5;
        p.still_speed = -0.1;
        assert!(p.check().unwrap_err().to_string().contains("still_speed"));
    }
}
