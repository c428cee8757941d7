//! The learner of section V on hand-made grid worlds: it reaches a near-optimal policy in
//! fewer primitive steps than flat Q-learning, refines only after the task's reward has
//! been seen, is reproducible from its seed, and reports its value loss and theorem 3.

mod common;

use common::grid::{Grid, THREE_ROOMS_LONG, grid};
use hirl_mdp::{
    Choice, Mdp, OptionId, QLearner, QLearning, Smdp, SmdpQLearner, StateId, StateSet, Termination, ValueIteration,
    rng_stream,
};
use hirl_partition::{
    Disagreement, Dynamics, Exploration, OptionSet, PartitionError, PartitionLearner, PartitionLearning,
    PartitionParams, Phase1, SubgoalOptions, build_partition, choice_indices, evaluate_choices, expected_value,
    first_within, reward_refinement,
};

const GAMMA: f64 = 0.95;

struct Setup {
    g: Grid,
    options: OptionSet,
    partition: hirl_mdp::Partition,
    v_star: Vec<f64>,
}

fn setup() -> Setup {
    let g = grid(THREE_ROOMS_LONG, 0.1, 10.0);
    let n = g.mdp.n_states();
    let doors = StateSet::from_states(n, g.doors.iter().copied()).unwrap();
    let options = OptionSet::to_subgoals(&g.mdp, &doors, &SubgoalOptions::new(GAMMA)).unwrap();
    let d = options.dynamics(&g.mdp, false).unwrap();
    let params = PartitionParams {
        delta: 0.4,
        epsilon: Some(3.0),
    };
    let partition = build_partition(&d, &[0, 1], &params).unwrap().blocks.into_partition();
    let v_star = ValueIteration::new(GAMMA).epsilon(1e-12).solve(&g.mdp).unwrap().values;
    Setup {
        g,
        options,
        partition,
        v_star,
    }
}

fn params() -> PartitionLearning {
    PartitionLearning {
        gamma: GAMMA,
        epsilon_p: 0.1,
        delta: 0.4,
        epsilon: 3.0,
        ..PartitionLearning::default()
    }
}

/// Runs until the greedy policy's value at the start is within 5% of optimal; returns
/// the primitive steps taken then, or `None` within `episodes`.
fn partition_steps(s: &Setup, seed: u64, episodes: usize) -> Option<u64> {
    partition_run(s, seed, episodes, params()).0
}

/// As [`partition_steps`], with the blocks at the end.
fn partition_run(s: &Setup, seed: u64, episodes: usize, p: PartitionLearning) -> (Option<u64>, usize) {
    let in_use = [OptionId(0), OptionId(1)];
    let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, p).unwrap();
    let mut rng = rng_stream(seed, 0);
    let target = s.v_star[s.g.start.index()];
    let mut curve = Vec::new();
    for _ in 0..episodes {
        l.episode(&mut rng).unwrap();
        let v = evaluate_choices(l.dynamics(), &l.greedy_indices(), 1e-9, 100_000, None)
            .unwrap()
            .values;
        curve.push((l.total_steps(), v[s.g.start.index()]));
        if let Some(k) = first_within(&curve, target, 0.05) {
            return (Some(k), l.n_blocks());
        }
    }
    (None, l.n_blocks())
}

fn flat_steps(s: &Setup, seed: u64, episodes: usize) -> Option<u64> {
    let d = Dynamics::with_primitives(&s.g.mdp, GAMMA).unwrap();
    let mut q = QLearner::new(
        &s.g.mdp,
        QLearning {
            gamma: GAMMA,
            ..QLearning::default()
        },
    )
    .unwrap();
    let mut rng = rng_stream(seed, 0);
    let target = s.v_star[s.g.start.index()];
    let mut curve = Vec::new();
    for _ in 0..episodes {
        q.episode(&mut rng);
        let policy: Vec<Option<usize>> = q.q().greedy().actions().iter().map(|a| a.map(|a| a.index())).collect();
        let v = evaluate_choices(&d, &policy, 1e-9, 100_000, None).unwrap().values;
        curve.push((q.total_steps(), v[s.g.start.index()]));
        if let Some(k) = first_within(&curve, target, 0.05) {
            return Some(k);
        }
    }
    None
}

/// SMDP Q-learning over the primitive actions and the options (no partition).
fn options_steps(s: &Setup, seed: u64, episodes: usize) -> Option<u64> {
    let d = s.options.dynamics(&s.g.mdp, true).unwrap();
    let smdp = Smdp::new(&s.g.mdp, s.options.options().to_vec(), true).unwrap();
    let mut q = SmdpQLearner::new(
        &smdp,
        QLearning {
            gamma: GAMMA,
            ..QLearning::default()
        },
    )
    .unwrap();
    let mut rng = rng_stream(seed, 0);
    let target = s.v_star[s.g.start.index()];
    let mut curve = Vec::new();
    for _ in 0..episodes {
        q.episode(&mut rng).unwrap();
        let greedy: Vec<Option<Choice>> = StateId::all(s.g.mdp.n_states()).map(|x| q.greedy(x)).collect();
        let policy = choice_indices(&d, &greedy).unwrap();
        let v = evaluate_choices(&d, &policy, 1e-9, 100_000, None).unwrap().values;
        curve.push((q.total_steps(), v[s.g.start.index()]));
        if let Some(k) = first_within(&curve, target, 0.05) {
            return Some(k);
        }
    }
    None
}

#[test]
fn partition_learner_needs_fewer_steps_than_flat_q_learning() {
    let s = setup();
    let seeds = 0..3u64;
    let ours: Vec<u64> = seeds
        .clone()
        .map(|k| partition_steps(&s, k, 3000).expect("near-optimal"))
        .collect();
    let flat: Vec<u64> = seeds.map(|k| flat_steps(&s, k, 3000).expect("near-optimal")).collect();
    let mean = |v: &[u64]| v.iter().sum::<u64>() as f64 / v.len() as f64;
    let with_options: Vec<Option<u64>> = (0..3).map(|k| options_steps(&s, k, 3000)).collect();
    eprintln!("steps to within 5% of optimal, seeds 0-2: partition {ours:?}, flat {flat:?}, options {with_options:?}");
    // measured (seeds 0–2): 19 124, 24 105, 25 655 steps against 65 007, 70 310, 69 381
    // (about 3 times fewer); a regression to parity fails
    assert!(mean(&ours) < 0.7 * mean(&flat), "partition {ours:?} vs flat {flat:?}");
}

#[test]
fn same_state_test_refines_less_than_block_value_test() {
    let s = setup();
    let run = |d: Disagreement| -> Vec<(Option<u64>, usize)> {
        (0..3)
            .map(|seed| {
                partition_run(
                    &s,
                    seed,
                    3000,
                    PartitionLearning {
                        disagreement: d,
                        ..params()
                    },
                )
            })
            .collect()
    };
    let same = run(Disagreement::SameState);
    let block = run(Disagreement::BlockValue);
    eprintln!("(steps, final blocks), seeds 0-2: same state {same:?}, block value {block:?}");
    assert!(same.iter().chain(&block).all(|r| r.0.is_some()));
    let blocks = |v: &[(Option<u64>, usize)]| v.iter().map(|r| r.1).sum::<usize>();
    assert!(blocks(&same) < blocks(&block));
}

#[test]
fn refinement_waits_for_the_warm_up_steps_and_happens_in_the_goal_room() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let p = params();
    let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, p.clone()).unwrap();
    let mut rng = rng_stream(11, 0);
    let start_blocks = l.n_blocks();
    for _ in 0..300 {
        l.episode(&mut rng).unwrap();
    }
    let events = l.refinements();
    assert!(!events.is_empty());
    assert!(
        events.iter().all(|e| e.total_steps >= p.warmup_steps),
        "refined before the warm-up ended"
    );
    assert!(l.n_blocks() > start_blocks);
    // the goal room (columns 18–24) needed primitive actions
    let in_goal_room = |st: StateId| s.g.cells[st.index()].1 >= 18;
    assert!(events.iter().any(|e| in_goal_room(e.state)));
    // every event added a primitive action the block's stability set now holds
    for e in events {
        assert!(
            l.stability_set(e.state)
                .contains(&hirl_mdp::Choice::Primitive(e.action))
        );
    }
    // the blocks stay a partition that refines the initial one
    assert!(l.partition().refines(&s.partition));
}

/// The warm-up once waited for an ended episode: where every episode was cut off before
/// the goal, the learner never refined.
#[test]
fn refinement_starts_even_when_no_episode_ever_ends() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let p = PartitionLearning {
        max_steps: 5,
        warmup_steps: 500,
        ..params()
    };
    let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, p.clone()).unwrap();
    let mut rng = rng_stream(5, 0);
    let start_blocks = l.n_blocks();
    for _ in 0..2000 {
        l.episode(&mut rng).unwrap();
    }
    assert!(
        l.history().iter().all(|e| e.termination == Termination::Truncated),
        "an episode reached the goal"
    );
    let events = l.refinements();
    assert!(!events.is_empty(), "no refinement without an ended episode");
    assert!(events.iter().all(|e| e.total_steps >= p.warmup_steps));
    assert!(l.n_blocks() > start_blocks);
}

#[test]
fn same_seed_same_learning_curve_other_seed_differs() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let run = |seed: u64| {
        let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, params()).unwrap();
        let mut rng = rng_stream(seed, 0);
        for _ in 0..40 {
            l.episode(&mut rng).unwrap();
        }
        (l.history().to_vec(), l.refinements().to_vec(), l.partition())
    };
    let a = run(5);
    assert_eq!(a, run(5));
    assert_ne!(a.0, run(6).0);
}

#[test]
fn final_report_has_small_loss_and_theorem_3_holds() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, params()).unwrap();
    let mut rng = rng_stream(3, 0);
    for _ in 0..600 {
        l.episode(&mut rng).unwrap();
    }
    let report = l.value_report(&s.v_star, 1e-10).unwrap();
    eprintln!("seed 3 after 600 episodes: {report:?}, {} blocks", l.n_blocks());
    assert!(report.policy_evaluation_converged);
    assert!(report.policy_loss <= 0.05 * report.optimal_value.abs(), "{report:?}");
    let t2 = &report.theorem2;
    assert!(t2.converged);
    assert!((t2.bound - 2.0 * t2.epsilon_p / (1.0 - GAMMA)).abs() < 1e-9);
    // the bound holds for the abstract optimum of the final blocks and choices
    assert!(t2.within_bound, "{t2:?}");
    let goal = StateSet::from_states(s.g.mdp.n_states(), [s.g.goal]).unwrap();
    let t3 = l.theorem3(&goal, 0.0).unwrap();
    assert!(t3.converged && t3.holds, "{t3:?}");
    assert_eq!(t3.states_with_path, s.g.mdp.n_states() - 1);
    // the greedy policy reaches the goal from the start
    let greedy = l.greedy_reach(&goal, 0.0).unwrap();
    assert!(greedy.satisfied > 0);
}

#[test]
fn refinement_can_be_switched_off_and_parameters_are_checked() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let fixed = PartitionLearning {
        refine: false,
        ..params()
    };
    let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, fixed).unwrap();
    let blocks = l.n_blocks();
    let mut rng = rng_stream(1, 0);
    for _ in 0..50 {
        l.episode(&mut rng).unwrap();
    }
    assert_eq!(l.n_blocks(), blocks);
    assert!(l.refinements().is_empty());
    let bad = |p: PartitionLearning| {
        PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, p)
            .err()
            .unwrap()
    };
    assert!(matches!(
        bad(PartitionLearning { gamma: 0.9, ..params() }),
        PartitionError::InvalidParameter { name: "gamma", .. }
    ));
    assert!(matches!(
        bad(PartitionLearning {
            exploration: 1.5,
            ..params()
        }),
        PartitionError::InvalidParameter {
            name: "exploration",
            ..
        }
    ));
    assert!(matches!(
        bad(PartitionLearning {
            min_visits: 0,
            ..params()
        }),
        PartitionError::InvalidParameter { name: "min_visits", .. }
    ));
    assert!(matches!(
        PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &[OptionId(7)], params()),
        Err(PartitionError::UnknownChoice { choice: 7, .. })
    ));
}

/// The wiring `docs/partition.md` shows for the transfer experiment, on two tasks of one
/// grid: options and phase 1 from the first task, carried to a task whose goal lies
/// elsewhere (and is terminal there).
#[test]
fn documented_transfer_wiring_runs() {
    let first = grid(THREE_ROOMS_LONG, 0.1, 10.0);
    let moved = THREE_ROOMS_LONG
        .replace('G', ".")
        .replacen("#........#......", "#........#..G...", 1);
    let second = grid(&moved, 0.1, 10.0);
    assert_eq!(first.mdp.n_states(), second.mdp.n_states());
    let (task1, task) = (&first.mdp, &second.mdp);
    let (delta, epsilon) = (0.4, 3.0);
    let subgoals = StateSet::from_states(task1.n_states(), first.doors.iter().copied()).unwrap();
    let options = OptionSet::to_subgoals(task1, &subgoals, &SubgoalOptions::new(GAMMA)).unwrap();
    let d1 = options.dynamics(task1, false).unwrap();
    let ids: Vec<usize> = (0..options.len()).collect();
    let mut phase1 = Phase1::for_choices(&d1, &ids, delta).unwrap();
    let p1 = phase1.combine(&d1, &ids).unwrap();
    let opts = options.for_model(task).unwrap();
    // the new goal is terminal: it left the options' initiation sets
    assert!(opts.options().iter().all(|o| !o.can_start(second.goal)));
    let d = opts.dynamics(task, false).unwrap();
    // the goal moved, so the options' transitions changed: phase 1 is recomputed
    assert!(!d1.same_transitions(&d, &ids).unwrap());
    let p1 = if d1.same_transitions(&d, &ids).unwrap() {
        p1
    } else {
        Phase1::new(delta).unwrap().combine(&d, &ids).unwrap()
    };
    let p = reward_refinement(&d, &ids, &p1, epsilon, delta).unwrap();
    let in_use: Vec<OptionId> = (0..opts.len()).map(OptionId::new).collect();
    let params = PartitionLearning {
        gamma: GAMMA,
        epsilon_p: 0.1,
        delta,
        epsilon,
        ..Default::default()
    };
    let mut learner = PartitionLearner::new(task, &opts, p.partition(), &in_use, params).unwrap();
    let mut rng = rng_stream(2, 0);
    let v_star = ValueIteration::new(GAMMA).epsilon(1e-10).solve(task).unwrap().values;
    let start = task.initial_distribution();
    let mut curve = Vec::new();
    for _ in 0..1500 {
        learner.episode(&mut rng).unwrap();
        let v = evaluate_choices(learner.dynamics(), &learner.greedy_indices(), 1e-9, 100_000, None).unwrap();
        curve.push((learner.total_steps(), expected_value(&v.values, &start)));
    }
    let steps = first_within(&curve, expected_value(&v_star, &start), 0.05);
    assert!(steps.is_some());
    let report = learner.value_report(&v_star, 1e-10).unwrap();
    assert!(report.theorem2.within_bound && report.theorem2.converged);
    assert!(learner.n_blocks() < task.n_states());
}

/// Exploratory options are long jumps to their subgoals; `Exploration::Primitives`
/// explores with primitive actions only, so with ε = 1 every decision is one step.
#[test]
fn primitive_exploration_takes_one_step_per_decision() {
    let s = setup();
    let in_use = [OptionId(0), OptionId(1)];
    let run = |explore: Exploration| {
        let p = PartitionLearning {
            exploration: 1.0,
            explore,
            max_steps: 200,
            ..params()
        };
        let mut l = PartitionLearner::new(&s.g.mdp, &s.options, &s.partition, &in_use, p).unwrap();
        let mut rng = rng_stream(3, 0);
        (0..20)
            .map(|_| {
                let e = l.episode(&mut rng).unwrap();
                (e.decisions, e.steps)
            })
            .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    };
    let (decisions, steps) = run(Exploration::Primitives);
    assert!(steps > 0);
    assert_eq!(decisions, steps);
    let (decisions, steps) = run(Exploration::Uniform);
    assert!(decisions < steps, "uniform exploration never ran an option");
}
