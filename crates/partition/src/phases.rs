//! The two phases of the subgoal paper's partitioning (section IV).
//!
//! Phase 1 (reward-independent, it transfers across tasks): for each option its initial
//! blocks and its own δ-stable refinement ([`Phase1`]); then the intersection over the
//! options in use and a final refinement that makes the intersection δ-stable for all of
//! them together ([`Phase1::combine`]). Adding an option computes only that option's
//! partition and redoes the intersection and the final refinement.
//!
//! Phase 2 (for the task at hand): reward refinement `|R(s,o) − R(s',o)| ≤ ε`
//! (equation 9), followed by the refinement that restores δ-stability
//! ([`reward_refinement`]). [`build_partition`] runs both.

use crate::blocks::CanonicalPartition;
use crate::dynamics::Dynamics;
use crate::error::{PartitionError, Result, check_non_negative};
use crate::refine::{Preds, refine, refine_with};
use crate::stability::{
    RewardViolation, TransitionViolation, reward_threshold, reward_violation, transition_violation,
};
use hirl_mdp::StateId;

/// The initial blocks of one choice: terminal states of the model; then, among the
/// others, whether the choice can start there, whether the state is one of its subgoals,
/// and whether `F(subgoals|s,c) > 0` (the choice can end in a subgoal from there).
///
/// These are the blocks "distinguishing terminal states (subgoals) for available options
/// from non-terminal states" of section IV, with availability added so that every block
/// of the result has one set of available choices.
///
/// # Errors
/// [`PartitionError::UnknownChoice`] for an index out of range.
pub fn initial_blocks(dynamics: &Dynamics, choice: usize) -> Result<CanonicalPartition> {
    let choices = dynamics.checked_choices(&[choice])?;
    let m = dynamics.choice(choices[0]);
    let keys: Vec<u8> = StateId::all(dynamics.n_states())
        .map(|s| {
            if dynamics.terminal().contains(s) {
                return 0;
            }
            let avail = m.available().contains(s);
            let target = m.target().contains(s);
            let reaches = avail && m.row(s).iter().any(|&(x, f)| f > 0.0 && m.target().contains(x));
            1 + u8::from(avail) + 2 * u8::from(target) + 4 * u8::from(reaches)
        })
        .collect();
    CanonicalPartition::from_keys(&keys)
}

/// The initial blocks of several choices: the intersection of their
/// [`initial_blocks`].
///
/// # Errors
/// As [`initial_blocks`], and for an empty or repeated list.
pub fn initial_blocks_of(dynamics: &Dynamics, choices: &[usize]) -> Result<CanonicalPartition> {
    let choices = dynamics.checked_choices(choices)?;
    let mut p = initial_blocks(dynamics, choices[0])?;
    for &c in &choices[1..] {
        p = p.intersect(&initial_blocks(dynamics, c)?);
    }
    Ok(p)
}

/// Splits every block by the rewards of each choice with the sort-and-cut rule
/// (equation 9): within a block, states are sorted by `R(s,c)` and a new piece starts
/// where a reward exceeds the first reward of the current piece by more than `ε`.
/// States where the choice is unavailable are kept apart from those where it is.
///
/// The result is ε-homogeneous in reward for every choice but in general no longer
/// δ-stable; [`reward_refinement`] restores that.
///
/// # Errors
/// Invalid `epsilon`, choice list or partition size.
///
/// # Complexity
/// O(k n log n) for k choices.
pub fn split_by_rewards(
    dynamics: &Dynamics,
    choices: &[usize],
    partition: &CanonicalPartition,
    epsilon: f64,
) -> Result<CanonicalPartition> {
    check_non_negative("epsilon", epsilon)?;
    let choices = dynamics.checked_choices(choices)?;
    dynamics.check_partition_size(partition.n_states())?;
    let thr = reward_threshold(dynamics, &choices, epsilon);
    let n = dynamics.n_states();
    let mut current = partition.clone();
    let mut order: Vec<u32> = (0..n as u32).collect();
    for &c in &choices {
        let m = dynamics.choice(c);
        let ranks = current.ranks();
        let key = |s: u32| {
            let s = StateId(s);
            (ranks[s.index()], m.available().contains(s))
        };
        order.sort_unstable_by(|&a, &b| {
            key(a)
                .cmp(&key(b))
                .then(m.reward(StateId(a)).total_cmp(&m.reward(StateId(b))))
                .then(a.cmp(&b))
        });
        let mut labels = vec![0u32; n];
        let mut next = 0u32;
        let mut i = 0;
        while i < n {
            let run = key(order[i]);
            let mut start_val = m.reward(StateId(order[i]));
            let mut j = i;
            while j < n && key(order[j]) == run {
                let r = m.reward(StateId(order[j]));
                if r - start_val > thr {
                    next += 1;
                    start_val = r;
                }
                labels[order[j] as usize] = next;
                j += 1;
            }
            next += 1;
            i = j;
        }
        current = CanonicalPartition::from_dense(labels, next as usize)?;
    }
    Ok(current)
}

/// Phase 2: the reward split of equation 9 followed by the refinement that makes the
/// result δ-stable again for the same choices. With `δ = 0` and `ε = 0` the result is the
/// coarsest stochastic bisimulation with rewards that refines `partition`.
///
/// # Errors
/// As [`split_by_rewards`] and [`refine`].
pub fn reward_refinement(
    dynamics: &Dynamics,
    choices: &[usize],
    partition: &CanonicalPartition,
    epsilon: f64,
    delta: f64,
) -> Result<CanonicalPartition> {
    let split = split_by_rewards(dynamics, choices, partition, epsilon)?;
    Ok(refine(dynamics, choices, &split, delta)?.blocks)
}

/// Phase 1 of the partitioning: one δ-stable partition per option, kept so that the
/// partition for any set of options in use is an intersection and one final refinement
/// away.
///
/// # Example
/// ```
/// use hirl_mdp::FiniteMdp;
/// use hirl_partition::{Dynamics, Phase1};
///
/// // 1 and 2 both reach the terminal state 0 by action 0; action 1 keeps 1 in place
/// // and takes 2 to 0
/// let mut b = FiniteMdp::builder(3, 2);
/// b.transition(1, 0, 0, 1.0, 0.0).transition(2, 0, 0, 1.0, 0.0);
/// b.transition(1, 1, 1, 1.0, 0.0).transition(2, 1, 0, 1.0, 0.0);
/// b.terminal(0);
/// let d = Dynamics::with_primitives(&b.build()?, 0.9)?;
/// let mut phase1 = Phase1::new(0.0)?;
/// let first = phase1.combine(&d, &[0])?;
/// assert_eq!(first.n_blocks(), 2); // {0}, {1, 2}
/// // adding action 1 reuses the partition of action 0
/// let both = phase1.combine(&d, &[0, 1])?;
/// assert_eq!(both.n_blocks(), 3);
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Phase1 {
    delta: f64,
    per_choice: Vec<Option<CanonicalPartition>>,
}

impl Phase1 {
    /// No per-option partition yet, for stability parameter `delta`.
    ///
    /// # Errors
    /// Negative or non-finite `delta`.
    pub fn new(delta: f64) -> Result<Self> {
        check_non_negative("delta", delta)?;
        Ok(Self {
            delta,
            per_choice: Vec::new(),
        })
    }

    /// Phase 1 with the partitions of `choices` computed.
    ///
    /// # Errors
    /// As [`Phase1::new`] and [`Phase1::compute`].
    pub fn for_choices(dynamics: &Dynamics, choices: &[usize], delta: f64) -> Result<Self> {
        let mut p = Self::new(delta)?;
        for &c in &dynamics.checked_choices(choices)? {
            p.compute(dynamics, c)?;
        }
        Ok(p)
    }

    /// The δ of this phase.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// The partition of choice `c` alone, computed on first use: its [`initial_blocks`]
    /// refined until δ-stable for `c`. Indices refer to `dynamics`, which may grow
    /// between calls but must not change the choices already used.
    ///
    /// # Errors
    /// [`PartitionError::UnknownChoice`].
    pub fn compute(&mut self, dynamics: &Dynamics, c: usize) -> Result<&CanonicalPartition> {
        let initial = initial_blocks(dynamics, c)?;
        if self.per_choice.len() <= c {
            self.per_choice.resize(c + 1, None);
        }
        if self.per_choice[c]
            .as_ref()
            .is_none_or(|p| p.n_states() != dynamics.n_states())
        {
            let r = refine(dynamics, &[c], &initial, self.delta)?;
            self.per_choice[c] = Some(r.blocks);
        }
        match &self.per_choice[c] {
            Some(p) => Ok(p),
            None => unreachable!("computed above"),
        }
    }

    /// The partition of choice `c` alone, if computed.
    pub fn get(&self, c: usize) -> Option<&CanonicalPartition> {
        self.per_choice.get(c).and_then(Option::as_ref)
    }

    /// The phase-1 partition for the choices in use: the intersection of their
    /// partitions (computing those not yet computed) and a final refinement that makes
    /// it δ-stable for all of them.
    ///
    /// # Errors
    /// The errors of the choice list.
    pub fn combine(&mut self, dynamics: &Dynamics, in_use: &[usize]) -> Result<CanonicalPartition> {
        let choices = dynamics.checked_choices(in_use)?;
        for &c in &choices {
            self.compute(dynamics, c)?;
        }
        let mut inter: Option<CanonicalPartition> = None;
        for &c in &choices {
            let p = self.get(c).ok_or(PartitionError::UnknownChoice {
                choice: c,
                n_choices: dynamics.n_choices(),
            })?;
            inter = Some(match inter {
                None => p.clone(),
                Some(q) => q.intersect(p),
            });
        }
        let inter = inter.ok_or(PartitionError::NoChoices)?;
        if choices.len() == 1 {
            return Ok(inter);
        }
        let preds = Preds::new(dynamics, &choices);
        Ok(refine_with(dynamics, &choices, &preds, &inter, self.delta).blocks)
    }
}

/// Parameters of the two-phase partitioning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartitionParams {
    /// δ of equation 8 (≥ 0); 0 gives the exact (bisimulation) refinement.
    pub delta: f64,
    /// ε of equation 9 (≥ 0); `None` skips phase 2 (a reward-independent partition).
    pub epsilon: Option<f64>,
}

impl PartitionParams {
    /// δ = 0 and ε = 0: the coarsest stochastic bisimulation with rewards.
    pub fn exact() -> Self {
        Self {
            delta: 0.0,
            epsilon: Some(0.0),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`PartitionError::InvalidParameter`] naming `delta` or `epsilon`.
    pub fn check(&self) -> Result<()> {
        check_non_negative("delta", self.delta)?;
        if let Some(e) = self.epsilon {
            check_non_negative("epsilon", e)?;
        }
        Ok(())
    }
}

/// The result of [`build_partition`].
#[derive(Debug, Clone, PartialEq)]
pub struct PartitionResult {
    /// The final partition.
    pub blocks: CanonicalPartition,
    /// The phase-1 partition it refines.
    pub phase1: CanonicalPartition,
    /// Whether the independent check found every block δ-stable with respect to every
    /// block for every choice (equation 8) and, with phase 2, ε-homogeneous in reward
    /// (equation 9).
    pub stable: bool,
    /// The largest violation of equation 8 found by the check.
    pub transition_violation: Option<TransitionViolation>,
    /// The largest violation of equation 9 found by the check.
    pub reward_violation: Option<RewardViolation>,
}

/// Both phases for the choices in use: per-option partitions, intersection and final
/// refinement, then (with `epsilon`) the reward refinement; then the independent check of
/// equations 8 and 9.
///
/// With all primitive actions as the choices and `δ = 0, ε = 0` this is the coarsest
/// stochastic bisimulation of the MDP with its rewards.
///
/// # Errors
/// Invalid parameters or choice list.
///
/// # Example
/// ```
/// use hirl_mdp::FiniteMdp;
/// use hirl_partition::{Dynamics, PartitionParams, build_partition};
///
/// // two symmetric arms 1 → 0 ← 2 of one step each, and the goal 0 is terminal
/// let mut b = FiniteMdp::builder(3, 1);
/// b.transition(1, 0, 0, 1.0, 5.0).transition(2, 0, 0, 1.0, 5.0).terminal(0);
/// let d = Dynamics::with_primitives(&b.build()?, 0.95)?;
/// let r = build_partition(&d, &[0], &PartitionParams::exact())?;
/// assert_eq!(r.blocks.n_blocks(), 2);
/// assert!(r.stable);
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
pub fn build_partition(dynamics: &Dynamics, choices: &[usize], params: &PartitionParams) -> Result<PartitionResult> {
    params.check()?;
    let choices = dynamics.checked_choices(choices)?;
    let mut phase1 = Phase1::new(params.delta)?;
    let p1 = phase1.combine(dynamics, &choices)?;
    let blocks = match params.epsilon {
        Some(eps) => reward_refinement(dynamics, &choices, &p1, eps, params.delta)?,
        None => p1.clone(),
    };
    let tv = transition_violation(dynamics, &choices, blocks.partition(), params.delta)?;
    let rv = match params.epsilon {
        Some(eps) => reward_violation(dynamics, &choices, blocks.partition(), eps)?,
        None => None,
    };
    Ok(PartitionResult {
        stable: tv.is_none() && rv.is_none(),
        blocks,
        phase1: p1,
        transition_violation: tv,
        reward_violation: rv,
    })
}
