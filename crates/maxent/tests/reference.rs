//! The reference problem of `../shared/peers` (`fixtures/maxent/maxent_grid32.json`): the
//! gradient at zero weights and the weights after the reference's 50 fixed steps, with both
//! kernels.

use hirl_maxent::{GradientAscent, Kernel, MaxEntProblem, Stopping, TableProblem, parse_table_problem};
use std::path::PathBuf;

fn load() -> TableProblem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/maxent/maxent_grid32.json");
    parse_table_problem(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn check_kernel(kernel: Kernel) {
    let p = load();
    let reference = p.reference.clone().unwrap();
    let params = p.params().kernel(kernel);
    let problem = MaxEntProblem::new(&p.model, &p.features, &p.demonstrations, &params).unwrap();
    assert_eq!(problem.uses_fast_kernel(), kernel != Kernel::LogSpace);
    let k = p.features.n_features();
    let at0 = problem.evaluate(&vec![0.0; k]).unwrap();
    // the reference's values fit in plain doubles; Kernel::Extended forces extended range
    assert_eq!(at0.extended_range, vec![kernel == Kernel::Extended]);
    for (i, (g, r)) in at0.gradient.iter().zip(&reference.grad_at_w0).enumerate() {
        assert!((g - r).abs() <= 1e-8 * r.abs(), "{kernel:?}: gradient {i}: {g} vs {r}");
    }
    let stopping = Stopping {
        max_iterations: reference.iters,
        gradient_tolerance: 0.0,
        ll_tolerance: 0.0,
    };
    let fit = GradientAscent {
        step: reference.lr,
        stopping,
    }
    .fit(&problem, &vec![0.0; k])
    .unwrap();
    assert_eq!(fit.iterations, 50);
    assert!(!fit.converged);
    for (i, (w, r)) in fit.theta.iter().zip(&reference.w_final).enumerate() {
        assert!((w - r).abs() <= 1e-6, "{kernel:?}: weight {i}: {w} vs {r}");
    }
}

#[test]
fn fast_kernel_reproduces_the_reference_gradient_and_weights() {
    check_kernel(Kernel::Auto);
}

#[test]
fn extended_range_kernel_reproduces_the_reference_gradient_and_weights() {
    check_kernel(Kernel::Extended);
}

#[test]
fn log_space_kernel_reproduces_the_reference_gradient_and_weights() {
    check_kernel(Kernel::LogSpace);
}

#[test]
fn stationary_policy_reuse_changes_nothing_beyond_rounding() {
    let p = load();
    let w = p.reference.clone().unwrap().w_final;
    let on = MaxEntProblem::new(&p.model, &p.features, &p.demonstrations, &p.params()).unwrap();
    let off_params = p.params().stationarity_tolerance(-1.0);
    let off = MaxEntProblem::new(&p.model, &p.features, &p.demonstrations, &off_params).unwrap();
    let (a, b) = (on.evaluate(&w).unwrap(), off.evaluate(&w).unwrap());
    let k = a.stationary_at[0].expect("the learned reward reaches a stationary policy within the horizon");
    assert!(k < p.horizon, "{k}");
    assert_eq!(b.stationary_at, vec![None]);
    for (x, y) in a.gradient.iter().zip(&b.gradient) {
        assert!((x - y).abs() <= 1e-10 * y.abs().max(1.0), "{x} vs {y}");
    }
    assert!((a.log_likelihood - b.log_likelihood).abs() < 1e-9);
}
