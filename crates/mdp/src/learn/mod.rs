//! Model-free learning: tabular Q-learning and SMDP Q-learning over options.

mod q_learning;
mod smdp_q;

pub use q_learning::{Episode, LearningRate, QLearner, QLearning, QLearningRun, q_learning};
pub use smdp_q::{SmdpExploration, SmdpQLearner};

use crate::StateId;
use crate::error::{MdpError, Result};
use rand::{Rng, RngExt};

/// ε-greedy choice among the entries of `row` that are not `-∞`: with probability
/// `epsilon` a uniformly random one, otherwise a maximal one with ties broken uniformly
/// at random. `None` when every entry is `-∞`.
pub(crate) fn epsilon_greedy(row: &[f64], epsilon: f64, rng: &mut impl Rng) -> Option<usize> {
    epsilon_greedy_among(row, row.len(), epsilon, rng)
}

/// ε-greedy over `row` whose exploratory choice is drawn among the available slots below
/// `explorable` only (when there is none, the choice is greedy); ties of the greedy choice
/// broken at random. `None` when no slot is available.
pub(crate) fn epsilon_greedy_among(row: &[f64], explorable: usize, epsilon: f64, rng: &mut impl Rng) -> Option<usize> {
    if row.iter().all(|q| *q == f64::NEG_INFINITY) {
        return None;
    }
    if epsilon > 0.0 && rng.random::<f64>() < epsilon {
        let live = row[..explorable].iter().filter(|q| **q != f64::NEG_INFINITY).count();
        if live > 0 {
            let k = rng.random_range(0..live);
            return row[..explorable]
                .iter()
                .enumerate()
                .filter(|(_, q)| **q != f64::NEG_INFINITY)
                .nth(k)
                .map(|(i, _)| i);
        }
    }
    let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties = row.iter().filter(|q| **q == best).count();
    let k = if ties > 1 { rng.random_range(0..ties) } else { 0 };
    row.iter()
        .enumerate()
        .filter(|(_, q)| **q == best)
        .nth(k)
        .map(|(i, _)| i)
}

/// Visit counter per `(state, choice)` for decaying learning rates.
#[derive(Debug, Clone)]
pub(crate) struct Visits {
    width: usize,
    counts: Vec<u32>,
}

impl Visits {
    pub(crate) fn new(n_states: usize, width: usize) -> Self {
        Self {
            width,
            counts: vec![0; n_states * width],
        }
    }
    pub(crate) fn bump(&mut self, s: StateId, c: usize) -> u32 {
        let n = &mut self.counts[s.index() * self.width + c];
        *n = n.saturating_add(1);
        *n
    }
}

/// `v` when it is finite, else [`MdpError::InvalidParameter`] naming `initial_q`;
/// `expected` says for what (the check of every per-entry initial value of a learner).
///
/// ```
/// use hirl_mdp::learn::finite_initial;
/// assert_eq!(finite_initial(-1.0, "must be finite").unwrap(), -1.0);
/// assert!(finite_initial(f64::NAN, "must be finite").is_err());
/// ```
pub fn finite_initial(v: f64, expected: &'static str) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(MdpError::InvalidParameter {
            name: "initial_q",
            value: v,
            expected,
        })
    }
}
