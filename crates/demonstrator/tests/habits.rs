//! The initial states the demonstrator starts from and the number of carries a task needs.

use hirl_demonstrator::{demonstrate, initial_near_goal, max_moves, random_initial, rng};
use hirl_scene::{EventKind, Location, Object, Scene, Task, Zone};

/// Carries (releases) in a demonstration of `task` from `initial`.
fn carries(scene: &Scene, task: Task, initial: hirl_scene::WorldState, seed: u64) -> usize {
    let d = demonstrate(scene, task, initial, seed).unwrap_or_else(|e| panic!("task {task} from {initial}: {e}"));
    assert!(task.goal().is_satisfied(&d.world_states.last().unwrap().value));
    d.events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Release { .. }))
        .count()
}

#[test]
fn a_count_task_needs_at_most_the_larger_side_of_each_kind() {
    // four cups, four plates, a jug and a bowl: for table counts (n, n, 1) the larger of
    // n and 4 − n cups and plates, and one of the jug and the bowl; clearing takes all ten
    let expected = [
        (Task::TableForOne, 3 + 3 + 1),
        (Task::TableForTwo, 2 + 2 + 1),
        (Task::TableForThree, 3 + 3 + 1),
        (Task::TableForFour, 4 + 4 + 1),
        (Task::ClearTable, 10),
    ];
    for (task, n) in expected {
        assert_eq!(max_moves(task), n, "task {task}");
    }
    // a placement task: one carry per object it places
    for task in &Task::ALL[5..] {
        let placed = Object::ALL
            .iter()
            .filter(|o| task.goal().required_location(**o).is_some())
            .count();
        assert!(placed > 0, "task {task}");
        assert_eq!(max_moves(*task), placed, "task {task}");
    }
}

#[test]
fn the_demonstrator_makes_exactly_the_carries_asked_for_clamped_to_the_tasks_range() {
    let scene = Scene::lab();
    for (i, task) in Task::ALL.iter().enumerate() {
        let seed = 40 + i as u64;
        let most = max_moves(*task);
        // the most a task can need, and more than that clamped to it
        for (asked, made) in [(most, most), (most + 5, most), (0, 1)] {
            let initial = initial_near_goal(&scene, *task, asked, &mut rng(seed, 9));
            assert!(initial.held().is_none());
            assert_eq!(
                carries(&scene, *task, initial, seed),
                made,
                "task {task}, {asked} asked"
            );
        }
    }
}

#[test]
fn random_initial_states_are_unfinished_and_drawn_as_the_task_suggests() {
    let scene = Scene::lab();
    let mut r = rng(3, 9);
    let draws = 300;
    let mut zones = [0usize; 4];
    for task in Task::ALL {
        let mut on_table = 0;
        for _ in 0..draws {
            let s = random_initial(&scene, task, &mut r);
            assert!(!task.goal().is_satisfied(&s), "task {task}: {s}");
            assert!(s.held().is_none());
            for o in Object::ALL {
                let l = s.location(o);
                assert!(
                    scene.surface(l).accepts().contains(&o.kind()),
                    "task {task}: {o} on the {l}"
                );
                on_table += usize::from(l == Location::Table);
            }
            zones[Zone::ALL.iter().position(|z| *z == s.zone()).unwrap()] += 1;
        }
        let share = on_table as f64 / (10 * draws) as f64;
        // setting the table starts from the shelves, clearing it from a laden table: each
        // object on the table with probability 0.12, 0.6 or 0.35 (every object here has a
        // shelf that accepts it), finished states drawn again
        let (lo, hi) = match task.number() {
            1..=4 => (0.08, 0.16),
            5 => (0.55, 0.66),
            _ => (0.3, 0.41),
        };
        assert!(
            (lo..=hi).contains(&share),
            "task {task}: {share:.3} of the objects on the table"
        );
    }
    let total = zones.iter().sum::<usize>() as f64;
    for (z, n) in Zone::ALL.iter().zip(zones) {
        let share = n as f64 / total;
        assert!((share - 0.25).abs() < 0.02, "zone {z}: {share:.3}");
    }
    // a random initial state needs no more than the task's most
    for (i, task) in Task::ALL.iter().enumerate() {
        let seed = 60 + i as u64;
        let initial = random_initial(&scene, *task, &mut rng(seed, 9));
        let n = carries(&scene, *task, initial, seed);
        assert!((1..=max_moves(*task)).contains(&n), "task {task}: {n} carries");
    }
}
