//! Equation 7 and theorem 1 hold empirically: the sampled count metric is within the
//! Hoeffding ε of the exhaustive one at the bound's sample size, and positions that
//! theorem 1 decides are classified alike.

mod common;

use common::*;
use hirl_gridworld::parse_domain;
use hirl_mdp::random::strategies::arb_mdp;
use hirl_mdp::{Mdp, StateId, rng_stream};
use hirl_subgoals::{CountBound, SubgoalDiscovery, SubgoalError, SubgoalParams, gradient_ratio, theorem_1};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A slippery two-room corridor world with the optimal policy.
fn slippery() -> (hirl_gridworld::GridWorld, hirl_mdp::DeterministicPolicy) {
    let w = parse_domain(
        r#"Grid(task: Navigate, moves: Four, slip: Sideways(success: 0.7), rewards: (step: -1.0, goal: 5.0),
           floors: [["S..#...", "...D..G", "...#..."]])"#,
    )
    .unwrap();
    let pi = optimal(&w, 0.95);
    (w, pi)
}

fn exact_params(h: usize) -> SubgoalParams {
    SubgoalParams {
        max_steps: Some(h),
        tolerance: None,
        ..SubgoalParams::new(2.0)
    }
}

fn max_error(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn the_sample_size_of_equation_7_keeps_every_count_within_epsilon() {
    let (w, pi) = slippery();
    let h = 40;
    let d = SubgoalDiscovery::new(&w, &pi, exact_params(h)).unwrap();
    let exact = d.exhaustive().unwrap();
    let bound = d.bound();
    assert_eq!(bound.n_starts, w.n_states() - 1);
    assert_eq!(bound.max_visits, 20.0);
    let (epsilon, delta) = (6.0, 0.1);
    let n = bound.samples(epsilon, delta).unwrap() as usize;
    let runs = 24;
    let mut failures = 0;
    let mut worst: f64 = 0.0;
    for k in 0..runs {
        let sampled = d.monte_carlo(n, &mut rng_stream(3, k)).unwrap();
        let err = max_error(&sampled.counts, &exact.counts);
        worst = worst.max(err);
        failures += usize::from(err >= epsilon);
    }
    assert!(
        failures as f64 <= delta * runs as f64,
        "{failures} of {runs} runs off by ≥ ε"
    );
    // the estimate is unbiased and concentrates: the worst error is far inside ε here
    // (Hoeffding ignores that most arrivals are 0 or 1)
    assert!(worst < epsilon, "worst error {worst}");
    // with a hundredth of the samples the guarantee is ten times weaker, and so is the fit
    let few = d.monte_carlo(n / 100, &mut rng_stream(3, 999)).unwrap();
    assert!(max_error(&few.counts, &exact.counts) > worst);
}

#[test]
fn theorem_1_says_nothing_outside_its_premises() {
    // decided inside its premises, at a wide margin either way
    assert_eq!(theorem_1(20.0, 0.5, 3.0, 1.0), Some(true));
    assert_eq!(theorem_1(1.0, 4.0, 3.0, 0.5), Some(false));
    // ρ must be a finite number above 1, ε finite and not negative
    for (rho, epsilon) in [
        (1.0, 1.0),
        (0.5, 1.0),
        (f64::INFINITY, 1.0),
        (f64::NAN, 1.0),
        (3.0, f64::INFINITY),
    ] {
        assert_eq!(theorem_1(20.0, 0.5, rho, epsilon), None, "ρ {rho}, ε {epsilon}");
    }
    // at the margin's edges: ρ = 3, Δ(s_{t+1}) = 4, ε = 0.5 give ρ D = 12 and a margin
    // 2ε(1 + ρ) = 4, so above 16 and below 8 are decided, the rest not
    for (dt, expected) in [
        (16.5, Some(true)),
        (16.0, None),
        (15.5, None),
        (12.0, None),
        (8.5, None),
        (8.0, None),
        (7.5, Some(false)),
    ] {
        assert_eq!(theorem_1(dt, 4.0, 3.0, 0.5), expected, "Δ(s_t) {dt}");
    }
    // D = max(1, Δ(s_{t+1})): a slope below 1 counts as 1, so the edges are 7 and −1
    for (dt, expected) in [(7.5, Some(true)), (6.5, None), (-0.5, None), (-1.5, Some(false))] {
        assert_eq!(theorem_1(dt, 0.25, 3.0, 0.5), expected, "Δ(s_t) {dt}");
    }
    // ε = 0 is exact counts: no margin
    assert_eq!(theorem_1(3.0 + 1e-9, 0.5, 3.0, 0.0), Some(true));
    // slopes must be finite, either of them
    for (dt, dn) in [
        (f64::NAN, 0.5),
        (f64::INFINITY, 0.5),
        (20.0, f64::NAN),
        (1.0, f64::INFINITY),
    ] {
        assert_eq!(theorem_1(dt, dn, 3.0, 1.0), None, "Δ {dt}, {dn}");
    }
}

#[test]
fn positions_decided_by_theorem_1_are_classified_alike() {
    let (w, pi) = slippery();
    let h = 40;
    let rho = 2.0;
    let d = SubgoalDiscovery::new(&w, &pi, exact_params(h)).unwrap();
    let c = d.exhaustive().unwrap().counts;
    let (epsilon, delta) = (1.0, 0.1);
    let n = d.bound().samples(epsilon, delta).unwrap() as usize;
    // every interior position the chain allows: (p, s, q) with p → s → q
    let chain = d.chain();
    let mut decided = Vec::new();
    for s in StateId::all(w.n_states()) {
        for e in chain.edges(s) {
            let q = e.next;
            for p in StateId::all(w.n_states()) {
                let into_s = chain.edges(p).iter().any(|x| x.next == s && !x.ends);
                if !into_s {
                    continue;
                }
                let (dt, dn) = (c[s.index()] - c[p.index()], c[q.index()] - c[s.index()]);
                if let Some(above) = theorem_1(dt, dn, rho, epsilon) {
                    decided.push((p, s, q, above));
                }
            }
        }
    }
    assert!(decided.iter().any(|x| x.3) && decided.iter().any(|x| !x.3));
    let runs = 10;
    let mut failures = 0;
    for k in 0..runs {
        let ch = d.monte_carlo(n, &mut rng_stream(4, k)).unwrap().counts;
        let wrong = decided.iter().any(|&(p, s, q, above)| {
            let r = gradient_ratio(ch[p.index()], ch[s.index()], ch[q.index()]);
            r.is_some_and(|r| r > rho) != above
        });
        failures += usize::from(wrong);
    }
    assert!(failures as f64 <= delta * runs as f64, "{failures} of {runs}");
}

proptest! {
    #![proptest_config(Config { cases: 32, rng_seed: RngSeed::Fixed(31), ..Config::default() })]

    /// As N grows the sampled counts approach the exhaustive ones, always inside the
    /// Hoeffding ε of equation 7 at confidence 1 − 10⁻⁶.
    #[test]
    fn the_monte_carlo_estimate_approaches_the_exhaustive_one_within_the_bound(
        mdp in arb_mdp(10, 3), seed in any::<u64>(), h in 2usize..10
    ) {
        let pi = random_policy(&mdp, seed);
        let d = SubgoalDiscovery::new(&mdp, &pi, exact_params(h)).unwrap();
        let exact = d.exhaustive().unwrap().counts;
        let bound: CountBound = d.bound();
        let mut previous_eps = f64::INFINITY;
        for (k, n) in [64usize, 256, 1024, 4096].into_iter().enumerate() {
            let sampled = d.monte_carlo(n, &mut rng_stream(seed, k as u64)).unwrap().counts;
            let eps = bound.epsilon(n as u64, 1e-6).unwrap();
            prop_assert!(eps < previous_eps);
            previous_eps = eps;
            prop_assert!(max_error(&sampled, &exact) < eps, "N = {}: {} ≥ {}", n, max_error(&sampled, &exact), eps);
        }
    }
}

#[test]
fn bound_parameters_are_checked() {
    let b = CountBound::new(10, 8, 10);
    assert_eq!(b.max_visits, 4.0);
    for (eps, delta, name) in [(0.0, 0.1, "epsilon"), (1.0, 1.0, "delta"), (1.0, 0.0, "delta")] {
        let err = b.samples(eps, delta).unwrap_err().to_string();
        assert!(err.starts_with(&format!("parameter {name} = ")), "{err}");
    }
    assert!(b.epsilon(0, 0.1).unwrap_err().to_string().contains("samples"));
    // the fields are public: a bound of no visits, infinitely many or none at all is refused
    for max_visits in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        let err = CountBound { max_visits, ..b }
            .samples(1.0, 0.1)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("parameter max_visits = "), "{max_visits}: {err}");
    }
    for (bad, name) in [
        (CountBound { states: 0, ..b }, "states"),
        (CountBound { n_starts: 0, ..b }, "n_starts"),
    ] {
        let err = bad.epsilon(10, 0.1).unwrap_err().to_string();
        assert!(err.starts_with(&format!("parameter {name} = ")), "{err}");
    }
    // more states to cover, or more confidence, cost more samples
    let wider = CountBound { states: 1000, ..b };
    assert!(wider.samples(1.0, 0.1).unwrap() > b.samples(1.0, 0.1).unwrap());
    assert!(b.samples(1.0, 0.01).unwrap() > b.samples(1.0, 0.1).unwrap());
    // figures out of range are errors, not saturated numbers
    let one = CountBound {
        n_starts: 10,
        max_visits: 1.0,
        states: 10,
    };
    for eps in [1e-9, 1e-200] {
        let err = one.samples(eps, 0.05).unwrap_err();
        assert!(
            matches!(err, SubgoalError::BoundOutOfRange { what: "samples", .. }),
            "{err:?}"
        );
        assert!(err.to_string().contains("more paths than 64 bits count"), "{err}");
    }
    assert!(one.samples(1e-8, 0.05).unwrap() < u64::MAX);
    let huge = CountBound {
        max_visits: 1e308,
        ..one
    };
    let err = huge.epsilon(1, 0.05).unwrap_err();
    assert!(
        matches!(err, SubgoalError::BoundOutOfRange { what: "epsilon", .. }),
        "{err:?}"
    );
}
