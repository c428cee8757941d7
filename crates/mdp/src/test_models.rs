//! Small models that the unit tests of several modules share.

use crate::{ActionId, DeterministicPolicy, FiniteMdp, Mdp, StateId, Transition};

/// A chain 0 → 1 → … → n − 1 (terminal) by its one action, `reward` a step, and the
/// policy that takes it wherever it can.
pub(crate) fn chain(n: usize, reward: f64) -> (FiniteMdp, DeterministicPolicy) {
    let mut b = FiniteMdp::builder(n, 1);
    for s in 0..n - 1 {
        b.transition(s, 0, s + 1, 1.0, reward);
    }
    let right = (0..n).map(|s| (s + 1 < n).then_some(ActionId(0))).collect();
    (b.terminal(n - 1).build().unwrap(), DeterministicPolicy::new(right))
}

/// One state that pays `reward` and stays, by its one action.
pub(crate) fn paying_loop(reward: f64) -> FiniteMdp {
    let mut b = FiniteMdp::builder(1, 1);
    b.transition(0, 0, 0, 1.0, reward);
    b.build().unwrap()
}

/// A generator whose every draw is its word: `random::<f64>()` is then
/// `(word >> 11) · 2⁻⁵³`, so that a test can put a draw exactly on a boundary.
pub(crate) struct Fixed(pub u64);

/// Words of [`Fixed`] and the draws they give: 0, 1/8, 1/4, the largest double below 1/4,
/// 3/8, 1/2 and the largest double below 1.
pub(crate) const ZERO: u64 = 0;
pub(crate) const EIGHTH: u64 = 1 << 61;
pub(crate) const QUARTER: u64 = 1 << 62;
pub(crate) const BELOW_QUARTER: u64 = (1 << 62) - (1 << 11);
pub(crate) const THREE_EIGHTHS: u64 = 3 << 61;
pub(crate) const HALF: u64 = 1 << 63;
pub(crate) const BELOW_ONE: u64 = u64::MAX;

impl rand::TryRng for Fixed {
    type Error = std::convert::Infallible;
    fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
        Ok((self.0 >> 32) as u32)
    }
    fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
        Ok(self.0)
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Self::Error> {
        for (d, b) in dst.iter_mut().zip(self.0.to_le_bytes().into_iter().cycle()) {
            *d = b;
        }
        Ok(())
    }
}

/// A computed model taken at its word: rows as given, nothing checked, so that
/// `check_model` and the default methods can be tried on anything.
pub(crate) struct Raw {
    pub n_actions: usize,
    pub terminal: Vec<bool>,
    /// `rows[s][a]`: `None` where unavailable.
    pub rows: Vec<Vec<Option<Vec<Transition>>>>,
    pub initial: Vec<(StateId, f64)>,
}

impl Mdp for Raw {
    fn n_states(&self) -> usize {
        self.rows.len()
    }
    fn n_actions(&self) -> usize {
        self.n_actions
    }
    fn is_terminal(&self, s: StateId) -> bool {
        self.terminal[s.index()]
    }
    fn is_available(&self, s: StateId, a: ActionId) -> bool {
        self.rows[s.index()][a.index()].is_some()
    }
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_ {
        self.rows[s.index()][a.index()].iter().flatten().copied()
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        self.initial.clone()
    }
}

/// The transition to `next` with probability `prob`.
pub(crate) fn t(next: u32, prob: f64, reward: f64, done: bool) -> Transition {
    Transition {
        next: StateId(next),
        prob,
        reward,
        done,
    }
}
