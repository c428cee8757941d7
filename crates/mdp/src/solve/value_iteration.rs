//! Value iteration.

use super::{Sweeper, bellman_max, check_iterate};
use crate::error::{MdpError, Result, check_positive, check_range};
use crate::model::Mdp;
use crate::policy::{DeterministicPolicy, greedy_policy};

/// Parameters of value iteration: `V_{k+1}(s) = max_a [R(s,a) + γ Σ P(s'|s,a) V_k(s')]`,
/// stopped when the sup-norm residual `‖V_{k+1} − V_k‖∞` is at most `epsilon`.
///
/// Sweeps are Jacobi sweeps (every state reads the previous iterate), run on several
/// threads for large models; the result does not depend on the number of threads. States
/// whose successors did not change in the last sweep are skipped, which changes the work
/// but not a bit of the result (see [`ValueIteration::skip_settled`]).
///
/// # Example
/// ```
/// use hirl_mdp::{FiniteMdp, ValueIteration};
///
/// // state 0 --(reward 1)--> state 1 --(reward 1)--> terminal state 2
/// let mut b = FiniteMdp::builder(3, 1);
/// b.transition(0, 0, 1, 1.0, 1.0).transition(1, 0, 2, 1.0, 1.0).terminal(2).initial_state(0);
/// let mdp = b.build()?;
/// let sol = ValueIteration::new(0.5).epsilon(1e-12).solve(&mdp)?;
/// assert!(sol.converged);
/// assert!((sol.values[0] - 1.5).abs() < 1e-12);
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
///
/// # Complexity
/// O(number of transitions) per iteration; with `γ < 1` at most
/// `log(ε (1−γ) / R_max) / log γ` iterations.
///
/// # Reference
/// Bellman (1957); Puterman, *Markov Decision Processes* (1994), §6.3.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueIteration {
    /// Discount factor, in `[0, 1]`.
    pub gamma: f64,
    /// Stop when the sup-norm residual is at most this (> 0).
    pub epsilon: f64,
    /// Give up after this many sweeps (≥ 1), reporting `converged: false`.
    pub max_iterations: usize,
    /// Skip the update of states whose successors did not change in the last sweep (their
    /// value cannot change). The iterates are bit-identical either way; `false` is for
    /// checking that.
    pub skip_settled: bool,
}

impl Default for ValueIteration {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            epsilon: 1e-8,
            max_iterations: 100_000,
            skip_settled: true,
        }
    }
}

/// The result of [`ValueIteration::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct ValueSolution {
    /// The last iterate `V_k`, one value per state (0 in terminal states).
    pub values: Vec<f64>,
    /// The greedy policy for `values` (first maximising action; `None` in terminal states).
    pub policy: DeterministicPolicy,
    /// Number of sweeps done.
    pub iterations: usize,
    /// `‖V_k − V_{k−1}‖∞` of the last sweep.
    pub residual: f64,
    /// Whether `residual <= epsilon`.
    pub converged: bool,
}

impl ValueIteration {
    /// Value iteration with discount `gamma` and the default tolerance (1e-8) and
    /// iteration limit (100 000).
    pub fn new(gamma: f64) -> Self {
        Self {
            gamma,
            ..Self::default()
        }
    }

    /// Sets the stopping tolerance.
    pub fn epsilon(mut self, epsilon: f64) -> Self {
        self.epsilon = epsilon;
        self
    }

    /// Sets the iteration limit.
    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`MdpError::InvalidParameter`] naming the parameter out of range.
    pub fn check(&self) -> Result<()> {
        check_range("gamma", self.gamma, 0.0, 1.0, "must be in [0, 1]")?;
        check_positive("epsilon", self.epsilon)?;
        if self.max_iterations == 0 {
            return Err(MdpError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                expected: "must be >= 1",
            });
        }
        Ok(())
    }

    /// Runs value iteration from `V_0 = 0`.
    ///
    /// # Errors
    /// Invalid parameters; [`MdpError::NonFiniteIterate`] when a value becomes infinite or
    /// NaN (rewards too large for `f64`). Non-convergence is not an error: see
    /// [`ValueSolution::converged`].
    pub fn solve<M: Mdp + ?Sized>(&self, model: &M) -> Result<ValueSolution> {
        self.solve_from(model, vec![0.0; model.n_states()])
    }

    /// Runs value iteration from the given initial values (terminal entries are ignored).
    ///
    /// # Errors
    /// Invalid parameters, initial values of the wrong length or not finite;
    /// [`MdpError::NonFiniteIterate`] when a value becomes infinite or NaN.
    pub fn solve_from<M: Mdp + ?Sized>(&self, model: &M, initial: Vec<f64>) -> Result<ValueSolution> {
        self.check()?;
        let n = model.n_states();
        if initial.len() != n {
            return Err(MdpError::Length {
                what: "initial values",
                expected: n,
                found: initial.len(),
            });
        }
        if let Some((s, &v)) = initial.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(MdpError::NonFiniteValue {
                what: "initial value",
                state: crate::StateId::new(s),
                value: v,
            });
        }
        let mut v = initial;
        for (s, x) in v.iter_mut().enumerate() {
            if model.is_terminal(crate::StateId::new(s)) {
                *x = 0.0;
            }
        }
        let mut next = v.clone();
        let gamma = self.gamma;
        let mut residual = f64::INFINITY;
        let mut iterations = 0;
        let mut sweeper = if self.skip_settled {
            Sweeper::tracking()
        } else {
            Sweeper::dense()
        };
        while iterations < self.max_iterations {
            residual = sweeper.sweep(model, &v, &mut next, |s, old| bellman_max(model, s, gamma, old));
            std::mem::swap(&mut v, &mut next);
            iterations += 1;
            if residual == f64::INFINITY {
                check_iterate("value iteration", iterations, &v)?;
            }
            if residual <= self.epsilon {
                break;
            }
        }
        let policy = greedy_policy(model, &v, gamma);
        Ok(ValueSolution {
            values: v,
            policy,
            iterations,
            residual,
            converged: residual <= self.epsilon,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FiniteMdp;

    #[test]
    fn values_that_overflow_are_an_error_not_convergence() {
        // V_1 = 1e308; V_2 = 1e308 + 0.99 · 1e308 is beyond the largest f64
        let mut b = FiniteMdp::builder(1, 1);
        b.transition(0, 0, 0, 1.0, 1e308);
        let mdp = b.build().unwrap();
        for skip_settled in [true, false] {
            let vi = ValueIteration {
                skip_settled,
                ..ValueIteration::new(0.99)
            };
            assert_eq!(
                vi.solve(&mdp).unwrap_err().to_string(),
                "value iteration: the value of state 0 is inf after sweep 2: \
                 the rewards are too large for the values to stay finite"
            );
        }
    }
}
