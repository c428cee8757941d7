//! The multi-time models of the choices a partition is built for, in the compact form the
//! refinement reads.
//!
//! A *choice* is an option or a primitive action seen as a one-step option. For each
//! choice `c` the partition algorithms need where it can start, which states it is meant
//! to end in (its subgoals, used for the initial blocks), the discounted multi-time
//! transition model `F(·|s,c)` of equation 1 as sparse rows, and `R(s,c)` of equation 2.
//! For a primitive action `a`, `F(s'|s,a) = γ P(s'|s,a)` over the outcomes that do not end
//! the episode and `R(s,a)` is the expected reward, exactly what
//! [`OptionModel`] gives for [`MarkovOption::primitive`].

use crate::error::{PartitionError, Result, check_range, choice_number};
use hirl_mdp::{ActionId, Choice, MarkovOption, Mdp, MdpError, OptionId, OptionModel, StateId, StateSet};

/// Tolerance on the row sums of `F`: a row may sum to at most `1 + ROW_TOLERANCE`.
const ROW_TOLERANCE: f64 = 1e-9;

/// The model of one choice: availability, subgoals, `F(·|s,c)` in compressed rows, `R(s,c)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ChoiceModel {
    choice: Choice,
    available: StateSet,
    target: StateSet,
    start: Vec<usize>,
    entries: Vec<(StateId, f64)>,
    reward: Vec<f64>,
}

impl ChoiceModel {
    /// The one-step model of primitive action `a` of `mdp` with discount `gamma`:
    /// available where `a` is, `F = γ P` over the outcomes that do not end the episode,
    /// `R(s,a)` the expected reward, every non-terminal state a target (a one-step option
    /// stops everywhere).
    ///
    /// # Errors
    /// `gamma` outside `(0, 1]`; [`MdpError::ActionOutOfRange`] for an action `mdp` does
    /// not have.
    pub fn primitive<M: Mdp + ?Sized>(mdp: &M, a: ActionId, gamma: f64) -> Result<Self> {
        check_range("gamma", gamma, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
        if a.index() >= mdp.n_actions() {
            return Err(MdpError::ActionOutOfRange {
                action: a.index() as u64,
                n_actions: mdp.n_actions(),
            }
            .into());
        }
        let n = mdp.n_states();
        let mut available = StateSet::empty(n);
        let mut target = StateSet::empty(n);
        let mut start = Vec::with_capacity(n + 1);
        let mut entries = Vec::new();
        let mut reward = vec![0.0; n];
        start.push(0);
        let mut row: Vec<(StateId, f64)> = Vec::new();
        for s in StateId::all(n) {
            if !mdp.is_terminal(s) {
                target.insert(s);
                if mdp.is_available(s, a) {
                    available.insert(s);
                    reward[s.index()] = mdp.expected_reward(s, a);
                    row.clear();
                    row.extend(
                        mdp.transitions(s, a)
                            .filter(|t| !t.done && t.prob > 0.0)
                            .map(|t| (t.next, gamma * t.prob)),
                    );
                    merge_row(&mut row);
                    entries.extend_from_slice(&row);
                }
            }
            start.push(entries.len());
        }
        Ok(Self {
            choice: Choice::Primitive(a),
            available,
            target,
            start,
            entries,
            reward,
        })
    }

    /// The model of option `id` from its computed multi-time model: available on the
    /// option's initiation set, with the given subgoals as targets.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] when the option, its model or `target` belong to a
    /// model of another size than `mdp`.
    pub fn from_option<M: Mdp + ?Sized>(
        mdp: &M,
        id: OptionId,
        option: &MarkovOption,
        model: &OptionModel,
        target: StateSet,
    ) -> Result<Self> {
        let n = mdp.n_states();
        for (what, found) in [
            ("option", option.n_states()),
            ("option model", model.n_states()),
            ("option targets", target.n_states()),
        ] {
            if found != n {
                return Err(PartitionError::StateCount {
                    what,
                    expected: n,
                    found,
                });
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut entries = Vec::new();
        let mut reward = vec![0.0; n];
        start.push(0);
        for s in StateId::all(n) {
            if option.can_start(s) {
                entries.extend(model.transitions(s).iter().copied().filter(|&(_, f)| f > 0.0));
                reward[s.index()] = model.reward(s);
            }
            start.push(entries.len());
        }
        let built = Self {
            choice: Choice::Option(id),
            available: option.initiation().clone(),
            target,
            start,
            entries,
            reward,
        };
        built.validate()?;
        Ok(built)
    }

    /// A model from compressed rows: `F(·|s,c)` is `entries[start[s]..start[s+1]]`.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for tables of the wrong size; [`PartitionError::BadRow`]
    /// for a row that is not sorted by state, has an entry outside the state space or
    /// outside `(0, 1]`, sums to more than one, belongs to a state where the choice is not
    /// available, or a reward that is not finite.
    pub fn from_csr(
        choice: Choice,
        available: StateSet,
        target: StateSet,
        start: Vec<usize>,
        entries: Vec<(StateId, f64)>,
        reward: Vec<f64>,
    ) -> Result<Self> {
        let n = available.n_states();
        if start.is_empty() {
            return Err(PartitionError::BadRow {
                choice: choice_number(choice),
                state: StateId(0),
                problem: "row starts are empty: they need one entry more than the states",
                value: 0.0,
            });
        }
        for (what, found) in [
            ("choice targets", target.n_states()),
            ("row starts (one more than the states)", start.len().saturating_sub(1)),
            ("rewards", reward.len()),
        ] {
            if found != n {
                return Err(PartitionError::StateCount {
                    what,
                    expected: n,
                    found,
                });
            }
        }
        let model = Self {
            choice,
            available,
            target,
            start,
            entries,
            reward,
        };
        model.validate()?;
        Ok(model)
    }

    /// A model from one row per state.
    ///
    /// # Errors
    /// As [`ChoiceModel::from_csr`].
    pub fn from_rows(
        choice: Choice,
        available: StateSet,
        target: StateSet,
        rows: &[Vec<(StateId, f64)>],
        reward: Vec<f64>,
    ) -> Result<Self> {
        let mut start = Vec::with_capacity(rows.len() + 1);
        start.push(0);
        let mut entries = Vec::new();
        for r in rows {
            entries.extend_from_slice(r);
            start.push(entries.len());
        }
        Self::from_csr(choice, available, target, start, entries, reward)
    }

    fn validate(&self) -> Result<()> {
        let n = self.available.n_states();
        let choice = choice_number(self.choice);
        let bad = |state: usize, problem: &'static str, value: f64| PartitionError::BadRow {
            choice,
            state: StateId::new(state),
            problem,
            value,
        };
        if self.start[0] != 0 || self.start[n] != self.entries.len() {
            return Err(bad(0, "row starts do not span the entries", self.start[n] as f64));
        }
        for s in 0..n {
            let (lo, hi) = (self.start[s], self.start[s + 1]);
            if hi < lo || hi > self.entries.len() {
                return Err(bad(s, "row start decreases or passes the end", hi as f64));
            }
            if !self.reward[s].is_finite() {
                return Err(bad(s, "reward is not finite", self.reward[s]));
            }
            if hi > lo && !self.available.contains(StateId::new(s)) {
                return Err(bad(s, "row given where the choice is not available", (hi - lo) as f64));
            }
            let mut sum = 0.0;
            for (i, &(x, f)) in self.entries[lo..hi].iter().enumerate() {
                if x.index() >= n {
                    return Err(bad(s, "next state out of range", f64::from(x.0)));
                }
                if i > 0 && self.entries[lo + i - 1].0 >= x {
                    return Err(bad(s, "row not sorted by strictly increasing state", f64::from(x.0)));
                }
                if !(f > 0.0 && f <= 1.0) {
                    return Err(bad(s, "discounted probability not in (0, 1]", f));
                }
                sum += f;
            }
            if sum > 1.0 + ROW_TOLERANCE {
                return Err(bad(s, "row sums to more than 1", sum));
            }
        }
        Ok(())
    }

    /// What this choice is.
    pub fn choice(&self) -> Choice {
        self.choice
    }

    /// The states where it can start.
    pub fn available(&self) -> &StateSet {
        &self.available
    }

    /// The states it is meant to end in (its subgoals).
    pub fn target(&self) -> &StateSet {
        &self.target
    }

    /// `F(·|s,c)` as `(state, discounted probability)` sorted by state; empty where the
    /// choice is unavailable.
    #[inline]
    pub fn row(&self, s: StateId) -> &[(StateId, f64)] {
        &self.entries[self.start[s.index()]..self.start[s.index() + 1]]
    }

    /// `R(s,c)`; zero where unavailable.
    #[inline]
    pub fn reward(&self, s: StateId) -> f64 {
        self.reward[s.index()]
    }

    /// Number of non-zero entries of `F`.
    pub fn n_entries(&self) -> usize {
        self.entries.len()
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.available.n_states()
    }

    /// Replaces the rewards (for a new task with the same dynamics).
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for a table of the wrong length,
    /// [`PartitionError::BadRow`] for a reward that is not finite.
    pub fn set_rewards(&mut self, reward: Vec<f64>) -> Result<()> {
        if reward.len() != self.n_states() {
            return Err(PartitionError::StateCount {
                what: "rewards",
                expected: self.n_states(),
                found: reward.len(),
            });
        }
        let old = std::mem::replace(&mut self.reward, reward);
        if let Err(e) = self.validate() {
            self.reward = old;
            return Err(e);
        }
        Ok(())
    }

    /// `R(s,c) + Σ_s' F(s'|s,c) V(s')`.
    #[inline]
    pub fn backup(&self, s: StateId, values: &[f64]) -> f64 {
        self.reward(s) + self.row(s).iter().map(|&(x, f)| f * values[x.index()]).sum::<f64>()
    }
}

/// Sorts a row by its keys (states, or blocks) and merges the entries of one key, adding
/// their weights in the row's order.
pub(crate) fn merge_row<K: Ord + Copy>(row: &mut Vec<(K, f64)>) {
    row.sort_by_key(|e| e.0);
    let mut out = 0;
    for i in 0..row.len() {
        if out > 0 && row[out - 1].0 == row[i].0 {
            row[out - 1].1 += row[i].1;
        } else {
            row[out] = row[i];
            out += 1;
        }
    }
    row.truncate(out);
}

/// The choices of one model, with the model's terminal states: everything a partition is
/// computed from.
///
/// Choices are numbered in the order they were added (indices into
/// [`Dynamics::choices`]); [`Dynamics::with_primitives`] and the option sets of this crate
/// put the primitive actions first and the options after them, as [`hirl_mdp::Smdp`]
/// numbers its choice slots.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    gamma: f64,
    terminal: StateSet,
    choices: Vec<ChoiceModel>,
}

impl Dynamics {
    /// Checks that a partition of `n_states` states is one of this model's states.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] when the counts differ.
    pub(crate) fn check_partition_size(&self, n_states: usize) -> Result<()> {
        if n_states != self.n_states() {
            return Err(PartitionError::StateCount {
                what: "partition",
                expected: self.n_states(),
                found: n_states,
            });
        }
        Ok(())
    }

    /// Dynamics from choice models.
    ///
    /// # Errors
    /// Invalid `gamma` (outside `(0, 1]`); [`PartitionError::StateCount`] when a choice
    /// has another number of states than `terminal`.
    pub fn new(gamma: f64, terminal: StateSet, choices: Vec<ChoiceModel>) -> Result<Self> {
        check_range("gamma", gamma, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
        let mut d = Self {
            gamma,
            terminal,
            choices: Vec::with_capacity(choices.len()),
        };
        for c in choices {
            d.push(c)?;
        }
        Ok(d)
    }

    /// The primitive actions of `mdp` as one-step choices (the partition "without
    /// options").
    ///
    /// # Errors
    /// `gamma` outside `(0, 1]`.
    pub fn with_primitives<M: Mdp + ?Sized>(mdp: &M, gamma: f64) -> Result<Self> {
        let terminal = StateSet::from_mask(StateId::all(mdp.n_states()).map(|s| mdp.is_terminal(s)).collect());
        let choices = ActionId::all(mdp.n_actions())
            .map(|a| ChoiceModel::primitive(mdp, a, gamma))
            .collect::<Result<Vec<_>>>()?;
        Self::new(gamma, terminal, choices)
    }

    /// Adds a choice; returns its index.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for a choice over another number of states.
    pub fn push(&mut self, choice: ChoiceModel) -> Result<usize> {
        if choice.n_states() != self.n_states() {
            return Err(PartitionError::StateCount {
                what: "choice model",
                expected: self.n_states(),
                found: choice.n_states(),
            });
        }
        self.choices.push(choice);
        Ok(self.choices.len() - 1)
    }

    /// The discount the models were computed with.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.terminal.n_states()
    }

    /// The terminal states of the model.
    pub fn terminal(&self) -> &StateSet {
        &self.terminal
    }

    /// The choices, in index order.
    pub fn choices(&self) -> &[ChoiceModel] {
        &self.choices
    }

    /// Choice `i`.
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn choice(&self, i: usize) -> &ChoiceModel {
        &self.choices[i]
    }

    /// Mutable access to choice `i` (to replace its rewards for a new task).
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn choice_mut(&mut self, i: usize) -> &mut ChoiceModel {
        &mut self.choices[i]
    }

    /// Number of choices.
    pub fn n_choices(&self) -> usize {
        self.choices.len()
    }

    /// The index of the first choice that is `c`.
    pub fn index_of(&self, c: Choice) -> Option<usize> {
        self.choices.iter().position(|m| m.choice == c)
    }

    /// Whether `other` has the same states, terminal states and, for the given choices,
    /// the same availability, targets and transition rows `F` (rewards may differ): then a
    /// reward-independent (phase-1) partition computed on one holds for the other.
    ///
    /// # Errors
    /// The errors of the choice list, checked against both.
    pub fn same_transitions(&self, other: &Dynamics, choices: &[usize]) -> Result<bool> {
        let choices = self.checked_choices(choices)?;
        other.checked_choices(&choices)?;
        if self.terminal != other.terminal {
            return Ok(false);
        }
        Ok(choices.iter().all(|&c| {
            let (a, b) = (&self.choices[c], &other.choices[c]);
            a.available == b.available && a.target == b.target && a.start == b.start && a.entries == b.entries
        }))
    }

    /// Number of non-zero entries of `F` over the given choices.
    pub fn n_entries(&self, choices: &[usize]) -> usize {
        choices.iter().map(|&c| self.choices[c].n_entries()).sum()
    }

    /// Checks a list of choice indices: non-empty, in range, no duplicates. Returns them
    /// in increasing order.
    pub(crate) fn checked_choices(&self, choices: &[usize]) -> Result<Vec<usize>> {
        if choices.is_empty() {
            return Err(PartitionError::NoChoices);
        }
        let mut sorted = choices.to_vec();
        sorted.sort_unstable();
        for w in sorted.windows(2) {
            if w[0] == w[1] {
                return Err(PartitionError::DuplicateChoice { choice: w[0] });
            }
        }
        if let Some(&c) = sorted.last().filter(|&&c| c >= self.n_choices()) {
            return Err(PartitionError::UnknownChoice {
                choice: c,
                n_choices: self.n_choices(),
            });
        }
        Ok(sorted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::{FiniteMdp, ModelMethod};

    fn chain() -> FiniteMdp {
        let mut b = FiniteMdp::builder(3, 2);
        b.transition(0, 0, 1, 0.5, 1.0).transition(0, 0, 1, 0.25, 1.0);
        b.transition_done(0, 0, 2, 0.25, 4.0, true);
        b.transition(1, 0, 2, 1.0, 0.0).transition(1, 1, 0, 1.0, -1.0);
        b.terminal(2);
        b.build().unwrap()
    }

    #[test]
    fn primitive_model_matches_the_option_model_of_the_primitive() {
        let m = chain();
        for a in ActionId::all(2) {
            let c = ChoiceModel::primitive(&m, a, 0.9).unwrap();
            let o = MarkovOption::primitive(&m, a).unwrap();
            let om = OptionModel::compute(&m, &o, 0.9, ModelMethod::Dense).unwrap();
            for s in StateId::all(3) {
                assert_eq!(c.available().contains(s), o.can_start(s));
                assert!((c.reward(s) - om.reward(s)).abs() < 1e-12);
                assert_eq!(c.row(s).len(), om.transitions(s).len());
                for (x, y) in c.row(s).iter().zip(om.transitions(s)) {
                    assert_eq!(x.0, y.0);
                    assert!((x.1 - y.1).abs() < 1e-12);
                }
            }
        }
        // the done outcome carries its reward but no transition mass
        let c = ChoiceModel::primitive(&m, ActionId(0), 0.9).unwrap();
        assert_eq!(c.row(StateId(0)), &[(StateId(1), 0.9 * 0.75)]);
        assert!((c.reward(StateId(0)) - (0.75 + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn malformed_rows_are_rejected_with_state_and_value() {
        let n = 2;
        let all = StateSet::full(n);
        let row = |r: Vec<Vec<(StateId, f64)>>| {
            ChoiceModel::from_rows(
                Choice::Primitive(ActionId(0)),
                all.clone(),
                all.clone(),
                &r,
                vec![0.0; n],
            )
        };
        assert_eq!(
            row(vec![vec![(StateId(1), 0.6), (StateId(0), 0.3)], vec![]]).unwrap_err(),
            PartitionError::BadRow {
                choice: 0,
                state: StateId(0),
                problem: "row not sorted by strictly increasing state",
                value: 0.0
            }
        );
        assert!(matches!(
            row(vec![vec![(StateId(0), 0.7), (StateId(1), 0.7)], vec![]]),
            Err(PartitionError::BadRow {
                problem: "row sums to more than 1",
                ..
            })
        ));
        assert!(matches!(
            row(vec![vec![], vec![(StateId(5), 0.5)]]),
            Err(PartitionError::BadRow {
                state: StateId(1),
                problem: "next state out of range",
                ..
            })
        ));
        assert!(row(vec![vec![(StateId(1), 0.9)], vec![(StateId(0), 0.9)]]).is_ok());
    }

    #[test]
    fn other_rewards_keep_the_transitions() {
        let m = chain();
        let d = Dynamics::with_primitives(&m, 0.9).unwrap();
        let mut e = d.clone();
        e.choice_mut(0).set_rewards(vec![7.0, 0.0, 0.0]).unwrap();
        assert!(d.same_transitions(&e, &[0, 1]).unwrap());
        let other = Dynamics::with_primitives(&m, 0.8).unwrap();
        assert!(!d.same_transitions(&other, &[0]).unwrap());
        assert!(matches!(
            e.choice_mut(0).set_rewards(vec![f64::NAN, 0.0, 0.0]),
            Err(PartitionError::BadRow {
                problem: "reward is not finite",
                ..
            })
        ));
        // a failed update leaves the rewards as they were
        assert_eq!(e.choice(0).reward(StateId(0)), 7.0);
    }

    #[test]
    fn choice_lists_are_checked() {
        let d = Dynamics::with_primitives(&chain(), 0.9).unwrap();
        assert_eq!(d.checked_choices(&[1, 0]).unwrap(), vec![0, 1]);
        assert_eq!(d.checked_choices(&[]), Err(PartitionError::NoChoices));
        assert_eq!(
            d.checked_choices(&[0, 0]),
            Err(PartitionError::DuplicateChoice { choice: 0 })
        );
        assert_eq!(
            d.checked_choices(&[2]),
            Err(PartitionError::UnknownChoice {
                choice: 2,
                n_choices: 2
            })
        );
    }
}
