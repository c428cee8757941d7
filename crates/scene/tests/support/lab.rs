//! Recordings of the lab made in the tests: resting places for the ten objects, and a raw
//! Motive recording from tracks in the scene's frame (the ten objects in the scene's order,
//! then the person as the rigid body `Hip`). Shared by the property test of the reader and
//! the tests of the extraction's events.

use hirl_scene::recording::{BodyKind, RawTrack, SourceFormat};
use hirl_scene::{Location, Object, Point3, RawRecording, Scene, UpAxis};

/// A resting place for every object, spread over the three surfaces, each at one of its
/// levels.
pub fn rest_positions(scene: &Scene) -> Vec<(Object, Location, Point3)> {
    Object::ALL
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let l = match o.kind() {
                hirl_scene::ObjectKind::Plate => [Location::Table, Location::BigShelf][i % 2],
                _ => Location::SURFACES[i % 3],
            };
            let f = scene.surface(l);
            let (w, d) = f.footprint().half_extents();
            let local = hirl_scene::Point::new(-w + 0.15 + 0.07 * (i % 4) as f64, -d + 0.15 + 0.03 * (i % 3) as f64);
            let p = f.footprint().from_local(local);
            let level = f.levels()[i % f.levels().len()];
            (*o, l, Point3::new(p.x, p.y, level))
        })
        .collect()
}

/// The recording at `rate_hz` of `tracks` (ten objects, then the person; `None` where a
/// body is not seen), put into the capture's frame with Y up.
pub fn raw_recording(scene: &Scene, tracks: &[Vec<Option<Point3>>], rate_hz: f64) -> RawRecording {
    let frames = tracks.first().map_or(0, Vec::len);
    let names = scene
        .objects()
        .iter()
        .map(|o| o.body().to_owned())
        .chain(std::iter::once("Hip".to_owned()));
    RawRecording {
        format: SourceFormat::MotiveCsv {
            version: "1.23".into(),
            rotation: "Quaternion".into(),
        },
        take: None,
        rate_hz,
        up: UpAxis::Y,
        times: (0..frames).map(|f| f as f64 / rate_hz).collect(),
        tracks: names
            .zip(tracks)
            .enumerate()
            .map(|(i, (name, t))| RawTrack {
                name,
                kind: BodyKind::RigidBody,
                column: 3 + 8 * i,
                positions: t
                    .iter()
                    .map(|p| p.map(|p| scene.capture().from_scene(p, UpAxis::Y)))
                    .collect(),
            })
            .collect(),
        warnings: Vec::new(),
    }
}
