//! Tabular Q-learning with ε-greedy exploration.

use super::{Visits, epsilon_greedy};
use crate::error::{MdpError, Result, check_range};
use crate::model::Mdp;
use crate::policy::QTable;
use crate::sample::{Termination, sample_from, step};
use crate::{ActionId, StateId};
use rand::Rng;

/// Step size of the temporal-difference update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearningRate {
    /// The same `α ∈ (0, 1]` for every update.
    Constant(f64),
    /// `α = 1 / n(s,a)^ω` after the `n`-th visit of `(s, a)`, with `ω ∈ (0.5, 1]`, which
    /// satisfies the Robbins–Monro conditions.
    Visits {
        /// The exponent ω.
        exponent: f64,
    },
}

impl LearningRate {
    /// Checks the rate: a constant in `(0, 1]`, a visit exponent in `(0.5, 1]`.
    ///
    /// # Errors
    /// [`MdpError::InvalidParameter`] naming the one out of range.
    pub fn check(&self) -> Result<()> {
        match *self {
            LearningRate::Constant(a) => check_range("learning_rate", a, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]"),
            LearningRate::Visits { exponent } => check_range(
                "learning_rate exponent",
                exponent,
                0.5 + f64::EPSILON,
                1.0,
                "must be in (0.5, 1]",
            ),
        }
    }

    #[inline]
    /// The step size of the `visits`-th update of a pair (visits counted from 1).
    pub fn alpha(&self, visits: u32) -> f64 {
        match *self {
            LearningRate::Constant(a) => a,
            LearningRate::Visits { exponent } => 1.0 / f64::from(visits.max(1)).powf(exponent),
        }
    }
}

/// Parameters of Q-learning: `Q(s,a) ← Q(s,a) + α [r + γ max_a' Q(s',a') − Q(s,a)]`, with
/// the bootstrap term dropped when the step ends the episode.
///
/// # Reference
/// Watkins & Dayan, *Q-learning* (1992); Sutton & Barto (2018), §6.5.
#[derive(Debug, Clone, PartialEq)]
pub struct QLearning {
    /// Discount factor, in `[0, 1]`.
    pub gamma: f64,
    /// Step size.
    pub learning_rate: LearningRate,
    /// Probability of a uniformly random action, in `[0, 1]`.
    pub exploration: f64,
    /// Steps after which an episode is cut off (≥ 1).
    pub max_steps: usize,
    /// Initial value of every available `Q(s, a)` (finite).
    pub initial_q: f64,
}

impl Default for QLearning {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            learning_rate: LearningRate::Constant(0.1),
            exploration: 0.1,
            max_steps: 10_000,
            initial_q: 0.0,
        }
    }
}

impl QLearning {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`MdpError::InvalidParameter`] naming the one out of range.
    pub fn check(&self) -> Result<()> {
        check_range("gamma", self.gamma, 0.0, 1.0, "must be in [0, 1]")?;
        self.learning_rate.check()?;
        check_range("exploration", self.exploration, 0.0, 1.0, "must be in [0, 1]")?;
        if self.max_steps == 0 {
            return Err(MdpError::InvalidParameter {
                name: "max_steps",
                value: 0.0,
                expected: "must be >= 1",
            });
        }
        if !self.initial_q.is_finite() {
            return Err(MdpError::InvalidParameter {
                name: "initial_q",
                value: self.initial_q,
                expected: "must be finite",
            });
        }
        Ok(())
    }
}

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// The state it started in.
    pub start: StateId,
    /// Sum of rewards (undiscounted).
    pub total_reward: f64,
    /// `Σ γ^k r_{k+1}`.
    pub discounted_return: f64,
    /// Primitive steps taken.
    pub steps: usize,
    /// Whether it ended or was cut off.
    pub termination: Termination,
}

impl Episode {
    /// An episode that has not taken a step yet (truncated until it ends).
    pub(crate) fn starting_at(start: StateId) -> Self {
        Self {
            start,
            total_reward: 0.0,
            discounted_return: 0.0,
            steps: 0,
            termination: Termination::Truncated,
        }
    }
}

/// A Q-learning agent on a model, learning episode by episode.
///
/// # Example
/// ```
/// use hirl_mdp::{FiniteMdp, QLearner, QLearning, rng_stream, StateId, ActionId};
///
/// // two actions from state 0: action 1 reaches the goal with reward 1, action 0 loops
/// let mut b = FiniteMdp::builder(2, 2);
/// b.transition(0, 0, 0, 1.0, 0.0).transition(0, 1, 1, 1.0, 1.0).terminal(1).initial_state(0);
/// let mdp = b.build()?;
/// let mut agent = QLearner::new(&mdp, QLearning { exploration: 0.2, ..QLearning::default() })?;
/// let mut rng = rng_stream(42, 0);
/// for _ in 0..200 {
///     agent.episode(&mut rng);
/// }
/// assert_eq!(agent.q().argmax(StateId(0)), Some(ActionId(1)));
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
#[derive(Debug, Clone)]
pub struct QLearner<'m, M: Mdp + ?Sized> {
    model: &'m M,
    params: QLearning,
    q: QTable,
    visits: Visits,
    start: Vec<(StateId, f64)>,
    steps: u64,
}

impl<'m, M: Mdp + ?Sized> QLearner<'m, M> {
    /// A fresh agent with every available `Q(s, a) = initial_q`.
    ///
    /// # Errors
    /// Invalid parameters; rewards too large for the values to stay finite (as
    /// [`QLearner::with_initial_values`]).
    pub fn new(model: &'m M, params: QLearning) -> Result<Self> {
        let init = params.initial_q;
        Self::with_initial_values(model, params, |_, _| init)
    }

    /// A fresh agent with every available `Q(s, a) = initial(s, a)`, for example the
    /// expected immediate reward `R(s, a)` (the value of acting once with the future taken
    /// as 0); `params.initial_q` is not used.
    ///
    /// Every update is sure to keep the values finite: with `γ < 1` the values stay within
    /// `max(|Q_0|, ρ / (1 − γ))` when every reward is within `±ρ`, and with any `γ` the
    /// largest value grows by at most `ρ` per step; the agent is refused when neither
    /// bound (over 2^64 steps for the second) stays within a quarter of the largest `f64`.
    /// With `γ = 0.99` rewards up to about 4.5e305 in magnitude are accepted, with `γ = 1`
    /// up to about 2.4e288.
    ///
    /// # Errors
    /// Invalid parameters; [`MdpError::InvalidParameter`] naming `initial_q` when `initial`
    /// gives a value that is not finite, or larger than `f64::MAX / 4` in magnitude, for an
    /// available pair; [`MdpError::RewardTooLarge`] naming the first transition whose reward
    /// is beyond the bound.
    ///
    /// # Complexity
    /// One call of `initial` per available `(s, a)`, and one look at every transition.
    pub fn with_initial_values(
        model: &'m M,
        params: QLearning,
        initial: impl Fn(StateId, ActionId) -> f64,
    ) -> Result<Self> {
        params.check()?;
        let mut q = QTable::new(model, 0.0);
        let mut largest_initial = 0.0f64;
        for s in StateId::all(model.n_states()) {
            for a in model.actions(s) {
                let v = super::finite_initial(initial(s, a), "must be finite for every available (state, action)")?;
                largest_initial = largest_initial.max(v.abs());
                *q.raw_mut(s, a) = v;
            }
        }
        super::check_value_range(model, params.gamma, largest_initial)?;
        let visits = Visits::new(model.n_states(), model.n_actions());
        let start = model.initial_distribution();
        Ok(Self {
            model,
            params,
            q,
            visits,
            start,
            steps: 0,
        })
    }

    /// Runs one episode from a start state drawn from the model's initial distribution.
    ///
    /// # Panics
    /// As [`QLearner::episode_from`].
    pub fn episode(&mut self, rng: &mut impl Rng) -> Episode {
        let s = sample_from(&self.start, rng);
        self.episode_from(s, rng)
    }

    /// Runs one episode from `start`.
    ///
    /// # Panics
    /// If `start` is not a state of the model, or if the model breaks the rules of [`Mdp`] (a non-terminal state without an available
    /// action); stored models cannot, computed ones are checked by
    /// [`check_model`](crate::check_model).
    pub fn episode_from(&mut self, start: StateId, rng: &mut impl Rng) -> Episode {
        let p = self.params.clone();
        let mut ep = Episode::starting_at(start);
        let mut s = start;
        let mut discount = 1.0;
        if self.model.is_terminal(s) {
            ep.termination = Termination::Terminated;
            return ep;
        }
        while ep.steps < p.max_steps {
            let Some(a) = epsilon_greedy(self.q.row(s), p.exploration, rng) else {
                // a non-terminal state always has an action: validated models guarantee it
                unreachable!("state {s:?} has no available action");
            };
            let a = ActionId::new(a);
            let st = match step(self.model, s, a, rng) {
                Ok(st) => st,
                Err(_) => unreachable!("Q-table offers only available actions"),
            };
            let target = if st.done {
                st.reward
            } else {
                st.reward + p.gamma * self.q.max(st.next)
            };
            let alpha = p.learning_rate.alpha(self.visits.bump(s, a.index()));
            let slot = self.q.raw_mut(s, a);
            *slot += alpha * (target - *slot);
            ep.total_reward += st.reward;
            ep.discounted_return += discount * st.reward;
            discount *= p.gamma;
            ep.steps += 1;
            self.steps += 1;
            s = st.next;
            if st.done {
                ep.termination = Termination::Terminated;
                break;
            }
        }
        ep
    }

    /// The current action values.
    pub fn q(&self) -> &QTable {
        &self.q
    }

    /// Takes the action values out.
    pub fn into_q(self) -> QTable {
        self.q
    }

    /// Primitive steps taken over all episodes.
    pub fn total_steps(&self) -> u64 {
        self.steps
    }
}

/// The result of [`q_learning`].
#[derive(Debug, Clone)]
pub struct QLearningRun {
    /// Learned action values.
    pub q: QTable,
    /// One entry per episode.
    pub episodes: Vec<Episode>,
}

/// Runs `episodes` episodes of Q-learning on `model`.
///
/// # Errors
/// Invalid parameters.
pub fn q_learning<M: Mdp + ?Sized>(
    model: &M,
    params: QLearning,
    episodes: usize,
    rng: &mut impl Rng,
) -> Result<QLearningRun> {
    let mut agent = QLearner::new(model, params)?;
    let eps = (0..episodes).map(|_| agent.episode(rng)).collect();
    Ok(QLearningRun {
        q: agent.into_q(),
        episodes: eps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FiniteMdp;

    /// Two states: action 0 of state 0 pays −1 and stays, action 1 pays 5 and ends.
    fn two_actions() -> FiniteMdp {
        let mut b = FiniteMdp::builder(2, 2);
        b.transition(0, 0, 0, 1.0, -1.0)
            .transition(0, 1, 1, 1.0, 5.0)
            .terminal(1)
            .initial_state(0);
        b.build().unwrap()
    }

    #[test]
    fn initial_values_are_set_per_entry_and_checked() {
        let mdp = two_actions();
        let agent =
            QLearner::with_initial_values(&mdp, QLearning::default(), |s, a| mdp.expected_reward(s, a)).unwrap();
        assert_eq!(agent.q().get(StateId(0), ActionId(0)), Some(-1.0));
        assert_eq!(agent.q().get(StateId(0), ActionId(1)), Some(5.0));
        assert_eq!(agent.q().get(StateId(1), ActionId(0)), None);
        let flat = QLearner::new(
            &mdp,
            QLearning {
                initial_q: 2.5,
                ..QLearning::default()
            },
        )
        .unwrap();
        assert_eq!(flat.q().row(StateId(0)), &[2.5, 2.5]);
        let bad =
            QLearner::with_initial_values(
                &mdp,
                QLearning::default(),
                |_, a| if a.index() == 1 { f64::NAN } else { 0.0 },
            );
        assert!(matches!(bad, Err(MdpError::InvalidParameter { name: "initial_q", .. })));
    }

    /// 0 → 1 → 0 … with rewards `reward`, ended from 1 with probability 1/2.
    fn loop_paying(reward: f64) -> FiniteMdp {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 1.0, reward)
            .transition(1, 0, 0, 0.5, reward)
            .transition(1, 0, 2, 0.5, 0.0)
            .terminal(2)
            .initial_state(0);
        b.build().unwrap()
    }

    #[test]
    fn rewards_too_large_for_finite_values_are_refused() {
        let mdp = loop_paying(1e308);
        assert_eq!(
            QLearner::new(&mdp, QLearning::default()).unwrap_err().to_string(),
            "state 0, action 0, next state 1: reward 1e308 is too large for Q-learning with gamma 0.99: \
             values stay finite only for rewards up to 4.494e305 in magnitude"
        );
        let undiscounted = QLearning {
            gamma: 1.0,
            ..QLearning::default()
        };
        assert_eq!(
            QLearner::new(&loop_paying(-1e290), undiscounted)
                .unwrap_err()
                .to_string(),
            "state 0, action 0, next state 1: reward -1e290 is too large for Q-learning with gamma 1: \
             values stay finite only for rewards up to 2.436e288 in magnitude"
        );
        let huge_start = QLearning {
            initial_q: 1e308,
            ..QLearning::default()
        };
        assert!(matches!(
            QLearner::new(&loop_paying(1.0), huge_start),
            Err(MdpError::InvalidParameter { name: "initial_q", .. })
        ));
    }

    #[test]
    fn rewards_within_the_bound_keep_the_values_finite() {
        // a loop that never ends: Q(0, 0) tends to r / (1 − γ) = 4.4e307, near the bound
        let mut b = FiniteMdp::builder(1, 1);
        b.transition(0, 0, 0, 1.0, 4.4e305);
        let mdp = b.build().unwrap();
        let mut agent = QLearner::new(&mdp, QLearning::default()).unwrap();
        let mut rng = crate::rng_stream(7, 0);
        for _ in 0..100 {
            agent.episode(&mut rng);
        }
        let q = agent.q().get(StateId(0), ActionId(0)).unwrap();
        assert!((q / 4.4e307 - 1.0).abs() < 1e-6, "Q(0, 0) = {q:e}");
    }
}
