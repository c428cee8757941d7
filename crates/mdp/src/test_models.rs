//! Small models that the unit tests of several modules share.

use crate::{ActionId, DeterministicPolicy, FiniteMdp};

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
