//! [`BranchError`]: everything that can go wrong in hirl-branches.

use hirl_maxent::MaxEntError;
use hirl_mdp::MdpError;
use hirl_scene::{BranchAction, BranchState, Location, MacroAction, ObjectKind, SceneError, Zone};

/// Everything that can go wrong in hirl-branches. Variants name the branch, the segment
/// (its index in the list the caller gave), the position in it, and the states and actions
/// at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BranchError {
    /// An error of the core.
    #[error(transparent)]
    Mdp(#[from] MdpError),
    /// An error of the MaxEnt learner.
    #[error(transparent)]
    MaxEnt(#[from] MaxEntError),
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
    /// A state of another object kind than the branch's.
    #[error("{branch}: state {state} is a {} state, the branch moves {}s", .state.kind().name(), .expected.name())]
    WrongKind {
        /// The branch.
        branch: MacroAction,
        /// The state.
        state: BranchState,
        /// The kind of the branch.
        expected: ObjectKind,
    },
    /// A segment with fewer than two states (no step at all).
    #[error("{branch}: segment {segment} has {states} state(s), a segment needs at least two")]
    ShortSegment {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Its number of states.
        states: usize,
    },
    /// A state of a segment that is not of the branch's kind.
    #[error("{branch}: segment {segment}, position {position}: state {state} is a {} state, the branch moves {}s", .state.kind().name(), .branch.kind().name())]
    SegmentKind {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Position of the state in the segment.
        position: usize,
        /// The state.
        state: BranchState,
    },
    /// Two consecutive states of a segment that no single action links (and that were not
    /// bridged, or could not be).
    #[error("{branch}: segment {segment}, position {position}: no action of the branch leads from {from} to {to}")]
    NotLinked {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Position of `from` in the segment.
        position: usize,
        /// The state.
        from: BranchState,
        /// The next state of the segment.
        to: BranchState,
    },
    /// A release onto a destination before the last step: the branch ends there, so the
    /// rest of the segment cannot belong to it.
    #[error(
        "{branch}: segment {segment}, position {position}: {action} in {state} ends the branch before the segment ends"
    )]
    EndsEarly {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Position of `state` in the segment.
        position: usize,
        /// The state.
        state: BranchState,
        /// The action that ends the branch.
        action: BranchAction,
    },
    /// A segment whose last step is not a release onto a destination of the branch.
    #[error("{branch}: segment {segment} ends with {action} in {state}, not with a release onto a destination")]
    Unfinished {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// The state the last step starts from.
        state: BranchState,
        /// The last action.
        action: BranchAction,
    },
    /// A grasp from, or a release onto, a surface that does not take the branch's kind in
    /// the scene of the model (a plate released on the lab's small shelf).
    #[error(
        "{branch}: segment {segment}, position {position}: {action} in {state} is not allowed in the scene: the {surface} does not take {}s", .branch.kind().name()
    )]
    NotInScene {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Position of `state` in the segment.
        position: usize,
        /// The state the action is taken in.
        state: BranchState,
        /// The action.
        action: BranchAction,
        /// The surface of the person's zone.
        surface: Location,
    },
    /// A state the scene of the model cannot hold: an object on a surface that does not
    /// take its kind.
    #[error(
        "{branch}: segment {segment}, position {position}: the scene cannot hold state {state}: a surface holds {}s it does not take", .branch.kind().name()
    )]
    OutsideScene {
        /// The branch.
        branch: MacroAction,
        /// Index of the segment.
        segment: usize,
        /// Position of `state` in the segment.
        position: usize,
        /// The state.
        state: BranchState,
    },
    /// A path of another branch.
    #[error("{branch}: path {segment} is a path of {found}")]
    WrongBranch {
        /// The branch.
        branch: MacroAction,
        /// Index of the path in the list given.
        segment: usize,
        /// The branch it belongs to.
        found: MacroAction,
    },
    /// No segment to learn from.
    #[error("{branch}: no segments to learn from")]
    NoSegments {
        /// The branch.
        branch: MacroAction,
    },
    /// Too few segments for leave-one-out.
    #[error("{branch}: leave-one-out needs at least 2 segments, found {found}")]
    TooFewSegments {
        /// The branch.
        branch: MacroAction,
        /// The number given.
        found: usize,
    },
    /// A distance that is negative, NaN or infinite.
    #[error("distance from the way point of zone {zone} to the {to} is {value}: distances must be finite and >= 0")]
    BadDistance {
        /// The zone.
        zone: Zone,
        /// The rigid object.
        to: Location,
        /// The distance.
        value: f64,
    },
    /// Every distance zero: nothing to normalise by.
    #[error("every distance is 0: the features would not distinguish any zone")]
    ZeroDistances,
    /// A way-point matrix that is not 4 × 4.
    #[error("way-point matrix: {what} has {found} entries, expected 4")]
    MatrixShape {
        /// Which part (`"rows"` or `"row i"`).
        what: String,
        /// Its length.
        found: usize,
    },
}

/// The result type of hirl-branches.
pub type Result<T, E = BranchError> = std::result::Result<T, E>;
