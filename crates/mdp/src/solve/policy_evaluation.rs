//! Policy evaluation, iterative and exact.

use super::{Sweeper, check_iterate};
use crate::StateId;
use crate::error::{MdpError, Result, check_positive, check_range};
use crate::model::Mdp;
use crate::policy::Policy;
use nalgebra::{DMatrix, DVector};

/// Largest model [`evaluate_policy_exact`] accepts: a dense `S × S` system.
pub const DENSE_LIMIT: usize = 4_096;

/// Refuses a dense `n × n` system for `what` past [`DENSE_LIMIT`].
pub(crate) fn check_dense(what: &'static str, n: usize) -> Result<()> {
    if n > DENSE_LIMIT {
        return Err(MdpError::TooLarge {
            what,
            n,
            limit: DENSE_LIMIT,
        });
    }
    Ok(())
}

/// Iterative policy evaluation: `V_{k+1}(s) = Σ_a π(a|s) [R(s,a) + γ Σ P(s'|s,a) V_k(s')]`
/// until `‖V_{k+1} − V_k‖∞ ≤ epsilon`.
///
/// # Example
/// ```
/// use hirl_mdp::{FiniteMdp, PolicyEvaluation, StochasticPolicy};
///
/// // one state that loops with reward 1: V = 1 / (1 - γ)
/// let mut b = FiniteMdp::builder(1, 1);
/// b.transition(0, 0, 0, 1.0, 1.0);
/// let mdp = b.build()?;
/// let pi = StochasticPolicy::uniform(&mdp);
/// let ev = PolicyEvaluation::new(0.9).epsilon(1e-12).evaluate(&mdp, &pi)?;
/// assert!((ev.values[0] - 10.0).abs() < 1e-9);
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
///
/// # Complexity
/// O(number of transitions) per iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyEvaluation {
    /// Discount factor, in `[0, 1]`.
    pub gamma: f64,
    /// Stop when the sup-norm change is at most this.
    pub epsilon: f64,
    /// Iteration limit.
    pub max_iterations: usize,
}

/// The result of [`PolicyEvaluation::evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// `V^π`, one value per state.
    pub values: Vec<f64>,
    /// Number of sweeps.
    pub iterations: usize,
    /// Sup-norm change of the last sweep.
    pub residual: f64,
    /// Whether `residual <= epsilon`.
    pub converged: bool,
}

impl PolicyEvaluation {
    /// Evaluation with discount `gamma`, tolerance 1e-10 and at most 1 000 000 sweeps.
    pub fn new(gamma: f64) -> Self {
        Self {
            gamma,
            epsilon: 1e-10,
            max_iterations: 1_000_000,
        }
    }

    /// Sets the tolerance.
    pub fn epsilon(mut self, epsilon: f64) -> Self {
        self.epsilon = epsilon;
        self
    }

    /// Sets the iteration limit.
    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Evaluates `policy` on `model`.
    ///
    /// # Errors
    /// Invalid parameters; a policy that does not fit the model (see [`Policy::check`]);
    /// [`MdpError::NonFiniteIterate`] when a value becomes infinite or NaN.
    pub fn evaluate<M: Mdp + ?Sized, P: Policy + Sync>(&self, model: &M, policy: &P) -> Result<Evaluation> {
        check_range("gamma", self.gamma, 0.0, 1.0, "must be in [0, 1]")?;
        check_positive("epsilon", self.epsilon)?;
        policy.check(model)?;
        let n = model.n_states();
        let gamma = self.gamma;
        let (mut v, mut next) = (vec![0.0; n], vec![0.0; n]);
        let (mut residual, mut iterations) = (f64::INFINITY, 0);
        let mut sweeper = Sweeper::tracking();
        while iterations < self.max_iterations {
            residual = sweeper.sweep(model, &v, &mut next, |s, old| {
                let mut acc = 0.0;
                policy.for_each_action(s, |a, p| acc += p * model.backup(s, a, gamma, old));
                acc
            });
            std::mem::swap(&mut v, &mut next);
            iterations += 1;
            if residual == f64::INFINITY {
                check_iterate("policy evaluation", iterations, &v)?;
            }
            if residual <= self.epsilon {
                break;
            }
        }
        Ok(Evaluation {
            values: v,
            iterations,
            residual,
            converged: residual <= self.epsilon,
        })
    }
}

/// Exact policy evaluation: solves `(I − γ P_π) V = R_π` by LU decomposition, where
/// `P_π` leaves out transitions that end the episode and terminal states have `V = 0`.
///
/// # Errors
/// Invalid `gamma`, a policy that does not fit the model, more than [`DENSE_LIMIT`]
/// states, or a singular system ([`MdpError::Singular`], e.g. `γ = 1` with a policy that
/// never ends).
///
/// # Complexity
/// O(S³) time, O(S²) memory.
pub fn evaluate_policy_exact<M: Mdp + ?Sized, P: Policy>(model: &M, policy: &P, gamma: f64) -> Result<Vec<f64>> {
    check_range("gamma", gamma, 0.0, 1.0, "must be in [0, 1]")?;
    policy.check(model)?;
    let n = model.n_states();
    check_dense("exact policy evaluation", n)?;
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for s in StateId::all(n) {
        if model.is_terminal(s) {
            continue;
        }
        policy.for_each_action(s, |act, p| {
            for t in model.transitions(s, act) {
                b[s.index()] += p * t.prob * t.reward;
                if !t.done && !model.is_terminal(t.next) {
                    a[(s.index(), t.next.index())] -= gamma * p * t.prob;
                }
            }
        });
    }
    let x = a.lu().solve(&b).ok_or(MdpError::Singular {
        what: "policy evaluation",
    })?;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(MdpError::Singular {
            what: "policy evaluation",
        });
    }
    Ok(x.iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{chain, paying_loop};

    #[test]
    fn dense_systems_are_refused_only_past_the_limit() {
        assert_eq!(check_dense("x", DENSE_LIMIT), Ok(()));
        assert_eq!(
            check_dense("x", DENSE_LIMIT + 1),
            Err(MdpError::TooLarge {
                what: "x",
                n: DENSE_LIMIT + 1,
                limit: DENSE_LIMIT
            })
        );
        // a model one state past the limit is refused before anything is allocated
        let n = DENSE_LIMIT + 1;
        let (m, policy) = chain(n, -1.0);
        assert_eq!(
            evaluate_policy_exact(&m, &policy, 0.9),
            Err(MdpError::TooLarge {
                what: "exact policy evaluation",
                n,
                limit: DENSE_LIMIT
            })
        );
    }

    #[test]
    fn iterative_evaluation_counts_its_sweeps_and_stops_at_the_tolerance_or_the_limit() {
        // one state that pays 1 and stays: v_k = 2 (1 − 2^−k), a residual of 2^{1−k} after sweep k
        let m = paying_loop(1.0);
        let policy = crate::StochasticPolicy::uniform(&m);
        let e = PolicyEvaluation::new(0.5).epsilon(1e-3).evaluate(&m, &policy).unwrap();
        assert_eq!((e.iterations, e.converged, e.residual), (11, true, 2f64.powi(-10)));
        assert_eq!(e.values, [2.0 * (1.0 - 2f64.powi(-11))]);
        let e = PolicyEvaluation::new(0.5)
            .max_iterations(5)
            .evaluate(&m, &policy)
            .unwrap();
        assert_eq!((e.iterations, e.converged, e.residual), (5, false, 2f64.powi(-4)));
        assert_eq!(e.values, [1.9375]);
        // values that leave the range of f64 are an error naming the sweep
        let m = paying_loop(1e308);
        let e = PolicyEvaluation::new(1.0).evaluate(&m, &policy).unwrap_err();
        assert!(matches!(e, MdpError::NonFiniteIterate { sweep: 2, .. }), "{e}");
    }
}
