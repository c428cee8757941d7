//! Writing a demonstration as OptiTrack Motive writes a CSV export, with the flaws of real
//! capture: marker noise, jitter (isolated jumps of a body, as when markers swap), and
//! dropouts (runs of empty cells).

use crate::act::Motion;
use crate::error::DemoError;
use hirl_scene::{Object, Point3, Scene, UpAxis};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use std::fmt::Write;

/// The flaws added to the true motion.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseParams {
    /// Standard deviation of the position noise per axis, metres.
    pub position_sd: f64,
    /// Standard deviation of the rotation noise, degrees.
    pub rotation_sd_deg: f64,
    /// Probability per body and frame that a jump (jitter) starts.
    pub jitter_rate: f64,
    /// Smallest and largest size of a jump, metres.
    pub jitter_size: (f64, f64),
    /// Longest jump, frames.
    pub jitter_frames: usize,
    /// Probability per body and frame that a dropout starts.
    pub dropout_rate: f64,
    /// Shortest and longest dropout, frames.
    pub dropout_frames: (usize, usize),
}

impl Default for NoiseParams {
    fn default() -> Self {
        NoiseParams {
            position_sd: 0.001,
            rotation_sd_deg: 0.3,
            jitter_rate: 2e-4,
            jitter_size: (0.005, 0.2),
            jitter_frames: 3,
            dropout_rate: 1.0 / (120.0 * 15.0),
            dropout_frames: (2, 48),
        }
    }
}

impl NoiseParams {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`DemoError::Parameter`] naming the first bad one.
    pub fn check(&self) -> Result<(), DemoError> {
        let bad = |name, value: f64, reason| Err(DemoError::Parameter { name, value, reason });
        for (name, v) in [
            ("position_sd", self.position_sd),
            ("rotation_sd_deg", self.rotation_sd_deg),
            ("jitter_size.0", self.jitter_size.0),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "must be finite and not negative");
            }
        }
        for (name, v) in [("jitter_rate", self.jitter_rate), ("dropout_rate", self.dropout_rate)] {
            if !(0.0..=0.1).contains(&v) {
                return bad(name, v, "must be a probability of at most 0.1 per frame");
            }
        }
        if !(self.jitter_size.1.is_finite() && self.jitter_size.1 >= self.jitter_size.0) {
            return bad("jitter_size.1", self.jitter_size.1, "must be at least jitter_size.0");
        }
        if self.jitter_frames == 0 {
            return bad("jitter_frames", 0.0, "must be at least 1");
        }
        if self.dropout_frames.0 == 0 || self.dropout_frames.1 < self.dropout_frames.0 {
            return bad(
                "dropout_frames",
                self.dropout_frames.0 as f64,
                "must be a range of at least one frame",
            );
        }
        Ok(())
    }
}

/// The length unit of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// `Meters`.
    Meters,
    /// `Centimeters`.
    Centimeters,
    /// `Millimeters`.
    Millimeters,
}

impl LengthUnit {
    fn per_metre(self) -> f64 {
        match self {
            LengthUnit::Meters => 1.0,
            LengthUnit::Centimeters => 100.0,
            LengthUnit::Millimeters => 1000.0,
        }
    }
    fn name(self) -> &'static str {
        match self {
            LengthUnit::Meters => "Meters",
            LengthUnit::Centimeters => "Centimeters",
            LengthUnit::Millimeters => "Millimeters",
        }
    }
}

/// How the person is tracked in an export.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PersonTrack {
    /// A rigid body of this name (one of the scene's person bodies).
    RigidBody(String),
    /// The hip bone of a skeleton: `SKELETON_BONE` (Motive 2) or `SKELETON:BONE` (Motive 3).
    Bone {
        /// The skeleton's name.
        skeleton: String,
        /// The separator between skeleton and bone name.
        separator: char,
    },
}

/// The layout choices of an export, as different Motive versions and settings make them.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStyle {
    /// `1.23` (Motive 2), `1.24` or `1.25` (Motive 3, with a `Parent` row).
    pub format_version: &'static str,
    /// The length unit.
    pub units: LengthUnit,
    /// How the person is tracked.
    pub person: PersonTrack,
    /// Whether each rigid body's three markers are exported too.
    pub markers: bool,
    /// Whether the furniture's rigid bodies are exported too.
    pub furniture: bool,
    /// The take's name.
    pub take: String,
    /// Export every this many captured frames (Motive's export frame rate below the
    /// capture rate); 1 exports every frame.
    pub export_every: usize,
}

impl RecordingStyle {
    /// The plainest export: format 1.23, metres, the first person body, no markers, no
    /// furniture.
    pub fn plain(scene: &Scene, take: &str) -> RecordingStyle {
        RecordingStyle {
            format_version: "1.23",
            units: LengthUnit::Meters,
            person: scene.person().bodies.first().map_or(
                PersonTrack::Bone {
                    skeleton: "Skeleton 001".into(),
                    separator: '_',
                },
                |b| PersonTrack::RigidBody(b.clone()),
            ),
            markers: false,
            furniture: false,
            take: take.to_owned(),
            export_every: 1,
        }
    }

    /// A random export style: version, unit, person body or skeleton bone, markers and
    /// furniture drawn at random.
    pub fn random(scene: &Scene, take: &str, rng: &mut impl Rng) -> RecordingStyle {
        let format_version = ["1.23", "1.24", "1.25"][rng.random_range(0..3)];
        let units = [LengthUnit::Meters, LengthUnit::Millimeters, LengthUnit::Centimeters][rng.random_range(0..3)];
        let bodies = &scene.person().bodies;
        let person = if scene.person().bone.is_some() && (bodies.is_empty() || rng.random_bool(0.3)) {
            PersonTrack::Bone {
                skeleton: "Skeleton 001".into(),
                separator: if format_version == "1.23" { '_' } else { ':' },
            }
        } else {
            PersonTrack::RigidBody(bodies[rng.random_range(0..bodies.len())].clone())
        };
        RecordingStyle {
            format_version,
            units,
            person,
            markers: rng.random_bool(0.2),
            furniture: rng.random_bool(0.3),
            take: take.to_owned(),
            export_every: 1,
        }
    }
}

struct Body {
    kind: &'static str,
    name: String,
    id: usize,
    error_column: bool,
    /// Positions per frame (scene frame) and yaw per frame.
    track: Vec<Point3>,
    yaw: Vec<f64>,
    markers: Vec<Point3>,
}

fn gauss(rng: &mut impl Rng) -> f64 {
    rng.sample::<f64, _>(StandardNormal)
}

fn quaternion_about_up(yaw: f64, noise: [f64; 3]) -> [f64; 4] {
    // rotation about Motive's +Y by `yaw`, then a small random rotation
    let (s, c) = (0.5 * yaw).sin_cos();
    let q = [noise[0] * 0.5, s + noise[1] * 0.5, noise[2] * 0.5, c];
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / n)
}

/// Writes the motion as a Motive CSV export.
///
/// # Errors
/// [`DemoError::Parameter`] for bad noise parameters or a person body the scene does not
/// name.
pub fn write_motive_csv(
    scene: &Scene,
    motion: &Motion,
    style: &RecordingStyle,
    noise: &NoiseParams,
    rng: &mut impl Rng,
) -> Result<String, DemoError> {
    noise.check()?;
    if style.export_every == 0 {
        return Err(DemoError::Parameter {
            name: "style.export_every",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    let n = motion.n_frames();
    let exported = n.div_ceil(style.export_every);
    let capture = scene.capture();
    let mut bodies: Vec<Body> = Vec::new();
    let mut id = 1;
    for o in Object::ALL {
        let spec = scene.object(o);
        let r = spec.radius().min(0.05);
        bodies.push(Body {
            kind: "Rigid Body",
            name: spec.body().to_owned(),
            id,
            error_column: true,
            track: motion.objects[o.index()].clone(),
            yaw: vec![motion.object_yaw[o.index()]; n],
            markers: vec![
                Point3::new(r, 0.0, 0.02),
                Point3::new(-0.5 * r, 0.8 * r, 0.03),
                Point3::new(-0.5 * r, -0.8 * r, 0.01),
            ],
        });
        id += 1;
    }
    match &style.person {
        PersonTrack::RigidBody(name) => {
            if !scene.person().bodies.contains(name) {
                return Err(DemoError::Parameter {
                    name: "style.person",
                    value: 0.0,
                    reason: "a person rigid body the scene does not name",
                });
            }
            bodies.push(Body {
                kind: "Rigid Body",
                name: name.clone(),
                id,
                error_column: true,
                track: motion.person.clone(),
                yaw: motion.heading.clone(),
                markers: vec![
                    Point3::new(0.12, 0.0, 0.05),
                    Point3::new(-0.08, 0.1, 0.0),
                    Point3::new(-0.08, -0.1, 0.02),
                ],
            });
        }
        PersonTrack::Bone { skeleton, separator } => {
            let Some(bone) = scene.person().bone.as_deref() else {
                return Err(DemoError::Parameter {
                    name: "style.person",
                    value: 0.0,
                    reason: "the scene names no skeleton bone for the person",
                });
            };
            bodies.push(Body {
                kind: "Bone",
                name: format!("{skeleton}{separator}{bone}"),
                id,
                error_column: false,
                track: motion.person.clone(),
                yaw: motion.heading.clone(),
                markers: Vec::new(),
            });
        }
    }
    id += 1;
    if style.furniture {
        for f in scene.furniture() {
            let Some(name) = f.body() else { continue };
            let c = f.footprint().center();
            bodies.push(Body {
                kind: "Rigid Body",
                name: name.to_owned(),
                id,
                error_column: true,
                track: vec![Point3::new(c.x, c.y, f.height()); n],
                yaw: vec![f.footprint().yaw(); n],
                markers: vec![
                    Point3::new(0.1, 0.1, 0.0),
                    Point3::new(-0.1, 0.1, 0.0),
                    Point3::new(0.0, -0.1, 0.0),
                ],
            });
            id += 1;
        }
    }
    if !style.markers {
        for b in bodies.iter_mut() {
            b.markers.clear();
        }
    }

    // flaws per body: dropouts and jumps, drawn before writing
    let mut lost = vec![vec![false; n]; bodies.len()];
    let mut jump = vec![vec![Point3::new(0.0, 0.0, 0.0); n]; bodies.len()];
    for (bi, _) in bodies.iter().enumerate() {
        let mut f = 0;
        while f < n {
            if rng.random_bool(noise.dropout_rate) {
                let len = rng.random_range(noise.dropout_frames.0..=noise.dropout_frames.1);
                for l in lost[bi].iter_mut().skip(f).take(len) {
                    *l = true;
                }
                f += len;
            }
            if f < n && rng.random_bool(noise.jitter_rate) {
                let size = rng.random_range(noise.jitter_size.0..=noise.jitter_size.1);
                let theta: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let lift: f64 = rng.random_range(-0.5..0.5);
                let d = Point3::new(size * theta.cos(), size * theta.sin(), size * lift);
                let len = rng.random_range(1..=noise.jitter_frames);
                for j in jump[bi].iter_mut().skip(f).take(len) {
                    *j = d;
                }
                f += len;
            }
            f += 1;
        }
    }

    let unit = style.units.per_metre();
    let mut out = String::with_capacity(n * bodies.len() * 90);
    let _ = write!(
        out,
        "Format Version,{},Take Name,{},Take Notes,,Capture Frame Rate,{:.6},Export Frame Rate,{:.6},\
         Capture Start Time,2024-03-14 10.30.00.000 AM,Capture Start Frame,0,Total Frames in Take,{n},\
         Total Exported Frames,{exported},Rotation Type,Quaternion,Length Units,{},Coordinate Space,Global\n\n",
        style.format_version,
        style.take,
        motion.rate_hz,
        motion.rate_hz / style.export_every as f64,
        style.units.name()
    );
    // description rows
    let mut rows: [String; 5] = [
        ",Type".into(),
        ",Name".into(),
        ",ID".into(),
        ",Parent".into(),
        ",".into(),
    ];
    let mut axes = String::from("Frame,Time (Seconds)");
    for b in &bodies {
        let mut cols: Vec<(&str, &str)> = vec![
            ("Rotation", "X"),
            ("Rotation", "Y"),
            ("Rotation", "Z"),
            ("Rotation", "W"),
            ("Position", "X"),
            ("Position", "Y"),
            ("Position", "Z"),
        ];
        if b.error_column {
            cols.push(("Mean Marker Error", ""));
        }
        for (q, a) in &cols {
            let _ = write!(rows[0], ",{}", b.kind);
            let _ = write!(rows[1], ",{}", b.name);
            let _ = write!(rows[2], ",{}", b.id);
            let _ = write!(rows[3], ",");
            let _ = write!(rows[4], ",{q}");
            let _ = write!(axes, ",{a}");
        }
        for m in 1..=b.markers.len() {
            for (q, a) in [
                ("Position", "X"),
                ("Position", "Y"),
                ("Position", "Z"),
                ("Marker Quality", ""),
            ] {
                let _ = write!(rows[0], ",Rigid Body Marker");
                let _ = write!(rows[1], ",{}:Marker{m}", b.name);
                let _ = write!(rows[2], ",{}", b.id * 100 + m);
                let _ = write!(rows[3], ",{}", b.name);
                let _ = write!(rows[4], ",{q}");
                let _ = write!(axes, ",{a}");
            }
        }
    }
    let with_parent = style.format_version != "1.23";
    for (i, r) in rows.iter().enumerate() {
        if i == 3 && !with_parent {
            continue;
        }
        out.push_str(r);
        out.push('\n');
    }
    out.push_str(&axes);
    out.push('\n');

    let sd = noise.position_sd;
    let rot_sd = noise.rotation_sd_deg.to_radians();
    let up = UpAxis::Y;
    for f in 0..n {
        if f % style.export_every != 0 {
            continue;
        }
        let _ = write!(out, "{},{:.6}", f / style.export_every, f as f64 / motion.rate_hz);
        for (bi, b) in bodies.iter().enumerate() {
            let missing = lost[bi][f];
            let j = jump[bi][f];
            let truth = b.track[f];
            let p = Point3::new(
                truth.x + j.x + sd * gauss(rng),
                truth.y + j.y + sd * gauss(rng),
                truth.z + j.z + sd * gauss(rng),
            );
            let q = quaternion_about_up(
                b.yaw[f] - capture.yaw(),
                [rot_sd * gauss(rng), rot_sd * gauss(rng), rot_sd * gauss(rng)],
            );
            let v = capture.from_scene(p, up);
            if missing {
                out.push_str(",,,,,,,");
                if b.error_column {
                    out.push(',');
                }
            } else {
                let _ = write!(
                    out,
                    ",{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                    q[0],
                    q[1],
                    q[2],
                    q[3],
                    v[0] * unit,
                    v[1] * unit,
                    v[2] * unit
                );
                if b.error_column {
                    let e = (0.0003 + 0.0001 * gauss(rng)).abs() * unit;
                    let _ = write!(out, ",{e:.6}");
                }
            }
            let (s, c) = b.yaw[f].sin_cos();
            for m in &b.markers {
                if missing {
                    out.push_str(",,,,");
                    continue;
                }
                let mp = Point3::new(
                    truth.x + j.x + c * m.x - s * m.y + sd * gauss(rng),
                    truth.y + j.y + s * m.x + c * m.y + sd * gauss(rng),
                    truth.z + j.z + m.z + sd * gauss(rng),
                );
                let mv = capture.from_scene(mp, up);
                let _ = write!(
                    out,
                    ",{:.6},{:.6},{:.6},{:.6}",
                    mv[0] * unit,
                    mv[1] * unit,
                    mv[2] * unit,
                    0.9 + 0.1 * rng.random::<f64>()
                );
            }
        }
        out.push('\n');
    }
    Ok(out)
}
