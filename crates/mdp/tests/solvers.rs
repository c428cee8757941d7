//! The planners on models small enough to solve by hand: sweep counts, limits and
//! tolerances, temperatures, final values, and the settings they refuse.

use hirl_mdp::{
    ActionId, FiniteMdp, MdpError, SoftValueIteration, StateId, ValueIteration, log_sum_exp,
    soft_value_iteration_finite,
};

/// State 0 chooses among `k` actions, action `a` paying `a / 10` and ending in the
/// terminal state 1.
fn bandit(k: usize) -> FiniteMdp {
    let mut b = FiniteMdp::builder(2, k);
    for a in 0..k {
        b.transition(0, a, 1, 1.0, a as f64 / 10.0);
    }
    b.terminal(1);
    b.build().unwrap()
}

/// One state that pays `reward` and stays.
fn paying_loop(reward: f64) -> FiniteMdp {
    let mut b = FiniteMdp::builder(1, 1);
    b.transition(0, 0, 0, 1.0, reward);
    b.build().unwrap()
}

#[test]
fn the_soft_maximum_has_the_temperature_inside_and_out_for_any_number_of_actions() {
    let tau = 0.5;
    // 40 actions take another path through the code than 3
    for k in [3, 40] {
        let m = bandit(k);
        let sol = SoftValueIteration::new(0.9, tau).epsilon(1e-12).solve(&m).unwrap();
        let v = tau * log_sum_exp((0..k).map(|a| a as f64 / 10.0 / tau));
        assert!(
            (sol.values[0] - v).abs() < 1e-12,
            "{k} actions: {} against {v}",
            sol.values[0]
        );
        assert_eq!(sol.values[1], 0.0);
        for a in 0..k {
            let p = ((a as f64 / 10.0 - v) / tau).exp();
            assert!((sol.policy.prob(StateId(0), ActionId::new(a)) - p).abs() < 1e-12);
        }
    }
}

#[test]
fn soft_value_iteration_counts_its_sweeps_and_stops_at_the_tolerance_or_the_limit() {
    // one action: the soft maximum is the backup, v_k = 2 (1 − 2^−k), a residual of 2^{1−k}
    let m = paying_loop(1.0);
    let sol = SoftValueIteration::new(0.5, 0.3).epsilon(1e-3).solve(&m).unwrap();
    assert_eq!((sol.iterations, sol.converged), (11, true));
    assert!(
        (sol.residual - 2f64.powi(-10)).abs() < 1e-12 && (sol.values[0] - 2.0 * (1.0 - 2f64.powi(-11))).abs() < 1e-12
    );
    let capped = SoftValueIteration {
        max_iterations: 5,
        ..SoftValueIteration::new(0.5, 0.3)
    };
    let sol = capped.solve(&m).unwrap();
    assert_eq!((sol.iterations, sol.converged), (5, false));
    assert!((sol.values[0] - 1.9375).abs() < 1e-12);
    // at τ = 1 the second sweep leaves the range of f64; at τ = 0.3 already the first,
    // whose backup 1e308 is divided by τ
    let e = SoftValueIteration::new(1.0, 1.0)
        .solve(&paying_loop(1e308))
        .unwrap_err();
    assert!(matches!(e, MdpError::NonFiniteIterate { sweep: 2, .. }), "{e}");
    let e = SoftValueIteration::new(1.0, 0.3)
        .solve(&paying_loop(1e308))
        .unwrap_err();
    assert!(matches!(e, MdpError::NonFiniteIterate { sweep: 1, .. }), "{e}");
}

#[test]
fn finite_horizon_soft_values_start_from_the_final_values_at_any_temperature() {
    // 0 chooses: action 0 to the live state 1 (paying 0), action 1 to the terminal state 2
    // (paying 1); state 1 stays with reward 0
    let mut b = FiniteMdp::builder(3, 2);
    b.transition(0, 0, 1, 1.0, 0.0).transition(0, 1, 2, 1.0, 1.0);
    b.transition(1, 0, 1, 1.0, 0.0).terminal(2);
    let m = b.build().unwrap();
    let (tau, gamma) = (0.5, 0.9);
    let sol = soft_value_iteration_finite(&m, 1, tau, gamma, Some(&[7.0, 3.0, 5.0])).unwrap();
    // the terminal state's final value is 0 whatever is given
    assert_eq!(sol.values[1], [7.0, 3.0, 0.0]);
    let v0 = tau * log_sum_exp([gamma * 3.0 / tau, 1.0 / tau]);
    assert!(
        (sol.values[0][0] - v0).abs() < 1e-12,
        "{} against {v0}",
        sol.values[0][0]
    );
    assert!((sol.values[0][1] - gamma * 3.0).abs() < 1e-12);
    assert_eq!(sol.values[0][2], 0.0);
    let p = ((1.0 - v0) / tau).exp();
    assert!((sol.policies[0].prob(StateId(0), ActionId(1)) - p).abs() < 1e-12);
    assert_eq!(
        soft_value_iteration_finite(&m, 1, tau, gamma, Some(&[7.0, 3.0])).unwrap_err(),
        MdpError::Length {
            what: "final values",
            expected: 3,
            found: 2
        }
    );
    let e = soft_value_iteration_finite(&m, 1, tau, gamma, Some(&[7.0, f64::NAN, 0.0])).unwrap_err();
    assert!(
        matches!(e, MdpError::NonFiniteValue { what: "final value", state: StateId(1), value } if value.is_nan()),
        "{e}"
    );
}

#[test]
fn value_iteration_keeps_its_limit_and_refuses_bad_settings() {
    let m = paying_loop(1.0);
    let sol = ValueIteration::new(0.5).max_iterations(3).solve(&m).unwrap();
    assert_eq!((sol.iterations, sol.converged, sol.values[0]), (3, false, 1.75));
    for (vi, name) in [
        (ValueIteration::new(1.5), "gamma"),
        (ValueIteration::new(-0.1), "gamma"),
        (ValueIteration::new(0.5).epsilon(0.0), "epsilon"),
        (ValueIteration::new(0.5).max_iterations(0), "max_iterations"),
    ] {
        let e = vi.solve(&m).unwrap_err();
        assert!(
            matches!(e, MdpError::InvalidParameter { name: n, .. } if n == name),
            "{e}"
        );
        assert_eq!(vi.check().unwrap_err(), e);
    }
}
