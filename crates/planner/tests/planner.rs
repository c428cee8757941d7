//! H1: learning from demonstrated macro sequences, running the planner, leave-one-out, and
//! every input error.

use hirl_planner::{H1Features, H1Model, Outcome, Planner, PlannerError, PlannerParams, leave_one_out, macro_actions};
use hirl_scene::{H1State, MacroAction, Task};
use proptest::prelude::*;

fn s(text: &str) -> H1State {
    text.parse().unwrap()
}

/// The plan of a person who always carries the first kind in `order` that is not yet as the
/// goal wants it (cups, plates, jug/bowl), towards the nearest goal count.
fn preferred_plan(model: &H1Model, start: H1State, order: [usize; 3]) -> Vec<H1State> {
    let goal = model.goal();
    let distance = |a: H1State, b: H1State| -> u32 {
        a.values()
            .iter()
            .zip(b.values())
            .map(|(x, y)| u32::from(x.abs_diff(y)))
            .sum()
    };
    let target = *goal.iter().min_by_key(|g| (distance(start, **g), **g)).unwrap();
    let mut plan = vec![start];
    let mut cur = start;
    while !model.is_goal(cur) {
        let kind = order
            .into_iter()
            .find(|&k| cur.values()[2 * k] != target.values()[2 * k])
            .unwrap();
        let to_table = cur.values()[2 * kind] < target.values()[2 * kind];
        let m = MacroAction::from_index(kind + if to_table { 3 } else { 0 }).unwrap();
        cur = cur.apply(m).unwrap();
        plan.push(cur);
    }
    plan
}

#[test]
fn a_consistent_demonstrator_is_reproduced_from_its_own_starts_and_from_unseen_ones() {
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let order = [2, 1, 0]; // jug or bowl first, then plates, then cups
    let starts = [
        "0,4,0,4,0,2",
        "3,1,2,2,0,2",
        "4,0,4,0,2,0",
        "2,2,0,4,1,1",
        "0,4,3,1,2,0",
    ];
    let demos: Vec<_> = starts.iter().map(|t| preferred_plan(&model, s(t), order)).collect();
    let planner = Planner::learn(&model, &demos, &PlannerParams::default()).unwrap();
    assert!(planner.converged);
    for d in &demos {
        let run = planner.run(d[0]);
        assert_eq!(run.outcome, Outcome::Reached);
        assert_eq!(&run.states, d, "from {}", d[0]);
    }
    // every state reaches the goal, and the run from an unseen start follows the same
    // preference
    let (reaching, cycling) = planner.reachability();
    assert_eq!((reaching.len(), cycling.len()), (74, 0));
    let unseen = s("4,0,0,4,0,2");
    assert_eq!(planner.run(unseen).states, preferred_plan(&model, unseen, order));
}

#[test]
fn leave_one_out_scores_each_held_out_plan_and_pools_the_decisions() {
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let starts = [
        "0,4,0,4,0,2",
        "3,1,2,2,0,2",
        "4,0,4,0,2,0",
        "2,2,0,4,1,1",
        "0,4,3,1,2,0",
        "1,3,0,4,2,0",
    ];
    let demos: Vec<_> = starts.iter().map(|t| preferred_plan(&model, s(t), [0, 1, 2])).collect();
    let loo = leave_one_out(&model, &demos, &PlannerParams::default()).unwrap();
    assert_eq!(loo.folds.len(), 6);
    let decisions: usize = demos.iter().map(|d| d.len() - 1).sum();
    assert_eq!(loo.folds.iter().map(|f| f.decisions).sum::<usize>(), decisions);
    for (i, f) in loo.folds.iter().enumerate() {
        assert_eq!(f.held_out, i);
        assert!(f.agreed <= f.decisions);
        assert_eq!(f.reproduced, f.agreed == f.decisions && f.reaches_goal, "fold {i}");
        assert!(f.nll_per_decision >= 0.0);
    }
    let pooled = loo.folds.iter().map(|f| f.agreed).sum::<usize>() as f64 / decisions as f64;
    assert_eq!(loo.decision_agreement, pooled);
    // state rewards teach the preference only where the other plans pass: the planner
    // takes more of the held-out decisions than a uniform choice would, and gives them
    // more probability
    assert!(loo.decision_agreement > 2.0 * loo.uniform_agreement, "{loo:?}");
    assert!(loo.nll_per_decision < loo.uniform_nll_per_decision);
    // the same input gives the same numbers, bit for bit
    assert_eq!(leave_one_out(&model, &demos, &PlannerParams::default()).unwrap(), loo);
}

#[test]
fn without_the_step_cost_a_prior_leaves_most_unvisited_states_cycling() {
    // the reason for the step cost (crate documentation): with state rewards only, the
    // prior pulls unvisited states' rewards to 0 where wandering earns the policy's entropy
    let goal = [H1State::TASK1_GOAL];
    let demos: Vec<Vec<H1State>> = ["0,4,0,4,0,2", "2,2,2,2,2,0"]
        .iter()
        .map(|t| preferred_plan(&H1Model::new(&goal).unwrap(), s(t), [0, 1, 2]))
        .collect();
    let params = PlannerParams::default();
    let bare = H1Model::with_features(&goal, H1Features::States).unwrap();
    let (_, cycling_bare) = Planner::learn(&bare, &demos, &params).unwrap().reachability();
    let full = H1Model::new(&goal).unwrap();
    let (_, cycling_full) = Planner::learn(&full, &demos, &params).unwrap().reachability();
    assert!(cycling_bare.len() > 37, "{} of 74 cycle", cycling_bare.len());
    assert!(cycling_full.is_empty(), "{cycling_full:?}");
}

#[test]
fn every_task_of_table_4_1_that_h1_can_express_can_be_planned() {
    for task in Task::ALL {
        let model = H1Model::for_task(task).unwrap();
        let starts: Vec<H1State> = H1State::all().filter(|x| !model.is_goal(*x)).step_by(7).collect();
        let demos: Vec<_> = starts.iter().map(|x| preferred_plan(&model, *x, [1, 0, 2])).collect();
        let planner = Planner::learn(&model, &demos, &PlannerParams::default()).unwrap();
        let (_, cycling) = planner.reachability();
        assert!(cycling.is_empty(), "task {task}: {cycling:?}");
        for d in &demos {
            assert!(model.is_goal(*planner.run(d[0]).states.last().unwrap()));
        }
    }
}

#[test]
fn learning_from_synthetic_recordings_brings_every_state_to_the_goal() {
    use hirl_demonstrator::{demonstrate, random_initial, rng};
    use hirl_scene::{Scene, h1_sequence};
    let scene = Scene::lab();
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let demos: Vec<Vec<H1State>> = (0..6u64)
        .map(|seed| {
            let initial = random_initial(&scene, Task::TableForOne, &mut rng(seed, 9));
            let demo = demonstrate(&scene, Task::TableForOne, initial, seed).unwrap();
            h1_sequence(&demo.world_states).into_iter().map(|x| x.value).collect()
        })
        .collect();
    for (i, d) in demos.iter().enumerate() {
        macro_actions(&model, d, i).unwrap();
    }
    let planner = Planner::learn(&model, &demos, &PlannerParams::default()).unwrap();
    assert!(planner.log_likelihood_per_decision < 0.0);
    let (reaching, cycling) = planner.reachability();
    assert_eq!((reaching.len(), cycling.len()), (74, 0), "{cycling:?}");
}

fn check_error(demos: &[Vec<H1State>], params: &PlannerParams, fragment: &str) {
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let e = Planner::learn(&model, demos, params).unwrap_err().to_string();
    assert!(e.contains(fragment), "{e}");
}

#[test]
fn bad_demonstrations_and_settings_are_refused_with_what_is_wrong() {
    let ok = vec![s("0,4,0,4,0,2"), s("1,3,0,4,0,2"), s("1,3,1,3,0,2"), s("1,3,1,3,1,1")];
    let p = PlannerParams::default();
    check_error(&[], &p, "no demonstrations");
    check_error(&[ok.clone(), vec![]], &p, "demonstration 1 has no H1 state");
    check_error(
        &[vec![s("0,4,0,4,0,2"), s("1,3,1,3,0,2"), s("1,3,1,3,1,1")]],
        &p,
        "demonstration 0, position 0: no macro action leads from [0,4,0,4,0,2] to [1,3,1,3,0,2]",
    );
    check_error(
        &[ok[..3].to_vec()],
        &p,
        "ends in [1,3,1,3,0,2], which is not a goal state",
    );
    check_error(
        &[vec![s("1,3,1,3,1,1"), s("1,3,1,3,0,2"), s("1,3,1,3,1,1")]],
        &p,
        "starts at the goal state",
    );
    check_error(
        &[vec![
            s("1,3,1,3,0,2"),
            s("1,3,1,3,1,1"),
            s("1,3,1,3,0,2"),
            s("1,3,1,3,1,1"),
        ]],
        &p,
        "reaches the goal state [1,3,1,3,1,1] at position 1, before its end",
    );
    let short = PlannerParams {
        horizon: 2,
        ..p.clone()
    };
    check_error(
        std::slice::from_ref(&ok),
        &short,
        "takes 3 macro actions, more than the horizon 2",
    );
    for (params, name) in [
        (
            PlannerParams {
                horizon: 0,
                ..p.clone()
            },
            "horizon",
        ),
        (
            PlannerParams {
                max_iterations: 0,
                ..p.clone()
            },
            "max_iterations",
        ),
        (PlannerParams { l2: -0.1, ..p.clone() }, "l2"),
        (
            PlannerParams {
                gradient_tolerance: f64::NAN,
                ..p.clone()
            },
            "gradient_tolerance",
        ),
    ] {
        check_error(std::slice::from_ref(&ok), &params, name);
    }
    // repeated states carry no decision and are merged
    let mut stuttered = ok.clone();
    stuttered.insert(1, ok[0]);
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    assert_eq!(macro_actions(&model, &stuttered, 0).unwrap().0, ok);
    let e = leave_one_out(&model, &[ok], &p).unwrap_err();
    assert!(matches!(e, PlannerError::TooFewForLeaveOneOut { found: 1 }), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn every_run_follows_the_moves_and_ends_at_a_goal_or_at_a_repeated_state(
        goal_ids in proptest::collection::btree_set(0..75usize, 1..20),
        start_ids in proptest::collection::vec(0..75usize, 1..6),
        order in Just([0usize, 1, 2]).prop_shuffle(),
        with_step: bool,
    ) {
        let goal: Vec<H1State> = goal_ids.iter().map(|&i| H1State::all().nth(i).unwrap()).collect();
        let kind = if with_step { H1Features::StepAndStates } else { H1Features::States };
        let model = H1Model::with_features(&goal, kind).unwrap();
        let order = [order[0], order[1], order[2]];
        let demos: Vec<Vec<H1State>> = start_ids
            .iter()
            .map(|&i| H1State::all().nth(i).unwrap())
            .filter(|x| !model.is_goal(*x))
            .map(|x| preferred_plan(&model, x, order))
            .collect();
        prop_assume!(!demos.is_empty());
        let planner = Planner::learn(&model, &demos, &PlannerParams::default()).unwrap();
        for x in H1State::all() {
            let run = planner.run(x);
            prop_assert_eq!(run.states[0], x);
            prop_assert_eq!(run.states.len(), run.actions.len() + 1);
            for (i, m) in run.actions.iter().enumerate() {
                prop_assert!(model.available(run.states[i]).contains(m));
                prop_assert_eq!(run.states[i].apply(*m), Some(run.states[i + 1]));
            }
            let last = *run.states.last().unwrap();
            match run.outcome {
                Outcome::Reached => prop_assert!(model.is_goal(last)),
                Outcome::Cycles => prop_assert!(run.states[..run.states.len() - 1].contains(&last)),
            }
            // the policy is a distribution over the available macro actions
            if !model.is_goal(x) {
                let total: f64 = MacroAction::ALL.iter().map(|m| planner.probability(x, *m)).sum();
                prop_assert!((total - 1.0).abs() < 1e-9);
            }
        }
    }
}

/// Plans of the preferred demonstrator from a few starts of task 1.
fn task1_plans(model: &H1Model, starts: &[&str]) -> Vec<Vec<H1State>> {
    starts.iter().map(|t| preferred_plan(model, s(t), [0, 1, 2])).collect()
}

#[test]
fn each_fold_is_the_planner_learned_without_its_demonstration() {
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let demos = task1_plans(&model, &["0,4,0,4,0,2", "3,1,2,2,0,2", "2,2,0,4,1,1"]);
    let p = PlannerParams::default();
    let loo = leave_one_out(&model, &demos, &p).unwrap();
    let mut pooled = [0.0; 3];
    for (i, f) in loo.folds.iter().enumerate() {
        let train: Vec<_> = demos
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, d)| d.clone())
            .collect();
        let planner = Planner::learn(&model, &train, &p).unwrap();
        let (states, actions) = macro_actions(&model, &demos[i], i).unwrap();
        let n = actions.len() as f64;
        let pairs = || states.iter().zip(&actions);
        let agreed = pairs().filter(|(x, m)| planner.action(**x) == Some(**m)).count();
        let nll = -pairs().map(|(x, m)| planner.probability(*x, *m).ln()).sum::<f64>() / n;
        let counts: Vec<f64> = states[..actions.len()]
            .iter()
            .map(|x| model.available(*x).len() as f64)
            .collect();
        let run = planner.run(states[0]);
        assert_eq!(
            (f.decisions, f.agreed, f.run_length),
            (actions.len(), agreed, run.actions.len())
        );
        assert_eq!(
            (f.reproduced, f.reaches_goal),
            (run.states == states, run.outcome == Outcome::Reached)
        );
        assert_eq!((f.iterations, f.converged), (planner.iterations, planner.converged));
        assert!(
            (f.nll_per_decision - nll).abs() < 1e-12,
            "fold {i}: {} against {nll}",
            f.nll_per_decision
        );
        let uniform_nll = counts.iter().map(|k| k.ln()).sum::<f64>() / n;
        let uniform_agreement = counts.iter().map(|k| 1.0 / k).sum::<f64>() / n;
        assert!((f.uniform_nll_per_decision - uniform_nll).abs() < 1e-12);
        assert!((f.uniform_agreement - uniform_agreement).abs() < 1e-12);
        for (acc, x) in pooled.iter_mut().zip([nll, uniform_nll, uniform_agreement]) {
            *acc += x * n;
        }
    }
    let decisions = loo.folds.iter().map(|f| f.decisions).sum::<usize>() as f64;
    let got = [
        loo.nll_per_decision,
        loo.uniform_nll_per_decision,
        loo.uniform_agreement,
    ];
    for (g, acc) in got.iter().zip(pooled) {
        assert!((g - acc / decisions).abs() < 1e-12, "{got:?}");
    }
    let share = |f: fn(&hirl_planner::Fold) -> bool| loo.folds.iter().filter(|x| f(x)).count() as f64 / 3.0;
    assert_eq!(
        (loo.reproduced, loo.reaches_goal),
        (share(|f| f.reproduced), share(|f| f.reaches_goal))
    );
    // the folds' plans have 3, 4 and 2 macro actions: the pooling weighs them
    assert_eq!(loo.folds.iter().map(|f| f.decisions).collect::<Vec<_>>(), [3, 4, 2]);
    // two demonstrations are enough
    assert_eq!(leave_one_out(&model, &demos[..2], &p).unwrap().folds.len(), 2);
}

#[test]
fn settings_are_checked_at_their_limits() {
    let p = PlannerParams::default();
    let refused = |q: PlannerParams, name: &str| {
        let e = q.check().unwrap_err();
        assert!(
            matches!(e, PlannerError::InvalidParameter { name: n, .. } if n == name),
            "{e}"
        );
    };
    refused(
        PlannerParams {
            horizon: 0,
            ..p.clone()
        },
        "horizon",
    );
    refused(
        PlannerParams {
            max_iterations: 0,
            ..p.clone()
        },
        "max_iterations",
    );
    for v in [-1e-9, f64::INFINITY, f64::NAN] {
        refused(PlannerParams { l2: v, ..p.clone() }, "l2");
        refused(
            PlannerParams {
                ll_tolerance: v,
                ..p.clone()
            },
            "ll_tolerance",
        );
        refused(
            PlannerParams {
                gradient_tolerance: v,
                ..p.clone()
            },
            "gradient_tolerance",
        );
    }
    PlannerParams { l2: 0.0, ..p.clone() }.check().unwrap();
    if usize::BITS > 32 {
        let top = u32::MAX as usize;
        PlannerParams {
            horizon: top,
            ..p.clone()
        }
        .check()
        .unwrap();
        refused(
            PlannerParams {
                horizon: top + 1,
                ..p.clone()
            },
            "horizon",
        );
    }
}

#[test]
fn the_horizon_may_equal_a_plan_and_the_update_limit_is_kept() {
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let demos = task1_plans(&model, &["0,4,0,4,0,2", "2,2,0,4,1,1"]);
    assert_eq!(demos[0].len() - 1, 3);
    let p = PlannerParams {
        horizon: 3,
        ..PlannerParams::default()
    };
    let planner = Planner::learn(&model, &demos, &p).unwrap();
    assert!(planner.converged && planner.iterations > 1, "{:?}", planner.fit());
    let once = PlannerParams { max_iterations: 1, ..p };
    let planner = Planner::learn(&model, &demos, &once).unwrap();
    assert_eq!((planner.iterations, planner.converged), (1, false));
}

#[test]
fn the_fit_is_scored_per_decision_under_the_policy_of_each_steps_to_go() {
    use hirl_maxent::{MaxEntParams, SoftPolicy};
    // on deterministic moves the log-likelihood of a plan is Σ_t log π_{T−t}(a_t|s_t),
    // with T the horizon and π_k the soft policy with k steps to go: the plan ends in a
    // goal state, which absorbs the rest of the horizon
    let model = H1Model::for_task(Task::TableForOne).unwrap();
    let demos = task1_plans(&model, &["0,4,0,4,0,2", "3,1,2,2,0,2", "2,2,0,4,1,1"]);
    let p = PlannerParams::default();
    let planner = Planner::learn(&model, &demos, &p).unwrap();
    let mp = MaxEntParams::new(p.horizon).l2(p.l2);
    let soft = SoftPolicy::new(model.mdp(), model.features(), planner.weights(), &mp, None).unwrap();
    let (mut ll, mut decisions) = (0.0, 0);
    for (i, d) in demos.iter().enumerate() {
        let (states, actions) = macro_actions(&model, d, i).unwrap();
        let h = actions.len();
        for (t, (x, m)) in states.iter().zip(&actions).enumerate() {
            ll += soft.steps_to_go(p.horizon - t).prob(x.to_id(), m.action_id()).ln();
        }
        decisions += h;
    }
    let per = ll / decisions as f64;
    assert!(
        (planner.log_likelihood_per_decision - per).abs() < 1e-9,
        "{} against {per}",
        planner.log_likelihood_per_decision
    );
    assert_eq!(
        planner.fit().log_likelihood_per_decision,
        planner.log_likelihood_per_decision
    );
}

#[test]
fn rewards_are_the_weights_of_each_states_features() {
    let goal = [H1State::TASK1_GOAL];
    let demos = task1_plans(&H1Model::new(&goal).unwrap(), &["0,4,0,4,0,2", "3,1,2,2,0,2"]);
    for kind in [H1Features::StepAndStates, H1Features::States] {
        let model = H1Model::with_features(&goal, kind).unwrap();
        assert_eq!(model.feature_kind(), kind);
        let planner = Planner::learn(&model, &demos, &PlannerParams::default()).unwrap();
        let w = planner.weights();
        let step = usize::from(kind == H1Features::StepAndStates);
        assert_eq!(w.len(), step + 74);
        assert!(w.iter().any(|x| *x != 0.0));
        for (j, x) in model.feature_states().into_iter().enumerate() {
            // the step feature is −1 in every non-goal state
            let expected = w[step + j] - if step == 1 { w[0] } else { 0.0 };
            assert!((planner.reward(x) - expected).abs() < 1e-12, "{kind:?} {x}");
        }
        assert_eq!(planner.reward(H1State::TASK1_GOAL), 0.0);
    }
}

#[test]
fn equal_probabilities_go_to_the_first_macro_action_in_table_order() {
    // every macro action from the empty table ends in a goal state, so the soft policy
    // gives them the same probability there
    let empty = s("0,4,0,4,0,2");
    let next: Vec<H1State> = MacroAction::ALL.iter().filter_map(|m| empty.apply(*m)).collect();
    assert_eq!(next.len(), 3);
    let model = H1Model::new(&next).unwrap();
    let planner = Planner::learn(&model, &[vec![empty, next[2]]], &PlannerParams::default()).unwrap();
    let moves = model.available(empty);
    let probs: Vec<f64> = moves.iter().map(|m| planner.probability(empty, *m)).collect();
    assert!(probs.iter().all(|q| *q == probs[0]), "{probs:?}");
    assert_eq!(planner.action(empty), Some(moves[0]));
    assert_eq!(
        moves[0],
        *MacroAction::ALL.iter().find(|m| empty.apply(**m).is_some()).unwrap()
    );
}
