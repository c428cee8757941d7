//! The optimisers' rules, as their history shows them: parameters are checked, each
//! stopping rule stops a run on its own, exponentiated gradient's updates and step rule,
//! and L-BFGS's first step, restarts and line search.

mod common;

use common::{assert_doubles_and_halves, assert_monotone};
use hirl_maxent::{
    Demonstration, ExponentiatedGradient, Features, FitStep, GradientAscent, Lbfgs, MaxEntError, MaxEntParams,
    MaxEntProblem, Optimizer, Stopping,
};
use hirl_mdp::{DeterministicMdp, StateId};

/// Three states in a row, two actions (back to 0 or on), the last state absorbing.
fn chain() -> DeterministicMdp {
    chain_with_terminal([false; 3])
}

/// [`chain`] with the states marked `terminal`.
fn chain_with_terminal(terminal: [bool; 3]) -> DeterministicMdp {
    let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
    DeterministicMdp::new(2, next, vec![0.0; 6], terminal.to_vec()).unwrap()
}

/// One step-cost feature (−1 in the first two states) and one of the middle state alone.
fn features() -> Features {
    scaled_features(1.0)
}

/// [`features`] times `scale`.
fn scaled_features(scale: f64) -> Features {
    Features::state(3, 2, [-1.0, 0.0, -1.0, -1.0, 0.0, 0.0].map(|x| x * scale).to_vec()).unwrap()
}

fn demos() -> Vec<Demonstration> {
    [vec![0, 1, 2], vec![0, 1, 0, 1, 2], vec![0, 1, 2]]
        .iter()
        .map(|p| Demonstration::new(p.iter().map(|&s| StateId(s)).collect()).unwrap())
        .collect()
}

fn stopping(max_iterations: usize, gradient_tolerance: f64, ll_tolerance: f64) -> Stopping {
    Stopping {
        max_iterations,
        gradient_tolerance,
        ll_tolerance,
    }
}

/// Whether the update `s` of an L-BFGS run whose line searches try at most `limit` steps
/// had its line search start at `first`: its step is `first` halved j times, j below the
/// limit for an accepted update; a rejected update reports it halved `limit` times.
fn searched_from(first: f64, s: &FitStep, limit: usize) -> bool {
    let j = (0..=limit).find(|&j| first * 0.5f64.powi(j as i32) == s.step);
    if s.accepted {
        j.is_some_and(|j| j < limit)
    } else {
        j == Some(limit)
    }
}

fn optimisers(stop: Stopping) -> [Optimizer; 3] {
    [
        Optimizer::GradientAscent(GradientAscent {
            step: 0.05,
            stopping: stop.clone(),
        }),
        Optimizer::ExponentiatedGradient(ExponentiatedGradient {
            stopping: stop.clone(),
            ..ExponentiatedGradient::default()
        }),
        Optimizer::Lbfgs(Lbfgs {
            stopping: stop,
            ..Lbfgs::default()
        }),
    ]
}

#[test]
fn every_optimiser_checks_its_parameters() {
    let (mdp, phi) = (chain(), features());
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let shown = format!("{problem:?}");
    for part in ["MaxEntProblem", "n_states: 3", "n_features: 2", "demonstrations: 3"] {
        assert!(shown.contains(part), "{shown}");
    }
    let good = Stopping::default();
    let mut bad: Vec<(Optimizer, &str)> = Vec::new();
    for (stop, name) in [
        (
            Stopping {
                gradient_tolerance: -1e-9,
                ..good.clone()
            },
            "gradient_tolerance",
        ),
        (
            Stopping {
                gradient_tolerance: f64::NAN,
                ..good.clone()
            },
            "gradient_tolerance",
        ),
        (
            Stopping {
                ll_tolerance: -1e-9,
                ..good.clone()
            },
            "ll_tolerance",
        ),
    ] {
        for o in optimisers(stop) {
            bad.push((o, name));
        }
    }
    bad.push((
        Optimizer::GradientAscent(GradientAscent {
            step: 0.0,
            stopping: good.clone(),
        }),
        "step",
    ));
    let eg = ExponentiatedGradient::default();
    bad.push((
        Optimizer::ExponentiatedGradient(ExponentiatedGradient {
            initial_step: 0.0,
            ..eg.clone()
        }),
        "initial_step",
    ));
    bad.push((
        Optimizer::ExponentiatedGradient(ExponentiatedGradient { min_step: -1.0, ..eg }),
        "min_step",
    ));
    bad.push((
        Optimizer::Lbfgs(Lbfgs {
            memory: 0,
            ..Lbfgs::default()
        }),
        "memory",
    ));
    bad.push((
        Optimizer::Lbfgs(Lbfgs {
            max_line_search: 0,
            ..Lbfgs::default()
        }),
        "max_line_search",
    ));
    for (o, name) in bad {
        let e = o.fit(&problem, &[1.0, 1.0]).unwrap_err();
        assert!(
            matches!(e, MaxEntError::InvalidParameter { name: n, .. } if n == name),
            "{o:?}: {e}"
        );
    }
}

#[test]
fn each_stopping_rule_stops_a_run_on_its_own() {
    let (mdp, phi) = (chain(), features());
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [1.0, 1.0];
    let start = problem.evaluate(&theta0).unwrap();
    assert!(
        start.objective < -1.0,
        "the relative rule scales by |ℓ| here: {}",
        start.objective
    );
    // a gradient tolerance above the norm: no update at all
    for o in optimisers(stopping(50, start.grad_norm * 2.0, 0.0)) {
        let fit = o.fit(&problem, &theta0).unwrap();
        assert_eq!((fit.iterations, fit.evaluations, fit.converged), (0, 1, true), "{o:?}");
        assert_eq!(fit.theta, theta0);
    }
    // any change of the log-likelihood is small: one accepted update
    for o in optimisers(stopping(50, 0.0, 1e9)) {
        let fit = o.fit(&problem, &theta0).unwrap();
        assert!(fit.converged, "{o:?}");
        assert_eq!(fit.history.iter().filter(|s| s.accepted).count(), 1, "{o:?}");
        assert!(fit.history.last().unwrap().accepted);
    }
    // neither rule can hold: the whole budget
    for o in optimisers(stopping(7, 0.0, 0.0)) {
        let fit = o.fit(&problem, &theta0).unwrap();
        assert_eq!((fit.iterations, fit.converged), (7, false), "{o:?}");
        assert_monotone(&fit, start.objective);
    }
    // the relative rule: a change of Δ stops the run when Δ ≤ tol · max(1, |ℓ|), at the
    // first update of gradient ascent
    let step = 0.05;
    let first: Vec<f64> = theta0.iter().zip(&start.gradient).map(|(t, g)| t + step * g).collect();
    let delta = (problem.evaluate(&first).unwrap().objective - start.objective).abs();
    assert!(delta > 0.0);
    let scale = start.objective.abs();
    for (tol, stops) in [(1.01 * delta / scale, true), (0.99 * delta / scale, false)] {
        let ga = GradientAscent {
            step,
            stopping: stopping(2, 0.0, tol),
        };
        let fit = ga.fit(&problem, &theta0).unwrap();
        assert_eq!(fit.iterations == 1, stops, "tolerance {tol}: {fit:?}");
        assert_eq!(
            fit.history[0].log_likelihood,
            problem.evaluate(&first).unwrap().objective
        );
    }
}

#[test]
fn exponentiated_gradient_multiplies_by_the_exponential_and_halves_after_a_rejection() {
    let (mdp, phi) = (chain(), features());
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [1.0, 1.0];
    let start = problem.evaluate(&theta0).unwrap();
    // one small step: θ ⊙ exp(λ ∇ℓ), one evaluation more than at the start
    let one = ExponentiatedGradient {
        initial_step: 0.01,
        min_step: 0.01,
        stopping: stopping(1, 0.0, 0.0),
    };
    let fit = one.fit(&problem, &theta0).unwrap();
    assert_eq!((fit.iterations, fit.evaluations), (1, 2));
    assert!(fit.history[0].accepted);
    for k in 0..2 {
        let expected = theta0[k] * (0.01 * start.gradient[k]).exp();
        assert!(
            (fit.theta[k] - expected).abs() < 1e-15,
            "{k}: {} against {expected}",
            fit.theta[k]
        );
    }
    // a huge first step overshoots: rejected, halved, until updates raise the objective
    let big = ExponentiatedGradient {
        initial_step: 64.0,
        min_step: 1e-12,
        stopping: stopping(40, 0.0, 0.0),
    };
    let fit = big.fit(&problem, &theta0).unwrap();
    assert!(!fit.history[0].accepted, "{:?}", fit.history[0]);
    assert!(fit.history.iter().any(|s| s.accepted));
    assert_eq!(fit.history[0].step, 64.0);
    assert_doubles_and_halves(&fit);
    assert_eq!(fit.evaluations, fit.iterations + 1);
    assert_monotone(&fit, start.objective);
}

#[test]
fn exponentiated_gradient_does_not_count_an_update_that_leaves_the_weights_as_they_were() {
    // a step of 10⁻²⁰ multiplies every weight by exp(10⁻²⁰ · g) = 1 exactly: the trial is
    // the start, its objective no higher, and the step halves until it passes its minimum
    let mdp = chain();
    let phi = Features::state(3, 2, vec![1.0, 0.5, 1.0, 0.0, 0.5, 0.5]).unwrap();
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [0.3, 0.7];
    let start = problem.evaluate(&theta0).unwrap();
    assert!(start.grad_norm > 0.0);
    let eg = ExponentiatedGradient {
        initial_step: 1e-20,
        min_step: 1e-22,
        stopping: stopping(100, 0.0, 0.0),
    };
    let fit = eg.fit(&problem, &theta0).unwrap();
    assert_monotone(&fit, start.objective);
    assert_eq!(fit.history.len(), 7, "{:?}", fit.history);
    assert!(
        fit.history
            .iter()
            .all(|s| !s.accepted && s.log_likelihood == start.objective)
    );
    assert_eq!(fit.theta, theta0);
    assert!(fit.converged);
}

#[test]
fn lbfgs_starts_with_a_step_of_one_over_the_gradient_norm_and_restarts_from_the_gradient() {
    // features ten times larger: gradients above 1 long enough for restarts to show
    let mdp = chain();
    let phi = scaled_features(10.0);
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [-0.1, 0.0];
    let start = problem.evaluate(&theta0).unwrap();
    assert!(start.grad_norm > 1.0, "{}", start.grad_norm);
    let base = |norm: f64| (1.0 / norm).min(1.0);
    for (memory, limit) in [(1, 2), (3, 2), (2, 3)] {
        let lbfgs = Lbfgs {
            memory,
            max_line_search: limit,
            stopping: stopping(60, 1e-10, 0.0),
        };
        let fit = lbfgs.fit(&problem, &theta0).unwrap();
        let tag = format!("memory {memory}, line search {limit}: {:?}", fit.history);
        assert!(
            fit.evaluations > fit.iterations && fit.evaluations <= limit * fit.iterations + 1,
            "{tag}"
        );
        assert_monotone(&fit, start.objective);
        let expect = |first: f64, s: &FitStep| searched_from(first, s, limit);
        assert!(expect(base(start.grad_norm), &fit.history[0]), "{tag}");
        let (mut restarts, mut quasi_newton) = (0, 0);
        for w in fit.history.windows(2) {
            if w[0].accepted {
                // the update just taken gave a curvature pair (the objective is strictly
                // concave): the next line search starts at 1
                quasi_newton += usize::from(base(w[0].grad_norm) < 1.0);
                assert!(expect(1.0, &w[1]), "{tag}");
            } else {
                // after a rejection the pairs are dropped: the next line search starts
                // from the gradient again, with the first update's size
                restarts += usize::from(base(w[0].grad_norm) < 1.0);
                assert!(expect(base(w[0].grad_norm), &w[1]), "{tag}");
            }
        }
        assert!(restarts > 0 && quasi_newton > 0, "{tag}");
        assert!(fit.evaluation.objective > start.objective, "{tag}");
    }
}

#[test]
fn lbfgs_keeps_the_curvature_pairs_of_tiny_updates() {
    // features 10⁷ times larger: from 10⁻⁷ the updates are of 10⁻⁷ and less while the
    // gradient stays above 1; the objective is strictly concave, so every update's pair
    // (s, y) has s·y > 0 and is kept, and the next line search starts at 1, not at
    // 1 / ‖g‖ as without pairs
    let mdp = chain();
    let phi = scaled_features(1e7);
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [-1e-7, 0.0];
    let start = problem.evaluate(&theta0).unwrap();
    let lbfgs = Lbfgs {
        stopping: stopping(40, 1e-3, 0.0),
        ..Lbfgs::default()
    };
    let fit = lbfgs.fit(&problem, &theta0).unwrap();
    assert_monotone(&fit, start.objective);
    let mut checked = 0;
    for w in fit.history.windows(2) {
        if w[0].accepted && w[1].accepted && w[0].grad_norm > 1.0 {
            assert!(searched_from(1.0, &w[1], lbfgs.max_line_search), "{w:?}");
            checked += 1;
        }
    }
    assert!(checked >= 3, "{checked} updates after an update: {:?}", fit.history);
}

#[test]
fn lbfgs_keeps_the_curvature_pair_of_an_update_where_the_gradient_barely_changes() {
    // far out on the step-cost weight the soft policy is greedy to within e⁻²⁵: the first
    // update (a step of length 1) changes the gradient by about 10⁻¹⁰ while it stays
    // above 1; its pair has s·y > 0 and is kept all the same, so the next line search
    // starts at 1 and not at 1 / ‖g‖
    let mdp = chain();
    let phi = scaled_features(10.0);
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta0 = [3.5, 0.0];
    let start = problem.evaluate(&theta0).unwrap();
    let lbfgs = Lbfgs {
        stopping: stopping(2, 0.0, 0.0),
        ..Lbfgs::default()
    };
    let fit = lbfgs.fit(&problem, &theta0).unwrap();
    let h = &fit.history;
    let tag = format!("start {start:?}: {h:?}");
    assert_monotone(&fit, start.objective);
    assert!(h[0].accepted && h[0].step == 1.0 / start.grad_norm, "{tag}");
    let theta1: Vec<f64> = theta0
        .iter()
        .zip(&start.gradient)
        .map(|(t, g)| t + h[0].step * g)
        .collect();
    let after = problem.evaluate(&theta1).unwrap();
    let y = start
        .gradient
        .iter()
        .zip(&after.gradient)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(y > 0.0 && y < 1e-8 && after.grad_norm > 1.0, "change {y}, {tag}");
    assert!(searched_from(1.0, &h[1], lbfgs.max_line_search), "{tag}");
}

#[test]
fn lbfgs_refuses_a_first_step_that_lowers_the_log_likelihood_by_less_than_its_margin() {
    // With the features scaled by c the objective is ℓ(cθ), ℓ that of `features()`, and
    // L-BFGS's first trial from 0 (the gradient c·g times 1 / (c‖g‖)) lands where ℓ is at
    // c·ĝ. Choose c past the point where ℓ along ĝ falls back to its start, so that the
    // trial lowers the objective by less than the Armijo margin 10⁻⁴ · step · slope
    // (= 10⁻⁴ · c‖g‖): a line search that compares against the start minus the margin
    // keeps it; the rule refuses it and halves.
    let mdp = chain();
    let params = MaxEntParams::new(6);
    let phi1 = features();
    let unit = MaxEntProblem::new(&mdp, &phi1, &demos(), &params).unwrap();
    let start = unit.evaluate(&[0.0, 0.0]).unwrap();
    let g = &start.gradient;
    let along = |r: f64| {
        let theta: Vec<f64> = g.iter().map(|x| r * x / start.grad_norm).collect();
        unit.evaluate(&theta).unwrap().objective - start.objective
    };
    // the change at c, less half the margin at c: positive just past 0, negative far out
    let below_by_half_a_margin = |r: f64| along(r) + 0.5e-4 * r * start.grad_norm;
    let (mut lo, mut hi) = (1e-3, 1.0);
    while below_by_half_a_margin(hi) > 0.0 {
        hi *= 2.0;
        assert!(hi < 1e6, "the objective does not fall along the gradient");
    }
    assert!(below_by_half_a_margin(lo) > 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if below_by_half_a_margin(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let c = hi;
    let margin = 1e-4 * c * start.grad_norm;
    assert!(
        along(c) < 0.0 && along(c) > -margin,
        "change {} at c = {c}, margin {margin}",
        along(c)
    );
    assert!(c * start.grad_norm > 1.0, "the first step is 1 / ‖g‖ only above 1");

    let phi = scaled_features(c);
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &params).unwrap();
    let first = problem.evaluate(&[0.0, 0.0]).unwrap();
    let lbfgs = Lbfgs {
        stopping: stopping(1, 0.0, 0.0),
        ..Lbfgs::default()
    };
    let fit = lbfgs.fit(&problem, &[0.0, 0.0]).unwrap();
    let step0 = 1.0 / first.grad_norm;
    let s = &fit.history[0];
    assert!(s.accepted && s.step < step0, "{:?} (first trial {step0})", fit.history);
    assert_monotone(&fit, first.objective);
}

#[test]
fn a_soft_policy_keeps_its_goal_and_the_problem_s_values() {
    let (mdp, phi) = (chain(), features());
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &MaxEntParams::new(6)).unwrap();
    let theta = [0.7, -0.3];
    for goal in [None, Some(StateId(2)), Some(StateId(1))] {
        let pi = problem.soft_policy(&theta, goal).unwrap();
        assert_eq!(pi.goal(), goal);
        let values = problem.values(&theta, goal, 6).unwrap();
        for (k, row) in values.iter().enumerate() {
            let v = pi.values(k);
            assert_eq!(v.len(), 3);
            for (a, b) in v.iter().zip(row) {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                    "goal {goal:?}, k {k}: {a} against {b}"
                );
            }
        }
        // V_6 of the start is not 0: the values are those of the rewards
        assert!(pi.values(6)[0].abs() > 1e-3);
        // elsewhere than at a goal the policy is not uniform
        let s0 = pi.steps_to_go(6);
        assert!((s0.prob(StateId(0), hirl_mdp::ActionId::new(0)) - 0.5).abs() > 1e-3);
        if let Some(g) = goal {
            // at its goal it is uniform over the actions
            for k in 1..=6 {
                let row: Vec<f64> = (0..2)
                    .map(|a| pi.steps_to_go(k).prob(g, hirl_mdp::ActionId::new(a)))
                    .collect();
                assert_eq!(row, vec![0.5, 0.5], "goal {g:?}, k {k}");
            }
            // and no sample starts where the episode has ended
            let e = pi.sample(&mdp, g, &mut hirl_mdp::rng_stream(1, 0)).unwrap_err();
            assert!(
                matches!(e, MaxEntError::DemoStartsAtEnd { state, .. } if state == g),
                "{e}"
            );
        }
    }
    // values of hundreds of nats: the policy is still a distribution, and stays where the
    // rewards are
    let rich = problem.soft_policy(&[-100.0, 0.0], None).unwrap();
    assert!(rich.values(6)[0] > 500.0, "{}", rich.values(6)[0]);
    let stay = rich.steps_to_go(6).prob(StateId(1), hirl_mdp::ActionId::new(0));
    assert!(stay > 1.0 - 1e-9, "{stay}");
    let ending = chain_with_terminal([false, false, true]);
    let pi = hirl_maxent::SoftPolicy::new(&ending, &phi, &theta, &MaxEntParams::new(6), None).unwrap();
    let e = pi
        .sample(&ending, StateId(2), &mut hirl_mdp::rng_stream(1, 0))
        .unwrap_err();
    assert!(matches!(e, MaxEntError::DemoStartsAtEnd { .. }), "{e}");
    let d = pi.sample(&ending, StateId(0), &mut hirl_mdp::rng_stream(1, 0)).unwrap();
    assert_eq!(d.states().first(), Some(&StateId(0)));
}

#[test]
fn a_problem_says_what_it_holds_and_counts_discounted_visits() {
    let (mdp, phi) = (chain(), features());
    let gamma = 0.5;
    let params = MaxEntParams {
        discount: gamma,
        ..MaxEntParams::new(6)
    };
    let problem = MaxEntProblem::new(&mdp, &phi, &demos(), &params).unwrap();
    assert_eq!((problem.n_features(), problem.n_demonstrations()), (2, 3));
    // padded to the common horizon
    assert_eq!((0..3).map(|i| problem.horizon_of(i)).collect::<Vec<_>>(), vec![6, 6, 6]);
    // the mean over the three paths of Σ_t γ^t [s_t = s]: 0 → 1 → 2 twice and
    // 0 → 1 → 0 → 1 → 2 once
    let v = problem.empirical_visitation();
    let g2 = gamma * gamma;
    assert!((v[0] - (3.0 + g2) / 3.0).abs() < 1e-15, "{v:?}");
    assert!((v[1] - (3.0 * gamma + gamma * g2) / 3.0).abs() < 1e-15, "{v:?}");
    assert!(v[2] > 0.0, "{v:?}");
}
