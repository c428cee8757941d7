//! Soft (log-sum-exp) value iteration, discounted and finite-horizon.

use super::{Sweeper, check_iterate};
use crate::error::{MdpError, Result, check_positive, check_range};
use crate::model::Mdp;
use crate::policy::{QTable, StochasticPolicy, q_values};
use crate::{ActionId, StateId};

/// `log Σ exp(x)` over the finite-or-`-∞` values of `xs`, computed with the maximum
/// subtracted so that it neither overflows nor underflows. `-∞` for an empty input or
/// one that is all `-∞`.
pub fn log_sum_exp(xs: impl IntoIterator<Item = f64> + Clone) -> f64 {
    let m = xs.clone().into_iter().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    if m == f64::INFINITY {
        return m;
    }
    m + xs.into_iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// The soft maximum `τ log Σ_a exp(backup(s, a) / τ)` over the available actions of `s`.
#[inline]
fn soft_max<M: Mdp + ?Sized>(model: &M, s: StateId, gamma: f64, tau: f64, values: &[f64]) -> f64 {
    if model.is_terminal(s) {
        return 0.0;
    }
    let mut buf = [0.0f64; 32];
    let n_actions = model.n_actions();
    if n_actions <= buf.len() {
        let mut k = 0;
        for a in ActionId::all(n_actions) {
            if model.is_available(s, a) {
                buf[k] = model.backup(s, a, gamma, values) / tau;
                k += 1;
            }
        }
        tau * log_sum_exp(buf[..k].iter().copied())
    } else {
        let qs: Vec<f64> = model
            .actions(s)
            .map(|a| model.backup(s, a, gamma, values) / tau)
            .collect();
        tau * log_sum_exp(qs.iter().copied())
    }
}

/// Discounted soft value iteration:
/// `V(s) = τ log Σ_a exp(Q(s,a)/τ)`, `Q(s,a) = R(s,a) + γ Σ P(s'|s,a) V(s')`,
/// policy `π(a|s) = exp((Q(s,a) − V(s))/τ)`.
///
/// As `τ → 0` the soft maximum tends to the maximum and the solution to that of
/// [`ValueIteration`](crate::ValueIteration): `V_hard ≤ V_soft ≤ V_hard + τ log|A| / (1−γ)`.
///
/// # Complexity
/// O(number of transitions) per iteration.
///
/// # Reference
/// Ziebart, *Modeling purposeful adaptive behavior with the principle of maximum causal
/// entropy* (2010), ch. 6; Haarnoja et al. (2017) for the temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftValueIteration {
    /// Discount factor, in `[0, 1]`.
    pub gamma: f64,
    /// Temperature τ > 0.
    pub temperature: f64,
    /// Stop when the sup-norm residual is at most this.
    pub epsilon: f64,
    /// Iteration limit.
    pub max_iterations: usize,
}

/// The result of [`SoftValueIteration::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct SoftSolution {
    /// Soft values.
    pub values: Vec<f64>,
    /// Soft Q-values of `values`.
    pub q: QTable,
    /// The soft-optimal policy `exp((Q − V)/τ)`.
    pub policy: StochasticPolicy,
    /// Sweeps done.
    pub iterations: usize,
    /// Sup-norm residual of the last sweep.
    pub residual: f64,
    /// Whether `residual <= epsilon`.
    pub converged: bool,
}

impl SoftValueIteration {
    /// Soft value iteration with discount `gamma` and temperature `temperature`,
    /// tolerance 1e-8, at most 100 000 sweeps.
    pub fn new(gamma: f64, temperature: f64) -> Self {
        Self {
            gamma,
            temperature,
            epsilon: 1e-8,
            max_iterations: 100_000,
        }
    }

    /// Sets the tolerance.
    pub fn epsilon(mut self, epsilon: f64) -> Self {
        self.epsilon = epsilon;
        self
    }

    /// Runs soft value iteration from `V = 0`.
    ///
    /// # Errors
    /// Invalid parameters; [`MdpError::NonFiniteIterate`] when a value becomes infinite or
    /// NaN.
    pub fn solve<M: Mdp + ?Sized>(&self, model: &M) -> Result<SoftSolution> {
        check_range("gamma", self.gamma, 0.0, 1.0, "must be in [0, 1]")?;
        check_positive("temperature", self.temperature)?;
        check_positive("epsilon", self.epsilon)?;
        let n = model.n_states();
        let (gamma, tau) = (self.gamma, self.temperature);
        let (mut v, mut next) = (vec![0.0; n], vec![0.0; n]);
        let (mut residual, mut iterations) = (f64::INFINITY, 0);
        let mut sweeper = Sweeper::tracking();
        while iterations < self.max_iterations {
            residual = sweeper.sweep(model, &v, &mut next, |s, old| soft_max(model, s, gamma, tau, old));
            std::mem::swap(&mut v, &mut next);
            iterations += 1;
            if residual == f64::INFINITY {
                check_iterate("soft value iteration", iterations, &v)?;
            }
            if residual <= self.epsilon {
                break;
            }
        }
        let q = q_values(model, &v, gamma);
        let policy = q.boltzmann(tau)?;
        Ok(SoftSolution {
            values: v,
            q,
            policy,
            iterations,
            residual,
            converged: residual <= self.epsilon,
        })
    }
}

/// The result of [`soft_value_iteration_finite`].
#[derive(Debug, Clone, PartialEq)]
pub struct SoftFiniteSolution {
    /// `values[t]` is `V_t` for `t = 0..=T`; `values[T]` is the terminal value.
    pub values: Vec<Vec<f64>>,
    /// `policies[t]` is `π_t` for `t = 0..T`.
    pub policies: Vec<StochasticPolicy>,
}

/// Finite-horizon soft value iteration: with `V_T = final_values` (zero when `None`),
/// `Q_t(s,a) = R(s,a) + γ Σ P(s'|s,a) V_{t+1}(s')`, `V_t = τ log Σ_a exp(Q_t/τ)`,
/// `π_t = exp((Q_t − V_t)/τ)`, for `t = T−1, …, 0`. Terminal states keep value 0.
///
/// # Errors
/// Invalid `gamma` or `temperature`; `final_values` of the wrong length or not finite;
/// [`MdpError::NonFiniteIterate`] when a value leaves the range of doubles (rewards too large
/// for the horizon).
///
/// # Complexity
/// O(T · transitions) time, O(T · S · A) memory for the policies.
pub fn soft_value_iteration_finite<M: Mdp + ?Sized>(
    model: &M,
    horizon: usize,
    temperature: f64,
    gamma: f64,
    final_values: Option<&[f64]>,
) -> Result<SoftFiniteSolution> {
    check_range("gamma", gamma, 0.0, 1.0, "must be in [0, 1]")?;
    check_positive("temperature", temperature)?;
    let n = model.n_states();
    let last = match final_values {
        Some(v) if v.len() != n => {
            return Err(MdpError::Length {
                what: "final values",
                expected: n,
                found: v.len(),
            });
        }
        Some(v) => {
            if let Some((s, &x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(MdpError::NonFiniteValue {
                    what: "final value",
                    state: StateId::new(s),
                    value: x,
                });
            }
            v.iter()
                .enumerate()
                .map(|(s, &x)| if model.is_terminal(StateId::new(s)) { 0.0 } else { x })
                .collect()
        }
        None => vec![0.0; n],
    };
    let mut values = vec![last];
    let mut policies = Vec::with_capacity(horizon);
    for step in 1..=horizon {
        let next_v = values.last().map(Vec::as_slice).unwrap_or(&[]);
        let q = q_values(model, next_v, gamma);
        let mut v = vec![0.0; n];
        for s in StateId::all(n) {
            if !model.is_terminal(s) {
                v[s.index()] = temperature * log_sum_exp(q.row(s).iter().map(|x| x / temperature));
            }
        }
        check_iterate("finite-horizon soft value iteration", step, &v)?;
        policies.push(q.boltzmann(temperature)?);
        values.push(v);
    }
    values.reverse();
    policies.reverse();
    Ok(SoftFiniteSolution { values, policies })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_horizon_values_that_overflow_are_an_error() {
        // one state looping on itself with reward 1e308: V_2 = 2e308 is infinite
        let m = crate::test_models::paying_loop(1e308);
        assert!(soft_value_iteration_finite(&m, 1, 1.0, 1.0, None).is_ok());
        assert_eq!(
            soft_value_iteration_finite(&m, 2, 1.0, 1.0, None).unwrap_err(),
            MdpError::NonFiniteIterate {
                what: "finite-horizon soft value iteration",
                state: StateId(0),
                sweep: 2,
                value: f64::INFINITY,
            }
        );
    }

    #[test]
    fn log_sum_exp_is_stable() {
        assert!((log_sum_exp([1000.0, 1000.0]) - (1000.0 + 2f64.ln())).abs() < 1e-12);
        assert!((log_sum_exp([-1000.0, f64::NEG_INFINITY]) + 1000.0).abs() < 1e-12);
        assert_eq!(log_sum_exp(std::iter::empty::<f64>()), f64::NEG_INFINITY);
    }
}
