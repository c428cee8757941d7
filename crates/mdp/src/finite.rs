//! [`FiniteMdp`]: a stored MDP with sparse transitions.

use crate::error::{MdpError, PROBABILITY_TOLERANCE, Result};
use crate::model::{Mdp, Transition, check_initial};
use crate::{ActionId, StateId};

/// A finite MDP stored in compressed sparse rows: for each `(state, action)` a slice of
/// [`Transition`]s.
///
/// An action is available in a state exactly when it has transitions there. Terminal
/// states have none. Built only through [`FiniteMdpBuilder`] (or the importers in
/// [`spec`](crate::spec)), which validate every rule of [`Mdp`].
///
/// # Example
/// ```
/// use hirl_mdp::{ActionId, FiniteMdp, Mdp, StateId};
///
/// // A two-state chain: action 0 in state 0 reaches the terminal state 1 with reward 1.
/// let mut b = FiniteMdp::builder(2, 1);
/// b.transition(0, 0, 1, 1.0, 1.0);
/// b.terminal(1);
/// b.initial_state(0);
/// let mdp = b.build()?;
/// assert_eq!(mdp.row(StateId(0), ActionId(0)).len(), 1);
/// assert!(mdp.is_terminal(StateId(1)));
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FiniteMdp {
    n_states: usize,
    n_actions: usize,
    /// `row_start[s * A + a] .. row_start[s * A + a + 1]` indexes `transitions`.
    row_start: Vec<usize>,
    transitions: Vec<Transition>,
    /// Expected immediate reward per `(s, a)`; zero where unavailable.
    expected: Vec<f64>,
    terminal: Vec<bool>,
    initial: Vec<(StateId, f64)>,
}

impl FiniteMdp {
    /// Starts building a model with `n_states` states and `n_actions` actions.
    pub fn builder(n_states: usize, n_actions: usize) -> FiniteMdpBuilder {
        FiniteMdpBuilder::new(n_states, n_actions)
    }

    /// The transitions of `a` in `s`, sorted by next state; empty when unavailable.
    ///
    /// # Panics
    /// If `s` or `a` is out of range.
    #[inline]
    pub fn row(&self, s: StateId, a: ActionId) -> &[Transition] {
        let k = s.index() * self.n_actions + a.index();
        &self.transitions[self.row_start[k]..self.row_start[k + 1]]
    }

    /// Total number of stored transitions.
    pub fn n_transitions(&self) -> usize {
        self.transitions.len()
    }

    /// The terminal states, in increasing order.
    pub fn terminal_states(&self) -> impl Iterator<Item = StateId> + '_ {
        StateId::all(self.n_states).filter(|s| self.terminal[s.index()])
    }

    /// Builds the stored form of any model, e.g. to cache a computed one.
    ///
    /// # Errors
    /// Whatever rule of [`Mdp`] `model` breaks.
    pub fn from_model<M: Mdp + ?Sized>(model: &M) -> Result<Self> {
        let mut b = FiniteMdpBuilder::new(model.n_states(), model.n_actions());
        for s in StateId::all(model.n_states()) {
            if model.is_terminal(s) {
                b.terminal(s.index());
            }
            for a in model.actions(s) {
                for t in model.transitions(s, a) {
                    b.transition_done(s.index(), a.index(), t.next.index(), t.prob, t.reward, t.done);
                }
            }
        }
        b.initial(model.initial_distribution().into_iter().map(|(s, p)| (s.index(), p)));
        b.build()
    }
}

impl Mdp for FiniteMdp {
    #[inline]
    fn n_states(&self) -> usize {
        self.n_states
    }
    #[inline]
    fn n_actions(&self) -> usize {
        self.n_actions
    }
    #[inline]
    fn is_terminal(&self, s: StateId) -> bool {
        self.terminal[s.index()]
    }
    #[inline]
    fn is_available(&self, s: StateId, a: ActionId) -> bool {
        let k = s.index() * self.n_actions + a.index();
        self.row_start[k + 1] > self.row_start[k]
    }
    #[inline]
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_ {
        self.row(s, a).iter().copied()
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        self.initial.clone()
    }
    #[inline]
    fn expected_reward(&self, s: StateId, a: ActionId) -> f64 {
        self.expected[s.index() * self.n_actions + a.index()]
    }
    #[inline]
    fn backup(&self, s: StateId, a: ActionId, gamma: f64, values: &[f64]) -> f64 {
        let mut cont = 0.0;
        for t in self.row(s, a) {
            let v = values[t.next.index()];
            cont += if t.done { 0.0 } else { t.prob * v };
        }
        self.expected[s.index() * self.n_actions + a.index()] + gamma * cont
    }
    #[inline]
    fn bellman_max(&self, s: StateId, gamma: f64, values: &[f64]) -> f64 {
        if self.terminal[s.index()] {
            return 0.0;
        }
        let base = s.index() * self.n_actions;
        let starts = &self.row_start[base..=base + self.n_actions];
        let expected = &self.expected[base..base + self.n_actions];
        let mut best = f64::NEG_INFINITY;
        for (w, &r) in starts.windows(2).zip(expected) {
            if w[1] == w[0] {
                continue;
            }
            let mut cont = 0.0;
            for t in &self.transitions[w[0]..w[1]] {
                let v = values[t.next.index()];
                cont += if t.done { 0.0 } else { t.prob * v };
            }
            let q = r + gamma * cont;
            best = if q > best { q } else { best };
        }
        best
    }
}

/// A raw row given to the builder, before merging and validation.
#[derive(Debug, Clone, Copy)]
struct RawRow {
    state: usize,
    action: usize,
    next: usize,
    prob: f64,
    reward: f64,
    done: bool,
    /// Position in the order given, for error messages.
    order: usize,
}

/// Collects transitions, terminal states and the initial distribution, then validates
/// them all at once in [`FiniteMdpBuilder::build`].
///
/// Rows with the same `(state, action, next, done)` are merged: their probabilities add
/// (Gymnasium lists some outcomes twice) and their rewards are averaged with the
/// probabilities as weights, which keeps every expected value unchanged. Rows of
/// probability zero are dropped after validation.
#[derive(Debug, Clone)]
pub struct FiniteMdpBuilder {
    n_states: usize,
    n_actions: usize,
    rows: Vec<RawRow>,
    terminal: Vec<usize>,
    initial: Option<Vec<(usize, f64)>>,
}

impl FiniteMdpBuilder {
    /// An empty model with `n_states` states and `n_actions` actions.
    pub fn new(n_states: usize, n_actions: usize) -> Self {
        Self {
            n_states,
            n_actions,
            rows: Vec::new(),
            terminal: Vec::new(),
            initial: None,
        }
    }

    /// Adds the outcome `next` with probability `prob` and reward `reward` to `(state, action)`.
    pub fn transition(&mut self, state: usize, action: usize, next: usize, prob: f64, reward: f64) -> &mut Self {
        self.transition_done(state, action, next, prob, reward, false)
    }

    /// As [`FiniteMdpBuilder::transition`], with the `done` flag of [`Transition`].
    pub fn transition_done(
        &mut self,
        state: usize,
        action: usize,
        next: usize,
        prob: f64,
        reward: f64,
        done: bool,
    ) -> &mut Self {
        let order = self.rows.len();
        self.rows.push(RawRow {
            state,
            action,
            next,
            prob,
            reward,
            done,
            order,
        });
        self
    }

    /// Marks `state` as terminal.
    pub fn terminal(&mut self, state: usize) -> &mut Self {
        self.terminal.push(state);
        self
    }

    /// Sets the initial distribution from sparse `(state, probability)` pairs. Without
    /// it, episodes start uniformly in the non-terminal states.
    pub fn initial(&mut self, dist: impl IntoIterator<Item = (usize, f64)>) -> &mut Self {
        self.initial = Some(dist.into_iter().collect());
        self
    }

    /// Episodes always start in `state`.
    pub fn initial_state(&mut self, state: usize) -> &mut Self {
        self.initial(std::iter::once((state, 1.0)))
    }

    /// Validates everything and builds the model.
    ///
    /// # Errors
    /// The first broken rule, in the order: sizes (no states or actions, or a model too
    /// large for 32-bit ids or for the memory its tables need: [`MdpError::ModelTooLarge`]),
    /// ids out of range, invalid probabilities and rewards (in the order the rows were
    /// given), terminal states with transitions, row sums off by more than 1e-9,
    /// non-terminal states without actions, the initial distribution. When several rows
    /// are wrong, the error names the first of them.
    ///
    /// # Complexity
    /// O(S·A + m log m) for m rows.
    pub fn build(&self) -> Result<FiniteMdp> {
        let (n_states, n_actions) = (self.n_states, self.n_actions);
        let pairs = check_sizes(n_states, n_actions)?;
        let (Some(mut row_start), Some(mut expected)) = (zeros::<usize>(pairs + 1), zeros::<f64>(pairs)) else {
            return Err(MdpError::ModelTooLarge {
                n_states,
                n_actions,
                limit: TABLE_LIMIT,
            });
        };
        for r in &self.rows {
            check_raw(r, n_states, n_actions)?;
        }
        let mut terminal = vec![false; n_states];
        for &s in &self.terminal {
            if s >= n_states {
                return Err(MdpError::StateOutOfRange {
                    state: s as u64,
                    n_states,
                });
            }
            terminal[s] = true;
        }
        if let Some(r) = self.rows.iter().find(|r| terminal[r.state]) {
            return Err(MdpError::TerminalWithTransitions {
                state: StateId::new(r.state),
                action: ActionId::new(r.action),
            });
        }

        let mut rows = self.rows.clone();
        rows.sort_by_key(|r| (r.state, r.action, r.next, r.done, r.order));
        let mut transitions: Vec<Transition> = Vec::with_capacity(rows.len());
        let mut i = 0;
        for k in 0..pairs {
            row_start[k] = transitions.len();
            let (s, a) = (k / n_actions, k % n_actions);
            let mut sum = 0.0;
            let mut any = false;
            while i < rows.len() && rows[i].state == s && rows[i].action == a {
                any = true;
                // merge the run of equal (next, done)
                let head = rows[i];
                let (mut p, mut pr) = (0.0, 0.0);
                while i < rows.len()
                    && rows[i].state == s
                    && rows[i].action == a
                    && rows[i].next == head.next
                    && rows[i].done == head.done
                {
                    p += rows[i].prob;
                    pr += rows[i].prob * rows[i].reward;
                    i += 1;
                }
                sum += p;
                if p > 0.0 {
                    transitions.push(Transition {
                        next: StateId::new(head.next),
                        prob: p,
                        reward: pr / p,
                        done: head.done,
                    });
                    expected[k] += pr;
                }
            }
            if any && (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
                return Err(MdpError::RowSum {
                    state: StateId::new(s),
                    action: ActionId::new(a),
                    sum,
                });
            }
        }
        row_start[pairs] = transitions.len();

        for s in 0..n_states {
            let has_action = (0..n_actions).any(|a| row_start[s * n_actions + a + 1] > row_start[s * n_actions + a]);
            if !terminal[s] && !has_action {
                return Err(MdpError::StateWithoutAction { state: StateId::new(s) });
            }
        }

        let initial: Vec<(StateId, f64)> = match &self.initial {
            Some(dist) => {
                for &(s, _) in dist {
                    if s >= n_states {
                        return Err(MdpError::StateOutOfRange {
                            state: s as u64,
                            n_states,
                        });
                    }
                }
                let mut dense = vec![0.0; n_states];
                for &(s, p) in dist {
                    if !(0.0..=1.0).contains(&p) {
                        return Err(MdpError::InitialProbability {
                            state: StateId::new(s),
                            prob: p,
                        });
                    }
                    dense[s] += p;
                }
                dense
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| **p > 0.0)
                    .map(|(s, &p)| (StateId::new(s), p))
                    .collect()
            }
            None => {
                let live: Vec<usize> = (0..n_states).filter(|&s| !terminal[s]).collect();
                let p = 1.0 / live.len().max(1) as f64;
                live.into_iter().map(|s| (StateId::new(s), p)).collect()
            }
        };
        check_initial(initial.iter().copied(), n_states, |s| terminal[s.index()])?;

        Ok(FiniteMdp {
            n_states,
            n_actions,
            row_start,
            transitions,
            expected,
            terminal,
            initial,
        })
    }
}

/// The limit [`MdpError::ModelTooLarge`] names when the tables of a model cannot be had.
const TABLE_LIMIT: &str = "its table of one entry per (state, action) pair cannot be allocated";

/// Checks that a model of this size can be named with 32-bit ids and indexed; returns its
/// number of `(state, action)` pairs.
pub(crate) fn check_sizes(n_states: usize, n_actions: usize) -> Result<usize> {
    if n_states == 0 {
        return Err(MdpError::NoStates);
    }
    if n_actions == 0 {
        return Err(MdpError::NoActions);
    }
    let too_large = |limit| MdpError::ModelTooLarge {
        n_states,
        n_actions,
        limit,
    };
    if u32::try_from(n_states).is_err() {
        return Err(too_large("state ids are 32-bit, so at most 4294967295 states"));
    }
    if u32::try_from(n_actions).is_err() {
        return Err(too_large("action ids are 32-bit, so at most 4294967295 actions"));
    }
    // the table of row offsets has one entry more than there are pairs
    match n_states.checked_mul(n_actions) {
        Some(pairs) if pairs < usize::MAX => Ok(pairs),
        _ => Err(too_large(TABLE_LIMIT)),
    }
}

/// `len` zeros, or `None` when that much memory cannot be had (the sizes of a model come
/// from its file, and a failed allocation would abort the process).
fn zeros<T: Clone + Default>(len: usize) -> Option<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).ok()?;
    v.resize(len, T::default());
    Some(v)
}

fn check_raw(r: &RawRow, n_states: usize, n_actions: usize) -> Result<()> {
    check_row(
        r.state as u64,
        r.action as u64,
        r.next as u64,
        r.prob,
        r.reward,
        n_states,
        n_actions,
    )
}

/// Checks one outcome row: ids in range, probability in `[0, 1]`, finite reward.
pub(crate) fn check_row(
    state: u64,
    action: u64,
    next: u64,
    prob: f64,
    reward: f64,
    n_states: usize,
    n_actions: usize,
) -> Result<()> {
    if state >= n_states as u64 {
        return Err(MdpError::StateOutOfRange { state, n_states });
    }
    if action >= n_actions as u64 {
        return Err(MdpError::ActionOutOfRange { action, n_actions });
    }
    let (state, action) = (StateId::new(state as usize), ActionId::new(action as usize));
    if next >= n_states as u64 {
        return Err(MdpError::NextStateOutOfRange {
            state,
            action,
            next,
            n_states,
        });
    }
    let next = StateId::new(next as usize);
    if !(0.0..=1.0).contains(&prob) {
        return Err(MdpError::InvalidProbability {
            state,
            action,
            next,
            prob,
        });
    }
    if !reward.is_finite() {
        return Err(MdpError::NonFiniteReward {
            state,
            action,
            next,
            reward,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_model;

    fn check(build: impl FnOnce(&mut FiniteMdpBuilder), expected: std::result::Result<(), MdpError>) {
        let mut b = FiniteMdp::builder(3, 2);
        build(&mut b);
        let got = b.build().map(|m| {
            check_model(&m).expect("a built model passes check_model");
        });
        assert_eq!(got, expected);
    }

    fn chain(b: &mut FiniteMdpBuilder) {
        b.transition(0, 0, 1, 1.0, -1.0)
            .transition(1, 0, 2, 0.5, -1.0)
            .transition(1, 0, 1, 0.5, -1.0);
        b.terminal(2).initial_state(0);
    }

    #[test]
    fn valid_chain_builds() {
        check(chain, Ok(()));
    }

    #[test]
    fn duplicate_rows_add_their_probabilities() {
        let mut b = FiniteMdp::builder(2, 1);
        b.transition(0, 0, 1, 0.25, 2.0)
            .transition(0, 0, 1, 0.25, 4.0)
            .transition(0, 0, 0, 0.5, 0.0);
        b.terminal(1);
        let m = b.build().unwrap();
        let row = m.row(StateId(0), ActionId(0));
        assert_eq!(row.len(), 2);
        assert_eq!(row[1].next, StateId(1));
        assert!((row[1].prob - 0.5).abs() < 1e-15);
        assert!((row[1].reward - 3.0).abs() < 1e-15);
        assert!((m.expected_reward(StateId(0), ActionId(0)) - 1.5).abs() < 1e-15);
        // the merged row is stored once
        assert_eq!(m.n_transitions(), 2);
    }

    #[test]
    fn start_states_of_probability_zero_are_left_out() {
        let mut b = FiniteMdp::builder(3, 1);
        chain(&mut b);
        b.initial([(0, 0.5), (1, 0.0), (0, 0.5)]);
        let m = b.build().unwrap();
        assert_eq!(m.initial_distribution(), [(StateId(0), 1.0)]);
    }

    #[test]
    fn errors_name_state_action_and_value() {
        let s = |i| StateId(i);
        let a = |i| ActionId(i);
        check(
            |b| {
                chain(b);
                b.transition(0, 1, 1, 0.7, 0.0);
            },
            Err(MdpError::RowSum {
                state: s(0),
                action: a(1),
                sum: 0.7,
            }),
        );
        check(
            |b| {
                chain(b);
                b.transition(0, 1, 1, -0.1, 0.0);
            },
            Err(MdpError::InvalidProbability {
                state: s(0),
                action: a(1),
                next: s(1),
                prob: -0.1,
            }),
        );
        check(
            |b| {
                chain(b);
                b.transition(0, 1, 1, 1.0, f64::INFINITY);
            },
            Err(MdpError::NonFiniteReward {
                state: s(0),
                action: a(1),
                next: s(1),
                reward: f64::INFINITY,
            }),
        );
        check(
            |b| {
                chain(b);
                b.transition(0, 1, 7, 1.0, 0.0);
            },
            Err(MdpError::NextStateOutOfRange {
                state: s(0),
                action: a(1),
                next: 7,
                n_states: 3,
            }),
        );
        check(
            |b| {
                chain(b);
                b.transition(0, 5, 1, 1.0, 0.0);
            },
            Err(MdpError::ActionOutOfRange {
                action: 5,
                n_actions: 2,
            }),
        );
        check(
            |b| {
                b.transition(0, 0, 1, 1.0, 0.0).terminal(2);
            },
            Err(MdpError::StateWithoutAction { state: s(1) }),
        );
        check(
            |b| {
                chain(b);
                b.transition(2, 1, 2, 1.0, 0.0);
            },
            Err(MdpError::TerminalWithTransitions {
                state: s(2),
                action: a(1),
            }),
        );
        check(
            |b| {
                chain(b);
                b.initial([(0, 0.5)]);
            },
            Err(MdpError::InitialSum { sum: 0.5 }),
        );
        check(
            |b| {
                chain(b);
                b.initial([(2, 1.0)]);
            },
            Err(MdpError::InitialTerminal { state: s(2), prob: 1.0 }),
        );
    }

    #[test]
    fn nan_probability_is_rejected() {
        let mut b = FiniteMdp::builder(1, 1);
        b.transition(0, 0, 0, f64::NAN, 0.0);
        assert!(matches!(b.build(), Err(MdpError::InvalidProbability { prob, .. }) if prob.is_nan()));
    }

    #[test]
    fn default_initial_distribution_is_uniform_over_live_states() {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 2, 1.0, 0.0)
            .transition(1, 0, 2, 1.0, 0.0)
            .terminal(2);
        let m = b.build().unwrap();
        assert_eq!(m.initial_distribution(), vec![(StateId(0), 0.5), (StateId(1), 0.5)]);
    }

    #[test]
    fn from_model_round_trips() {
        let mut b = FiniteMdp::builder(3, 2);
        chain(&mut b);
        let m = b.build().unwrap();
        assert_eq!(FiniteMdp::from_model(&m).unwrap(), m);
    }

    #[test]
    fn a_model_too_large_to_hold_is_an_error_not_an_abort() {
        let err = FiniteMdp::builder(1, 1 << 40).build().unwrap_err();
        assert_eq!(
            err.to_string(),
            "an MDP of 1 states and 1099511627776 actions is too large: \
             action ids are 32-bit, so at most 4294967295 actions"
        );
        let err = FiniteMdp::builder(1 << 32, 1).build().unwrap_err();
        assert_eq!(
            err.to_string(),
            "an MDP of 4294967296 states and 1 actions is too large: \
             state ids are 32-bit, so at most 4294967295 states"
        );
        // (2^32 − 1)² pairs fit in a usize, their table of offsets does not fit in memory
        let n = u32::MAX as usize;
        let mut b = FiniteMdp::builder(n, n);
        b.transition(0, 0, 0, 1.0, 0.0);
        assert_eq!(
            b.build().unwrap_err().to_string(),
            "an MDP of 4294967295 states and 4294967295 actions is too large: \
             its table of one entry per (state, action) pair cannot be allocated"
        );
    }
}
