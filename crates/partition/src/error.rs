//! The error type of `hirl-partition`.

use hirl_mdp::{ActionId, BlockId, Choice, MdpError, OptionId, StateId};

/// Everything that can go wrong when building options, partitions, abstract SMDPs and
/// learners, or reading an options file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PartitionError {
    /// An error of the core crate (models, options, policies).
    #[error(transparent)]
    Mdp(#[from] MdpError),
    /// A parameter is out of its range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        expected: &'static str,
    },
    /// Two things that must describe the same state space do not.
    #[error("{what}: expected {expected} states, found {found}")]
    StateCount {
        /// What was given.
        what: &'static str,
        /// The number of states of the model.
        expected: usize,
        /// The number found.
        found: usize,
    },
    /// A subgoal is a terminal state of the model: no option can usefully end there.
    #[error("subgoal {state} is a terminal state of the model")]
    TerminalSubgoal {
        /// The subgoal.
        state: StateId,
    },
    /// No state can reach a subgoal, so its option would have an empty initiation set.
    #[error("subgoal {state} cannot be reached from any other state")]
    UnreachableSubgoal {
        /// The subgoal.
        state: StateId,
    },
    /// A choice index does not name a choice of the dynamics.
    #[error("choice {choice} does not exist: there are {n_choices} choices")]
    UnknownChoice {
        /// The index given.
        choice: usize,
        /// The number of choices.
        n_choices: usize,
    },
    /// The same choice was listed twice.
    #[error("choice {choice} is listed twice")]
    DuplicateChoice {
        /// The index given twice.
        choice: usize,
    },
    /// No choice was given where at least one is needed.
    #[error("no choice given: a partition needs at least one option or action")]
    NoChoices,
    /// A row of a choice model is malformed.
    #[error("choice {choice}, state {state}: {problem} (value {value})")]
    BadRow {
        /// The choice.
        choice: usize,
        /// The state whose row is malformed.
        state: StateId,
        /// What is wrong.
        problem: &'static str,
        /// The number at fault.
        value: f64,
    },
    /// A block of the abstract space has no choice that every one of its states can take.
    #[error("block {block} (first state {state}) has no choice available in all of its states")]
    BlockWithoutChoice {
        /// The block.
        block: BlockId,
        /// Its smallest state.
        state: StateId,
    },
    /// An option of an options file is malformed.
    ///
    /// The message ends with the message of `error`, which is therefore not also its
    /// [`source`](std::error::Error::source): a chain of causes names the fault once.
    #[error("option {option}: {error}")]
    InOption {
        /// The option (its position in the file).
        option: OptionId,
        /// What is wrong with it.
        error: Box<PartitionError>,
    },
    /// An options file names an action that the model does not have.
    #[error("state {state}: action {action} is out of range: the MDP has {n_actions} actions")]
    ActionOutOfRange {
        /// The state.
        state: StateId,
        /// The action given.
        action: ActionId,
        /// The number of actions.
        n_actions: usize,
    },
    /// An options file names a state twice where each state may appear once.
    #[error("{what}: state {state} is listed twice")]
    DuplicateState {
        /// Which list.
        what: &'static str,
        /// The state.
        state: StateId,
    },
    /// A policy picks a choice that cannot start in a state.
    #[error("state {state}: choice {choice} cannot start there")]
    UnavailableChoice {
        /// The state.
        state: StateId,
        /// The index of the choice.
        choice: usize,
    },
    /// An options file defines no option at all.
    #[error("the options file defines no option: give subgoals, options or primitives: true")]
    EmptyOptions,
}

/// Result type of `hirl-partition`.
pub type Result<T, E = PartitionError> = std::result::Result<T, E>;

/// Checks that `value` lies in `[lo, hi]` and is not NaN.
pub(crate) fn check_range(name: &'static str, value: f64, lo: f64, hi: f64, expected: &'static str) -> Result<()> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(PartitionError::InvalidParameter { name, value, expected })
    }
}

/// Checks that `value` is finite and at least zero.
pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(PartitionError::InvalidParameter {
            name,
            value,
            expected: "must be finite and >= 0",
        })
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PartitionError::InvalidParameter {
            name,
            value,
            expected: "must be finite and > 0",
        })
    }
}

/// A parameter error of the core crate as this crate's own (the same name, value and
/// expectation); any other core error wrapped.
pub(crate) fn as_parameter_error(e: MdpError) -> PartitionError {
    match e {
        MdpError::InvalidParameter { name, value, expected } => {
            PartitionError::InvalidParameter { name, value, expected }
        }
        e => e.into(),
    }
}

/// The number a choice carries, as the errors name it: the action's or the option's own
/// index (not its slot among all choices).
pub(crate) fn choice_number(c: Choice) -> usize {
    match c {
        Choice::Primitive(a) => a.index(),
        Choice::Option(o) => o.index(),
    }
}
