//! The extraction's events, frames and errors on recordings of the lab made for them: an
//! object lifted and put back, one put down in the last frames, objects in the air at the
//! first frame, objects moved with the person too far away. The tracks are exact (no noise)
//! and read without smoothing (windows of one frame), so that every frame can be said.

#[path = "support/lab.rs"]
mod lab;

use hirl_scene::extract::smooth;
use hirl_scene::{
    EventKind, ExtractParams, Location, Object, Point3, ReadParams, Recording, Scene, SceneError, Sequences, extract,
};
use lab::{raw_recording, rest_positions};

const RATE: f64 = 30.0;
const FRAMES: usize = 300;

/// Unsmoothed, with the default thresholds: at 30 Hz the rest window is 8 frames.
fn params() -> ExtractParams {
    ExtractParams {
        median_frames: 1,
        mean_frames: 1,
        ..ExtractParams::default()
    }
}

/// Every object at its resting place and the person at the way point of the first
/// object's surface, for `FRAMES` frames; the last track is the person.
fn still(scene: &Scene) -> Vec<Vec<Point3>> {
    let rest = rest_positions(scene);
    let person = scene.way_point(rest[0].1.zone().unwrap());
    rest.iter()
        .map(|r| r.2)
        .chain(std::iter::once(Point3::new(person.x, person.y, 1.0)))
        .map(|p| vec![p; FRAMES])
        .collect()
}

fn recording(scene: &Scene, tracks: &[Vec<Point3>]) -> Recording {
    let seen: Vec<Vec<Option<Point3>>> = tracks.iter().map(|t| t.iter().copied().map(Some).collect()).collect();
    Recording::from_raw(scene, raw_recording(scene, &seen, RATE), &ReadParams::default()).unwrap()
}

fn read(scene: &Scene, tracks: &[Vec<Point3>]) -> Result<Sequences, SceneError> {
    extract(scene, &recording(scene, tracks), &params())
}

/// The horizontal distance between an object and the person at a frame, as the extraction
/// measures it: on the tracks read and smoothed.
fn gap(rec: &Recording, object: Object, frame: usize) -> f64 {
    let p = params();
    let at = |positions: &[Point3]| smooth(positions, p.median_frames, p.mean_frames)[frame].plane();
    at(rec.object(object).positions()).distance(at(rec.person().positions()))
}

/// The first object's track: at rest until frame `lift`, then up by `step` metres a frame for
/// `frames` frames.
fn lift(track: &mut [Point3], lift: usize, step: f64, frames: usize) {
    let rest = track[0];
    for k in 0..frames.min(track.len() - lift) {
        track[lift + k].z = rest.z + step * (k + 1) as f64;
    }
    let top = track[lift + frames - 1];
    for p in track.iter_mut().skip(lift + frames) {
        *p = top;
    }
}

/// Moves a track 1 cm up and down by turns from frame `from` on: never at rest.
fn swing(track: &mut [Point3], from: usize) {
    for (k, p) in track.iter_mut().enumerate().skip(from) {
        p.z += if k % 2 == 0 { 0.01 } else { -0.01 };
    }
}

#[test]
fn a_lifted_object_put_back_is_grasped_where_it_left_its_place_and_released_where_it_settled() {
    let scene = Scene::lab();
    let (object, surface, rest) = rest_positions(&scene)[0];
    let mut tracks = still(&scene);
    let person = tracks[10][0];
    assert!(rest.plane().distance(person.plane()) < 1.0, "within reach");
    // up 2 mm a frame from frame 100 to 10 cm, then back down 2 mm a frame to its place
    lift(&mut tracks[0], 100, 0.002, 50);
    for k in 0..50 {
        tracks[0][150 + k].z = rest.z + 0.1 - 0.002 * (k + 1) as f64;
    }
    for p in tracks[0].iter_mut().skip(200) {
        *p = rest;
    }
    let seq = read(&scene, &tracks).unwrap();
    // frame 100 is 2 mm off its place, within the 3 mm of the onset; frame 110 is the first
    // beyond the 20 mm of a grasp: the grasp is dated to frame 101
    // it is back in place at frame 199; the 8 frames from 196 (6, 4, 2 mm above, then 0) stay
    // within 5 mm of their mean, those from 195 (8 mm) do not: the release is dated to 196
    let events: Vec<(usize, EventKind)> = seq.events.iter().map(|e| (e.frame, e.kind)).collect();
    assert_eq!(
        events,
        [
            (101, EventKind::Grasp { object, from: surface }),
            (196, EventKind::Release { object, to: surface }),
        ]
    );
    // the object is back where it was: the one H1 state stays one span over the recording
    assert_eq!(seq.world_states.len(), 3);
    assert_eq!(seq.world_states[0].value, seq.world_states[2].value);
    assert_eq!(seq.h1.len(), 1, "{:?}", seq.h1);
    assert_eq!((seq.h1[0].start, seq.h1[0].end), (0, FRAMES - 1));
}

#[test]
fn an_object_put_down_in_the_last_frames_is_still_held() {
    let scene = Scene::lab();
    let (object, _, rest) = rest_positions(&scene)[0];
    let mut tracks = still(&scene);
    // lifted at frame 100 to 10 cm and put back down at the third frame from the end: its
    // last 3 frames are fewer than the 8 of a rest window
    lift(&mut tracks[0], 100, 0.002, 50);
    for p in tracks[0].iter_mut().skip(FRAMES - 3) {
        *p = rest;
    }
    let seq = read(&scene, &tracks).unwrap();
    assert_eq!(seq.events.len(), 1, "{:?}", seq.events);
    assert!(matches!(seq.events[0].kind, EventKind::Grasp { .. }));
    assert_eq!(
        seq.world_states.last().unwrap().value.location(object),
        Location::Person
    );
}

#[test]
fn an_object_in_the_air_at_the_first_frame_is_held_when_the_person_is_near_and_an_error_when_not() {
    let scene = Scene::lab();
    let object = rest_positions(&scene)[0].0;
    let mut tracks = still(&scene);
    let person = tracks[10][0];
    // 1.4 m from the person, within the 1.5 m of a carry: held
    let near = Point3::new(person.x + 1.4, person.y, 1.0);
    tracks[0] = vec![near; FRAMES];
    let seq = read(&scene, &tracks).unwrap();
    assert_eq!(seq.initial.location(object), Location::Person);
    assert!(seq.events.is_empty());
    // 1.6 m away: neither held nor on a surface
    tracks[0] = vec![Point3::new(person.x + 1.6, person.y, 1.0); FRAMES];
    let e = read(&scene, &tracks).unwrap_err();
    assert!(
        matches!(&e, SceneError::OffSurface { frame: 0, body, .. } if body == scene.object(object).body()),
        "{e}"
    );
    // far and moving: still neither, not an object carried away
    swing(&mut tracks[0], 0);
    let e = read(&scene, &tracks).unwrap_err();
    assert!(matches!(&e, SceneError::OffSurface { frame: 0, .. }), "{e}");
    // two objects in the air near the person
    tracks[0] = vec![near; FRAMES];
    tracks[1] = vec![Point3::new(person.x, person.y + 0.3, 1.0); FRAMES];
    let e = read(&scene, &tracks).unwrap_err();
    assert!(
        matches!(e, SceneError::TwoHeld { frame: Some(0), first, second } if first == object && second == Object::ALL[1]),
        "{e}"
    );
}

#[test]
fn an_object_moved_without_the_person_is_an_error_at_the_frame_it_started_to_move() {
    let scene = Scene::lab();
    let (object, _, rest) = rest_positions(&scene)[0];
    let mut tracks = still(&scene);
    // the person stands 1.2 m from the object, beyond the 1 m of reach
    tracks[10] = vec![Point3::new(rest.x + 1.2, rest.y, 1.0); FRAMES];
    lift(&mut tracks[0], 100, 0.002, 50);
    let e = read(&scene, &tracks).unwrap_err();
    assert!(
        matches!(&e, SceneError::MovedWithoutPerson { frame: 101, body, distance }
            if body == scene.object(object).body() && (distance - 1.2).abs() < 1e-9),
        "{e}"
    );
}

#[test]
fn a_held_object_left_behind_is_an_error_off_a_surface_or_moving() {
    let scene = Scene::lab();
    let object = rest_positions(&scene)[0].0;
    let body = scene.object(object).body().to_owned();
    let mut tracks = still(&scene);
    let person = tracks[10][0];
    // grasped at frame 101 and held 1 m above its place, while the person walks away along
    // x at 2 cm a frame from frame 160
    lift(&mut tracks[0], 100, 0.02, 50);
    for (k, p) in tracks[10].iter_mut().enumerate().skip(160) {
        p.x = person.x + 0.02 * (k - 159) as f64;
    }
    let apart = |f: usize| tracks[0][f].plane().distance(tracks[10][f].plane());
    let first_far = (0..FRAMES).find(|f| apart(*f) > 1.5).unwrap();
    let e = read(&scene, &tracks).unwrap_err();
    // still in the air: it rests where no surface is
    assert!(
        matches!(&e, SceneError::OffSurface { frame, body: b, .. } if *frame == first_far && *b == body),
        "{e} (first frame beyond 1.5 m: {first_far})"
    );
    // swinging 1 cm up and down: it moves without the person
    swing(&mut tracks[0], 150);
    let e = read(&scene, &tracks).unwrap_err();
    assert!(
        matches!(&e, SceneError::MovedWithoutPerson { frame, body: b, distance }
            if *frame == first_far && *b == body && *distance > 1.5),
        "{e}"
    );
}

#[test]
fn reach_and_carry_are_largest_distances_that_still_count() {
    let scene = Scene::lab();
    let (object, _, rest) = rest_positions(&scene)[0];
    // held at exactly the carry distance, in a recording of one frame (over more frames the
    // running sums of the smoothing move the distance by an ulp or so from frame to frame)
    let mut tracks: Vec<Vec<Point3>> = still(&scene).into_iter().map(|t| t[..1].to_vec()).collect();
    let person = tracks[10][0];
    tracks[0] = vec![Point3::new(person.x + 1.4, person.y, 1.0)];
    let rec = recording(&scene, &tracks);
    let at_carry = ExtractParams {
        carry_distance: gap(&rec, object, 0),
        ..params()
    };
    let seq = extract(&scene, &rec, &at_carry).unwrap();
    assert_eq!(seq.initial.location(object), Location::Person);
    let beyond = ExtractParams {
        carry_distance: gap(&rec, object, 0) * (1.0 - 1e-12),
        ..params()
    };
    assert!(matches!(
        extract(&scene, &rec, &beyond),
        Err(SceneError::OffSurface { frame: 0, .. })
    ));
    // grasped at exactly the reach
    let mut tracks = still(&scene);
    tracks[10] = vec![Point3::new(rest.x + 1.2, rest.y, 1.0); FRAMES];
    lift(&mut tracks[0], 100, 0.002, 50);
    let rec = recording(&scene, &tracks);
    let at_reach = ExtractParams {
        reach: gap(&rec, object, 101),
        ..params()
    };
    let seq = extract(&scene, &rec, &at_reach).unwrap();
    assert_eq!(seq.events[0].frame, 101);
}

#[test]
fn a_fast_walk_is_a_path_of_neighbouring_cells() {
    let scene = Scene::lab();
    let mut tracks = still(&scene);
    let from = tracks[10][0];
    let zone = scene.zone_at(from.plane());
    let to = hirl_scene::Zone::ALL
        .into_iter()
        .filter(|z| *z != zone && scene.zone_circle(*z).is_some())
        .map(|z| scene.way_point(z))
        .next()
        .unwrap();
    // 10 cm a frame (3 m/s), two and a half cells of 4 cm, from frame 50 until it arrives
    let steps = (from.plane().distance(to) / 0.1).ceil() as usize;
    for (k, p) in tracks[10].iter_mut().enumerate().skip(50) {
        let t = ((k - 49) as f64 / steps as f64).min(1.0);
        let q = from.plane().lerp(to, t);
        (p.x, p.y) = (q.x, q.y);
    }
    let seq = read(&scene, &tracks).unwrap();
    assert_eq!(seq.paths.len(), 1, "{:?}", seq.paths);
    let path = &seq.paths[0];
    assert_eq!((path.from, path.to), (zone, scene.zone_at(to)));
    assert!(path.cells.len() as f64 >= from.plane().distance(to) / 0.04 / 2f64.sqrt());
    assert!(
        path.cells.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]),
        "{:?}",
        path.cells
    );
}
