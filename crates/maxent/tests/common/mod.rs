//! Checks of an optimiser's history that several test files make.

use hirl_maxent::Fit;

/// Accepted updates raise the objective above the best so far and rejected ones do not;
/// the fit ends at the best, from the objective `start` at its first weights.
pub fn assert_monotone(fit: &Fit, start: f64) {
    let mut best = start;
    for s in &fit.history {
        if s.accepted {
            assert!(s.log_likelihood > best, "{s:?} after {best}");
            best = s.log_likelihood;
        } else {
            // a trial that left the finite range is reported at −∞ (or its norm as NaN)
            assert!(s.log_likelihood <= best, "{s:?} after {best}");
        }
    }
    assert_eq!(fit.evaluation.objective, best);
}

/// Exponentiated gradient's step rule: the step doubles after an accepted update and
/// halves after a rejected one.
pub fn assert_doubles_and_halves(fit: &Fit) {
    for w in fit.history.windows(2) {
        let expect = if w[0].accepted {
            w[0].step * 2.0
        } else {
            w[0].step / 2.0
        };
        assert_eq!(w[1].step, expect, "{w:?}");
    }
}
