//! [`PlannerError`]: everything that can go wrong in hirl-planner.

use hirl_maxent::MaxEntError;
use hirl_mdp::MdpError;
use hirl_scene::{H1State, SceneError};

/// Everything that can go wrong in hirl-planner. Variants carry the demonstration, position
/// and states at fault; callers add file names.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// An error of the core.
    #[error(transparent)]
    Mdp(#[from] MdpError),
    /// An error of the MaxEnt learner.
    #[error(transparent)]
    MaxEnt(#[from] MaxEntError),
    /// An error of the scene vocabulary.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A goal without any H1 state.
    #[error("the goal has no H1 state: at least one terminal state is needed")]
    EmptyGoal,
    /// The goal holds every H1 state: nothing would be left to decide.
    #[error("every H1 state is a goal state: nothing is left to plan")]
    EverythingIsGoal,
    /// No demonstrations to learn from.
    #[error("no demonstrations to learn from")]
    NoDemonstrations,
    /// A demonstration without any state.
    #[error("demonstration {demo} has no H1 state")]
    EmptyDemonstration {
        /// Index of the demonstration.
        demo: usize,
    },
    /// Two consecutive states of a demonstration that no macro action links.
    #[error(
        "demonstration {demo}, position {position}: no macro action leads from {from} to {to} (a macro action moves one object between the table and the shelves)"
    )]
    NotOneMove {
        /// Index of the demonstration.
        demo: usize,
        /// Position of `from` in the demonstration.
        position: usize,
        /// The state.
        from: H1State,
        /// The next state.
        to: H1State,
    },
    /// A demonstration that passes through a goal state before its end.
    #[error("demonstration {demo} reaches the goal state {state} at position {position}, before its end")]
    GoalBeforeEnd {
        /// Index of the demonstration.
        demo: usize,
        /// Position of the goal state.
        position: usize,
        /// The goal state.
        state: H1State,
    },
    /// A demonstration whose last state is not a goal state.
    #[error(
        "demonstration {demo} ends in {last}, which is not a goal state: H1 demonstrations must end at the task's goal"
    )]
    DoesNotReachGoal {
        /// Index of the demonstration.
        demo: usize,
        /// Its last state.
        last: H1State,
    },
    /// A demonstration that starts at a goal state: it holds no decision.
    #[error("demonstration {demo} starts at the goal state {state}: it holds no decision to learn from")]
    StartsAtGoal {
        /// Index of the demonstration.
        demo: usize,
        /// The goal state.
        state: H1State,
    },
    /// A demonstration with more decisions than the horizon.
    #[error("demonstration {demo} takes {decisions} macro actions, more than the horizon {horizon}")]
    LongerThanHorizon {
        /// Index of the demonstration.
        demo: usize,
        /// Its number of macro actions.
        decisions: usize,
        /// The horizon.
        horizon: usize,
    },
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
    /// Leave-one-out needs at least two demonstrations.
    #[error("leave-one-out needs at least 2 demonstrations, found {found}")]
    TooFewForLeaveOneOut {
        /// The number given.
        found: usize,
    },
}

/// The result type of hirl-planner.
pub type Result<T, E = PlannerError> = std::result::Result<T, E>;
