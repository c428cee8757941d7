//! Invariants of the branches: the model stays inside its state space, paths built from
//! valid action sequences come back out unchanged, a reward's own greedy runs are learned
//! back, and leave-one-out does not depend on the order of the segments.

use hirl_branches::{
    BranchModel, BranchPath, Coverage, FeatureSet, LearnParams, LearnedBranch, PathOptions, RunEnd, coverage, learn,
    leave_one_out,
};
use hirl_scene::{BranchAction, BranchState, MacroAction, Scene, Zone};
use proptest::prelude::*;

/// Paths exactly as given: no bridging, passes through away kept.
const EXACT: PathOptions = PathOptions {
    bridge_gaps: false,
    skip_away_transits: false,
};

fn branch() -> impl Strategy<Value = MacroAction> {
    (0usize..6).prop_map(|i| MacroAction::ALL[i])
}

fn euclidean() -> FeatureSet {
    FeatureSet::euclidean(&Scene::lab()).unwrap()
}

/// The greedy runs of weights `theta` that finish, one per start state, as paths.
fn runs_of(branch: MacroAction, theta: &[f64]) -> Vec<BranchPath> {
    let truth = LearnedBranch::from_weights(branch, &euclidean(), theta, &LearnParams::default()).unwrap();
    truth
        .model()
        .states()
        .iter()
        .filter_map(|s| {
            let run = truth.run(s, 50).unwrap();
            run.finished()
                .then(|| BranchPath::new(branch, &run.states, EXACT).unwrap())
        })
        .collect()
}

/// A path of `branch` from state `start`: random available actions (no release) for up to
/// `walk` steps, then the shortest way to a release, if there is one.
fn random_path(branch: MacroAction, start: usize, choices: &[usize]) -> Option<Vec<BranchState>> {
    let model = BranchModel::new(branch).unwrap();
    let mut s = model.states()[start % model.n_states()];
    let mut states = vec![s];
    for &c in choices {
        let acts: Vec<BranchAction> = model
            .actions(&s)
            .into_iter()
            .filter(|&a| a != BranchAction::Release)
            .collect();
        s = model.step(&s, acts[c % acts.len()])?.next;
        states.push(s);
    }
    // finish greedily: walk to a source, grasp, walk to a destination, release
    for _ in 0..6 {
        if let Some(step) = model.step(&s, BranchAction::Release) {
            states.push(step.next);
            return Some(states);
        }
        let next = if s.captured() {
            let zone = Zone::ALL
                .into_iter()
                .find(|z| z.surface().is_some_and(|l| branch.is_destination(l)))?;
            model.step(&s, BranchAction::MoveTo(zone))
        } else {
            model.step(&s, BranchAction::Grasp).or_else(|| {
                let zone = Zone::ALL.into_iter().find(|z| {
                    z.surface()
                        .is_some_and(|l| branch.is_source(l) && s.count(l) > 0 && *z != s.zone())
                })?;
                model.step(&s, BranchAction::MoveTo(zone))
            })
        }?;
        s = next.next;
        states.push(s);
    }
    None
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn every_available_action_leads_to_a_valid_state_of_the_same_kind(m in branch(), i in 0usize..100) {
        let model = BranchModel::new(m).unwrap();
        let s = model.states()[i % model.n_states()];
        let actions = model.actions(&s);
        // the moves to the three other zones are always there
        prop_assert_eq!(actions.iter().filter(|a| matches!(a, BranchAction::MoveTo(_))).count(), 3);
        for a in actions {
            let step = model.step(&s, a).unwrap();
            prop_assert_eq!(step.next.kind(), m.kind());
            let v = step.next.values();
            let again = BranchState::new(m.kind(), v[0], v[1], v[2], step.next.zone(), step.next.captured());
            prop_assert_eq!(again.unwrap(), step.next);
            prop_assert_eq!(model.state(model.id(&step.next).unwrap()).unwrap(), step.next);
            prop_assert_eq!(step.done, a == BranchAction::Release);
            if step.done {
                prop_assert!(model.terminal_states().contains(&step.next));
            }
        }
    }

    #[test]
    fn a_path_of_available_actions_comes_back_unchanged(
        m in branch(),
        start in 0usize..100,
        choices in proptest::collection::vec(0usize..6, 0..6),
    ) {
        if let Some(states) = random_path(m, start, &choices) {
            let path = BranchPath::new(m, &states, EXACT).unwrap();
            prop_assert_eq!(path.states(), &states[..]);
            prop_assert_eq!(path.actions().last(), Some(&BranchAction::Release));
            // one state left out (not the first or last) is bridged back
            if states.len() > 2 {
                let k = 1 + start % (states.len() - 2);
                let mut gappy = states.clone();
                gappy.remove(k);
                let bridge = PathOptions { bridge_gaps: true, ..EXACT };
                let repaired = BranchPath::new(m, &gappy, bridge).unwrap();
                prop_assert_eq!(repaired.start(), states[0]);
                prop_assert_eq!(repaired.states().last(), states.last());
                prop_assert!(repaired.steps() <= path.steps() + 1);
            }
        }
    }

    #[test]
    fn coverage_counts_how_the_runs_from_every_state_end(
        m in branch(),
        theta in proptest::array::uniform5(-3.0f64..3.0),
        max_steps in 1usize..12,
    ) {
        let learned = LearnedBranch::from_weights(m, &euclidean(), &theta, &LearnParams::default()).unwrap();
        let model = learned.model();
        let mut tally = Coverage {
            states: model.n_states(),
            can_finish: model.can_finish().iter().filter(|&&c| c).count(),
            finished: 0,
            blocked: 0,
            step_cap: 0,
        };
        for (i, s) in model.states().iter().enumerate() {
            let run = learned.run(s, max_steps).unwrap();
            prop_assert_eq!(run.states.len(), run.actions.len() + 1);
            prop_assert!(run.actions.len() <= max_steps);
            match run.end {
                RunEnd::Finished => {
                    prop_assert!(model.can_finish()[i]);
                    prop_assert_eq!(run.actions.last(), Some(&BranchAction::Release));
                    tally.finished += 1;
                }
                RunEnd::Blocked { loop_start } => {
                    // the last state is the first to come back, at `loop_start`
                    let (last, before) = run.states.split_last().unwrap();
                    prop_assert_eq!(before[loop_start], *last);
                    for (k, a) in before.iter().enumerate() {
                        prop_assert!(before[k + 1..].iter().all(|b| b != a));
                    }
                    tally.blocked += 1;
                }
                RunEnd::StepCap => {
                    prop_assert_eq!(run.actions.len(), max_steps);
                    tally.step_cap += 1;
                }
            }
        }
        prop_assert_eq!(&coverage(&learned, max_steps).unwrap(), &tally);
        prop_assert!(tally.blocked + tally.step_cap >= tally.states - tally.can_finish);
    }

    #[test]
    fn the_greedy_runs_of_a_known_reward_are_learned_back(
        m in branch(),
        d in proptest::array::uniform3(0.0f64..3.0),
        grasp in -1.0f64..1.0,
        release in -1.0f64..1.0,
    ) {
        let theta = [-d[0], -d[1], -d[2], grasp, release];
        let paths = runs_of(m, &theta);
        if !paths.is_empty() {
            let learned = learn(m, &euclidean(), &paths, &LearnParams::default()).unwrap();
            let reproduced = paths
                .iter()
                .filter(|p| {
                    let run = learned.run(&p.start(), 50).unwrap();
                    run.end == RunEnd::Finished && run.states == p.states()
                })
                .count();
            prop_assert!(
                reproduced as f64 >= 0.8 * paths.len() as f64,
                "{reproduced} of {} runs of {theta:?} reproduced", paths.len()
            );
        }
    }

    #[test]
    fn leave_one_out_does_not_depend_on_the_order_of_the_segments(
        m in branch(),
        d in proptest::array::uniform3(0.0f64..3.0),
        pick in proptest::collection::vec(0usize..1000, 3..6),
        rotate in 1usize..5,
    ) {
        let runs = runs_of(m, &[-d[0], -d[1], -d[2], 0.5, 0.5]);
        if runs.len() >= 3 {
            let paths: Vec<BranchPath> = pick.iter().map(|&i| runs[i % runs.len()].clone()).collect();
            let mut order: Vec<usize> = (0..paths.len()).collect();
            order.rotate_left(rotate % paths.len());
            order.swap(0, paths.len() - 1);
            let permuted: Vec<BranchPath> = order.iter().map(|&i| paths[i].clone()).collect();
            let params = LearnParams::default();
            let a = leave_one_out(m, &euclidean(), &paths, &params).unwrap();
            let b = leave_one_out(m, &euclidean(), &permuted, &params).unwrap();
            // the training set is put in a canonical order: the same bits either way
            let (la, lb) = (learn(m, &euclidean(), &paths, &params).unwrap(), learn(m, &euclidean(), &permuted, &params).unwrap());
            prop_assert_eq!(la.theta(), lb.theta());
            prop_assert_eq!(&a.coverage, &b.coverage);
            prop_assert_eq!(a.reproduced, b.reproduced);
            prop_assert_eq!(a.decision_accuracy, b.decision_accuracy);
            for (k, &i) in order.iter().enumerate() {
                let (fa, fb) = (&a.folds[i], &b.folds[k]);
                prop_assert_eq!(fa.start, fb.start);
                prop_assert_eq!(fa.reproduced, fb.reproduced);
                prop_assert_eq!(fa.matching_decisions, fb.matching_decisions);
                prop_assert_eq!(fa.run_end, fb.run_end);
            }
        }
    }
}
