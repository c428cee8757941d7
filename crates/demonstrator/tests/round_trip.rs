//! The round trip: demonstrator → Motive CSV → hirl-scene recovers the demonstrator's own
//! log (zone changes, grasps, releases, world states) exactly, on 100 seeds.

use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, initial_near_goal, rng};
use hirl_scene::{EventKind, ExtractParams, ReadParams, Recording, Scene, Task, extract};

/// How far apart the demonstrator's and the reader's frame of one event may be: the
/// reader dates a grasp by a 3 mm displacement and a release by a 0.25 s rest window, a
/// zone change by the smoothed hip; a quarter of a second bounds all three.
const FRAME_TOLERANCE: usize = 30;

#[test]
fn the_reader_recovers_the_demonstrators_log_on_100_seeds() {
    let scene = Scene::lab();
    let mut worst = 0usize;
    for seed in 0..100u64 {
        let task = Task::ALL[(seed % 16) as usize];
        let moves = 1 + (seed % 2) as usize;
        let initial = initial_near_goal(&scene, task, moves, &mut rng(seed, 9));
        let demo = demonstrate(&scene, task, initial, seed)
            .unwrap_or_else(|e| panic!("seed {seed}, task {task}, from {initial}: {e}"));
        let style = RecordingStyle::random(&scene, &format!("seed{seed}"), &mut rng(seed, 2));
        let csv = demo.motive_csv(&scene, &style, &NoiseParams::default()).unwrap();
        let rec = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let seq = extract(&scene, &rec, &ExtractParams::default()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let ours: Vec<EventKind> = demo.events.iter().map(|e| e.kind).collect();
        let theirs: Vec<EventKind> = seq.events.iter().map(|e| e.kind).collect();
        assert_eq!(theirs, ours, "seed {seed}, task {task}, style {style:?}");
        for (a, b) in demo.events.iter().zip(&seq.events) {
            let d = a.frame.abs_diff(b.frame);
            worst = worst.max(d);
            assert!(
                d <= FRAME_TOLERANCE,
                "seed {seed}: {:?} at {} read at {}",
                a.kind,
                a.frame,
                b.frame
            );
        }
        assert_eq!(seq.initial, demo.initial, "seed {seed}");
        let states = |s: &[hirl_scene::Span<hirl_scene::WorldState>]| s.iter().map(|x| x.value).collect::<Vec<_>>();
        assert_eq!(states(&seq.world_states), states(&demo.world_states), "seed {seed}");
        assert!(
            task.goal().is_satisfied(&seq.world_states.last().unwrap().value),
            "seed {seed}"
        );
    }
    eprintln!("largest frame difference: {worst}");
}
