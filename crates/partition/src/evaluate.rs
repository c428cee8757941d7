//! Exact evaluation of policies over choices (primitive actions and options) on the
//! original states, for learning curves and value losses.

use crate::dynamics::Dynamics;
use crate::error::{PartitionError, Result, check_positive, choice_number};
use hirl_mdp::{Choice, MdpError, StateId};

/// The result of [`evaluate_choices`].
#[derive(Debug, Clone, PartialEq)]
pub struct ChoiceEvaluation {
    /// `V^π(s)` per state (0 in terminal states).
    pub values: Vec<f64>,
    /// Sweeps done.
    pub iterations: usize,
    /// Largest change of the last sweep.
    pub residual: f64,
    /// Whether the residual met the tolerance.
    pub converged: bool,
}

/// Evaluates the policy that takes choice `policy[s]` (an index into `dynamics`) in every
/// decision state `s`: `V(s) = R(s,c) + Σ_s' F(s'|s,c) V(s')` with the multi-time models
/// of the choices, so that an option runs until it stops and the policy decides again
/// where it stopped.
///
/// Gauss–Seidel sweeps in state order from `warm_start` (or zero) until no value changes
/// by more than `tolerance`.
///
/// # Errors
/// [`PartitionError::StateCount`] for a policy or warm start of the wrong length;
/// [`PartitionError::UnknownChoice`]; [`PartitionError::UnavailableChoice`] for a choice
/// that cannot start in its state; [`MdpError::MissingAction`] for a non-terminal state
/// without a choice; an invalid tolerance.
///
/// # Complexity
/// O(entries of the chosen rows) per sweep; the masses of `F` sum to at most γ, so the
/// sweeps contract by γ or better.
///
/// # Example
/// ```
/// use hirl_mdp::FiniteMdp;
/// use hirl_partition::{Dynamics, evaluate_choices};
///
/// // 0 → 1 → 2 (terminal), reward 1 per step
/// let mut b = FiniteMdp::builder(3, 1);
/// b.transition(0, 0, 1, 1.0, 1.0).transition(1, 0, 2, 1.0, 1.0).terminal(2);
/// let d = Dynamics::with_primitives(&b.build()?, 0.5)?;
/// let e = evaluate_choices(&d, &[Some(0), Some(0), None], 1e-12, 1000, None)?;
/// assert!((e.values[0] - 1.5).abs() < 1e-12);
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
pub fn evaluate_choices(
    dynamics: &Dynamics,
    policy: &[Option<usize>],
    tolerance: f64,
    max_iterations: usize,
    warm_start: Option<&[f64]>,
) -> Result<ChoiceEvaluation> {
    check_positive("tolerance", tolerance)?;
    let n = dynamics.n_states();
    if policy.len() != n {
        return Err(PartitionError::StateCount {
            what: "policy",
            expected: n,
            found: policy.len(),
        });
    }
    for (s, c) in StateId::all(n).zip(policy) {
        let terminal = dynamics.terminal().contains(s);
        match *c {
            None if !terminal => return Err(MdpError::MissingAction { state: s }.into()),
            Some(c) if c >= dynamics.n_choices() => {
                return Err(PartitionError::UnknownChoice {
                    choice: c,
                    n_choices: dynamics.n_choices(),
                });
            }
            Some(c) if terminal || !dynamics.choice(c).available().contains(s) => {
                return Err(PartitionError::UnavailableChoice { state: s, choice: c });
            }
            _ => {}
        }
    }
    let mut values = match warm_start {
        Some(w) if w.len() != n => {
            return Err(PartitionError::StateCount {
                what: "warm start",
                expected: n,
                found: w.len(),
            });
        }
        Some(w) => w.to_vec(),
        None => vec![0.0; n],
    };
    for s in dynamics.terminal().iter() {
        values[s.index()] = 0.0;
    }
    let (mut iterations, mut residual) = (0, f64::INFINITY);
    while iterations < max_iterations {
        residual = 0.0f64;
        for (i, c) in policy.iter().enumerate() {
            if let Some(c) = *c {
                let v = dynamics.choice(c).backup(StateId::new(i), &values);
                residual = residual.max((v - values[i]).abs());
                values[i] = v;
            }
        }
        iterations += 1;
        if residual <= tolerance {
            break;
        }
    }
    Ok(ChoiceEvaluation {
        values,
        iterations,
        residual,
        converged: residual <= tolerance,
    })
}

/// A policy over [`Choice`]s (as [`hirl_mdp::SmdpQLearner::greedy`] or a greedy
/// primitive policy give them) as dynamics indices.
///
/// # Errors
/// [`PartitionError::UnknownChoice`] for a choice the dynamics does not have (its index is
/// reported as the option or action number).
pub fn choice_indices(dynamics: &Dynamics, policy: &[Option<Choice>]) -> Result<Vec<Option<usize>>> {
    policy
        .iter()
        .map(|c| match *c {
            None => Ok(None),
            Some(c) => dynamics.index_of(c).map(Some).ok_or(PartitionError::UnknownChoice {
                choice: choice_number(c),
                n_choices: dynamics.n_choices(),
            }),
        })
        .collect()
}

/// `Σ_s d(s) V(s)` for a sparse distribution `d` (an initial distribution).
///
/// # Panics
/// If `distribution` names a state beyond `values`.
pub fn expected_value(values: &[f64], distribution: &[(StateId, f64)]) -> f64 {
    distribution.iter().map(|&(s, p)| p * values[s.index()]).sum()
}

/// The first point `(steps, value)` of a learning curve where `value` is within
/// `fraction` of `target`: `value ≥ target − fraction · |target|`. Returns its step
/// count.
pub fn first_within(curve: &[(u64, f64)], target: f64, fraction: f64) -> Option<u64> {
    let floor = target - fraction * target.abs();
    curve.iter().find(|&&(_, v)| v >= floor).map(|&(k, _)| k)
}
