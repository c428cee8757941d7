//! [`HierarchyError`]: everything that can go wrong in hirl-hierarchy.

use hirl_branches::BranchError;
use hirl_nav::NavError;
use hirl_planner::PlannerError;
use hirl_scene::{Location, MacroAction, Object, SceneError, WorldState};

/// Everything that can go wrong in hirl-hierarchy. The level errors pass through
/// unchanged; the variants of this crate carry the recording, macro action or state at
/// fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HierarchyError {
    /// An error of H1 (its message is part of this one's, so it is not also a `source`).
    #[error("H1: {0}")]
    Planner(PlannerError),
    /// An error of H2.
    #[error("H2: {0}")]
    Branch(BranchError),
    /// An error of one branch of a saved model: its weights or horizon.
    #[error("h2 {branch}: {error}")]
    SavedBranch {
        /// The branch.
        branch: MacroAction,
        /// What is wrong with it.
        error: BranchError,
    },
    /// An error of H3.
    #[error("H3: {0}")]
    Nav(NavError),
    /// An error of the scene vocabulary.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A parameter out of its range.
    #[error("parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// No recordings to train on.
    #[error("no recordings to train on")]
    NoRecordings,
    /// Leave-one-out needs at least two recordings.
    #[error("leave-one-out needs at least 2 recordings, found {found}")]
    TooFewRecordings {
        /// The number given.
        found: usize,
    },
    /// A recording whose H1 sequence is not a plan to the task's goal.
    #[error("recording {recording}: {error}")]
    Recording {
        /// Index of the recording.
        recording: usize,
        /// What is wrong with it (its message is part of this one's).
        error: Box<HierarchyError>,
    },
    /// A syntax error in a saved model.
    #[error("line {line}, column {column}: {message}")]
    ModelSyntax {
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// What the reader expected.
        message: String,
    },
    /// A file of another format.
    #[error("format {found:?}: expected {expected:?} (a saved hierarchy)")]
    ModelFormat {
        /// The format found.
        found: String,
        /// The format expected.
        expected: &'static str,
    },
    /// A saved model of another version.
    #[error("version {found}: this build reads version {expected} of the saved hierarchy")]
    ModelVersion {
        /// The version found.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A saved model whose contents do not fit the levels of this build.
    #[error("the saved model does not fit: {what}")]
    ModelMismatch {
        /// What does not fit.
        what: String,
    },
    /// The RON writer failed.
    #[error("cannot write the model: {message}")]
    Encode {
        /// Its message.
        message: String,
    },
    /// A run started from a state with an object in the hand (H1 decides only between
    /// macro actions).
    #[error("the initial state {state} has an object in the hand: H1 starts with nothing held")]
    StartsHolding {
        /// The state.
        state: WorldState,
    },
    /// A run started from a state with an object on a surface that does not take its kind.
    #[error("the initial state {state} puts {object} on {location}, which takes no {} in this scene", object.kind().name())]
    NotInScene {
        /// The state.
        state: WorldState,
        /// The object.
        object: Object,
        /// Where the state puts it.
        location: Location,
    },
    /// A branch picked an object that is not where the branch state says it is (a broken
    /// invariant between the world state and the branch state; reported rather than
    /// panicking).
    #[error("branch {macro_action}: no {what} in world state {state}")]
    Inconsistent {
        /// The branch.
        macro_action: MacroAction,
        /// What was looked for.
        what: &'static str,
        /// The world state.
        state: WorldState,
    },
}

impl From<PlannerError> for HierarchyError {
    fn from(e: PlannerError) -> Self {
        HierarchyError::Planner(e)
    }
}

impl From<BranchError> for HierarchyError {
    fn from(e: BranchError) -> Self {
        HierarchyError::Branch(e)
    }
}

impl From<NavError> for HierarchyError {
    fn from(e: NavError) -> Self {
        HierarchyError::Nav(e)
    }
}

/// The result type of hirl-hierarchy.
pub type Result<T, E = HierarchyError> = std::result::Result<T, E>;
