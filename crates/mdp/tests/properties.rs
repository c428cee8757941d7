//! Property tests of the core solvers over random valid MDPs.

use hirl_mdp::random::strategies::{arb_ergodic_mdp, arb_mdp};
use hirl_mdp::{
    ActionId, DeterministicPolicy, MarkovOption, Mdp, ModelMethod, OptionModel, PolicyEvaluation, SoftValueIteration,
    StateId, StochasticPolicy, ValueIteration, check_model, evaluate_policy_exact, q_values,
};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn rows_are_distributions(mdp in arb_mdp(30, 4)) {
        check_model(&mdp).unwrap();
        for s in StateId::all(mdp.n_states()) {
            for a in mdp.actions(s) {
                let sum: f64 = mdp.row(s, a).iter().map(|t| t.prob).sum();
                prop_assert!((sum - 1.0).abs() <= 1e-9);
                prop_assert!(mdp.row(s, a).iter().all(|t| t.prob > 0.0 && t.prob <= 1.0));
            }
        }
    }

    #[test]
    fn ergodic_models_never_end(mdp in arb_ergodic_mdp(30, 4)) {
        for s in StateId::all(mdp.n_states()) {
            prop_assert!(!mdp.is_terminal(s));
            for a in mdp.actions(s) {
                prop_assert!(mdp.row(s, a).iter().all(|t| !t.done), "{:?} {:?}", s, a);
            }
        }
    }

    #[test]
    fn value_iteration_residual_policy_and_evaluation(mdp in arb_mdp(30, 4), gamma in 0.0f64..0.98) {
        let eps = 1e-9;
        let sol = ValueIteration::new(gamma).epsilon(eps).solve(&mdp).unwrap();
        prop_assert!(sol.converged);
        let q = q_values(&mdp, &sol.values, gamma);
        // Bellman residual of the returned values is at most ε
        for s in StateId::all(mdp.n_states()) {
            let tv = if mdp.is_terminal(s) { 0.0 } else { q.max(s) };
            prop_assert!((tv - sol.values[s.index()]).abs() <= eps, "residual at {:?}", s);
            // the policy is greedy for the values
            if let Some(a) = sol.policy.action(s) {
                prop_assert_eq!(q.get(s, a).unwrap(), q.max(s));
            } else {
                prop_assert!(mdp.is_terminal(s));
            }
        }
        // evaluating the greedy policy reproduces the values (ε-optimal policy: within
        // 2γε/(1−γ) of V*, and V is within γε/(1−γ) of V*)
        let exact = evaluate_policy_exact(&mdp, &sol.policy, gamma).unwrap();
        let tol = 4.0 * eps / (1.0 - gamma) + 1e-9;
        for (a, b) in exact.iter().zip(&sol.values) {
            prop_assert!((a - b).abs() <= tol, "V^π = {} vs V = {}", a, b);
        }
        let iterative = PolicyEvaluation::new(gamma).epsilon(1e-12).evaluate(&mdp, &sol.policy).unwrap();
        for (a, b) in exact.iter().zip(&iterative.values) {
            prop_assert!((a - b).abs() <= 1e-9);
        }
    }

    #[test]
    fn exact_and_iterative_evaluation_agree_on_stochastic_policies(mdp in arb_mdp(20, 4), gamma in 0.0f64..0.95) {
        let policy = StochasticPolicy::uniform(&mdp);
        let exact = evaluate_policy_exact(&mdp, &policy, gamma).unwrap();
        let iterative = PolicyEvaluation::new(gamma).epsilon(1e-12).evaluate(&mdp, &policy).unwrap();
        prop_assert!(iterative.converged);
        for (a, b) in exact.iter().zip(&iterative.values) {
            prop_assert!((a - b).abs() <= 1e-9, "exact {} against iterative {}", a, b);
        }
    }

    #[test]
    fn soft_value_iteration_tends_to_value_iteration(mdp in arb_mdp(20, 4), gamma in 0.0f64..0.95) {
        let hard = ValueIteration::new(gamma).epsilon(1e-11).solve(&mdp).unwrap();
        let log_a = (mdp.n_actions() as f64).ln();
        let mut previous_gap = f64::INFINITY;
        for tau in [1.0, 0.1, 0.01, 0.001] {
            let soft = SoftValueIteration::new(gamma, tau).epsilon(1e-11).solve(&mdp).unwrap();
            prop_assert!(soft.converged);
            let gap = soft.values.iter().zip(&hard.values).map(|(s, h)| s - h).fold(0.0f64, f64::max);
            let lowest = soft.values.iter().zip(&hard.values).map(|(s, h)| s - h).fold(0.0f64, f64::min);
            // V ≤ V_soft ≤ V + τ log|A| / (1 − γ)
            prop_assert!(lowest >= -1e-8, "soft below hard by {}", lowest);
            prop_assert!(gap <= tau * log_a / (1.0 - gamma) + 1e-8, "gap {} at τ={}", gap, tau);
            prop_assert!(gap <= previous_gap + 1e-9);
            previous_gap = gap;
        }
        prop_assert!(previous_gap <= 0.001 * log_a / (1.0 - gamma) + 1e-8);
    }

    #[test]
    fn one_step_option_model_is_gamma_p(mdp in arb_mdp(25, 3), gamma in 0.0f64..=1.0) {
        for a in ActionId::all(mdp.n_actions()) {
            let Ok(option) = MarkovOption::primitive(&mdp, a) else { continue };
            for method in [ModelMethod::default(), ModelMethod::Dense] {
                let model = OptionModel::compute(&mdp, &option, gamma, method).unwrap();
                prop_assert!(model.converged);
                for s in StateId::all(mdp.n_states()) {
                    if !option.can_start(s) {
                        continue;
                    }
                    prop_assert!((model.reward(s) - mdp.expected_reward(s, a)).abs() <= 1e-12);
                    let expected: Vec<(StateId, f64)> =
                        mdp.row(s, a).iter().filter(|t| !t.done).map(|t| (t.next, gamma * t.prob)).filter(|x| x.1 != 0.0).collect();
                    let got = model.transitions(s);
                    prop_assert_eq!(got.len(), expected.len());
                    for (g, e) in got.iter().zip(&expected) {
                        prop_assert_eq!(g.0, e.0);
                        prop_assert!((g.1 - e.1).abs() <= 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn option_models_iterative_equals_dense(mdp in arb_ergodic_mdp(20, 3), gamma in 0.1f64..0.95, seed in any::<u64>()) {
        // an option that follows a fixed random policy and stops with probability 0.3 anywhere
        let mut rng = hirl_mdp::rng_stream(seed, 1);
        use rand::RngExt;
        let actions: Vec<Option<ActionId>> = StateId::all(mdp.n_states())
            .map(|s| { let avail: Vec<ActionId> = mdp.actions(s).collect(); Some(avail[rng.random_range(0..avail.len())]) })
            .collect();
        let init = hirl_mdp::StateSet::full(mdp.n_states());
        let option = MarkovOption::new(&mdp, init, DeterministicPolicy::new(actions), vec![0.3; mdp.n_states()]).unwrap();
        let it = OptionModel::compute(&mdp, &option, gamma, ModelMethod::default()).unwrap();
        let de = OptionModel::compute(&mdp, &option, gamma, ModelMethod::Dense).unwrap();
        prop_assert!(it.converged);
        for s in StateId::all(mdp.n_states()) {
            prop_assert!((it.reward(s) - de.reward(s)).abs() <= 1e-10);
            let mut a = vec![0.0; mdp.n_states()];
            let mut b = vec![0.0; mdp.n_states()];
            for &(x, f) in it.transitions(s) { a[x.index()] = f; }
            for &(x, f) in de.transitions(s) { b[x.index()] = f; }
            for (x, y) in a.iter().zip(&b) { prop_assert!((x - y).abs() <= 1e-10); }
            // total discounted stopping mass is at most γ
            prop_assert!(a.iter().sum::<f64>() <= gamma + 1e-12);
        }
    }
}

/// A random deterministic "grid-like" model: each state moves to one of its ring
/// neighbours, costs in [−2, −1], a few terminal goals. Values settle state by state, so
/// value iteration goes through its sparse sweeps.
fn ring_world(n: usize, seed: u64) -> hirl_mdp::DeterministicMdp {
    use rand::RngExt;
    let mut rng = hirl_mdp::rng_stream(seed, 7);
    let n_actions = 3;
    let mut next = Vec::with_capacity(n * n_actions);
    let mut reward = Vec::with_capacity(n * n_actions);
    for s in 0..n {
        for a in 0..n_actions {
            let step = [1, n - 1, rng.random_range(0..n)][a];
            next.push(StateId::new((s + step) % n));
            reward.push(-1.0 - rng.random::<f64>());
        }
    }
    let terminal = (0..n).map(|s| s % 97 == 3).collect();
    hirl_mdp::DeterministicMdp::new(n_actions, next, reward, terminal).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn skipping_settled_states_changes_no_bit(n in 50usize..3000, seed in any::<u64>(), gamma in 0.5f64..0.999) {
        let mdp = ring_world(n, seed);
        let fast = ValueIteration::new(gamma).epsilon(1e-10).solve(&mdp).unwrap();
        let plain = ValueIteration { skip_settled: false, ..ValueIteration::new(gamma).epsilon(1e-10) }.solve(&mdp).unwrap();
        prop_assert_eq!(fast.iterations, plain.iterations);
        prop_assert_eq!(fast.residual.to_bits(), plain.residual.to_bits());
        prop_assert!(fast.values.iter().zip(&plain.values).all(|(a, b)| a.to_bits() == b.to_bits()));
        prop_assert_eq!(fast.policy, plain.policy);
    }

    #[test]
    fn skipping_settled_states_changes_no_bit_on_stochastic_models(mdp in arb_mdp(40, 4), gamma in 0.0f64..0.99) {
        let fast = ValueIteration::new(gamma).epsilon(1e-10).solve(&mdp).unwrap();
        let plain = ValueIteration { skip_settled: false, ..ValueIteration::new(gamma).epsilon(1e-10) }.solve(&mdp).unwrap();
        prop_assert_eq!(fast.iterations, plain.iterations);
        prop_assert!(fast.values.iter().zip(&plain.values).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn value_iteration_is_bit_identical_across_thread_counts() {
    // large enough for parallel sweeps
    let mdp = ring_world(70_000, 3);
    let vi = ValueIteration::new(0.99).epsilon(1e-9);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| vi.solve(&mdp).unwrap());
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| vi.solve(&mdp).unwrap());
    assert_eq!(one.iterations, two.iterations);
    assert!(
        one.values
            .iter()
            .zip(&two.values)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}
