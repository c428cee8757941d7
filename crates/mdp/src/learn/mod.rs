//! Model-free learning: tabular Q-learning and SMDP Q-learning over options.

mod q_learning;
mod smdp_q;

pub use q_learning::{Episode, LearningRate, QLearner, QLearning, QLearningRun, q_learning};
pub use smdp_q::{SmdpExploration, SmdpQLearner};

use crate::StateId;
use crate::error::{MdpError, Result};
use crate::model::Mdp;
use rand::{Rng, RngExt};

/// ε-greedy choice among the entries of `row` that are not `-∞`: with probability
/// `epsilon` a uniformly random one, otherwise a maximal one with ties broken uniformly
/// at random. `None` when every entry is `-∞`.
pub(crate) fn epsilon_greedy(row: &[f64], epsilon: f64, rng: &mut impl Rng) -> Option<usize> {
    epsilon_greedy_among(row, row.len(), epsilon, rng)
}

/// ε-greedy over `row` whose exploratory choice is drawn among the available slots below
/// `explorable` only (when there is none, the choice is greedy); ties of the greedy choice
/// broken at random. `None` when no slot is available. With `epsilon` 0 and a single
/// maximum nothing is drawn from `rng`.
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

/// The largest magnitude a learner's values may reach: a quarter of the largest `f64`, so
/// that the difference of a target and a value, and its product with `α ≤ 1`, never
/// overflow, with room to spare for rounding.
const VALUE_LIMIT: f64 = f64::MAX / 4.0;

/// The number of updates a learner is taken never to exceed (its step counter is a `u64`).
const MAX_UPDATES: f64 = u64::MAX as f64;

/// The largest `|r|` for which a learner with discount `gamma` whose initial values have
/// magnitude at most `largest_initial` (≤ [`VALUE_LIMIT`]) keeps every value within
/// [`VALUE_LIMIT`].
///
/// An update moves `Q(s,c)` to a convex combination of itself and
/// `R + γ^k max Q(s', ·)`, where `R` sums the `k ≥ 1` discounted rewards of the step (one
/// for a primitive action). With `γ < 1` and `|r| ≤ ρ`, `|R| ≤ ρ (1 − γ^k) / (1 − γ)`, so the
/// values never leave `max(largest_initial, ρ / (1 − γ))`. With any `γ ≤ 1` an update adds
/// at most `k ρ` to the largest magnitude, so after `n` primitive steps in all it is at most
/// `largest_initial + n ρ`. The limit is the larger `ρ` for which one of the two bounds is
/// within [`VALUE_LIMIT`].
fn reward_limit(gamma: f64, largest_initial: f64) -> f64 {
    let for_ever = VALUE_LIMIT * (1.0 - gamma);
    let for_max_updates = (VALUE_LIMIT - largest_initial) / MAX_UPDATES;
    for_ever.max(for_max_updates)
}

/// Checks that a learner's values on `model` stay finite (see [`reward_limit`]): the
/// largest initial magnitude, then every reward of an available transition.
///
/// # Errors
/// [`MdpError::InvalidParameter`] naming `initial_q` when `largest_initial` exceeds
/// [`VALUE_LIMIT`]; [`MdpError::RewardTooLarge`] for the first reward, in state and action
/// order, beyond the limit.
pub(crate) fn check_value_range<M: Mdp + ?Sized>(model: &M, gamma: f64, largest_initial: f64) -> Result<()> {
    if largest_initial > VALUE_LIMIT {
        return Err(MdpError::InvalidParameter {
            name: "initial_q",
            value: largest_initial,
            expected: "must be at most f64::MAX / 4 in magnitude",
        });
    }
    let limit = reward_limit(gamma, largest_initial);
    for state in StateId::all(model.n_states()) {
        for action in model.actions(state) {
            for t in model.transitions(state, action) {
                if t.reward.abs() > limit {
                    return Err(MdpError::RewardTooLarge {
                        state,
                        action,
                        next: t.next,
                        reward: t.reward,
                        gamma,
                        limit,
                    });
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FiniteMdp, rng_stream};

    const NO: f64 = f64::NEG_INFINITY;

    /// The choice and whether it drew anything from the random stream.
    fn choose(row: &[f64], explorable: usize, epsilon: f64, seed: u64) -> (Option<usize>, bool) {
        let mut rng = rng_stream(seed, 0);
        let mut untouched = rng.clone();
        let c = epsilon_greedy_among(row, explorable, epsilon, &mut rng);
        (c, rng.random::<u64>() != untouched.random::<u64>())
    }

    #[test]
    fn a_greedy_choice_of_one_maximum_draws_nothing() {
        assert_eq!(choose(&[1.0, 3.0, 2.0], 3, 0.0, 7), (Some(1), false));
        assert_eq!(choose(&[NO, NO], 2, 0.5, 7), (None, false));
        // exploring draws
        assert!(choose(&[1.0, 3.0, 2.0], 3, 0.5, 7).1);
    }

    #[test]
    fn ties_are_broken_at_random_and_exploration_stays_below_explorable() {
        let mut seen = [0usize; 4];
        for seed in 0..400 {
            let (c, drew) = choose(&[2.0, NO, 2.0, 1.0], 4, 0.0, seed);
            assert!(drew);
            seen[c.unwrap()] += 1;
        }
        assert_eq!(seen[1] + seen[3], 0);
        assert!(seen[0] > 150 && seen[2] > 150, "{seen:?}");
        // ε = 1: uniform among the live slots below `explorable`
        let mut seen = [0usize; 4];
        for seed in 0..400 {
            seen[choose(&[0.0, NO, 0.0, 5.0], 3, 1.0, seed).0.unwrap()] += 1;
        }
        assert_eq!(seen[1] + seen[3], 0);
        assert!(seen[0] > 150 && seen[2] > 150, "{seen:?}");
        // no live slot to explore: the greedy choice
        for seed in 0..20 {
            assert_eq!(choose(&[NO, 1.0], 1, 1.0, seed).0, Some(1));
            assert_eq!(choose(&[4.0, 1.0], 0, 1.0, seed).0, Some(0));
        }
    }

    #[test]
    fn visits_count_each_state_and_choice_apart() {
        let mut v = Visits::new(3, 3);
        assert_eq!((v.bump(StateId(2), 1), v.bump(StateId(2), 1)), (1, 2));
        assert_eq!((v.bump(StateId(0), 1), v.bump(StateId(1), 0)), (1, 1));
        assert_eq!(v.bump(StateId(2), 1), 3);
    }

    #[test]
    fn values_and_rewards_are_checked_up_to_their_limits() {
        // without discounting only the update count bounds the values
        assert_eq!(reward_limit(1.0, VALUE_LIMIT / 2.0), VALUE_LIMIT / 2.0 / MAX_UPDATES);
        assert_eq!(reward_limit(0.5, 0.0), VALUE_LIMIT / 2.0);
        let model = |reward: f64| {
            let mut b = FiniteMdp::builder(2, 1);
            b.transition(0, 0, 1, 1.0, reward).terminal(1);
            b.build().unwrap()
        };
        let limit = VALUE_LIMIT / 2.0;
        let above = f64::from_bits(limit.to_bits() + 1);
        check_value_range(&model(limit), 0.5, 1.0).unwrap();
        check_value_range(&model(-limit), 0.5, 1.0).unwrap();
        let e = check_value_range(&model(-above), 0.5, 1.0).unwrap_err();
        assert!(
            matches!(e, MdpError::RewardTooLarge { reward, .. } if reward == -above),
            "{e}"
        );
        check_value_range(&model(1.0), 0.5, VALUE_LIMIT).unwrap();
        let e = check_value_range(&model(1.0), 0.5, f64::from_bits(VALUE_LIMIT.to_bits() + 1)).unwrap_err();
        assert!(matches!(e, MdpError::InvalidParameter { name: "initial_q", .. }), "{e}");
    }
}
