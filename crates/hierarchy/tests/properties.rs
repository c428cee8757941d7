//! Invariants of runs from arbitrary initial world states.

mod common;

use common::{nav, recordings};
use hirl_hierarchy::{EpisodeEnd, Hierarchy, HierarchyParams, TrainingSet};
use hirl_scene::{BranchAction, BranchState, H1State, Location, Object, Scene, Task, WorldState, Zone};
use proptest::prelude::*;
use std::sync::OnceLock;

/// One model for every case: task 1 from eight synthetic recordings, H2 also from three of
/// clearing the table (so that every branch is trained).
fn model() -> &'static Hierarchy {
    static MODEL: OnceLock<Hierarchy> = OnceLock::new();
    MODEL.get_or_init(|| {
        let task1 = recordings(Task::TableForOne, 0..8);
        let clear = recordings(Task::ClearTable, 200..203);
        let data = TrainingSet::from_recordings(&task1).with_segments_of(&clear);
        Hierarchy::train(Task::TableForOne, &data, nav(), &HierarchyParams::default()).unwrap()
    })
}

/// A world state with nothing held: each object on a surface that takes it.
fn world_state() -> impl Strategy<Value = WorldState> {
    (proptest::collection::vec(0..3u8, 10), 0..4usize).prop_map(|(places, zone)| {
        let scene = Scene::lab();
        let mut locations = [Location::Table; 10];
        for (i, p) in places.iter().enumerate() {
            let object = Object::from_index(i).unwrap();
            let wanted = Location::from_index(usize::from(*p)).unwrap();
            locations[i] = if scene.surface(wanted).accepts().contains(&object.kind()) {
                wanted
            } else {
                Location::BigShelf
            };
        }
        WorldState::new(locations, Zone::from_index(zone).unwrap()).unwrap()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn every_run_is_a_consistent_chain_of_macro_and_branch_steps(initial in world_state()) {
        let model = model();
        let e = model.run(initial).unwrap();
        let goal = Task::TableForOne.goal();
        prop_assert!(e.macros.len() <= model.params().max_macro_actions);
        let mut world = initial;
        let mut h1_seen = Vec::new();
        for (k, m) in e.macros.iter().enumerate() {
            prop_assert_eq!(H1State::from_world(&world), Some(m.h1));
            prop_assert!(!h1_seen.contains(&m.h1), "H1 state {} twice", m.h1);
            h1_seen.push(m.h1);
            prop_assert_eq!(model.planner().action(m.h1), Some(m.macro_action));
            for st in &m.steps {
                prop_assert_eq!(st.state, BranchState::from_world(&world, m.macro_action.kind()));
                if let BranchAction::MoveTo(z) = st.action {
                    prop_assert_eq!(st.walk.as_ref().map(|w| (w.from, w.to)), Some((world.zone(), z)));
                }
                world = st.world;
            }
            let last = k + 1 == e.macros.len();
            if !last || e.end == EpisodeEnd::GoalReached {
                prop_assert_eq!(world.held(), None);
                prop_assert_eq!(H1State::from_world(&world), m.h1.apply(m.macro_action));
            }
        }
        prop_assert_eq!(world, e.final_state);
        prop_assert_eq!(e.end == EpisodeEnd::GoalReached, goal.is_satisfied(&e.final_state));
        // the same start gives the same run
        prop_assert_eq!(model.run(initial).unwrap(), e);
    }
}
