//! Q-learning and SMDP Q-learning: they learn the optimal policy of small problems, and the
//! same seed gives the same numbers while another seed gives others.

use hirl_mdp::{
    ActionId, Choice, DeterministicPolicy, FiniteMdp, LearningRate, MarkovOption, OptionId, QLearner, QLearning, Smdp,
    SmdpExploration, SmdpQLearner, StateId, StateSet, Termination, ValueIteration, rng_stream,
};

/// A corridor of `n` cells; action 0 moves right with probability 0.8 (else stays), action
/// 1 moves left; every step costs 1; the last cell is the terminal goal.
fn corridor(n: usize) -> FiniteMdp {
    let mut b = FiniteMdp::builder(n, 2);
    for s in 0..n - 1 {
        b.transition(s, 0, s + 1, 0.8, -1.0).transition(s, 0, s, 0.2, -1.0);
        b.transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
    }
    b.terminal(n - 1).initial_state(0);
    b.build().unwrap()
}

fn params() -> QLearning {
    QLearning {
        gamma: 0.95,
        learning_rate: LearningRate::Constant(0.2),
        exploration: 0.2,
        max_steps: 500,
        initial_q: 0.0,
    }
}

fn q_bits(agent: &QLearner<'_, FiniteMdp>, n: usize) -> Vec<u64> {
    StateId::all(n)
        .flat_map(|s| agent.q().row(s).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        .collect()
}

#[test]
fn q_learning_finds_the_optimal_policy_of_a_corridor() {
    let mdp = corridor(8);
    let mut agent = QLearner::new(&mdp, params()).unwrap();
    let mut rng = rng_stream(1, 0);
    let episodes: Vec<_> = (0..400).map(|_| agent.episode(&mut rng)).collect();
    assert!(episodes.iter().all(|e| e.termination == Termination::Terminated));
    let optimal = ValueIteration::new(0.95).epsilon(1e-12).solve(&mdp).unwrap();
    for s in StateId::all(7) {
        assert_eq!(agent.q().argmax(s), optimal.policy.action(s), "state {s:?}");
    }
    // later episodes are shorter than early ones
    let early: usize = episodes[..20].iter().map(|e| e.steps).sum();
    let late: usize = episodes[380..].iter().map(|e| e.steps).sum();
    assert!(late < early, "early {early} vs late {late} steps");
    assert_eq!(
        agent.total_steps() as usize,
        episodes.iter().map(|e| e.steps).sum::<usize>()
    );
}

#[test]
fn q_learning_same_seed_same_bits_other_seed_differs() {
    let mdp = corridor(6);
    let run = |seed| {
        let mut agent = QLearner::new(&mdp, params()).unwrap();
        let mut rng = rng_stream(seed, 3);
        for _ in 0..50 {
            agent.episode(&mut rng);
        }
        q_bits(&agent, 6)
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}

#[test]
fn q_learning_rejects_bad_parameters() {
    let mdp = corridor(3);
    for bad in [
        QLearning { gamma: 1.5, ..params() },
        QLearning {
            exploration: -0.1,
            ..params()
        },
        QLearning {
            learning_rate: LearningRate::Constant(0.0),
            ..params()
        },
        QLearning {
            learning_rate: LearningRate::Visits { exponent: 0.4 },
            ..params()
        },
        QLearning {
            max_steps: 0,
            ..params()
        },
        QLearning {
            initial_q: f64::NAN,
            ..params()
        },
    ] {
        assert!(QLearner::new(&mdp, bad).is_err());
    }
}

/// The option "move right until the goal": from any cell it reaches the goal.
fn run_right(mdp: &FiniteMdp, n: usize) -> MarkovOption {
    run_right_from(mdp, n, 0..n - 1)
}

/// "Move right until the goal", started only in `starts`.
fn run_right_from(mdp: &FiniteMdp, n: usize, starts: impl IntoIterator<Item = usize>) -> MarkovOption {
    let actions = (0..n).map(|s| (s + 1 < n).then_some(ActionId(0))).collect();
    let init = StateSet::from_states(n, starts.into_iter().map(StateId::new)).unwrap();
    let beta = (0..n).map(|s| if s + 1 == n { 1.0 } else { 0.0 }).collect();
    MarkovOption::new(mdp, init, DeterministicPolicy::new(actions), beta).unwrap()
}

#[test]
fn smdp_q_learning_learns_to_use_a_good_option() {
    let n = 10;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    let mut agent = SmdpQLearner::new(&smdp, params()).unwrap();
    let mut rng = rng_stream(4, 0);
    let mut steps = 0;
    for _ in 0..300 {
        let ep = agent.episode(&mut rng).unwrap();
        assert_eq!(ep.termination, Termination::Terminated);
        steps += ep.steps;
    }
    assert_eq!(agent.total_steps() as usize, steps);
    // the option runs the optimal policy, so its value from the start equals the optimal value
    let optimal = ValueIteration::new(0.95).epsilon(1e-12).solve(&mdp).unwrap();
    let q_opt = agent.get(StateId(0), Choice::Option(OptionId(0))).unwrap();
    assert!(
        (q_opt - optimal.values[0]).abs() < 0.5,
        "Q(s0, option) = {q_opt}, V*(s0) = {}",
        optimal.values[0]
    );
    assert!(agent.get(StateId(0), Choice::Primitive(ActionId(1))).unwrap() < q_opt);
    assert_eq!(agent.get(StateId::new(n - 1), Choice::Option(OptionId(0))), None);
}

#[test]
fn smdp_q_learning_same_seed_same_bits_other_seed_differs() {
    let n = 6;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    let run = |seed| {
        let mut agent = SmdpQLearner::new(&smdp, params()).unwrap();
        let mut rng = rng_stream(seed, 0);
        for _ in 0..30 {
            agent.episode(&mut rng).unwrap();
        }
        StateId::all(n)
            .flat_map(|s| agent.row(s).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}

#[test]
fn smdp_q_learning_can_explore_with_primitives_only() {
    let n = 8;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    // with ε = 1 every decision explores: among primitives only, the option is never run
    // and its values stay where they started
    let always = QLearning {
        exploration: 1.0,
        max_steps: 50,
        ..params()
    };
    let mut agent = SmdpQLearner::new(&smdp, always.clone())
        .unwrap()
        .exploring(SmdpExploration::Primitives);
    let mut rng = rng_stream(5, 0);
    for _ in 0..20 {
        agent.episode(&mut rng).unwrap();
    }
    for s in 0..n - 1 {
        assert_eq!(
            agent.get(StateId::new(s), Choice::Option(OptionId(0))),
            Some(0.0),
            "state {s}"
        );
    }
    assert!((0..n - 1).any(|s| agent.get(StateId::new(s), Choice::Primitive(ActionId(1))).unwrap() < 0.0));
    // exploring among every choice, the option is tried and its value moves
    let mut all = SmdpQLearner::new(&smdp, always).unwrap();
    let mut rng = rng_stream(5, 0);
    for _ in 0..20 {
        all.episode(&mut rng).unwrap();
    }
    assert!((0..n - 1).any(|s| all.get(StateId::new(s), Choice::Option(OptionId(0))).unwrap() != 0.0));
}

#[test]
fn smdp_without_primitives_needs_a_choice_everywhere() {
    let n = 5;
    let mdp = corridor(n);
    let only_from_zero = run_right_from(&mdp, n, [0]);
    let err = Smdp::new(&mdp, vec![only_from_zero], false).unwrap_err();
    assert_eq!(err, hirl_mdp::MdpError::StateWithoutAction { state: StateId(1) });
}

#[test]
fn choices_and_states_the_smdp_does_not_have_are_refused_not_aliased() {
    let n = 4;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    // every entry starts at a value that names its state and slot
    let mut agent =
        SmdpQLearner::with_initial_values(&smdp, params(), |s, c| (10 * s.index() + smdp.index_of(c)) as f64).unwrap();
    let (s0, s1) = (StateId(0), StateId(1));
    assert_eq!(agent.get(s0, Choice::Option(OptionId(0))), Some(2.0));
    // option 1 and action 2 do not exist: their slots would run into state 1's row
    assert_eq!(agent.get(s0, Choice::Option(OptionId(1))), None);
    assert_eq!(agent.get(s0, Choice::Primitive(ActionId(2))), None);
    assert_eq!(agent.get(StateId(99), Choice::Primitive(ActionId(0))), None);
    assert_eq!(agent.get(StateId(4), Choice::Primitive(ActionId(0))), None);
    agent.set(s0, Choice::Option(OptionId(1)), 99.0);
    agent.set(StateId(99), Choice::Primitive(ActionId(0)), 99.0);
    assert_eq!(agent.row(s1), &[10.0, 11.0, 12.0]);
    assert_eq!(smdp.try_index_of(Choice::Option(OptionId(1))), None);
    assert_eq!(smdp.try_index_of(Choice::Option(OptionId(0))), Some(2));
    assert!(!smdp.is_available(StateId(99), Choice::Primitive(ActionId(0))));
    let mut rng = rng_stream(1, 0);
    assert_eq!(
        agent.episode_from(StateId(99), &mut rng).unwrap_err().to_string(),
        "state 99 is out of range: the MDP has 4 states"
    );
    // an option that cannot start names the option, not an action
    let from_two = run_right_from(&mdp, n, [2]);
    let smdp = Smdp::new(&mdp, vec![from_two], true).unwrap();
    let run = |s, c, max| smdp.execute(s, c, 0.9, max, &mut rng_stream(2, 0)).map(|o| o.steps);
    assert_eq!(
        run(s0, Choice::Option(OptionId(0)), 10).unwrap_err().to_string(),
        "option 0 cannot start in state 0"
    );
    assert_eq!(
        run(s0, Choice::Option(OptionId(3)), 10).unwrap_err().to_string(),
        "option 3 cannot start in state 0"
    );
    assert_eq!(
        run(StateId(9), Choice::Primitive(ActionId(0)), 10)
            .unwrap_err()
            .to_string(),
        "state 9 is out of range: the MDP has 4 states"
    );
    assert_eq!(
        run(StateId(2), Choice::Option(OptionId(0)), 0).unwrap_err().to_string(),
        "parameter max_steps = 0 is invalid: must be at least 1"
    );
    // one step at most: the option stops after it whether or not it reached its goal
    assert_eq!(run(StateId(2), Choice::Option(OptionId(0)), 1).unwrap(), 1);
}

#[test]
fn q_learning_episodes_add_their_rewards_update_by_alpha_and_stop_at_the_cap() {
    // 0 → 1 → 2 (terminal) with rewards 1 and 2; one action, so no choice is random
    let mut b = FiniteMdp::builder(3, 1);
    b.transition(0, 0, 1, 1.0, 1.0)
        .transition(1, 0, 2, 1.0, 2.0)
        .terminal(2);
    let mdp = b.build().unwrap();
    let p = QLearning {
        gamma: 0.9,
        learning_rate: LearningRate::Constant(0.5),
        exploration: 0.0,
        max_steps: 10,
        initial_q: 0.0,
    };
    let mut agent = QLearner::new(&mdp, p.clone()).unwrap();
    let mut rng = rng_stream(3, 0);
    let e = agent.episode_from(StateId(0), &mut rng);
    assert_eq!((e.steps, e.termination), (2, Termination::Terminated));
    assert_eq!((e.total_reward, e.discounted_return), (3.0, 1.0 + 0.9 * 2.0));
    // Q(0) moved halfway to 1 + γ Q(1) with Q(1) still 0; Q(1) halfway to 2 (the episode ends)
    assert_eq!(agent.q().row(StateId(0)), &[0.5]);
    assert_eq!(agent.q().row(StateId(1)), &[1.0]);
    agent.episode_from(StateId(0), &mut rng);
    assert_eq!(agent.q().row(StateId(0)), &[0.5 + 0.5 * (1.0 + 0.9 * 1.0 - 0.5)]);
    assert_eq!(agent.total_steps(), 4);
    // a state that never ends is cut off after max_steps
    let mut b = FiniteMdp::builder(1, 1);
    b.transition(0, 0, 0, 1.0, -1.0);
    let mdp = b.build().unwrap();
    let mut agent = QLearner::new(&mdp, QLearning { max_steps: 5, ..p }).unwrap();
    let e = agent.episode_from(StateId(0), &mut rng);
    assert_eq!(
        (e.steps, e.termination, e.total_reward),
        (5, Termination::Truncated, -5.0)
    );
    let expected = -(1.0 - 0.9f64.powi(5)) / (1.0 - 0.9);
    assert!((e.discounted_return - expected).abs() < 1e-12, "{e:?}");
}

#[test]
fn step_sizes_decay_with_visits_and_are_checked() {
    let rate = LearningRate::Visits { exponent: 1.0 };
    assert_eq!((rate.alpha(0), rate.alpha(1), rate.alpha(4)), (1.0, 1.0, 0.25));
    let slow = LearningRate::Visits { exponent: 0.75 };
    assert_eq!(slow.alpha(16), 0.125);
    assert_eq!(LearningRate::Constant(0.3).alpha(7), 0.3);
    LearningRate::Constant(1.0).check().unwrap();
    rate.check().unwrap();
    for bad in [0.5, 1.0 + 1e-12] {
        assert!(LearningRate::Visits { exponent: bad }.check().is_err(), "{bad}");
    }
    // with α = 1/n the value of a one-step bandit is the mean of the rewards seen
    let mut b = FiniteMdp::builder(3, 1);
    b.transition(0, 0, 1, 0.5, 0.0)
        .transition(0, 0, 2, 0.5, 1.0)
        .terminal(1)
        .terminal(2);
    let mdp = b.build().unwrap();
    let p = QLearning {
        learning_rate: rate,
        exploration: 0.0,
        ..params()
    };
    let mut agent = QLearner::new(&mdp, p).unwrap();
    let mut rng = rng_stream(5, 0);
    let rewards: Vec<f64> = (0..200)
        .map(|_| agent.episode_from(StateId(0), &mut rng).total_reward)
        .collect();
    let mean = rewards.iter().sum::<f64>() / 200.0;
    assert!(rewards.contains(&0.0) && rewards.contains(&1.0));
    assert!(
        (agent.q().row(StateId(0))[0] - mean).abs() < 1e-12,
        "{:?} against {mean}",
        agent.q().row(StateId(0))
    );
}

#[test]
fn without_primitives_to_explore_every_decision_is_greedy() {
    let n = 5;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n), run_right(&mdp, n)], false).unwrap();
    let always = QLearning {
        exploration: 1.0,
        ..params()
    };
    let (first, second) = (Choice::Option(OptionId(0)), Choice::Option(OptionId(1)));
    for seed in 0..20 {
        // option 0 starts above option 1, and every run ends the episode
        let mut agent =
            SmdpQLearner::with_initial_values(&smdp, always.clone(), |_, c| if c == first { 5.0 } else { 0.0 })
                .unwrap()
                .exploring(SmdpExploration::Primitives);
        agent.episode_from(StateId(0), &mut rng_stream(seed, 0)).unwrap();
        assert_eq!(agent.get(StateId(0), second), Some(0.0), "seed {seed}");
        assert_ne!(agent.get(StateId(0), first), Some(5.0), "seed {seed}");
    }
}

#[test]
fn values_are_set_only_where_a_choice_can_start_and_only_to_finite_numbers() {
    let n = 4;
    let mdp = corridor(n);
    let from_two = run_right_from(&mdp, n, [2]);
    let smdp = Smdp::new(&mdp, vec![from_two], true).unwrap();
    let mut agent = SmdpQLearner::new(&smdp, params()).unwrap();
    let (go, option) = (Choice::Primitive(ActionId(0)), Choice::Option(OptionId(0)));
    agent.set(StateId(0), option, 3.0);
    assert_eq!(agent.get(StateId(0), option), None);
    agent.set(StateId(2), option, 3.0);
    agent.set(StateId(0), go, 4.0);
    agent.set(StateId(0), go, f64::NAN);
    agent.set(StateId(0), go, f64::INFINITY);
    assert_eq!(
        (agent.get(StateId(2), option), agent.get(StateId(0), go)),
        (Some(3.0), Some(4.0))
    );
}

#[test]
fn an_option_runs_only_for_the_steps_left_in_the_episode() {
    let n = 20;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    let greedy = QLearning {
        exploration: 0.0,
        max_steps: 5,
        ..params()
    };
    let (go, option) = (Choice::Primitive(ActionId(0)), Choice::Option(OptionId(0)));
    for seed in 0..10 {
        // a step right from 0 first, then the option, which needs at least 18 more steps
        let mut agent = SmdpQLearner::with_initial_values(&smdp, greedy.clone(), |s, c| match c {
            _ if c == go && s == StateId(0) => 10.0,
            _ if c == option => 5.0,
            _ => 0.0,
        })
        .unwrap();
        let e = agent.episode_from(StateId(0), &mut rng_stream(seed, 0)).unwrap();
        assert_eq!((e.steps, e.termination), (5, Termination::Truncated), "seed {seed}");
        assert_eq!(agent.total_steps(), 5);
    }
}

#[test]
fn smdp_episodes_add_the_rewards_of_their_options_step_by_step() {
    // every primitive step of the corridor costs 1, inside an option or not: an episode of
    // T steps has total reward −T and discounted return −(1 − γ^T)/(1 − γ)
    let n = 6;
    let mdp = corridor(n);
    let smdp = Smdp::new(&mdp, vec![run_right(&mdp, n)], true).unwrap();
    let p = params();
    let mut agent = SmdpQLearner::new(&smdp, p.clone()).unwrap();
    let mut rng = rng_stream(4, 0);
    let mut steps = 0;
    for _ in 0..30 {
        let e = agent.episode(&mut rng).unwrap();
        let t = e.steps as i32;
        assert_eq!(e.total_reward, -f64::from(t));
        let expected = -(1.0 - p.gamma.powi(t)) / (1.0 - p.gamma);
        assert!(
            (e.discounted_return - expected).abs() < 1e-9,
            "{e:?} against {expected}"
        );
        steps += e.steps;
    }
    assert_eq!(agent.total_steps(), steps as u64);
    // the option was run: its entry moved from 0
    assert!((0..n - 1).any(|s| agent.get(StateId::new(s), Choice::Option(OptionId(0))) != Some(0.0)));
}
