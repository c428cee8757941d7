//! # hirl-partition: action-dependent partitions and learning on them
//!
//! Sections IV–V of the subgoal paper: options to discovered subgoals, state-space
//! partitions that depend on the options in use, and hierarchical learning on the
//! partition space with refinement.
//!
//! - [`OptionSet::to_subgoals`]: one option per subgoal, learned off-line by value
//!   iteration, with its multi-time model `F`, `R` (equations 1–2).
//! - [`Dynamics`]: the choices (options, primitive actions) in the compact form the
//!   partitioning reads.
//! - Phase 1 ([`Phase1`]): per-option initial blocks, δ-stability (equation 8) by
//!   splitter-based [`refine`](fn@refine)ment, intersection across the options in use and a final
//!   refinement; adding an option reuses the other options' partitions. With δ = 0 the
//!   coarsest stochastic bisimulation in O(m log n).
//! - Phase 2 ([`reward_refinement`]): ε reward homogeneity (equation 9).
//! - [`AbstractSmdp`]: the SMDP over blocks, with the maps between blocks and states.
//! - [`PartitionLearner`]: SMDP Q-learning over blocks with a value function kept on the
//!   original states; where they disagree by more than the bound of theorem 2, the
//!   state's best primitive action joins its block's choices and the block is refined.
//!   [`theorem3`] checks theorem 3's condition.
//! - [`spec`]: the options file read by `hirl partition --options`.
//!
//! The one design choice a reader may question: partitions travel as
//! [`CanonicalPartition`]s, which carry an order of the blocks derived from how they were
//! made rather than from state ids. δ-stable refinement with δ > 0 has no unique result
//! (approximate equality is not transitive), and processing blocks in that order is what
//! makes the result independent of how the states are numbered.
//!
//! The reconstruction of the paper's equations 8–9 and theorems 2–3 from the damaged
//! text, and the proofs of the splitting rule, are in `docs/partition.md`.

#![warn(missing_docs)]

mod abstraction;
mod blocks;
mod dynamics;
mod error;
mod evaluate;
mod graph;
mod learner;
mod options;
mod phases;
mod refine;
pub mod spec;
mod stability;
mod theorems;

pub use abstraction::{AbstractSmdp, AbstractSolution, BlockChoice};
pub use blocks::CanonicalPartition;
pub use dynamics::{ChoiceModel, Dynamics};
pub use error::{PartitionError, Result};
pub use evaluate::{ChoiceEvaluation, choice_indices, evaluate_choices, expected_value, first_within};
pub use learner::{
    Disagreement, Exploration, LearnerEpisode, PartitionLearner, PartitionLearning, PieceValues, RefinementEvent,
    ValueReport,
};
pub use options::{OptionReward, OptionSet, SubgoalOptions};
pub use phases::{
    PartitionParams, PartitionResult, Phase1, build_partition, initial_blocks, initial_blocks_of, reward_refinement,
    split_by_rewards,
};
pub use refine::{Refinement, TRANSITION_TOLERANCE, refine};
pub use stability::{REWARD_TOLERANCE, RewardViolation, TransitionViolation, reward_violation, transition_violation};
pub use theorems::{Theorem2, Theorem3, epsilon_p, theorem2, theorem2_bound, theorem3};
