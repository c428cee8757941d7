//! Independent checks of δ-stability (equation 8) and ε reward homogeneity (equation 9).
//!
//! These do not share code with the refinement: they compute every block-to-block
//! weight from the forward rows of `F` and compare extremes, so that tests and the
//! command line can confirm what the refinement claims.

use crate::dynamics::{Dynamics, merge_row};
use crate::error::{Result, check_non_negative};
use crate::refine::TRANSITION_TOLERANCE;
use hirl_mdp::{BlockId, Partition, StateId};
use serde::Serialize;

/// Relative rounding allowance on rewards: two rewards are equal for ε-homogeneity when
/// they differ by at most `ε + REWARD_TOLERANCE · max(1, max |R|)`.
pub const REWARD_TOLERANCE: f64 = 1e-9;

/// A pair of blocks that breaks equation 8 for one choice.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TransitionViolation {
    /// Index of the choice.
    pub choice: usize,
    /// The block whose states disagree.
    pub block: BlockId,
    /// The block their weights go to.
    pub target: BlockId,
    /// `max − min` of `Σ_{x∈target} F(x|s,c)` over `s ∈ block`.
    pub spread: f64,
}

/// A block that breaks equation 9 for one choice.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RewardViolation {
    /// Index of the choice.
    pub choice: usize,
    /// The block whose states disagree.
    pub block: BlockId,
    /// `max − min` of `R(s,c)` over the states of the block where the choice is available.
    pub spread: f64,
}

/// The largest violation of δ-stability (equation 8) of `partition` for the given choices
/// (of equal spreads, the first by choice, block and target), or `None` when every block
/// is δ-stable with respect to every block (up to [`TRANSITION_TOLERANCE`]).
///
/// # Errors
/// Invalid `delta`, choice list or partition size.
///
/// # Complexity
/// O(m log m) for m entries of `F` over the choices.
pub fn transition_violation(
    dynamics: &Dynamics,
    choices: &[usize],
    partition: &Partition,
    delta: f64,
) -> Result<Option<TransitionViolation>> {
    check_non_negative("delta", delta)?;
    let choices = dynamics.checked_choices(choices)?;
    dynamics.check_partition_size(partition.n_states())?;
    let mut worst: Option<TransitionViolation> = None;
    let mut row: Vec<(u32, f64)> = Vec::new();
    let mut weights: Vec<(u32, u32, f64)> = Vec::new();
    for &c in &choices {
        let m = dynamics.choice(c);
        weights.clear();
        for s in StateId::all(dynamics.n_states()) {
            row.clear();
            row.extend(m.row(s).iter().map(|&(x, f)| (partition.block_of(x).0, f)));
            merge_row(&mut row);
            let from = partition.block_of(s).0;
            weights.extend(row.iter().map(|&(t, w)| (from, t, w)));
        }
        weights.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
        let mut i = 0;
        while i < weights.len() {
            let (from, to) = (weights[i].0, weights[i].1);
            let lo = weights[i].2;
            let mut j = i;
            while j < weights.len() && weights[j].0 == from && weights[j].1 == to {
                j += 1;
            }
            let hi = weights[j - 1].2;
            let count = j - i;
            let size = partition.block(BlockId(from)).len();
            let lo = if count < size { 0.0 } else { lo };
            let spread = hi - lo;
            if spread > delta + TRANSITION_TOLERANCE && worst.is_none_or(|w| spread > w.spread) {
                worst = Some(TransitionViolation {
                    choice: c,
                    block: BlockId(from),
                    target: BlockId(to),
                    spread,
                });
            }
            i = j;
        }
    }
    Ok(worst)
}

/// The reward tolerance actually used for `epsilon` over the given choices.
pub(crate) fn reward_threshold(dynamics: &Dynamics, choices: &[usize], epsilon: f64) -> f64 {
    let scale = choices
        .iter()
        .flat_map(|&c| {
            let m = dynamics.choice(c);
            m.available().iter().map(move |s| m.reward(s).abs())
        })
        .fold(1.0f64, f64::max);
    epsilon + REWARD_TOLERANCE * scale
}

/// The largest violation of ε reward homogeneity (equation 9) of `partition` for the
/// given choices (of equal spreads, the first by choice and block), or `None` when in
/// every block `|R(s,c) − R(s',c)| ≤ ε` (up to [`REWARD_TOLERANCE`]) wherever the choice
/// is available.
///
/// # Errors
/// Invalid `epsilon`, choice list or partition size.
pub fn reward_violation(
    dynamics: &Dynamics,
    choices: &[usize],
    partition: &Partition,
    epsilon: f64,
) -> Result<Option<RewardViolation>> {
    check_non_negative("epsilon", epsilon)?;
    let choices = dynamics.checked_choices(choices)?;
    dynamics.check_partition_size(partition.n_states())?;
    let thr = reward_threshold(dynamics, &choices, epsilon);
    let mut worst: Option<RewardViolation> = None;
    for &c in &choices {
        let m = dynamics.choice(c);
        for (b, block) in partition.blocks().iter().enumerate() {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &s in block.iter().filter(|&&s| m.available().contains(s)) {
                lo = lo.min(m.reward(s));
                hi = hi.max(m.reward(s));
            }
            let spread = hi - lo;
            if spread > thr && worst.is_none_or(|w| spread > w.spread) {
                worst = Some(RewardViolation {
                    choice: c,
                    block: BlockId::new(b),
                    spread,
                });
            }
        }
    }
    Ok(worst)
}
