//! Invariants of the recursion on random models: policies are distributions, mass is
//! kept, the gradient is the derivative of the log-likelihood, and learning from the
//! soft-optimal policy's own demonstrations matches its feature expectations.

use hirl_maxent::{
    Demonstration, Features, FinalState, Kernel, Lbfgs, Lengths, MaxEntParams, MaxEntProblem, SoftPolicy, Stopping,
};
use hirl_mdp::random::{RandomMdp, random_mdp};
use hirl_mdp::{ActionId, FiniteMdp, Mdp, StateId, rng_stream};
use proptest::prelude::*;
use rand::RngExt;

/// A random model: stochastic or deterministic, with terminal states and `done` outcomes.
fn model(n: usize, a: usize, deterministic: bool, seed: u64) -> FiniteMdp {
    let shape = RandomMdp {
        max_branching: if deterministic { 1 } else { 3 },
        terminal_prob: 0.15,
        done_prob: 0.1,
        ..RandomMdp::new(n, a)
    };
    random_mdp(&shape, seed)
}

fn features(n: usize, a: usize, k: usize, state_action: bool, seed: u64) -> Features {
    let mut rng = rng_stream(seed, 1);
    if state_action {
        Features::state_action(
            n,
            a,
            k,
            (0..n * a * k).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect(),
        )
        .unwrap()
    } else {
        Features::state(n, k, (0..n * k).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect()).unwrap()
    }
}

fn weights(k: usize, scale: f64, seed: u64) -> Vec<f64> {
    let mut rng = rng_stream(seed, 2);
    (0..k).map(|_| (rng.random::<f64>() * 2.0 - 1.0) * scale).collect()
}

fn demos(
    m: &FiniteMdp,
    phi: &Features,
    theta: &[f64],
    params: &MaxEntParams,
    count: usize,
    seed: u64,
) -> Vec<Demonstration> {
    let pi = SoftPolicy::new(m, phi, theta, params, None).unwrap();
    let live: Vec<StateId> = StateId::all(m.n_states()).filter(|&s| !m.is_terminal(s)).collect();
    let mut rng = rng_stream(seed, 3);
    (0..count)
        .map(|_| pi.sample(m, live[rng.random_range(0..live.len())], &mut rng).unwrap())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_policy_row_is_a_finite_distribution(
        n in 1..=7usize, a in 1..=3usize, k in 1..=3usize, horizon in 1..=6usize,
        state_action: bool, gamma in 0.5..=1.0f64, scale in 0.0..=30.0f64, seed: u64,
    ) {
        let m = model(n, a, false, seed);
        let phi = features(n, a, k, state_action, seed);
        let theta = weights(k, scale, seed);
        let params = MaxEntParams::new(horizon).discount(gamma);
        let pi = SoftPolicy::new(&m, &phi, &theta, &params, None).unwrap();
        for steps in 1..=horizon {
            let p = pi.steps_to_go(steps);
            for s in StateId::all(n) {
                let row = p.row(s);
                prop_assert!(row.iter().all(|x| x.is_finite() && *x >= 0.0));
                let sum: f64 = row.iter().sum();
                let target = if m.is_terminal(s) { 0.0 } else { 1.0 };
                prop_assert!((sum - target).abs() < 1e-12, "k {} s {:?}: {}", steps, s, sum);
            }
        }
    }

    #[test]
    fn mass_is_kept_and_terminal_states_absorb(
        n in 2..=7usize, a in 1..=3usize, k in 1..=2usize, horizon in 1..=8usize,
        deterministic: bool, fast: bool, state_action: bool, scale in 0.0..=30.0f64, seed: u64,
    ) {
        let m = model(n, a, deterministic, seed);
        let phi = features(n, a, k, state_action, seed);
        let kernel = if fast { Kernel::Auto } else { Kernel::LogSpace };
        let params = MaxEntParams::new(horizon).kernel(kernel).lengths(Lengths::PerDemonstration);
        let theta = weights(k, scale, seed);
        let ds = demos(&m, &phi, &weights(k, 1.0, seed + 1), &MaxEntParams::new(horizon), 3, seed);
        let problem = MaxEntProblem::new(&m, &phi, &ds, &params).unwrap();
        // (a model drawn with up to 3 outcomes may still have one everywhere)
        prop_assert!(fast || !problem.uses_fast_kernel());
        prop_assert!(!(fast && deterministic) || problem.uses_fast_kernel());
        for (i, d) in ds.iter().enumerate() {
            let dist = problem.distributions(&theta, i).unwrap();
            prop_assert_eq!(dist.states.len(), d.transitions() + 1);
            let mut absorbed = vec![0.0; n];
            for (t, row) in dist.states.iter().enumerate() {
                prop_assert!(row.iter().all(|x| x.is_finite() && *x >= 0.0));
                let total: f64 = row.iter().sum::<f64>() + dist.ended[t];
                prop_assert!((total - 1.0).abs() < 1e-12, "t {}: {}", t, total);
                for s in StateId::all(n).filter(|&s| m.is_terminal(s)) {
                    prop_assert!(row[s.index()] >= absorbed[s.index()] - 1e-15);
                    absorbed[s.index()] = row[s.index()];
                }
            }
        }
    }

    #[test]
    fn the_gradient_is_the_derivative_of_the_objective(
        n in 1..=6usize, a in 1..=3usize, k in 1..=3usize, horizon in 1..=5usize,
        deterministic: bool, state_action: bool, rewarded: bool, pad: bool,
        // exactly 1 half the time: deterministic dynamics then run the fast kernel
        gamma in prop_oneof![Just(1.0f64), 0.5..1.0f64], seed: u64, prior: bool,
    ) {
        let m = model(n, a, deterministic, seed);
        let phi = features(n, a, k, state_action, seed);
        let final_state = if rewarded && !state_action { FinalState::Rewarded } else { FinalState::Excluded };
        let lengths = if pad { Lengths::Pad } else { Lengths::PerDemonstration };
        let lambda = if prior { 0.7 } else { 0.0 };
        let params = MaxEntParams::new(horizon).discount(gamma).final_state(final_state).lengths(lengths).l2(lambda);
        let ds = demos(&m, &phi, &weights(k, 1.0, seed + 7), &params, 4, seed);
        let problem = MaxEntProblem::new(&m, &phi, &ds, &params).unwrap();
        let theta = weights(k, 2.0, seed + 3);
        let e = problem.evaluate(&theta).unwrap();
        // state-action features: the visitation of (s, a) at s · A + a, summing over the
        // actions to that of s and giving the expected features with φ(s, a)
        prop_assert_eq!(e.state_action_visitation.is_some(), state_action);
        if let Some(sav) = &e.state_action_visitation {
            prop_assert_eq!(sav.len(), n * a);
            let mut expected = vec![0.0; k];
            for s in 0..n {
                let row = &sav[s * a..(s + 1) * a];
                let total: f64 = row.iter().sum();
                prop_assert!((total - e.visitation[s]).abs() <= 1e-12 * (1.0 + total.abs()),
                    "state {}: {} against {}", s, total, e.visitation[s]);
                for (act, v) in row.iter().enumerate() {
                    for (x, f) in expected.iter_mut().zip(phi.row(StateId::new(s), ActionId::new(act))) {
                        *x += v * f;
                    }
                }
            }
            for (x, y) in expected.iter().zip(&e.expected_features) {
                prop_assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{:?} against {:?}", expected, e.expected_features);
            }
        }
        let penalty = 0.5 * lambda * theta.iter().map(|w| w * w).sum::<f64>();
        prop_assert!((e.objective - (e.log_likelihood - penalty)).abs() <= 1e-12 * (1.0 + e.objective.abs()));
        let h = 1e-5;
        for j in 0..k {
            let (mut up, mut down) = (theta.clone(), theta.clone());
            up[j] += h;
            down[j] -= h;
            let fd = (problem.evaluate(&up).unwrap().objective
                - problem.evaluate(&down).unwrap().objective) / (2.0 * h);
            prop_assert!((fd - e.gradient[j]).abs() < 1e-6 * (1.0 + e.gradient[j].abs()),
                "feature {}: finite difference {} vs gradient {}", j, fd, e.gradient[j]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On deterministic dynamics the demonstrations' mean counts are a mixture of path
    /// counts, so some soft-optimal policy matches them and the optimum is finite. (On
    /// stochastic dynamics sampled transitions carry noise that no policy reproduces, and
    /// exact matching need not exist.)
    #[test]
    fn learning_from_soft_optimal_demonstrations_matches_their_feature_counts(
        n in 3..=6usize, a in 2..=3usize, k in 1..=3usize, horizon in 2..=5usize, seed: u64,
    ) {
        let m = model(n, a, true, seed);
        let phi = features(n, a, k, false, seed);
        let params = MaxEntParams::new(horizon);
        let truth = weights(k, 1.5, seed + 11);
        let ds = demos(&m, &phi, &truth, &params, 200, seed);
        let problem = MaxEntProblem::new(&m, &phi, &ds, &params).unwrap();
        let lbfgs = Lbfgs {
            stopping: Stopping { max_iterations: 2000, gradient_tolerance: 1e-6, ll_tolerance: 0.0 },
            ..Lbfgs::default()
        };
        let fit = lbfgs.fit(&problem, &vec![0.0; k]).unwrap();
        let e = &fit.evaluation;
        let gap = e.empirical_features.iter().zip(&e.expected_features)
            .map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        prop_assert!(gap <= 1e-3, "feature counts differ by {} after {} updates (converged {})",
            gap, fit.iterations, fit.converged);
    }
}
