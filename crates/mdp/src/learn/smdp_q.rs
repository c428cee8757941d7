//! SMDP Q-learning over options and primitive actions.

use super::{QLearning, Visits, epsilon_greedy_among};
use crate::StateId;
use crate::error::{MdpError, Result};
use crate::learn::Episode;
use crate::model::Mdp;
use crate::options::{Choice, Smdp};
use crate::sample::{Termination, sample_from};
use rand::Rng;

/// What an exploratory (probability ε) decision of [`SmdpQLearner`] draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SmdpExploration {
    /// Every choice available in the state, primitives and options alike.
    #[default]
    AllChoices,
    /// The available primitive actions only (greedy decisions still range over every
    /// choice): exploration then moves one step at a time, as flat Q-learning's does,
    /// instead of jumping to an option's subgoal. Without primitives in the SMDP, or where
    /// none is available, the decision is greedy.
    Primitives,
}

/// SMDP Q-learning: after executing choice `c` from `s` for `k` steps with discounted
/// reward `R` and arriving in `s'`,
/// `Q(s,c) ← Q(s,c) + α [R + γ^k max_c' Q(s',c') − Q(s,c)]`
/// (the bootstrap term dropped when the episode ended).
///
/// The table has one column per choice slot of the [`Smdp`] (`-∞` where a choice cannot
/// start). Step limits count primitive steps, so that learners with and without options
/// are compared on the experience they actually used.
///
/// # Reference
/// Bradtke & Duff (1995); Sutton, Precup & Singh, *Between MDPs and semi-MDPs* (1999), §3.
#[derive(Debug, Clone)]
pub struct SmdpQLearner<'s, 'm, M: Mdp + ?Sized> {
    smdp: &'s Smdp<'m, M>,
    params: QLearning,
    width: usize,
    q: Vec<f64>,
    visits: Visits,
    start: Vec<(StateId, f64)>,
    steps: u64,
    exploration: SmdpExploration,
}

impl<'s, 'm, M: Mdp + ?Sized> SmdpQLearner<'s, 'm, M> {
    /// A fresh learner with every available `Q(s, c) = initial_q`.
    ///
    /// # Errors
    /// Invalid parameters; rewards too large for the values to stay finite (as
    /// [`SmdpQLearner::with_initial_values`]).
    pub fn new(smdp: &'s Smdp<'m, M>, params: QLearning) -> Result<Self> {
        let init = params.initial_q;
        Self::with_initial_values(smdp, params, |_, _| init)
    }

    /// A fresh learner with every available `Q(s, c) = initial(s, c)`, for example the
    /// reward `R(s, c)` of the choice's multi-time model (equation 2 of the subgoal paper;
    /// the value of executing `c` once with the future taken as 0, see
    /// [`Smdp::option_models`]); `params.initial_q` is not used.
    ///
    /// The rewards of the model are checked as
    /// [`QLearner::with_initial_values`](super::QLearner::with_initial_values) checks
    /// them, which bounds the values of options too: an option's reward is a discounted sum
    /// of the rewards of its steps.
    ///
    /// # Errors
    /// Invalid parameters; [`MdpError::InvalidParameter`] naming `initial_q` when `initial`
    /// gives a value that is not finite, or larger than `f64::MAX / 4` in magnitude, for an
    /// available pair; [`MdpError::RewardTooLarge`] naming the first transition of the model
    /// whose reward is beyond the bound.
    ///
    /// # Complexity
    /// One call of `initial` per available `(s, c)`, and one look at every transition of the
    /// model.
    pub fn with_initial_values(
        smdp: &'s Smdp<'m, M>,
        params: QLearning,
        initial: impl Fn(StateId, Choice) -> f64,
    ) -> Result<Self> {
        params.check()?;
        let n = smdp.model().n_states();
        let width = smdp.n_choices();
        let mut q = vec![f64::NEG_INFINITY; n * width];
        let mut largest_initial = 0.0f64;
        for s in StateId::all(n) {
            for c in smdp.choices(s) {
                let v = super::finite_initial(initial(s, c), "must be finite for every available (state, choice)")?;
                largest_initial = largest_initial.max(v.abs());
                q[s.index() * width + smdp.index_of(c)] = v;
            }
        }
        super::check_value_range(smdp.model(), params.gamma, largest_initial)?;
        let start = smdp.model().initial_distribution();
        Ok(Self {
            smdp,
            params,
            width,
            q,
            visits: Visits::new(n, width),
            start,
            steps: 0,
            exploration: SmdpExploration::default(),
        })
    }

    /// The same learner exploring as `exploration` says.
    #[must_use]
    pub fn exploring(mut self, exploration: SmdpExploration) -> Self {
        self.exploration = exploration;
        self
    }

    /// The row of `Q(s, ·)` over choice slots (`-∞` where unavailable).
    pub fn row(&self, s: StateId) -> &[f64] {
        &self.q[s.index() * self.width..(s.index() + 1) * self.width]
    }

    /// The entry of `(s, c)`, `None` for a state or choice the SMDP does not have.
    fn slot(&self, s: StateId, c: Choice) -> Option<usize> {
        let i = self.smdp.try_index_of(c)?;
        (s.index() < self.smdp.model().n_states()).then(|| s.index() * self.width + i)
    }

    /// `Q(s, c)`, or `None` when `c` cannot be chosen in `s` (or either is out of range).
    pub fn get(&self, s: StateId, c: Choice) -> Option<f64> {
        let v = self.q[self.slot(s, c)?];
        (v != f64::NEG_INFINITY).then_some(v)
    }

    /// Sets `Q(s, c)` (for example from values learned on another representation).
    /// Ignored when `c` cannot be chosen in `s` (or either is out of range) or `value` is
    /// not finite.
    pub fn set(&mut self, s: StateId, c: Choice, value: f64) {
        let Some(i) = self.slot(s, c) else { return };
        let slot = &mut self.q[i];
        if *slot != f64::NEG_INFINITY && value.is_finite() {
            *slot = value;
        }
    }

    /// `max_c Q(s, c)`, 0 in terminal states.
    pub fn value(&self, s: StateId) -> f64 {
        let m = self.row(s).iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY { 0.0 } else { m }
    }

    /// The greedy choice in `s` (first maximal slot).
    pub fn greedy(&self, s: StateId) -> Option<Choice> {
        let row = self.row(s);
        let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if best == f64::NEG_INFINITY {
            return None;
        }
        row.iter().position(|&q| q == best).map(|i| self.smdp.choice_at(i))
    }

    /// Primitive steps taken over all episodes.
    pub fn total_steps(&self) -> u64 {
        self.steps
    }

    /// Runs one episode from a start state drawn from the model's initial distribution.
    ///
    /// # Errors
    /// An option whose policy breaks down mid-run (see [`Smdp::execute`]).
    pub fn episode(&mut self, rng: &mut impl Rng) -> Result<Episode> {
        let s = sample_from(&self.start, rng);
        self.episode_from(s, rng)
    }

    /// Runs one episode from `start`, at most `max_steps` primitive steps long.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] for a start the model does not have; otherwise as
    /// [`SmdpQLearner::episode`].
    pub fn episode_from(&mut self, start: StateId, rng: &mut impl Rng) -> Result<Episode> {
        let p = self.params.clone();
        let model = self.smdp.model();
        let n_states = model.n_states();
        if start.index() >= n_states {
            return Err(MdpError::StateOutOfRange {
                state: start.index() as u64,
                n_states,
            });
        }
        let mut ep = Episode::starting_at(start);
        if model.is_terminal(start) {
            ep.termination = Termination::Terminated;
            return Ok(ep);
        }
        let mut s = start;
        let mut discount = 1.0;
        // the primitive actions take the first slots
        let explorable = match self.exploration {
            SmdpExploration::AllChoices => self.width,
            SmdpExploration::Primitives if self.smdp.has_primitives() => model.n_actions(),
            SmdpExploration::Primitives => 0,
        };
        while ep.steps < p.max_steps {
            let Some(i) = epsilon_greedy_among(self.row(s), explorable, p.exploration, rng) else {
                unreachable!("Smdp::new guarantees a choice in every non-terminal state");
            };
            let c = self.smdp.choice_at(i);
            let out = self.smdp.execute(s, c, p.gamma, p.max_steps - ep.steps, rng)?;
            let target = if out.done {
                out.reward
            } else {
                out.reward + out.discount * self.value(out.next)
            };
            let alpha = p.learning_rate.alpha(self.visits.bump(s, i));
            let slot = &mut self.q[s.index() * self.width + i];
            *slot += alpha * (target - *slot);
            ep.total_reward += out.total_reward;
            ep.discounted_return += discount * out.reward;
            discount *= out.discount;
            ep.steps += out.steps;
            self.steps += out.steps as u64;
            s = out.next;
            if out.done {
                ep.termination = Termination::Terminated;
                break;
            }
        }
        Ok(ep)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::{MarkovOption, ModelMethod};
    use crate::{ActionId, DeterministicPolicy, FiniteMdp, MdpError, OptionId, StateSet};

    /// A corridor 0 → 1 → 2 (terminal) of −1 steps, with the option "right until the end".
    fn corridor() -> (FiniteMdp, MarkovOption) {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 1.0, -1.0)
            .transition(1, 0, 2, 1.0, -1.0)
            .terminal(2)
            .initial_state(0);
        let mdp = b.build().unwrap();
        let policy = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(ActionId(0)), None]);
        let init = StateSet::from_states(3, [StateId(0), StateId(1)]).unwrap();
        let option = MarkovOption::new(&mdp, init, policy, vec![0.0, 0.0, 1.0]).unwrap();
        (mdp, option)
    }

    #[test]
    fn initial_values_come_from_the_choice_models() {
        let (mdp, option) = corridor();
        let smdp = Smdp::new(&mdp, vec![option], true).unwrap();
        let gamma = 0.9;
        let models = smdp.option_models(gamma, ModelMethod::Dense).unwrap();
        let params = QLearning {
            gamma,
            ..QLearning::default()
        };
        let agent = SmdpQLearner::with_initial_values(&smdp, params.clone(), |s, c| match c {
            Choice::Primitive(a) => mdp.expected_reward(s, a),
            Choice::Option(o) => models[o.index()].reward(s),
        })
        .unwrap();
        let option = Choice::Option(OptionId(0));
        // two steps of −1 from state 0: −1 − 0.9
        assert!((agent.get(StateId(0), option).unwrap() + 1.9).abs() < 1e-12);
        assert_eq!(agent.get(StateId(1), option), Some(-1.0));
        assert_eq!(agent.get(StateId(0), Choice::Primitive(ActionId(0))), Some(-1.0));
        assert_eq!(agent.get(StateId(2), option), None);
        assert_eq!(agent.greedy(StateId(0)), Some(Choice::Primitive(ActionId(0))));
        let constant = SmdpQLearner::new(
            &smdp,
            QLearning {
                initial_q: 3.0,
                ..params.clone()
            },
        )
        .unwrap();
        assert_eq!(constant.row(StateId(0)), &[3.0, 3.0]);
        let bad = SmdpQLearner::with_initial_values(&smdp, params, |_, _| f64::INFINITY);
        assert!(matches!(bad, Err(MdpError::InvalidParameter { name: "initial_q", .. })));
    }

    #[test]
    fn rewards_too_large_for_finite_values_are_refused() {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 1.0, -1.0)
            .transition(1, 0, 2, 1.0, 1e308)
            .terminal(2)
            .initial_state(0);
        let mdp = b.build().unwrap();
        let smdp = Smdp::new(&mdp, Vec::new(), true).unwrap();
        assert_eq!(
            SmdpQLearner::new(&smdp, QLearning::default()).unwrap_err().to_string(),
            "state 1, action 0, next state 2: reward 1e308 is too large for Q-learning with gamma 0.99: \
             values stay finite only for rewards up to 4.494e305 in magnitude"
        );
    }
}
