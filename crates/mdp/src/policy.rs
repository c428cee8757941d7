//! Policies and action-value tables.

use crate::error::{MdpError, PROBABILITY_TOLERANCE, Result, check_positive};
use crate::model::Mdp;
use crate::{ActionId, StateId};
use rand::{Rng, RngExt};
use serde::Serialize;

/// A (possibly stochastic) Markov policy over the states of a model.
pub trait Policy {
    /// Number of states the policy is defined over.
    fn n_states(&self) -> usize;

    /// Calls `f(action, probability)` for every action the policy may take in `s`, with
    /// positive probability, in increasing action order. Calls nothing where the policy
    /// takes no action (terminal states).
    fn for_each_action(&self, s: StateId, f: impl FnMut(ActionId, f64));

    /// Draws the action taken in `s`, or `None` where the policy takes no action.
    fn sample(&self, s: StateId, rng: &mut impl Rng) -> Option<ActionId>;

    /// Checks the policy against `model`: defined over its states, in every non-terminal
    /// state a distribution over available actions, no action in terminal states.
    ///
    /// # Errors
    /// [`MdpError::Length`], [`MdpError::UnavailableAction`], [`MdpError::MissingAction`],
    /// [`MdpError::PolicyProbability`], [`MdpError::PolicyRowSum`].
    fn check<M: Mdp + ?Sized>(&self, model: &M) -> Result<()> {
        if self.n_states() != model.n_states() {
            return Err(MdpError::Length {
                what: "policy",
                expected: model.n_states(),
                found: self.n_states(),
            });
        }
        for s in StateId::all(model.n_states()) {
            let (mut sum, mut count) = (0.0, 0usize);
            let mut bad = None;
            self.for_each_action(s, |a, p| {
                count += 1;
                sum += p;
                if bad.is_none() {
                    if a.index() >= model.n_actions() || !model.is_available(s, a) {
                        bad = Some(MdpError::UnavailableAction { state: s, action: a });
                    } else if !(0.0..=1.0).contains(&p) {
                        bad = Some(MdpError::PolicyProbability {
                            state: s,
                            action: a,
                            prob: p,
                        });
                    }
                }
            });
            if let Some(e) = bad {
                return Err(e);
            }
            if model.is_terminal(s) {
                continue;
            }
            if count == 0 {
                return Err(MdpError::MissingAction { state: s });
            }
            if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                return Err(MdpError::PolicyRowSum { state: s, sum });
            }
        }
        Ok(())
    }
}

/// A deterministic policy: one action per state, none in terminal states.
///
/// Serialises as a list with `null` where there is no action.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct DeterministicPolicy {
    actions: Vec<Option<ActionId>>,
}

impl DeterministicPolicy {
    /// A policy from its table, without checking it against a model.
    pub fn new(actions: Vec<Option<ActionId>>) -> Self {
        Self { actions }
    }

    /// A policy checked against `model`: one entry per state, an available action in
    /// every non-terminal state.
    ///
    /// # Errors
    /// [`MdpError::Length`], [`MdpError::MissingAction`], [`MdpError::UnavailableAction`].
    pub fn for_model<M: Mdp + ?Sized>(model: &M, actions: Vec<Option<ActionId>>) -> Result<Self> {
        let p = Self::new(actions);
        Policy::check(&p, model)?;
        Ok(p)
    }

    /// The action taken in `s`.
    #[inline]
    pub fn action(&self, s: StateId) -> Option<ActionId> {
        self.actions[s.index()]
    }

    /// The table of actions.
    pub fn actions(&self) -> &[Option<ActionId>] {
        &self.actions
    }
}

impl Policy for DeterministicPolicy {
    fn n_states(&self) -> usize {
        self.actions.len()
    }
    #[inline]
    fn for_each_action(&self, s: StateId, mut f: impl FnMut(ActionId, f64)) {
        if let Some(a) = self.actions[s.index()] {
            f(a, 1.0);
        }
    }
    #[inline]
    fn sample(&self, s: StateId, _rng: &mut impl Rng) -> Option<ActionId> {
        self.actions[s.index()]
    }
}

/// A stochastic policy: a distribution over the available actions of each non-terminal
/// state, stored densely as `S × A` probabilities.
#[derive(Debug, Clone, PartialEq)]
pub struct StochasticPolicy {
    n_actions: usize,
    probs: Vec<f64>,
}

impl StochasticPolicy {
    /// A policy from its `S × A` table (`s * n_actions + a`), checked against `model`:
    /// probabilities in `[0, 1]`, zero on unavailable actions, rows summing to one in
    /// non-terminal states and to zero in terminal states.
    ///
    /// # Errors
    /// [`MdpError::Length`], [`MdpError::PolicyProbability`],
    /// [`MdpError::UnavailableAction`], [`MdpError::PolicyRowSum`].
    pub fn for_model<M: Mdp + ?Sized>(model: &M, probs: Vec<f64>) -> Result<Self> {
        let (n_states, n_actions) = (model.n_states(), model.n_actions());
        if probs.len() != n_states * n_actions {
            return Err(MdpError::Length {
                what: "policy table",
                expected: n_states * n_actions,
                found: probs.len(),
            });
        }
        for s in StateId::all(n_states) {
            let row = &probs[s.index() * n_actions..(s.index() + 1) * n_actions];
            let mut sum = 0.0;
            for (a, &p) in ActionId::all(n_actions).zip(row) {
                if !(0.0..=1.0).contains(&p) {
                    return Err(MdpError::PolicyProbability {
                        state: s,
                        action: a,
                        prob: p,
                    });
                }
                if p > 0.0 && !model.is_available(s, a) {
                    return Err(MdpError::UnavailableAction { state: s, action: a });
                }
                sum += p;
            }
            let target = if model.is_terminal(s) { 0.0 } else { 1.0 };
            if (sum - target).abs() > PROBABILITY_TOLERANCE {
                return Err(MdpError::PolicyRowSum { state: s, sum });
            }
        }
        Ok(Self { n_actions, probs })
    }

    /// The policy that takes each available action with equal probability.
    pub fn uniform<M: Mdp + ?Sized>(model: &M) -> Self {
        let n_actions = model.n_actions();
        let mut probs = vec![0.0; model.n_states() * n_actions];
        for s in StateId::all(model.n_states()) {
            if model.is_terminal(s) {
                continue;
            }
            let avail: Vec<ActionId> = model.actions(s).collect();
            for a in &avail {
                probs[s.index() * n_actions + a.index()] = 1.0 / avail.len() as f64;
            }
        }
        Self { n_actions, probs }
    }

    /// Probability of `a` in `s`.
    #[inline]
    pub fn prob(&self, s: StateId, a: ActionId) -> f64 {
        self.probs[s.index() * self.n_actions + a.index()]
    }

    /// The row of `s`.
    #[inline]
    pub fn row(&self, s: StateId) -> &[f64] {
        &self.probs[s.index() * self.n_actions..(s.index() + 1) * self.n_actions]
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The whole `S × A` table.
    pub fn table(&self) -> &[f64] {
        &self.probs
    }

    /// Builds a policy from a table that the caller guarantees valid (crate internal).
    pub(crate) fn from_table_unchecked(n_actions: usize, probs: Vec<f64>) -> Self {
        Self { n_actions, probs }
    }
}

impl Policy for StochasticPolicy {
    fn n_states(&self) -> usize {
        self.probs.len() / self.n_actions.max(1)
    }
    #[inline]
    fn for_each_action(&self, s: StateId, mut f: impl FnMut(ActionId, f64)) {
        for (a, &p) in ActionId::all(self.n_actions).zip(self.row(s)) {
            if p > 0.0 {
                f(a, p);
            }
        }
    }
    fn sample(&self, s: StateId, rng: &mut impl Rng) -> Option<ActionId> {
        let row = self.row(s);
        let mut u: f64 = rng.random();
        let mut last = None;
        for (a, &p) in ActionId::all(self.n_actions).zip(row) {
            if p > 0.0 {
                if u < p {
                    return Some(a);
                }
                u -= p;
                last = Some(a);
            }
        }
        last
    }
}

/// Either kind of policy, for places that store one without being generic.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyPolicy {
    /// A deterministic policy.
    Deterministic(DeterministicPolicy),
    /// A stochastic policy.
    Stochastic(StochasticPolicy),
}

impl Policy for AnyPolicy {
    fn n_states(&self) -> usize {
        match self {
            AnyPolicy::Deterministic(p) => p.n_states(),
            AnyPolicy::Stochastic(p) => p.n_states(),
        }
    }
    fn for_each_action(&self, s: StateId, f: impl FnMut(ActionId, f64)) {
        match self {
            AnyPolicy::Deterministic(p) => p.for_each_action(s, f),
            AnyPolicy::Stochastic(p) => p.for_each_action(s, f),
        }
    }
    fn sample(&self, s: StateId, rng: &mut impl Rng) -> Option<ActionId> {
        match self {
            AnyPolicy::Deterministic(p) => p.sample(s, rng),
            AnyPolicy::Stochastic(p) => p.sample(s, rng),
        }
    }
}

impl From<DeterministicPolicy> for AnyPolicy {
    fn from(p: DeterministicPolicy) -> Self {
        AnyPolicy::Deterministic(p)
    }
}

impl From<StochasticPolicy> for AnyPolicy {
    fn from(p: StochasticPolicy) -> Self {
        AnyPolicy::Stochastic(p)
    }
}

/// Action values `Q(s, a)`, `S × A`, with `None` where an action is unavailable.
///
/// Internally, unavailable entries are `-∞`; every stored finite value is a real
/// action value.
#[derive(Debug, Clone, PartialEq)]
pub struct QTable {
    n_actions: usize,
    q: Vec<f64>,
}

impl QTable {
    /// A table holding `init` for every available action of `model`.
    pub fn new<M: Mdp + ?Sized>(model: &M, init: f64) -> Self {
        let n_actions = model.n_actions();
        let mut q = vec![f64::NEG_INFINITY; model.n_states() * n_actions];
        for s in StateId::all(model.n_states()) {
            for a in model.actions(s) {
                q[s.index() * n_actions + a.index()] = init;
            }
        }
        Self { n_actions, q }
    }

    /// `Q(s, a)`, or `None` when `a` is unavailable in `s`.
    #[inline]
    pub fn get(&self, s: StateId, a: ActionId) -> Option<f64> {
        let v = self.q[s.index() * self.n_actions + a.index()];
        (v != f64::NEG_INFINITY).then_some(v)
    }

    /// Sets `Q(s, a)`.
    ///
    /// # Panics
    /// If `(s, a)` is unavailable (its entry is `-∞`) or `value` is not finite: both would
    /// break the table's invariant.
    #[inline]
    pub fn set(&mut self, s: StateId, a: ActionId, value: f64) {
        let slot = &mut self.q[s.index() * self.n_actions + a.index()];
        assert!(
            *slot != f64::NEG_INFINITY && value.is_finite(),
            "Q({s:?}, {a:?}) set to {value}"
        );
        *slot = value;
    }

    /// The row of `s`, `-∞` where unavailable.
    #[inline]
    pub fn row(&self, s: StateId) -> &[f64] {
        &self.q[s.index() * self.n_actions..(s.index() + 1) * self.n_actions]
    }

    /// `max_a Q(s, a)`, or 0 where no action is available (terminal states).
    #[inline]
    pub fn max(&self, s: StateId) -> f64 {
        let m = self.row(s).iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY { 0.0 } else { m }
    }

    /// The first action with the largest value in `s`, or `None` where none is available.
    #[inline]
    pub fn argmax(&self, s: StateId) -> Option<ActionId> {
        let mut best: Option<(ActionId, f64)> = None;
        for (a, &v) in ActionId::all(self.n_actions).zip(self.row(s)) {
            if v != f64::NEG_INFINITY && best.is_none_or(|(_, b)| v > b) {
                best = Some((a, v));
            }
        }
        best.map(|(a, _)| a)
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.q.len() / self.n_actions.max(1)
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The table as rows of `Option<f64>` (`None` where unavailable), e.g. for JSON.
    pub fn to_rows(&self) -> Vec<Vec<Option<f64>>> {
        StateId::all(self.n_states())
            .map(|s| ActionId::all(self.n_actions).map(|a| self.get(s, a)).collect())
            .collect()
    }

    /// The state values `max_a Q(s, a)` (0 in terminal states).
    pub fn values(&self) -> Vec<f64> {
        StateId::all(self.n_states()).map(|s| self.max(s)).collect()
    }

    /// The greedy policy: the first maximising action in each state.
    pub fn greedy(&self) -> DeterministicPolicy {
        DeterministicPolicy::new(StateId::all(self.n_states()).map(|s| self.argmax(s)).collect())
    }

    /// The Boltzmann (softmax) policy `π(a|s) ∝ exp(Q(s,a)/τ)` over available actions,
    /// computed with the maximum subtracted so that it cannot overflow.
    ///
    /// # Errors
    /// [`MdpError::InvalidParameter`] unless `temperature` is finite and positive.
    pub fn boltzmann(&self, temperature: f64) -> Result<StochasticPolicy> {
        check_positive("temperature", temperature)?;
        let mut probs = vec![0.0; self.q.len()];
        for s in StateId::all(self.n_states()) {
            let row = self.row(s);
            let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if m == f64::NEG_INFINITY {
                continue;
            }
            let out = &mut probs[s.index() * self.n_actions..(s.index() + 1) * self.n_actions];
            let mut z = 0.0;
            for (o, &q) in out.iter_mut().zip(row) {
                *o = if q == f64::NEG_INFINITY {
                    0.0
                } else {
                    ((q - m) / temperature).exp()
                };
                z += *o;
            }
            for o in out.iter_mut() {
                *o /= z;
            }
        }
        Ok(StochasticPolicy::from_table_unchecked(self.n_actions, probs))
    }

    /// Builds a table from raw values laid out `s * n_actions + a` (crate internal).
    pub(crate) fn from_raw(n_actions: usize, q: Vec<f64>) -> Self {
        Self { n_actions, q }
    }

    /// Mutable access to a raw entry (crate internal; keeps `-∞` for unavailable).
    #[inline]
    pub(crate) fn raw_mut(&mut self, s: StateId, a: ActionId) -> &mut f64 {
        &mut self.q[s.index() * self.n_actions + a.index()]
    }
}

/// The Q-values of `values`: `Q(s, a) = R(s, a) + γ Σ P(s'|s,a) V(s')`.
///
/// # Complexity
/// O(number of transitions).
pub fn q_values<M: Mdp + ?Sized>(model: &M, values: &[f64], gamma: f64) -> QTable {
    let n_actions = model.n_actions();
    let mut q = vec![f64::NEG_INFINITY; model.n_states() * n_actions];
    for s in StateId::all(model.n_states()) {
        if model.is_terminal(s) {
            continue;
        }
        for a in model.actions(s) {
            q[s.index() * n_actions + a.index()] = model.backup(s, a, gamma, values);
        }
    }
    QTable::from_raw(n_actions, q)
}

/// The greedy policy for `values`: in each non-terminal state the first action with the
/// largest Q-value.
pub fn greedy_policy<M: Mdp + ?Sized>(model: &M, values: &[f64], gamma: f64) -> DeterministicPolicy {
    DeterministicPolicy::new(
        StateId::all(model.n_states())
            .map(|s| {
                if model.is_terminal(s) {
                    return None;
                }
                let mut best: Option<(ActionId, f64)> = None;
                for a in model.actions(s) {
                    let q = model.backup(s, a, gamma, values);
                    if best.is_none_or(|(_, b)| q > b) {
                        best = Some((a, q));
                    }
                }
                best.map(|(a, _)| a)
            })
            .collect(),
    )
}

/// The Boltzmann policy of the Q-values of `values`; see [`QTable::boltzmann`].
///
/// # Errors
/// [`MdpError::InvalidParameter`] unless `temperature` is finite and positive.
pub fn boltzmann_policy<M: Mdp + ?Sized>(
    model: &M,
    values: &[f64],
    gamma: f64,
    temperature: f64,
) -> Result<StochasticPolicy> {
    q_values(model, values, gamma).boltzmann(temperature)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FiniteMdp;
    use crate::test_models::{BELOW_ONE, BELOW_QUARTER, EIGHTH, Fixed, HALF, QUARTER, THREE_EIGHTHS, ZERO};
    use rand::SeedableRng;

    fn two_actions() -> FiniteMdp {
        let mut b = FiniteMdp::builder(2, 3);
        b.transition(0, 0, 1, 1.0, 1.0)
            .transition(0, 2, 1, 1.0, 3.0)
            .terminal(1)
            .initial_state(0);
        b.build().unwrap()
    }

    #[test]
    fn greedy_and_boltzmann_respect_availability() {
        let m = two_actions();
        let q = q_values(&m, &[0.0, 0.0], 0.9);
        assert_eq!(q.get(StateId(0), ActionId(1)), None);
        assert_eq!(q.argmax(StateId(0)), Some(ActionId(2)));
        assert_eq!(q.argmax(StateId(1)), None);
        let pi = q.boltzmann(1.0).unwrap();
        let e = (-2.0f64).exp();
        assert!((pi.prob(StateId(0), ActionId(0)) - e / (1.0 + e)).abs() < 1e-12);
        assert_eq!(pi.prob(StateId(0), ActionId(1)), 0.0);
        StochasticPolicy::for_model(&m, pi.table().to_vec()).unwrap();
        // extreme values do not overflow
        let mut q2 = q.clone();
        q2.set(StateId(0), ActionId(2), 1e300);
        let pi2 = q2.boltzmann(1e-3).unwrap();
        assert_eq!(pi2.prob(StateId(0), ActionId(2)), 1.0);
        assert_eq!(
            q.boltzmann(0.0),
            Err(MdpError::InvalidParameter {
                name: "temperature",
                value: 0.0,
                expected: "must be finite and > 0"
            })
        );
    }

    #[test]
    fn policies_are_checked_against_the_model() {
        let m = two_actions();
        assert_eq!(
            DeterministicPolicy::for_model(&m, vec![Some(ActionId(1)), None]),
            Err(MdpError::UnavailableAction {
                state: StateId(0),
                action: ActionId(1)
            })
        );
        assert_eq!(
            DeterministicPolicy::for_model(&m, vec![None, None]),
            Err(MdpError::MissingAction { state: StateId(0) })
        );
        assert_eq!(
            StochasticPolicy::for_model(&m, vec![0.5, 0.0, 0.4, 0.0, 0.0, 0.0]),
            Err(MdpError::PolicyRowSum {
                state: StateId(0),
                sum: 0.9
            })
        );
    }

    /// 3 states, 3 actions: in 0 actions 0 (to 1 or 2) and 1 (stays); in 1 action 2
    /// (to 2); 2 is terminal.
    fn three_states() -> FiniteMdp {
        let mut b = FiniteMdp::builder(3, 3);
        b.transition(0, 0, 1, 0.5, 1.0)
            .transition(0, 0, 2, 0.5, 0.0)
            .transition(0, 1, 0, 1.0, -1.0)
            .transition(1, 2, 2, 1.0, 2.0)
            .terminal(2);
        b.build().unwrap()
    }

    fn visits(p: &impl Policy, s: StateId) -> Vec<(ActionId, f64)> {
        let mut out = Vec::new();
        p.for_each_action(s, |a, q| out.push((a, q)));
        out
    }

    #[test]
    fn the_check_of_a_policy_names_its_first_fault() {
        let m = three_states();
        let det = |v: &[Option<u32>]| DeterministicPolicy::new(v.iter().map(|a| a.map(ActionId)).collect());
        let table = |v: &[f64]| StochasticPolicy::from_table_unchecked(3, v.to_vec());
        assert_eq!(
            det(&[Some(0), Some(2)]).check(&m),
            Err(MdpError::Length {
                what: "policy",
                expected: 3,
                found: 2
            })
        );
        det(&[Some(1), Some(2), None]).check(&m).unwrap();
        // an action past the last, one the state does not have, one in a terminal state
        for (actions, state, action) in [
            ([Some(7), Some(2), None], 0, 7),
            ([Some(2), Some(2), None], 0, 2),
            ([Some(0), Some(0), None], 1, 0),
            ([Some(0), Some(2), Some(1)], 2, 1),
        ] {
            assert_eq!(
                det(&actions).check(&m),
                Err(MdpError::UnavailableAction {
                    state: StateId(state),
                    action: ActionId(action)
                }),
                "{actions:?}"
            );
        }
        assert_eq!(
            det(&[Some(0), None, None]).check(&m),
            Err(MdpError::MissingAction { state: StateId(1) })
        );
        // a probability above 1 is named before the sum, and the first fault of a row wins
        assert_eq!(
            table(&[1.5, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).check(&m),
            Err(MdpError::PolicyProbability {
                state: StateId(0),
                action: ActionId(0),
                prob: 1.5
            })
        );
        assert_eq!(
            table(&[0.0, 0.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).check(&m),
            Err(MdpError::UnavailableAction {
                state: StateId(0),
                action: ActionId(2)
            })
        );
        assert_eq!(
            table(&[0.0, 0.0, 1.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).check(&m),
            Err(MdpError::UnavailableAction {
                state: StateId(0),
                action: ActionId(2)
            })
        );
        // sums within the tolerance pass, beyond it they do not
        table(&[0.5, 0.5 + 0.5e-9, 0.0, 0.0, 0.0, 1.0 - 0.5e-9, 0.0, 0.0, 0.0])
            .check(&m)
            .unwrap();
        let e = table(&[0.5, 0.5, 0.0, 0.0, 0.0, 1.0 - 2e-9, 0.0, 0.0, 0.0]).check(&m);
        assert!(
            matches!(e, Err(MdpError::PolicyRowSum { state: StateId(1), sum }) if sum == 1.0 - 2e-9),
            "{e:?}"
        );
        let e = table(&[0.5, 0.5 + 2e-9, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).check(&m);
        assert!(
            matches!(e, Err(MdpError::PolicyRowSum { state: StateId(0), .. })),
            "{e:?}"
        );
        // both kinds through AnyPolicy
        let any: AnyPolicy = det(&[Some(0), None, None]).into();
        assert_eq!(any.check(&m), Err(MdpError::MissingAction { state: StateId(1) }));
        let any: AnyPolicy = table(&[0.5; 9]).into();
        assert_eq!(any.n_states(), 3);
        assert!(any.check(&m).is_err());
    }

    #[test]
    fn a_stochastic_table_is_checked_entry_by_entry() {
        let m = three_states();
        let check = |v: &[f64]| StochasticPolicy::for_model(&m, v.to_vec());
        assert_eq!(
            check(&[0.5; 8]),
            Err(MdpError::Length {
                what: "policy table",
                expected: 9,
                found: 8
            })
        );
        for bad in [-0.1, 1.1, f64::NAN] {
            let e = check(&[bad, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap_err();
            assert!(
                matches!(e, MdpError::PolicyProbability { state: StateId(0), action: ActionId(0), prob }
                    if prob.to_bits() == bad.to_bits()),
                "{bad}: {e:?}"
            );
        }
        // a zero on an unavailable action is fine, a positive one is not, nor is an
        // action in a terminal state
        let ok = check(&[0.25, 0.75, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(ok.prob(StateId(0), ActionId(1)), 0.75);
        assert_eq!(ok.prob(StateId(1), ActionId(2)), 1.0);
        assert_eq!(ok.prob(StateId(1), ActionId(0)), 0.0);
        assert_eq!(ok.row(StateId(1)), &[0.0, 0.0, 1.0]);
        assert_eq!((ok.n_actions(), ok.n_states(), ok.table().len()), (3, 3, 9));
        assert_eq!(
            check(&[0.25, 0.75, 0.0, 0.5, 0.0, 0.5, 0.0, 0.0, 0.0]),
            Err(MdpError::UnavailableAction {
                state: StateId(1),
                action: ActionId(0)
            })
        );
        assert_eq!(
            check(&[0.25, 0.75, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1e-12]),
            Err(MdpError::UnavailableAction {
                state: StateId(2),
                action: ActionId(2)
            })
        );
        // rows sum to 1, within the tolerance
        check(&[0.25, 0.75 + 0.5e-9, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(
            check(&[0.25, 0.5, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
            Err(MdpError::PolicyRowSum {
                state: StateId(0),
                sum: 0.75
            })
        );
        assert_eq!(
            check(&[0.25, 0.75, 0.0, 0.0, 0.0, 1.0 + 2e-9, 0.0, 0.0, 0.0]),
            Err(MdpError::PolicyProbability {
                state: StateId(1),
                action: ActionId(2),
                prob: 1.0 + 2e-9
            })
        );
        let e = check(&[0.25, 0.75, 0.0, 0.0, 0.0, 0.999_999_99, 0.0, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, MdpError::PolicyRowSum { state: StateId(1), .. }), "{e:?}");
    }

    #[test]
    fn the_uniform_policy_spreads_over_the_available_actions() {
        let m = three_states();
        let u = StochasticPolicy::uniform(&m);
        assert_eq!(u.table(), &[0.5, 0.5, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        u.check(&m).unwrap();
        // for_each_action: positive entries only, in increasing action order
        assert_eq!(visits(&u, StateId(0)), vec![(ActionId(0), 0.5), (ActionId(1), 0.5)]);
        assert_eq!(visits(&u, StateId(2)), vec![]);
        let d = DeterministicPolicy::new(vec![Some(ActionId(1)), Some(ActionId(2)), None]);
        assert_eq!(visits(&d, StateId(1)), vec![(ActionId(2), 1.0)]);
        assert_eq!(visits(&d, StateId(2)), vec![]);
        assert_eq!((d.action(StateId(0)), d.actions().len()), (Some(ActionId(1)), 3));
        let any: AnyPolicy = u.clone().into();
        assert_eq!(visits(&any, StateId(0)), visits(&u, StateId(0)));
        let any: AnyPolicy = d.clone().into();
        assert_eq!(visits(&any, StateId(1)), visits(&d, StateId(1)));
        assert_eq!(any.n_states(), 3);
        assert_eq!(any.sample(StateId(0), &mut Fixed(ZERO)), Some(ActionId(1)));
        // a model without actions: no row is lost to a division by zero
        let none = StochasticPolicy::from_table_unchecked(0, vec![]);
        assert_eq!(none.n_states(), 0);
    }

    #[test]
    fn a_draw_takes_the_action_whose_interval_holds_it() {
        let m = three_states();
        let pi = StochasticPolicy::for_model(&m, vec![0.25, 0.75, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        // u = 0, u = 0.25 exactly (the start of the second interval), u just below 1
        assert_eq!(pi.sample(StateId(0), &mut Fixed(ZERO)), Some(ActionId(0)));
        assert_eq!(pi.sample(StateId(0), &mut Fixed(QUARTER)), Some(ActionId(1)));
        assert_eq!(pi.sample(StateId(0), &mut Fixed(BELOW_QUARTER)), Some(ActionId(0)));
        assert_eq!(pi.sample(StateId(0), &mut Fixed(BELOW_ONE)), Some(ActionId(1)));
        assert_eq!(pi.sample(StateId(2), &mut Fixed(ZERO)), None);
        let any: AnyPolicy = pi.into();
        assert_eq!(any.sample(StateId(0), &mut Fixed(QUARTER)), Some(ActionId(1)));
        // a row whose sum rounds below the draw ends at its last positive action
        let short = StochasticPolicy::from_table_unchecked(4, vec![0.5, 0.0, 0.5 - 1e-12, 0.0]);
        assert_eq!(short.sample(StateId(0), &mut Fixed(BELOW_ONE)), Some(ActionId(2)));
        // three intervals: what is left of the draw after each one decides the next
        let three = StochasticPolicy::from_table_unchecked(4, vec![0.25, 0.25, 0.5, 0.0]);
        for (u, a) in [(EIGHTH, 0), (THREE_EIGHTHS, 1), (HALF, 2), (BELOW_ONE, 2)] {
            assert_eq!(three.sample(StateId(0), &mut Fixed(u)), Some(ActionId(a)), "{u}");
        }
        let det = DeterministicPolicy::new(vec![Some(ActionId(1)), None]);
        assert_eq!(det.sample(StateId(0), &mut Fixed(BELOW_ONE)), Some(ActionId(1)));
        assert_eq!(det.sample(StateId(1), &mut Fixed(ZERO)), None);
    }

    #[test]
    fn a_q_table_keeps_unavailable_actions_out() {
        let m = three_states();
        let mut q = QTable::new(&m, 2.5);
        assert_eq!((q.n_states(), q.n_actions()), (3, 3));
        assert_eq!(
            q.to_rows(),
            vec![
                vec![Some(2.5), Some(2.5), None],
                vec![None, None, Some(2.5)],
                vec![None, None, None]
            ]
        );
        assert_eq!(q.row(StateId(1)), &[f64::NEG_INFINITY, f64::NEG_INFINITY, 2.5]);
        // ties go to the first action; the terminal state has value 0 and no action
        assert_eq!(q.argmax(StateId(0)), Some(ActionId(0)));
        q.set(StateId(0), ActionId(1), 3.0);
        assert_eq!(q.argmax(StateId(0)), Some(ActionId(1)));
        q.set(StateId(1), ActionId(2), -4.0);
        assert_eq!(q.values(), vec![3.0, -4.0, 0.0]);
        assert_eq!(q.max(StateId(2)), 0.0);
        assert_eq!(q.greedy().actions(), &[Some(ActionId(1)), Some(ActionId(2)), None]);
        let all_negative = QTable::from_raw(2, vec![-5.0, -3.0]);
        assert_eq!(
            (all_negative.max(StateId(0)), all_negative.argmax(StateId(0))),
            (-3.0, Some(ActionId(1)))
        );
        // Boltzmann over the two available actions of state 0, none in the terminal state
        let pi = q.boltzmann(2.0).unwrap();
        let e = (-0.25f64).exp();
        assert!((pi.prob(StateId(0), ActionId(1)) - 1.0 / (1.0 + e)).abs() < 1e-15);
        assert!((pi.prob(StateId(0), ActionId(0)) - e / (1.0 + e)).abs() < 1e-15);
        assert_eq!(pi.row(StateId(1)), &[0.0, 0.0, 1.0]);
        assert_eq!(pi.row(StateId(2)), &[0.0, 0.0, 0.0]);
        StochasticPolicy::for_model(&m, pi.table().to_vec()).unwrap();
        for t in [f64::INFINITY, -1.0, f64::NAN] {
            assert!(
                matches!(
                    q.boltzmann(t),
                    Err(MdpError::InvalidParameter {
                        name: "temperature",
                        ..
                    })
                ),
                "{t}"
            );
        }
    }

    #[test]
    #[should_panic(expected = "set to")]
    fn an_unavailable_action_value_cannot_be_set() {
        QTable::new(&three_states(), 0.0).set(StateId(0), ActionId(2), 1.0);
    }

    #[test]
    #[should_panic(expected = "set to NaN")]
    fn a_value_that_is_not_finite_cannot_be_set() {
        QTable::new(&three_states(), 0.0).set(StateId(0), ActionId(0), f64::NAN);
    }

    #[test]
    fn q_values_and_the_greedy_policy_are_one_step_backups() {
        let m = three_states();
        let v = [10.0, 4.0, 100.0];
        let q = q_values(&m, &v, 0.5);
        // Q(0,0) = 0.5·1 + 0.5·0 + 0.5·(0.5·4 + 0.5·100); Q(0,1) = −1 + 0.5·10
        assert_eq!(q.get(StateId(0), ActionId(0)), Some(0.5 + 0.5 * 52.0));
        assert_eq!(q.get(StateId(0), ActionId(1)), Some(-1.0 + 5.0));
        assert_eq!(q.get(StateId(1), ActionId(2)), Some(2.0 + 50.0));
        assert_eq!(q.to_rows()[2], vec![None, None, None]);
        assert_eq!(
            greedy_policy(&m, &v, 0.5).actions(),
            &[Some(ActionId(0)), Some(ActionId(2)), None]
        );
        // a value of 0 for the terminal state and a larger one at 0: action 1 wins
        let v2 = [20.0, 4.0, 0.0];
        assert_eq!(greedy_policy(&m, &v2, 0.5).action(StateId(0)), Some(ActionId(1)));
        // equal backups: the first action
        // Q(0,0) = 0.5 + 0.5·6 = 3.5 = −1 + 0.5·9 = Q(0,1)
        let tie = [9.0, 6.0, 6.0];
        let qt = q_values(&m, &tie, 0.5);
        assert_eq!(qt.get(StateId(0), ActionId(0)), qt.get(StateId(0), ActionId(1)));
        assert_eq!(greedy_policy(&m, &tie, 0.5).action(StateId(0)), Some(ActionId(0)));
        let pi = boltzmann_policy(&m, &v, 0.5, 1.0).unwrap();
        assert_eq!(pi, q.boltzmann(1.0).unwrap());
        assert!(boltzmann_policy(&m, &v, 0.5, 0.0).is_err());
    }

    #[test]
    fn stochastic_sampling_follows_probabilities() {
        let m = two_actions();
        let pi = StochasticPolicy::for_model(&m, vec![0.25, 0.0, 0.75, 0.0, 0.0, 0.0]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let twos = (0..n)
            .filter(|_| pi.sample(StateId(0), &mut rng) == Some(ActionId(2)))
            .count();
        let freq = twos as f64 / n as f64;
        assert!((freq - 0.75).abs() < 0.02, "{freq}");
        assert_eq!(pi.sample(StateId(1), &mut rng), None);
    }
}
