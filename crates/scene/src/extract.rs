//! From a recording to the state sequences of every level (thesis §4.3): the person's zone
//! with hysteresis, grasps and releases, the [`WorldState`] sequence with frame ranges, and
//! from it the H1 sequence (at macro-action boundaries), the H2 branch segments and the H3
//! walking paths as grid-cell sequences.
//!
//! Detection works on smoothed tracks (a running median against isolated outliers, then a
//! running mean against marker noise):
//!
//! - **zone**: the [`ZoneTracker`] over the person's floor position (one enters a circle at
//!   its radius and leaves it beyond the radius plus the scene's hysteresis);
//! - **at rest**: an object is at rest on a surface when, over `rest_window_s`, it stays
//!   within `rest_spread` of its mean and that mean lies on the surface's footprint (grown by
//!   `footprint_margin`) within `level_tolerance` of one of its levels;
//! - **grasp**: an object at rest moves more than `grasp_distance` from its rest position;
//!   the grasp is dated to the first frame after the last one within `onset_distance` of it
//!   (the start of the lift); the person must then be within `reach`;
//! - **release**: a held object comes to rest on a surface; dated to the first frame of
//!   the rest window.

use crate::error::SceneError;
use crate::geometry::{Point, Point3};
use crate::grid::Cell;
use crate::recording::{Recording, Warning};
use crate::scene::{Scene, ZoneTracker};
use crate::vocab::{BranchState, H1State, Location, MacroAction, Object, WorldState, Zone};

/// Thresholds of the extraction (metres and seconds).
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractParams {
    /// Running-median window, frames (odd).
    pub median_frames: usize,
    /// Running-mean window after the median, frames (odd).
    pub mean_frames: usize,
    /// How long an object must be still to be at rest, seconds.
    pub rest_window_s: f64,
    /// How far from its mean a still object may wander within the window, metres.
    pub rest_spread: f64,
    /// Displacement from the rest position that makes a grasp, metres.
    pub grasp_distance: f64,
    /// Displacement that dates the start of a grasp, metres.
    pub onset_distance: f64,
    /// Height tolerance around a surface level, metres.
    pub level_tolerance: f64,
    /// Growth of a surface's footprint when deciding what an object rests on, metres.
    pub footprint_margin: f64,
    /// Largest horizontal distance between the person and an object at a grasp, metres.
    pub reach: f64,
    /// Largest horizontal distance between the person and a held object, metres.
    pub carry_distance: f64,
}

impl Default for ExtractParams {
    fn default() -> Self {
        ExtractParams {
            median_frames: 7,
            mean_frames: 9,
            rest_window_s: 0.25,
            rest_spread: 0.005,
            grasp_distance: 0.02,
            onset_distance: 0.003,
            level_tolerance: 0.04,
            footprint_margin: 0.03,
            reach: 1.0,
            carry_distance: 1.5,
        }
    }
}

impl ExtractParams {
    /// Checks every threshold.
    ///
    /// # Errors
    /// [`SceneError::Parameter`] naming the first bad one.
    pub fn check(&self) -> Result<(), SceneError> {
        for (name, v) in [("median_frames", self.median_frames), ("mean_frames", self.mean_frames)] {
            if v == 0 || v % 2 == 0 {
                return Err(SceneError::Parameter {
                    name,
                    value: v as f64,
                    reason: "must be odd",
                });
            }
        }
        for (name, v) in [
            ("rest_window_s", self.rest_window_s),
            ("rest_spread", self.rest_spread),
            ("grasp_distance", self.grasp_distance),
            ("onset_distance", self.onset_distance),
            ("level_tolerance", self.level_tolerance),
            ("reach", self.reach),
            ("carry_distance", self.carry_distance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SceneError::Parameter {
                    name,
                    value: v,
                    reason: "must be positive",
                });
            }
        }
        if !(self.footprint_margin.is_finite() && self.footprint_margin >= 0.0) {
            return Err(SceneError::Parameter {
                name: "footprint_margin",
                value: self.footprint_margin,
                reason: "must not be negative",
            });
        }
        if self.onset_distance >= self.grasp_distance {
            return Err(SceneError::Parameter {
                name: "onset_distance",
                value: self.onset_distance,
                reason: "must be below grasp_distance",
            });
        }
        Ok(())
    }
}

/// A value over a range of frames, `start..=end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span<T> {
    /// The value.
    pub value: T,
    /// First frame.
    pub start: usize,
    /// Last frame (equal to `start` for a state left in the frame it was entered).
    pub end: usize,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The person went from one zone to another.
    Zone {
        /// The zone left.
        from: Zone,
        /// The zone entered.
        to: Zone,
    },
    /// The person took an object from a surface.
    Grasp {
        /// The object.
        object: Object,
        /// The surface.
        from: Location,
    },
    /// The person put the held object on a surface.
    Release {
        /// The object.
        object: Object,
        /// The surface.
        to: Location,
    },
}

impl EventKind {
    fn rank(&self) -> u8 {
        match self {
            EventKind::Release { .. } => 0,
            EventKind::Zone { .. } => 1,
            EventKind::Grasp { .. } => 2,
        }
    }
}

/// An event and its frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Event {
    /// The frame it happened at.
    pub frame: usize,
    /// What happened.
    pub kind: EventKind,
}

/// One carried object: the H2 branch segment from the end of the previous carry (or the
/// start of the recording) to this release, as in thesis table 4.4.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchSegment {
    /// The object carried.
    pub object: Object,
    /// Where it was grasped (`None` when it was already held at the first frame).
    pub from: Option<Location>,
    /// Where it was released.
    pub to: Location,
    /// The macro action of the move, if it is one of the six (table ↔ shelf).
    pub macro_action: Option<MacroAction>,
    /// First frame.
    pub start: usize,
    /// Frame of the release.
    pub end: usize,
    /// The branch states of the object's kind, consecutive duplicates merged.
    pub states: Vec<Span<BranchState>>,
}

/// A walk of the person between two zones: an H3 demonstration. The cells run from where
/// the person stood at the start (a grasp, a release, or the first frame) to where they
/// stood at the end; `from` and `to` name the zones whose way points the navigation level
/// plans between (thesis §4.3.4).
#[derive(Debug, Clone, PartialEq)]
pub struct WalkingPath {
    /// Zone at the start.
    pub from: Zone,
    /// Zone at the end.
    pub to: Zone,
    /// First frame (a grasp, a release or the start of the recording).
    pub start: usize,
    /// Last frame (the next grasp, release or the end).
    pub end: usize,
    /// The cells visited, 8-connected, without consecutive repeats.
    pub cells: Vec<Cell>,
}

/// Everything extracted from one recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequences {
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub rate_hz: f64,
    /// The world state at the first frame.
    pub initial: WorldState,
    /// Zone changes, grasps and releases, in frame order.
    pub events: Vec<Event>,
    /// The world-state sequence.
    pub world_states: Vec<Span<WorldState>>,
    /// The H1 sequence: the H1 state wherever nothing is held, consecutive duplicates
    /// merged.
    pub h1: Vec<Span<H1State>>,
    /// One H2 segment per carried object.
    pub segments: Vec<BranchSegment>,
    /// One walking path per walk between two different zones.
    pub paths: Vec<WalkingPath>,
    /// What the reader and the extraction repaired, assumed or could not resolve.
    pub warnings: Vec<Warning>,
}

/// Running median then running mean of a track, per coordinate; at the ends the windows
/// keep their length and shift inwards.
pub fn smooth(positions: &[Point3], median_frames: usize, mean_frames: usize) -> Vec<Point3> {
    let n = positions.len();
    let hm = median_frames / 2;
    let mut med = Vec::with_capacity(n);
    let mut buf: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    // windows keep their length at the ends (shifted inwards), so that a run of outliers
    // at the very end is outvoted as well as one in the middle
    let window = |i: usize, h: usize| {
        let len = (2 * h + 1).min(n);
        let lo = i.saturating_sub(h).min(n - len);
        (lo, lo + len - 1)
    };
    for i in 0..n {
        let (lo, hi) = window(i, hm);
        for b in buf.iter_mut() {
            b.clear();
        }
        for p in &positions[lo..=hi] {
            buf[0].push(p.x);
            buf[1].push(p.y);
            buf[2].push(p.z);
        }
        let m = buf.each_mut().map(|b| {
            b.sort_by(f64::total_cmp);
            let k = b.len();
            if k % 2 == 1 {
                b[k / 2]
            } else {
                0.5 * (b[k / 2 - 1] + b[k / 2])
            }
        });
        med.push(Point3::new(m[0], m[1], m[2]));
    }
    let ha = mean_frames / 2;
    let mut prefix = vec![[0.0f64; 3]; n + 1];
    for i in 0..n {
        prefix[i + 1] = [
            prefix[i][0] + med[i].x,
            prefix[i][1] + med[i].y,
            prefix[i][2] + med[i].z,
        ];
    }
    (0..n)
        .map(|i| {
            let (lo, hi) = window(i, ha);
            let hi = hi + 1;
            let k = (hi - lo) as f64;
            Point3::new(
                (prefix[hi][0] - prefix[lo][0]) / k,
                (prefix[hi][1] - prefix[lo][1]) / k,
                (prefix[hi][2] - prefix[lo][2]) / k,
            )
        })
        .collect()
}

/// The world-state sequence from an initial state and events in frame order.
///
/// # Errors
/// [`SceneError::TwoHeld`] if a grasp would make two objects held.
pub fn world_states_from_events(
    initial: WorldState,
    events: &[Event],
    frames: usize,
) -> Result<Vec<Span<WorldState>>, SceneError> {
    let last = frames.saturating_sub(1);
    let mut out = vec![Span {
        value: initial,
        start: 0,
        end: last,
    }];
    let mut state = initial;
    for e in events {
        state = match e.kind {
            EventKind::Zone { to, .. } => state.with_zone(to),
            EventKind::Grasp { object, .. } => {
                state.with_location(object, Location::Person).map_err(|err| match err {
                    SceneError::TwoHeld { first, second, .. } => SceneError::TwoHeld {
                        frame: Some(e.frame),
                        first,
                        second,
                    },
                    other => other,
                })?
            }
            EventKind::Release { object, to } => state.with_location(object, to)?,
        };
        if let Some(prev) = out.last_mut() {
            prev.end = e.frame.saturating_sub(1).max(prev.start);
        }
        out.push(Span {
            value: state,
            start: e.frame,
            end: last,
        });
    }
    Ok(out)
}

enum ObjectState {
    AtRest {
        location: Location,
        rest: Point3,
        since: usize,
    },
    Held,
}

/// Extracts every level's sequences from a recording of `scene`.
///
/// # Errors
/// [`SceneError::Parameter`] for bad thresholds; [`SceneError::TwoHeld`] when a second
/// object is grasped while one is held (naming the frame and both bodies);
/// [`SceneError::MovedWithoutPerson`] when an object moves or is carried with the person out
/// of reach; [`SceneError::OffSurface`] when an object rests where no surface is.
///
/// Complexity: `O(frames · (objects · rest window + smoothing windows))`.
pub fn extract(scene: &Scene, recording: &Recording, params: &ExtractParams) -> Result<Sequences, SceneError> {
    params.check()?;
    let n = recording.n_frames();
    if n == 0 {
        return Err(SceneError::NoFrames);
    }
    let mut warnings: Vec<Warning> = recording.warnings().to_vec();
    let person = smooth(recording.person().positions(), params.median_frames, params.mean_frames);
    let objects: Vec<Vec<Point3>> = Object::ALL
        .iter()
        .map(|o| {
            smooth(
                recording.object(*o).positions(),
                params.median_frames,
                params.mean_frames,
            )
        })
        .collect();

    // zones
    let mut tracker = ZoneTracker::new(scene, person[0].plane());
    let mut zones = Vec::with_capacity(n);
    let mut events = Vec::new();
    for (f, p) in person.iter().enumerate() {
        if let Some((from, to)) = tracker.update(p.plane()) {
            events.push(Event {
                frame: f,
                kind: EventKind::Zone { from, to },
            });
        }
        zones.push(tracker.zone());
    }
    let initial_zone = zones[0];

    // rest windows
    let window = ((params.rest_window_s * recording.rate_hz()).round() as usize).clamp(2, n.max(2));
    let rest_at = |track: &[Point3], f: usize| -> Option<Point3> {
        let end = (f + window).min(track.len());
        if end - f < window.min(track.len()) || end <= f {
            return None;
        }
        let k = (end - f) as f64;
        let mut m = Point3::new(0.0, 0.0, 0.0);
        for p in &track[f..end] {
            m.x += p.x / k;
            m.y += p.y / k;
            m.z += p.z / k;
        }
        track[f..end]
            .iter()
            .all(|p| p.distance(m) <= params.rest_spread)
            .then_some(m)
    };
    let horizontal = |a: Point3, b: Point3| a.plane().distance(b.plane());
    let surface = |p: Point3| scene.surface_at(p, params.footprint_margin, params.level_tolerance);

    // initial locations
    let mut states = Vec::with_capacity(10);
    let mut initial_locations = [Location::Table; 10];
    let mut held: Option<Object> = None;
    for o in Object::ALL {
        let track = &objects[o.index()];
        let state = match rest_at(track, 0).and_then(|m| surface(m).map(|l| (l, m))) {
            Some((location, rest)) => ObjectState::AtRest {
                location,
                rest,
                since: 0,
            },
            None => {
                let d = horizontal(track[0], person[0]);
                if d > params.carry_distance {
                    return Err(SceneError::OffSurface {
                        frame: 0,
                        body: scene.object(o).body().to_owned(),
                        x: track[0].x,
                        y: track[0].y,
                        z: track[0].z,
                    });
                }
                if let Some(first) = held {
                    return Err(SceneError::TwoHeld {
                        frame: Some(0),
                        first,
                        second: o,
                    });
                }
                held = Some(o);
                ObjectState::Held
            }
        };
        initial_locations[o.index()] = match state {
            ObjectState::AtRest { location, .. } => location,
            ObjectState::Held => Location::Person,
        };
        states.push(state);
    }
    let initial = WorldState::new(initial_locations, initial_zone)?;

    // grasps and releases
    for f in 0..n {
        for o in Object::ALL {
            let track = &objects[o.index()];
            let p = track[f];
            match states[o.index()] {
                ObjectState::AtRest { location, rest, since } => {
                    if p.distance(rest) <= params.grasp_distance {
                        continue;
                    }
                    let g = (since..f)
                        .rev()
                        .find(|k| track[*k].distance(rest) <= params.onset_distance)
                        .map_or(since, |k| k + 1);
                    let d = horizontal(track[g], person[g]);
                    if d > params.reach {
                        return Err(SceneError::MovedWithoutPerson {
                            frame: g,
                            body: scene.object(o).body().to_owned(),
                            distance: d,
                        });
                    }
                    if let Some(first) = held {
                        return Err(SceneError::TwoHeld {
                            frame: Some(g),
                            first,
                            second: o,
                        });
                    }
                    if location.zone() != Some(zones[g]) {
                        warnings.push(Warning::OutsideZone {
                            frame: g,
                            object: o,
                            action: "grasp",
                            zone: zones[g],
                            surface: location,
                        });
                    }
                    events.push(Event {
                        frame: g,
                        kind: EventKind::Grasp {
                            object: o,
                            from: location,
                        },
                    });
                    held = Some(o);
                    states[o.index()] = ObjectState::Held;
                }
                ObjectState::Held => {
                    if let Some((location, rest)) = rest_at(track, f).and_then(|m| surface(m).map(|l| (l, m))) {
                        if location.zone() != Some(zones[f]) {
                            warnings.push(Warning::OutsideZone {
                                frame: f,
                                object: o,
                                action: "release",
                                zone: zones[f],
                                surface: location,
                            });
                        }
                        events.push(Event {
                            frame: f,
                            kind: EventKind::Release {
                                object: o,
                                to: location,
                            },
                        });
                        held = None;
                        states[o.index()] = ObjectState::AtRest {
                            location,
                            rest,
                            since: f,
                        };
                        continue;
                    }
                    let d = horizontal(p, person[f]);
                    if d > params.carry_distance {
                        if rest_at(track, f).is_some() {
                            return Err(SceneError::OffSurface {
                                frame: f,
                                body: scene.object(o).body().to_owned(),
                                x: p.x,
                                y: p.y,
                                z: p.z,
                            });
                        }
                        return Err(SceneError::MovedWithoutPerson {
                            frame: f,
                            body: scene.object(o).body().to_owned(),
                            distance: d,
                        });
                    }
                }
            }
        }
    }
    sort_events(&mut events);

    let world_states = world_states_from_events(initial, &events, n)?;
    let h1 = h1_sequence(&world_states);
    let segments = branch_segments(&world_states, &events);
    let paths = walking_paths(scene, &person, &zones, &events);
    Ok(Sequences {
        frames: n,
        rate_hz: recording.rate_hz(),
        initial,
        events,
        world_states,
        h1,
        segments,
        paths,
        warnings,
    })
}

/// Events in frame order; within a frame releases come first, then zone changes, then
/// grasps, so that a hand lets go before it takes and the person has arrived before taking.
fn sort_events(events: &mut [Event]) {
    events.sort_by_key(|e| (e.frame, e.kind.rank()));
}

/// The H1 states of the spans with nothing held, consecutive duplicates merged.
pub fn h1_sequence(world_states: &[Span<WorldState>]) -> Vec<Span<H1State>> {
    let mut out: Vec<Span<H1State>> = Vec::new();
    for s in world_states {
        let Some(h) = H1State::from_world(&s.value) else {
            continue;
        };
        match out.last_mut() {
            Some(last) if last.value == h => last.end = s.end,
            _ => out.push(Span {
                value: h,
                start: s.start,
                end: s.end,
            }),
        }
    }
    out
}

fn branch_segments(world_states: &[Span<WorldState>], events: &[Event]) -> Vec<BranchSegment> {
    // world_states[i + 1] is the state after events[i]
    let mut out = Vec::new();
    let mut seg_start = 0usize;
    let mut grasp: Option<(Object, Location)> = None;
    for (i, e) in events.iter().enumerate() {
        match e.kind {
            EventKind::Grasp { object, from } => grasp = Some((object, from)),
            EventKind::Release { object, to } => {
                let from = grasp.filter(|(o, _)| *o == object).map(|(_, l)| l);
                grasp = None;
                let kind = object.kind();
                let mut states: Vec<Span<BranchState>> = Vec::new();
                for s in &world_states[seg_start..=i + 1] {
                    let b = BranchState::from_world(&s.value, kind);
                    match states.last_mut() {
                        Some(last) if last.value == b => last.end = s.end,
                        _ => states.push(Span {
                            value: b,
                            start: s.start,
                            end: s.end,
                        }),
                    }
                }
                if let Some(last) = states.last_mut() {
                    last.end = e.frame.max(last.start);
                }
                out.push(BranchSegment {
                    object,
                    from,
                    to,
                    macro_action: from.and_then(|f| MacroAction::for_move(kind, f, to)),
                    start: world_states[seg_start].start,
                    end: e.frame,
                    states,
                });
                seg_start = i + 1;
            }
            EventKind::Zone { .. } => {}
        }
    }
    out
}

fn walking_paths(scene: &Scene, person: &[Point3], zones: &[Zone], events: &[Event]) -> Vec<WalkingPath> {
    let n = person.len();
    let mut anchors: Vec<usize> = vec![0];
    anchors.extend(
        events
            .iter()
            .filter(|e| !matches!(e.kind, EventKind::Zone { .. }))
            .map(|e| e.frame),
    );
    anchors.push(n - 1);
    anchors.dedup();
    let grid = scene.grid();
    let mut out = Vec::new();
    for w in anchors.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a || zones[a] == zones[b] {
            continue;
        }
        let mut cells: Vec<Cell> = Vec::new();
        for p in &person[a..=b] {
            let c = grid.clamped_cell_at(Point::new(p.x, p.y));
            match cells.last() {
                Some(last) if *last == c => {}
                Some(last) if !last.is_adjacent8(c) => {
                    let line = grid.line(*last, c);
                    cells.extend_from_slice(&line[1..]);
                }
                _ => cells.push(c),
            }
        }
        out.push(WalkingPath {
            from: zones[a],
            to: zones[b],
            start: a,
            end: b,
            cells,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_removes_isolated_spikes_and_keeps_lines() {
        let mut v: Vec<Point3> = (0..50).map(|i| Point3::new(i as f64 * 0.01, 1.0, 0.5)).collect();
        v[20].y = 1.3;
        let s = smooth(&v, 7, 9);
        assert!((s[20].y - 1.0).abs() < 1e-12);
        assert!((s[25].x - 0.25).abs() < 1e-12, "a straight line is kept in the middle");
        assert_eq!(s.len(), 50);
    }

    /// The world state the tests start from, nothing held.
    fn start() -> WorldState {
        "2,2,2,2,1,1,1,1,1,1,2".parse().unwrap()
    }

    const CUP: Object = Object::Cup(crate::Color::Blue);

    fn grasp(frame: usize, object: Object, from: Location) -> Event {
        Event {
            frame,
            kind: EventKind::Grasp { object, from },
        }
    }

    fn release(frame: usize, object: Object, to: Location) -> Event {
        Event {
            frame,
            kind: EventKind::Release { object, to },
        }
    }

    fn walk(frame: usize, from: Zone, to: Zone) -> Event {
        Event {
            frame,
            kind: EventKind::Zone { from, to },
        }
    }

    #[test]
    fn world_states_follow_events() {
        let s0 = start();
        let ev = [
            grasp(10, CUP, Location::SmallShelf),
            walk(20, Zone::SmallShelf, Zone::Away),
            walk(40, Zone::Away, Zone::Table),
            release(50, CUP, Location::Table),
        ];
        let ws = world_states_from_events(s0, &ev, 100).unwrap();
        assert_eq!(ws.len(), 5);
        assert_eq!(ws[4].value.to_string(), "0,2,2,2,1,1,1,1,1,1,0");
        assert_eq!((ws[0].start, ws[0].end, ws[4].start, ws[4].end), (0, 9, 50, 99));
        let h = h1_sequence(&ws);
        assert_eq!(h.len(), 2);
        assert_eq!(h[1].value.values(), [1, 3, 0, 4, 0, 2]);
        let seg = branch_segments(&ws, &ev);
        assert_eq!(seg.len(), 1);
        assert_eq!(seg[0].macro_action, Some(MacroAction::CupShelvesToTable));
        let vals: Vec<String> = seg[0].states.iter().map(|s| s.value.to_string()).collect();
        assert_eq!(
            vals,
            [
                "[0,0,4,2,0]",
                "[0,0,3,2,1]",
                "[0,0,3,3,1]",
                "[0,0,3,0,1]",
                "[1,0,3,0,0]"
            ]
        );
        let two = [ev[0], grasp(12, Object::Jug, Location::BigShelf)];
        let e = world_states_from_events(s0, &two, 100).unwrap_err().to_string();
        assert!(
            e.contains("frame 12") && e.contains("cup_blue") && e.contains("jug"),
            "{e}"
        );
    }

    #[test]
    fn within_a_frame_a_release_comes_before_a_zone_change_and_a_grasp() {
        let take = grasp(10, Object::Jug, Location::BigShelf);
        let arrive = walk(10, Zone::Table, Zone::BigShelf);
        let put = release(10, CUP, Location::Table);
        let earlier = Event { frame: 9, ..take };
        let mut events = [take, arrive, earlier, put];
        sort_events(&mut events);
        assert_eq!(events, [earlier, put, arrive, take]);
        let mut events = [arrive, take, put];
        sort_events(&mut events);
        assert_eq!(events, [put, arrive, take]);
        // with the cup in hand, it is put down in the frame the jug is taken
        let held = world_states_from_events(start(), &[grasp(5, CUP, Location::SmallShelf)], 100).unwrap()[1].value;
        assert!(world_states_from_events(held, &[take, put], 100).is_err());
        let ws = world_states_from_events(held, &[put, take], 100).unwrap();
        assert_eq!(ws.last().unwrap().start, 10);
    }

    #[test]
    fn a_second_carry_starts_its_segment_at_the_first_release() {
        let s0 = start();
        let ev = [
            grasp(10, CUP, Location::SmallShelf),
            release(20, CUP, Location::Table),
            walk(30, Zone::Table, Zone::BigShelf),
            grasp(40, Object::Jug, Location::BigShelf),
            release(50, Object::Jug, Location::Table),
        ];
        let ws = world_states_from_events(s0, &ev, 100).unwrap();
        let seg = branch_segments(&ws, &ev);
        assert_eq!(seg.len(), 2);
        assert_eq!((seg[0].start, seg[0].end, seg[1].start, seg[1].end), (0, 20, 20, 50));
        assert_eq!((seg[1].from, seg[1].to), (Some(Location::BigShelf), Location::Table));
        let starts: Vec<usize> = seg[1].states.iter().map(|s| s.start).collect();
        assert_eq!(starts, [20, 30, 40, 50]);
    }

    #[test]
    fn smoothing_windows_keep_their_length_at_the_ends() {
        // along a line, the 7-frame median at either end repeats the fourth frame from it
        // and the 9-frame mean averages four of those repeats with the next five frames
        let line: Vec<Point3> = (0..50).map(|i| Point3::new(i as f64 * 0.01, 1.0, 0.5)).collect();
        let s = smooth(&line, 7, 9);
        let end = (4.0 * 0.03 + 0.04 + 0.05 + 0.06 + 0.07 + 0.08) / 9.0;
        assert!((s[0].x - end).abs() < 1e-12, "{}", s[0].x);
        assert!((s[49].x - (0.49 - end)).abs() < 1e-12, "{}", s[49].x);
        assert!((s[7].x - 0.07).abs() < 1e-12 && (s[42].x - 0.42).abs() < 1e-12);
        // a run of three outliers is outvoted by a 7-frame median, in the middle and at an end
        let mut v = line.clone();
        for i in [20, 21, 22, 47, 48, 49] {
            v[i].y = 1.3;
        }
        let s = smooth(&v, 7, 1);
        assert!(s.iter().all(|p| (p.y - 1.0).abs() < 1e-12));
        let s = smooth(&v, 5, 1);
        assert!((s[21].y - 1.3).abs() < 1e-12, "a 5-frame median keeps a run of three");
        // a track shorter than a window is one window; of an even count the median is the
        // mean of the middle two
        let short: Vec<Point3> = [1.0, 2.0, 10.0, 3.0]
            .iter()
            .map(|&y| Point3::new(0.0, y, 0.0))
            .collect();
        assert!(smooth(&short, 7, 1).iter().all(|p| p.y == 2.5));
        let short: Vec<Point3> = [1.0, 2.0, 10.0].iter().map(|&y| Point3::new(0.0, y, 0.0)).collect();
        assert!(smooth(&short, 7, 1).iter().all(|p| p.y == 2.0));
        assert!(smooth(&short, 1, 9).iter().all(|p| (p.y - 13.0 / 3.0).abs() < 1e-12));
    }

    #[test]
    fn parameters_are_checked() {
        assert!(ExtractParams::default().check().is_ok());
        let p = ExtractParams {
            median_frames: 4,
            ..ExtractParams::default()
        };
        assert!(p.check().unwrap_err().to_string().contains("median_frames"));
        let p = ExtractParams {
            onset_distance: 0.05,
            ..ExtractParams::default()
        };
        assert!(p.check().unwrap_err().to_string().contains("onset_distance"));
    }

    #[test]
    fn every_threshold_is_refused_by_name() {
        let refused = |p: ExtractParams| p.check().map_err(|e| e.to_string()).unwrap_err();
        type Window = fn(&mut ExtractParams) -> &mut usize;
        let windows: [(&str, Window); 2] = [
            ("median_frames", |p| &mut p.median_frames),
            ("mean_frames", |p| &mut p.mean_frames),
        ];
        for (name, field) in windows {
            for n in [0, 2, 8] {
                let mut p = ExtractParams::default();
                *field(&mut p) = n;
                let e = refused(p);
                assert!(e.contains(name) && e.contains("must be odd"), "{name} = {n}: {e}");
            }
        }
        type Field = fn(&mut ExtractParams) -> &mut f64;
        let positive: [(&str, Field); 7] = [
            ("rest_window_s", |p| &mut p.rest_window_s),
            ("rest_spread", |p| &mut p.rest_spread),
            ("grasp_distance", |p| &mut p.grasp_distance),
            ("onset_distance", |p| &mut p.onset_distance),
            ("level_tolerance", |p| &mut p.level_tolerance),
            ("reach", |p| &mut p.reach),
            ("carry_distance", |p| &mut p.carry_distance),
        ];
        for (name, field) in positive {
            for v in [0.0, -0.5, f64::INFINITY, f64::NAN] {
                let mut p = ExtractParams::default();
                *field(&mut p) = v;
                let e = refused(p);
                assert!(e.contains(name) && e.contains("must be positive"), "{name} = {v}: {e}");
            }
        }
        for v in [-0.001, f64::INFINITY, f64::NAN] {
            let e = refused(ExtractParams {
                footprint_margin: v,
                ..ExtractParams::default()
            });
            assert!(
                e.contains("footprint_margin") && e.contains("must not be negative"),
                "{v}: {e}"
            );
        }
        let touching = ExtractParams {
            footprint_margin: 0.0,
            ..ExtractParams::default()
        };
        assert!(
            touching.check().is_ok(),
            "a margin of 0 keeps the footprints as they are"
        );
        let e = refused(ExtractParams {
            onset_distance: 0.02,
            grasp_distance: 0.02,
            ..ExtractParams::default()
        });
        assert!(
            e.contains("onset_distance") && e.contains("below grasp_distance"),
            "{e}"
        );
        let below = ExtractParams {
            onset_distance: 0.019,
            grasp_distance: 0.02,
            ..ExtractParams::default()
        };
        assert!(below.check().is_ok());
    }
}
