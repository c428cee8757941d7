//! How the demonstrator behaves: it finishes every task, keeps clear of the furniture,
//! walks at human speeds, stands still to grasp and release, moves an object only while it
//! carries it, and is reproducible from its seed.

use hirl_demonstrator::{Demonstration, NoiseParams, RATE_HZ, RecordingStyle, demonstrate, initial_near_goal, rng};
use hirl_scene::{EventKind, ExtractParams, Location, Point3, ReadParams, Recording, Scene, Task, WorldState, extract};

fn short(scene: &Scene, task: Task, seed: u64) -> Demonstration {
    let initial = initial_near_goal(scene, task, 2, &mut rng(seed, 9));
    demonstrate(scene, task, initial, seed).unwrap()
}

#[test]
fn every_task_is_finished_from_its_initial_state() {
    let scene = Scene::lab();
    for (i, task) in Task::ALL.iter().enumerate() {
        let d = short(&scene, *task, 100 + i as u64);
        let last = d.world_states.last().unwrap().value;
        assert!(task.goal().is_satisfied(&last), "task {task}: ends in {last}");
        assert!(!task.goal().is_satisfied(&d.initial));
        let carries = d
            .events
            .iter()
            .filter(|e| matches!(e.kind, EventKind::Release { .. }))
            .count();
        assert_eq!(carries, 2, "task {task}: two carries from two moves away");
    }
}

#[test]
fn the_hip_keeps_clear_of_furniture_and_walls_at_human_speeds() {
    let scene = Scene::lab();
    for seed in 0..12u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let hips = &d.motion.person;
        for (f, h) in hips.iter().enumerate() {
            // the body's radius less the sway of the hip
            let clear = scene.person().radius - 0.03;
            assert!(
                scene.inside_walls(h.plane(), clear),
                "seed {seed}, frame {f}: {h:?} in a wall"
            );
            for furniture in scene.furniture() {
                let dist = furniture.footprint().signed_distance(h.plane());
                assert!(
                    dist >= clear,
                    "seed {seed}, frame {f}: {:.3} m from {}",
                    dist,
                    furniture.name()
                );
            }
        }
        // speed over 0.1 s (the hip's sway averaged out)
        let peak = hips
            .windows(13)
            .map(|w| w[0].plane().distance(w[12].plane()) * RATE_HZ / 12.0)
            .fold(0.0, f64::max);
        assert!(
            peak > 0.6 && peak < 1.7,
            "seed {seed}: peak walking speed {peak:.2} m/s"
        );
    }
}

#[test]
fn objects_move_only_while_carried_and_the_person_stands_still_to_take_them() {
    let scene = Scene::lab();
    for seed in 20..28u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let n = d.n_frames();
        for o in hirl_scene::Object::ALL {
            let track = &d.motion.objects[o.index()];
            let mut carried = vec![false; n];
            let mut from = None;
            for e in &d.events {
                match e.kind {
                    EventKind::Grasp { object, .. } if object == o => from = Some(e.frame),
                    EventKind::Release { object, .. } if object == o => {
                        for c in carried.iter_mut().take(e.frame + 1).skip(from.take().unwrap()) {
                            *c = true;
                        }
                    }
                    _ => {}
                }
            }
            for f in 1..n {
                if !carried[f] {
                    assert_eq!(track[f], track[f - 1], "seed {seed}, {o} moves at frame {f} uncarried");
                }
            }
        }
        for e in &d.events {
            if let EventKind::Grasp { .. } | EventKind::Release { .. } = e.kind {
                let h: &[Point3] = &d.motion.person;
                let still = (e.frame.saturating_sub(10)..(e.frame + 10).min(n)).all(|f| h[f] == h[e.frame]);
                assert!(still, "seed {seed}: the person moves around {e:?}");
                let zone = scene.zone_at(h[e.frame].plane());
                let surface = match e.kind {
                    EventKind::Grasp { from, .. } => from,
                    EventKind::Release { to, .. } => to,
                    EventKind::Zone { .. } => unreachable!(),
                };
                assert_eq!(Some(zone), surface.zone(), "seed {seed}: {e:?} outside its zone");
            }
        }
    }
}

#[test]
fn a_demonstration_may_start_with_an_object_in_hand() {
    // the example state of thesis §4.3.1, the pink plate in hand away from every surface,
    // with the blue plate on the big shelf (the lab's small shelf takes no plates)
    let scene = Scene::lab();
    let initial: WorldState = "0,1,1,2,1,3,1,0,0,1,3".parse().unwrap();
    let d = demonstrate(&scene, Task::TableForOne, initial, 5).unwrap();
    assert!(
        matches!(d.events.iter().find(|e| !matches!(e.kind, EventKind::Zone { .. })).unwrap().kind,
        EventKind::Release { object, to } if object == hirl_scene::Object::Plate(hirl_scene::Color::Pink) && to.is_shelf())
    );
    let csv = d
        .motive_csv(&scene, &RecordingStyle::plain(&scene, "held"), &NoiseParams::default())
        .unwrap();
    let rec = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default()).unwrap();
    let seq = extract(&scene, &rec, &ExtractParams::default()).unwrap();
    assert_eq!(seq.initial, initial);
    assert_eq!(
        seq.initial.location(hirl_scene::Object::Plate(hirl_scene::Color::Pink)),
        Location::Person
    );
    let kinds = |e: &[hirl_scene::Event]| e.iter().map(|e| e.kind).collect::<Vec<_>>();
    assert_eq!(kinds(&seq.events), kinds(&d.events));
    assert_eq!(seq.segments[0].from, None, "grasped before the recording began");
}

#[test]
fn the_same_seed_gives_the_same_bytes_and_another_seed_differs() {
    let scene = Scene::lab();
    let style = RecordingStyle::plain(&scene, "t");
    let csv = |seed| {
        short(&scene, Task::TableForTwo, seed)
            .motive_csv(&scene, &style, &NoiseParams::default())
            .unwrap()
    };
    let a = csv(3);
    assert_eq!(a, csv(3));
    assert_ne!(a, csv(4));
    // the initial state alone does not fix the demonstration
    let initial = initial_near_goal(&scene, Task::TableForTwo, 2, &mut rng(3, 9));
    let d1 = demonstrate(&scene, Task::TableForTwo, initial, 1).unwrap();
    let d2 = demonstrate(&scene, Task::TableForTwo, initial, 2).unwrap();
    assert_ne!(d1.motion.person, d2.motion.person);
}

#[test]
fn bad_parameters_and_initial_states_are_errors() {
    let scene = Scene::lab();
    // a plate on the small shelf, which does not accept plates
    let initial: WorldState = "2,2,2,2,2,1,1,1,1,1,2".parse().unwrap();
    let e = demonstrate(&scene, Task::TableForOne, initial, 0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("plate_blue on the small_shelf"), "{e}");
    let d = short(&scene, Task::TableForOne, 1);
    let noise = NoiseParams {
        dropout_rate: 0.5,
        ..NoiseParams::default()
    };
    let e = d
        .motive_csv(&scene, &RecordingStyle::plain(&scene, "t"), &noise)
        .unwrap_err()
        .to_string();
    assert!(e.contains("dropout_rate"), "{e}");
    let mut style = RecordingStyle::plain(&scene, "t");
    style.export_every = 0;
    assert!(d.motive_csv(&scene, &style, &NoiseParams::default()).is_err());
}

#[test]
fn objects_rest_inside_their_surfaces_apart_from_each_other_and_within_reach() {
    let scene = Scene::lab();
    // the longest reach a demonstrator draws
    let reach = 0.8;
    for seed in 30..42u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let n = d.n_frames();
        let at = |o: hirl_scene::Object, f: usize| d.motion.objects[o.index()][f.min(n - 1)];
        for e in &d.events {
            let (surface, rest) = match e.kind {
                EventKind::Grasp { object, from } => (from, at(object, e.frame.saturating_sub(1))),
                EventKind::Release { object, to } => (to, at(object, e.frame + 1)),
                EventKind::Zone { .. } => continue,
            };
            let hip = d.motion.person[e.frame].plane();
            assert!(
                hip.distance(rest.plane()) <= reach,
                "seed {seed}: {e:?} {:.3} m from the hip",
                hip.distance(rest.plane())
            );
            assert_eq!(
                scene.surface_at(rest, 0.0, 1e-9),
                Some(surface),
                "seed {seed}: {e:?} at {rest:?}"
            );
        }
        // before and after: every object on a level of its surface, its base at least its
        // radius and 2 cm inside the edges, and clear of the others on the same level
        for f in [0, n - 1] {
            let state = d
                .world_states
                .iter()
                .find(|s| s.start <= f && f <= s.end)
                .unwrap()
                .value;
            for o in hirl_scene::Object::ALL {
                let l = state.location(o);
                let p = at(o, f);
                let surface = scene.surface(l);
                assert!(
                    surface.levels().iter().any(|z| (p.z - z).abs() < 1e-9),
                    "seed {seed}, frame {f}: {o} at {p:?}"
                );
                let r = scene.object(o).radius();
                let inside = -surface.footprint().signed_distance(p.plane());
                assert!(
                    inside >= r + 0.02 - 1e-9,
                    "seed {seed}, frame {f}: {o} {inside:.3} m inside the {l}"
                );
                for other in hirl_scene::Object::ALL {
                    let q = at(other, f);
                    if other == o || state.location(other) != l || (q.z - p.z).abs() > 0.05 {
                        continue;
                    }
                    let gap = p.plane().distance(q.plane()) - r - scene.object(other).radius();
                    assert!(
                        gap >= 0.02 - 1e-9,
                        "seed {seed}, frame {f}: {o} and {other} {gap:.3} m apart"
                    );
                }
            }
        }
    }
}

#[test]
fn a_carried_object_keeps_its_place_ahead_of_the_walking_hip() {
    let scene = Scene::lab();
    for seed in 50..58u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let m = &d.motion;
        let mut grasped = None;
        let mut carries = 0;
        for e in &d.events {
            match e.kind {
                EventKind::Grasp { object, .. } => grasped = Some((object, e.frame)),
                EventKind::Release { object, .. } => {
                    let Some((o, from)) = grasped.take() else {
                        continue;
                    };
                    assert_eq!(o, object);
                    // where the object is in the hip's frame while the hip walks:
                    // forward, left, and its height less half the hip's
                    let offsets: Vec<(f64, f64, f64)> = (from + 1..e.frame)
                        .filter(|&f| m.person[f] != m.person[f - 1])
                        .map(|f| {
                            let (h, p) = (m.person[f], m.objects[o.index()][f]);
                            let (s, c) = m.heading[f].sin_cos();
                            let (dx, dy) = (p.x - h.x, p.y - h.y);
                            (c * dx + s * dy, -s * dx + c * dy, p.z - 0.5 * h.z)
                        })
                        .collect();
                    assert!(offsets.len() > 60, "seed {seed}: {} walking frames", offsets.len());
                    let (fwd, left, _) = offsets[0];
                    assert!(
                        (0.25..0.35).contains(&fwd) && (-0.15..0.15).contains(&left),
                        "seed {seed}: {:?}",
                        offsets[0]
                    );
                    for x in &offsets {
                        let d = (x.0 - offsets[0].0).abs() + (x.1 - offsets[0].1).abs() + (x.2 - offsets[0].2).abs();
                        assert!(d < 1e-9, "seed {seed}: {o} at {x:?}, first at {:?}", offsets[0]);
                    }
                    carries += 1;
                }
                EventKind::Zone { .. } => {}
            }
        }
        assert_eq!(carries, 2, "seed {seed}");
    }
}

#[test]
fn a_grasp_is_the_objects_first_move_and_a_release_its_arrival() {
    let scene = Scene::lab();
    for seed in 60..68u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        for e in &d.events {
            match e.kind {
                EventKind::Grasp { object, .. } => {
                    let track = &d.motion.objects[object.index()];
                    assert_ne!(track[e.frame], track[e.frame - 1], "seed {seed}: {e:?}");
                }
                EventKind::Release { object, .. } => {
                    let track = &d.motion.objects[object.index()];
                    assert_ne!(track[e.frame], track[e.frame - 1], "seed {seed}: {e:?}");
                    assert_eq!(track[e.frame], track[e.frame + 1], "seed {seed}: {e:?}");
                    // set down smoothly: its last step is short
                    let step = track[e.frame - 1].distance(track[e.frame]);
                    assert!(step < 0.01, "seed {seed}: {e:?}, last step {step:.4} m");
                }
                EventKind::Zone { .. } => {}
            }
        }
    }
}

#[test]
fn the_hip_crosses_a_zone_threshold_cleanly_or_keeps_away_from_it() {
    // within 2 cm of a threshold (a circle's radius, or the radius plus the hysteresis) the
    // hip stays at most 18 frames and leaves on the other side
    let scene = Scene::lab();
    let mut crossings = 0;
    for seed in 70..82u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let hips = &d.motion.person;
        for z in &hirl_scene::Zone::ALL[..3] {
            let c = scene.zone_circle(*z).unwrap();
            for thr in [c.radius, c.radius + scene.zone_hysteresis()] {
                let gap: Vec<f64> = hips.iter().map(|h| c.center.distance(h.plane()) - thr).collect();
                let near: Vec<bool> = gap.iter().map(|g| g.abs() <= 0.02).collect();
                let mut f = 0;
                while f < near.len() {
                    if !near[f] {
                        f += 1;
                        continue;
                    }
                    let start = f;
                    while f < near.len() && near[f] {
                        f += 1;
                    }
                    assert!(start > 0 && f < near.len(), "seed {seed}: {z} at the start or end");
                    assert!(
                        f - start <= 18,
                        "seed {seed}: {} frames near {z} from {start}",
                        f - start
                    );
                    assert!(
                        gap[start - 1].signum() != gap[f].signum(),
                        "seed {seed}: turns back at {z} near frame {start}"
                    );
                    crossings += 1;
                }
            }
        }
    }
    assert!(crossings > 24, "{crossings} crossings");
}

#[test]
fn a_place_is_taken_near_an_edge_and_near_the_way_the_person_comes() {
    let scene = Scene::lab();
    // how far inside the table the objects of the initial state stand beyond their radius,
    // and per carry how much farther the person walks (straight) to the place than to the
    // nearest point 0.3 m off the surface
    let (mut start, mut extra) = (Vec::new(), Vec::new());
    for seed in 100..140u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let m = &d.motion;
        let table = scene.surface(Location::Table).footprint();
        for o in hirl_scene::Object::ALL {
            if d.initial.location(o) == Location::Table {
                let p = m.objects[o.index()][0];
                start.push(-table.signed_distance(p.plane()) - scene.object(o).radius());
            }
        }
        let mut walk_from = None;
        for e in &d.events {
            match e.kind {
                EventKind::Grasp { .. } => walk_from = Some(m.person[e.frame].plane()),
                EventKind::Release { to, .. } => {
                    if let Some(from) = walk_from.take() {
                        let nearest = (scene.surface(to).footprint().signed_distance(from) - 0.3).max(0.0);
                        extra.push(from.distance(m.person[e.frame].plane()) - nearest);
                    }
                }
                EventKind::Zone { .. } => {}
            }
        }
    }
    assert_eq!((start.len(), extra.len()), (140, 80));
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    // measured: 0.057 m and 0.090 m; a place drawn evenly among those within reach gives
    // 0.111 m, one that ignores where the person comes from 0.31 m
    assert!(mean(&start) < 0.085, "{:.3} m inside the edge", mean(&start));
    assert!(mean(&extra) < 0.2, "{:.3} m farther", mean(&extra));
}

/// Runs of frames in which `holds(f)`, as (start, length).
fn runs_where(n: usize, holds: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut f = 0;
    while f < n {
        if !holds(f) {
            f += 1;
            continue;
        }
        let start = f;
        while f < n && holds(f) {
            f += 1;
        }
        out.push((start, f - start));
    }
    out
}

#[test]
fn the_person_stands_before_starting_hesitates_now_and_then_and_lifts_in_an_arc() {
    let scene = Scene::lab();
    let (mut walks, mut hesitations) = (0, 0);
    let (mut arcs, mut lifts) = (Vec::new(), 0);
    for seed in 200..240u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let m = &d.motion;
        let n = d.n_frames();
        // 0.3 s at least before the first move or turn
        assert!(
            (1..36).all(|f| m.person[f] == m.person[0] && m.heading[f] == m.heading[0]),
            "seed {seed}: moves in the first 0.3 s"
        );
        // a hesitation: the hip stops while walking (it moves in the frames on both sides)
        // for 0.4 to 1.5 s
        let hip_still = |f: usize| f > 0 && m.person[f] == m.person[f - 1];
        let runs = runs_where(n, hip_still);
        for w in runs.windows(2) {
            // between two stands: one walk (with its hesitations)
            let gap = w[1].0 - (w[0].0 + w[0].1);
            if gap > 30 {
                walks += 1;
            }
        }
        for &(start, len) in &runs {
            let moving_before = start >= 2 && !hip_still(start - 1);
            let moving_after = start + len < n && !hip_still(start + len);
            let heading_still = (start..start + len).all(|f| m.heading[f] == m.heading[start]);
            if moving_before && moving_after && heading_still && len > 10 {
                assert!(
                    (47..=181).contains(&len),
                    "seed {seed}: a stop of {len} frames at {start}"
                );
                hesitations += 1;
            }
        }
        // a lift: from the object's place to the hand in a straight line across, raised
        // in the middle by 6 cm
        for e in &d.events {
            let EventKind::Grasp { object, .. } = e.kind else {
                continue;
            };
            let track = &m.objects[object.index()];
            let from = track[e.frame - 1];
            let mut last = e.frame;
            while m.person[last + 1] == m.person[e.frame] && m.heading[last + 1] == m.heading[e.frame] {
                last += 1;
            }
            let to = track[last];
            // (the part of the way across measures the progress: skip lifts nearly straight up)
            let across = from.plane().distance(to.plane());
            lifts += 1;
            if across < 0.1 {
                continue;
            }
            let rise = (e.frame..=last)
                .map(|f| {
                    let p = track[f];
                    let t = from.plane().distance(p.plane()) / across;
                    p.z - (from.z + t * (to.z - from.z))
                })
                .fold(f64::NEG_INFINITY, f64::max);
            arcs.push(rise);
        }
    }
    // a hesitation splits its walk in two; odds of 3–15 % per walk (measured: 7 in 160)
    let walks = walks - hesitations;
    assert!(walks > 100, "{walks} walks");
    let share = hesitations as f64 / walks as f64;
    assert!(
        hesitations > 0 && share < 0.2,
        "{hesitations} hesitations in {walks} walks"
    );
    assert!(arcs.len() * 2 > lifts, "{} of {lifts} lifts measured", arcs.len());
    for rise in arcs {
        assert!((0.059..=0.0601).contains(&rise), "a lift raised by {rise:.4} m");
    }
}

#[test]
fn a_cup_in_hand_goes_to_the_table_while_the_table_lacks_one_else_to_a_shelf() {
    let scene = Scene::lab();
    // table for one; the blue cup in hand, one plate and the jug on the table; with the
    // pink cup on the big shelf the table lacks a cup, with it on the table it has one
    for (state, to_table) in [("3,1,1,1,0,1,1,1,0,1,3", true), ("3,0,1,1,0,1,1,1,0,1,3", false)] {
        let initial: WorldState = state.parse().unwrap();
        for seed in 0..4 {
            let d = demonstrate(&scene, Task::TableForOne, initial, seed).unwrap();
            let releases: Vec<_> = d
                .events
                .iter()
                .filter_map(|e| match e.kind {
                    EventKind::Release { object, to } => Some((object, to)),
                    _ => None,
                })
                .collect();
            let blue = hirl_scene::Object::Cup(hirl_scene::Color::Blue);
            assert_eq!(releases.len(), 1, "{state}, seed {seed}: {releases:?}");
            assert_eq!(releases[0].0, blue);
            assert_eq!(
                releases[0].1 == Location::Table,
                to_table,
                "{state}, seed {seed}: {releases:?}"
            );
            assert!(releases[0].1 == Location::Table || releases[0].1.is_shelf());
        }
    }
}

#[test]
fn walks_go_nearly_straight_and_now_and_then_take_a_detour() {
    // per walk (the hip moving between two stops, at least 0.5 m apart), its length over
    // the straight distance; detours (odds of 2–10 % a walk, through a point up to a metre
    // off the way) make a few long
    let scene = Scene::lab();
    let mut ratios = Vec::new();
    for seed in 300..360u64 {
        let d = short(&scene, Task::ALL[(seed % 16) as usize], seed);
        let hip = &d.motion.person;
        for (start, len) in runs_where(d.n_frames(), |f| f > 0 && hip[f] != hip[f - 1]) {
            let (from, to) = (start - 1, start + len - 1);
            let walked: f64 = (from..to).map(|k| hip[k + 1].plane().distance(hip[k].plane())).sum();
            let straight = hip[from].plane().distance(hip[to].plane());
            if straight > 0.5 {
                ratios.push(walked / straight);
            }
        }
    }
    ratios.sort_by(f64::total_cmp);
    let n = ratios.len();
    assert!(n > 150, "{n} walks");
    // measured: median 1.011, 2 of 228 longer than 1.5 (a detour on every walk: median
    // 1.22, 23 % longer than 1.5)
    assert!(ratios[n / 2] < 1.05, "median {}", ratios[n / 2]);
    let long = ratios.iter().filter(|r| **r > 1.5).count();
    assert!(
        long > 0 && (long as f64) < 0.08 * n as f64,
        "{long} of {n} walks longer than 1.5 times the way"
    );
}
