//! The whole model on synthetic recordings: runs hand control down and up consistently,
//! comparisons and leave-one-out count what they say, bad input is refused.

mod common;

use common::{nav, recordings};
use hirl_hierarchy::{
    EpisodeEnd, Hierarchy, HierarchyError, HierarchyParams, TrainingSet, leave_one_out, walk_length_m,
};
use hirl_scene::{BranchAction, BranchState, H1State, Location, MacroAction, Object, Scene, Task, WorldState};

#[test]
fn every_run_hands_control_down_and_up_consistently() {
    let recs = recordings(Task::TableForOne, 0..8);
    let model = Hierarchy::train(
        Task::TableForOne,
        &TrainingSet::from_recordings(&recs),
        nav(),
        &HierarchyParams::default(),
    )
    .unwrap();
    let goal = Task::TableForOne.goal();
    let (mut reached, mut untrained) = (0, 0);
    // every initial state with nothing held and the person at the table, per H1 state
    for h in H1State::all() {
        let v = h.values();
        // put the table's objects first, the rest on the big shelf (the small shelf takes
        // no plates)
        let mut locations = [Location::BigShelf; 10];
        for (k, first) in [(0usize, 0usize), (1, 4), (2, 8)] {
            for i in 0..usize::from(v[2 * k]) {
                locations[first + i] = Location::Table;
            }
        }
        let initial = WorldState::new(locations, hirl_scene::Zone::Table).unwrap();
        let e = model.run(initial).unwrap();
        assert_eq!(e.initial, initial);
        let mut world = initial;
        let mut walked = 0.0;
        for m in &e.macros {
            assert_eq!(H1State::from_world(&world), Some(m.h1));
            let before = m.h1;
            for st in &m.steps {
                assert_eq!(st.state, BranchState::from_world(&world, m.macro_action.kind()));
                match st.action {
                    BranchAction::MoveTo(z) => {
                        let w = st.walk.as_ref().unwrap();
                        assert_eq!((w.from, w.to), (world.zone(), z));
                        assert_eq!(st.world, world.with_zone(z));
                        walked += w.length_m;
                    }
                    BranchAction::Grasp | BranchAction::Release => {
                        assert!(st.walk.is_none());
                        let surface = world.zone().surface().unwrap();
                        let moved: Vec<_> = (0..10)
                            .filter_map(hirl_scene::Object::from_index)
                            .filter(|o| world.location(*o) != st.world.location(*o))
                            .collect();
                        assert_eq!(moved.len(), 1);
                        assert_eq!(moved[0].kind(), m.macro_action.kind());
                        if st.action == BranchAction::Grasp {
                            assert_eq!(world.location(moved[0]), surface);
                            assert_eq!(st.world.held(), Some(moved[0]));
                        } else {
                            assert_eq!(st.world.location(moved[0]), surface);
                            assert_eq!(world.held(), Some(moved[0]));
                        }
                    }
                }
                world = st.world;
            }
            if e.macros.last() != Some(m) || e.end == EpisodeEnd::GoalReached {
                assert_eq!(H1State::from_world(&world), before.apply(m.macro_action));
            }
        }
        assert_eq!(world, e.final_state);
        assert!((walked - e.walked_m).abs() < 1e-9);
        let taken: Vec<MacroAction> = e.macros.iter().map(|m| m.macro_action).collect();
        assert_eq!(e.macro_actions(), taken);
        assert_eq!(e.reached_goal(), goal.is_satisfied(&e.final_state));
        match e.end {
            EpisodeEnd::GoalReached => {
                assert!(goal.is_satisfied(&e.final_state));
                reached += 1;
            }
            EpisodeEnd::NoBranch { macro_action } => {
                assert!(!goal.is_satisfied(&e.final_state));
                assert!(model.branch(macro_action).is_none());
                untrained += 1;
            }
            other => panic!("{}: {other:?}", e.initial),
        }
    }
    // every run either sets the table or needs a branch the eight recordings never show
    // (in this draw, nobody took the jug or the bowl off the table)
    assert_eq!(reached + untrained, 75);
    assert!(reached >= 40, "{reached} of 75");
}

#[test]
fn comparisons_and_leave_one_out_count_what_they_say() {
    let recs = recordings(Task::TableForOne, 0..5);
    let others = recordings(Task::ClearTable, 100..103);
    let params = HierarchyParams::default();
    let loo = leave_one_out(Task::TableForOne, &recs, &others, &nav(), &params).unwrap();
    assert_eq!(loo.folds.len(), 5);
    let cell = Scene::lab().grid().cell_size();
    for (f, r) in loo.folds.iter().zip(&recs) {
        assert_eq!(f.same_macro_sequence, f.demonstrated == f.simulated);
        assert!((0.0..=1.0).contains(&f.macro_similarity));
        assert_eq!(f.macro_similarity == 1.0, f.same_macro_sequence);
        let walked: f64 = r.paths.iter().map(|p| walk_length_m(p, cell)).sum();
        assert_eq!(f.demonstrated_walk_m, walked);
        assert_eq!(f.reached_goal, f.end == EpisodeEnd::GoalReached);
    }
    let share = |f: fn(&hirl_hierarchy::Comparison) -> bool| loo.folds.iter().filter(|x| f(x)).count() as f64 / 5.0;
    assert_eq!(loo.reached_goal, share(|f| f.reached_goal));
    assert_eq!(loo.same_macro_sequence, share(|f| f.same_macro_sequence));
    let similarity = loo.folds.iter().map(|f| f.macro_similarity).sum::<f64>() / 5.0;
    assert!((loo.macro_similarity - similarity).abs() < 1e-12);
    let (sim, demo) = loo.folds.iter().fold((0.0, 0.0), |(a, b), f| {
        (a + f.simulated_walk_m, b + f.demonstrated_walk_m)
    });
    assert!((loo.walk_ratio - sim / demo).abs() < 1e-12, "{loo:?}");
    // some fold differs from its recording, so that the mean is not trivially 1
    assert!(loo.reached_goal >= 0.6 && loo.macro_similarity < 1.0, "{loo:?}");
    // each fold is the model trained without its recording, bit for bit
    for (i, fold) in loo.folds.iter().enumerate() {
        let rest: Vec<_> = recs
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, r)| r.clone())
            .collect();
        let data = TrainingSet::from_recordings(&rest).with_segments_of(&others);
        let model = Hierarchy::train(Task::TableForOne, &data, nav(), &params).unwrap();
        assert_eq!(&model.compare(&recs[i]).unwrap(), fold, "fold {i}");
    }
}

#[test]
fn a_walk_is_as_long_as_its_steps() {
    use hirl_scene::{Cell, WalkingPath, Zone};
    let cells = [(0, 0), (1, 0), (2, 1), (2, 3)]
        .map(|(ix, iy)| Cell { ix, iy })
        .to_vec();
    let path = WalkingPath {
        from: Zone::Table,
        to: Zone::BigShelf,
        start: 0,
        end: 9,
        cells,
    };
    // a straight step, a diagonal one and a jump of two
    let expected = (1.0 + 2f64.sqrt() + 2.0) * 0.25;
    assert!((walk_length_m(&path, 0.25) - expected).abs() < 1e-12);
}

#[test]
fn a_macro_action_without_demonstrations_ends_the_run_at_its_branch() {
    // task 1 recordings from states that need only moves to the table: no branch takes
    // anything away, so a start with a laden table cannot be cleared
    let recs = recordings(Task::TableForOne, 0..6);
    let mut data = TrainingSet::from_recordings(&recs);
    for segments in &mut data.segments {
        segments.retain(|s| s.macro_action.is_some_and(|m| m.to_table()));
    }
    let params = HierarchyParams {
        max_macro_actions: 12,
        ..HierarchyParams::default()
    };
    let model = Hierarchy::train(Task::TableForOne, &data, nav(), &params).unwrap();
    assert_eq!(model.params(), &params);
    let laden: WorldState = "0,0,0,0,0,0,0,0,0,0,0".parse().unwrap();
    let e = model.run(laden).unwrap();
    assert!(
        matches!(e.end, EpisodeEnd::NoBranch { macro_action } if !macro_action.to_table()),
        "{:?}",
        e.end
    );
    assert!(e.macros.is_empty());
}

#[test]
fn bad_input_is_refused_with_what_is_wrong() {
    let recs = recordings(Task::TableForOne, 0..3);
    let params = HierarchyParams::default();
    let e = Hierarchy::train(Task::TableForOne, &TrainingSet::default(), nav(), &params).unwrap_err();
    assert!(matches!(e, HierarchyError::NoRecordings), "{e}");
    // a recording of another task is not a plan to this task's goal
    let mut data = TrainingSet::from_recordings(&recs);
    data.h1.push(
        recordings(Task::ClearTable, 50..51)[0]
            .h1
            .iter()
            .map(|s| s.value)
            .collect(),
    );
    let e = Hierarchy::train(Task::TableForOne, &data, nav(), &params)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("recording 3: H1: demonstration 3"), "{e}");
    let model = Hierarchy::train(Task::TableForOne, &TrainingSet::from_recordings(&recs), nav(), &params).unwrap();
    let holding: WorldState = "3,1,1,1,1,1,1,1,1,1,0".parse().unwrap();
    let e = model.run(holding).unwrap_err().to_string();
    assert!(e.contains("has an object in the hand"), "{e}");
    // the lab's small shelf takes no plates: a start with one there is refused, naming it
    let plate_on_small_shelf: WorldState = "1,1,1,1,1,2,1,1,1,1,0".parse().unwrap();
    let e = model.run(plate_on_small_shelf).unwrap_err();
    assert!(
        matches!(
            e,
            HierarchyError::NotInScene {
                object: Object::Plate(_),
                location: Location::SmallShelf,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("on small_shelf, which takes no plate"), "{e}");
    let e = leave_one_out(Task::TableForOne, &recs[..1], &[], &nav(), &params).unwrap_err();
    assert!(matches!(e, HierarchyError::TooFewRecordings { found: 1 }), "{e}");
    // two are enough
    let loo = leave_one_out(Task::TableForOne, &recs[..2], &[], &nav(), &params).unwrap();
    assert_eq!(loo.folds.len(), 2);
    let bad = HierarchyParams {
        max_macro_actions: 0,
        ..params
    };
    let e = Hierarchy::train(Task::TableForOne, &TrainingSet::from_recordings(&recs), nav(), &bad).unwrap_err();
    assert!(e.to_string().contains("max_macro_actions"), "{e}");
}

#[test]
fn a_saved_model_reads_back_to_the_same_runs_and_bad_files_are_refused() {
    let recs = recordings(Task::TableForOne, 0..6);
    let others = recordings(Task::ClearTable, 100..102);
    let data = TrainingSet::from_recordings(&recs).with_segments_of(&others);
    for features in [
        hirl_hierarchy::BranchFeatures::PathLength,
        hirl_hierarchy::BranchFeatures::Euclidean,
        hirl_hierarchy::BranchFeatures::None,
    ] {
        let params = HierarchyParams {
            features,
            ..HierarchyParams::default()
        };
        let model = Hierarchy::train(Task::TableForOne, &data, nav(), &params).unwrap();
        let text = model.to_ron().unwrap();
        let back = Hierarchy::from_ron(&text).unwrap();
        assert_eq!(back.to_ron().unwrap(), text, "{features:?}: the file is a fixed point");
        assert_eq!(back.params(), model.params());
        for h in H1State::all() {
            let mut locations = [Location::BigShelf; 10];
            for (k, first) in [(0usize, 0usize), (1, 4), (2, 8)] {
                for i in 0..usize::from(h.values()[2 * k]) {
                    locations[first + i] = Location::Table;
                }
            }
            let initial = WorldState::new(locations, hirl_scene::Zone::SmallShelf).unwrap();
            assert_eq!(
                back.run(initial).unwrap(),
                model.run(initial).unwrap(),
                "{features:?} from {initial}"
            );
        }
    }
    let text = Hierarchy::train(Task::TableForOne, &data, nav(), &HierarchyParams::default())
        .unwrap()
        .to_ron()
        .unwrap();
    let check = |bad: String, fragment: &str| {
        assert!(bad != text, "the edit for {fragment:?} changed nothing");
        let e = Hierarchy::from_ron(&bad).map_or_else(|e| e.to_string(), |_| "accepted".to_owned());
        assert!(e.contains(fragment), "{fragment:?}: {e}");
    };
    check(text.replacen("version: 1", "version: 7", 1), "version 7");
    check(
        text.replacen("\"hirl-hierarchy\"", "\"hirl-nav-model\"", 1),
        "expected \"hirl-hierarchy\"",
    );
    check(text.replacen("\"step\"", "\"steps\"", 1), "h1: feature 0 is \"steps\"");
    check(
        text.replacen("task: 1,", "task: 1, colour: 2,", 1),
        "line 5, column 14: Unexpected field named `colour`",
    );
    check(text.replacen("h1_horizon: 30", "h1_horizon: 0", 1), "horizon");
    check(
        text.replacen("branch: CupTableToShelves", "branch: Nothing", 1),
        "Unexpected variant named `Nothing` in enum `MacroAction`",
    );
    check(
        text.replacen("branch: PlateTableToShelves", "branch: CupTableToShelves", 1),
        "branch H21 listed twice",
    );
    // the fit summaries of H1 and H2 take no unknown or misspelt field
    check(
        text.replacen("log_likelihood_per_decision:", "log_likelihood_per_decison:", 1),
        "Unexpected field named `log_likelihood_per_decison`",
    );
    check(
        text.replacen("log_likelihood: Some(", "log_likelihod: Some(", 1),
        "Unexpected field named `log_likelihod`",
    );
    // a branch's bad weights or horizon name the branch, and every message is said once
    let h2 = text.find("h2: [").unwrap();
    let start = h2 + text[h2..].find("weights: [").unwrap() + "weights: [".len();
    let end = start + text[start..].find(',').unwrap();
    let mut bad = text.clone();
    bad.replace_range(start..end, "inf");
    let e = Hierarchy::from_ron(&bad).unwrap_err();
    assert!(
        matches!(
            e,
            hirl_hierarchy::HierarchyError::SavedBranch {
                branch: MacroAction::CupTableToShelves,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "h2 H21: weight 0 is inf, not finite");
    assert!(std::error::Error::source(&e).is_none());
    let e = Hierarchy::from_ron(&text.replacen(
        "horizon: 30,\n            features",
        "horizon: 4000000000,\n            features",
        1,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("h2 H21: a horizon of 4000000000 steps over "), "{e}");
    let e = Hierarchy::from_ron(&text.replacen("h1_horizon: 30", "h1_horizon: 4000000000", 1)).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("H1: a horizon of 4000000000 steps over 75 states needs "),
        "{e}"
    );
    assert!(std::error::Error::source(&e).is_none(), "the message is said once: {e}");
}
