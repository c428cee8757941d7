//! The error type of `hirl-mdp`.
//!
//! Every variant carries the ids and the numbers at fault, so that a message can name the
//! state, action and value that broke a rule. Crates above wrap this error with
//! `#[error(transparent)]`.

use crate::{ActionId, BlockId, OptionId, StateId};

/// Tolerance on probability sums: a distribution is accepted when its sum is within this
/// distance of one.
pub const PROBABILITY_TOLERANCE: f64 = 1e-9;

/// The text format a document was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// JSON (the tabular layout of Gymnasium's `env.unwrapped.P`).
    Json,
    /// RON (the project's own spec).
    Ron,
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Format::Json => "JSON",
            Format::Ron => "RON",
        })
    }
}

/// Everything that can be wrong with an MDP, a policy, an option or solver parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MdpError {
    /// The model has no states.
    #[error("the MDP has no states")]
    NoStates,
    /// The model has no actions.
    #[error("the MDP has no actions")]
    NoActions,
    /// A state id is not below the number of states.
    #[error("state {state} is out of range: the MDP has {n_states} states")]
    StateOutOfRange {
        /// The id as given.
        state: u64,
        /// The number of states.
        n_states: usize,
    },
    /// A state listed in a field of a document is not below the number of states.
    #[error("{field}: state {state} is out of range: the MDP has {n_states} states")]
    StateOutOfRangeIn {
        /// The field (`terminal_states`, `initial`, `subgoals`, ...).
        field: &'static str,
        /// The id as given.
        state: u64,
        /// The number of states.
        n_states: usize,
    },
    /// An action id is not below the number of actions.
    #[error("action {action} is out of range: the MDP has {n_actions} actions")]
    ActionOutOfRange {
        /// The id as given.
        action: u64,
        /// The number of actions.
        n_actions: usize,
    },
    /// A transition leads to a state that does not exist.
    #[error("state {state}, action {action}: next state {next} is out of range: the MDP has {n_states} states")]
    NextStateOutOfRange {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
        /// The next state as given.
        next: u64,
        /// The number of states.
        n_states: usize,
    },
    /// A transition probability is negative, above one or NaN.
    #[error("state {state}, action {action}, next state {next}: probability {prob} is not a number in [0, 1]")]
    InvalidProbability {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
        /// Next state.
        next: StateId,
        /// The offending probability.
        prob: f64,
    },
    /// A reward is NaN or infinite.
    #[error("state {state}, action {action}, next state {next}: reward {reward} is not finite")]
    NonFiniteReward {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
        /// Next state.
        next: StateId,
        /// The offending reward.
        reward: f64,
    },
    /// The probabilities of one `(state, action)` do not sum to one.
    #[error("state {state}, action {action}: probabilities sum to {sum}, not 1 (tolerance {PROBABILITY_TOLERANCE:e})")]
    RowSum {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
        /// The sum found.
        sum: f64,
    },
    /// A non-terminal state has no available action.
    #[error("state {state} is not terminal but has no available action")]
    StateWithoutAction {
        /// The state.
        state: StateId,
    },
    /// A terminal state was given transitions.
    #[error("state {state} is terminal but has transitions for action {action}; a terminal state has no actions")]
    TerminalWithTransitions {
        /// The terminal state.
        state: StateId,
        /// The action that has transitions.
        action: ActionId,
    },
    /// The same `(state, action)` was given transitions twice by a builder.
    #[error("state {state}, action {action}: transitions given twice")]
    DuplicateRow {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
    },
    /// An initial-state probability is negative, above one or NaN.
    #[error("initial distribution: state {state} has probability {prob}, not a number in [0, 1]")]
    InitialProbability {
        /// The state.
        state: StateId,
        /// The offending probability.
        prob: f64,
    },
    /// The initial distribution does not sum to one.
    #[error("initial distribution sums to {sum}, not 1 (tolerance {PROBABILITY_TOLERANCE:e})")]
    InitialSum {
        /// The sum found.
        sum: f64,
    },
    /// The initial distribution puts mass on a terminal state only, or on no state at all.
    #[error("initial distribution puts probability {prob} on terminal state {state}")]
    InitialTerminal {
        /// The terminal state.
        state: StateId,
        /// Its probability.
        prob: f64,
    },
    /// An array has the wrong length.
    #[error("{what}: expected {expected} entries, found {found}")]
    Length {
        /// What the array holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A solver or learner parameter is out of its range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        expected: &'static str,
    },
    /// A value that must be finite is not.
    #[error("{what} of state {state} is {value}, not finite")]
    NonFiniteValue {
        /// What the value is (a value function, a termination probability, ...).
        what: &'static str,
        /// The state.
        state: StateId,
        /// The value.
        value: f64,
    },
    /// An iterate of a solver is not finite: the rewards are too large for the values to
    /// stay within the range of `f64` (whose largest number is about 1.8e308).
    #[error(
        "{what}: the value of state {state} is {value} after sweep {sweep}: the rewards are too large for the values to stay finite"
    )]
    NonFiniteIterate {
        /// The solver.
        what: &'static str,
        /// The first state whose value is not finite.
        state: StateId,
        /// The sweep (counted from 1) that left the range.
        sweep: usize,
        /// Its value (infinite or NaN).
        value: f64,
    },
    /// A reward is too large for a learner's values to be sure to stay finite (see
    /// [`QLearner::with_initial_values`](crate::QLearner::with_initial_values)).
    #[error(
        "state {state}, action {action}, next state {next}: reward {reward:e} is too large for Q-learning with gamma {gamma}: values stay finite only for rewards up to {limit:.3e} in magnitude"
    )]
    RewardTooLarge {
        /// Source state.
        state: StateId,
        /// Action.
        action: ActionId,
        /// Next state.
        next: StateId,
        /// The offending reward.
        reward: f64,
        /// The learner's discount factor.
        gamma: f64,
        /// The largest magnitude of reward allowed.
        limit: f64,
    },
    /// A policy picks an action that is not available in a state.
    #[error("policy chooses action {action} in state {state}, where it is not available")]
    UnavailableAction {
        /// The state.
        state: StateId,
        /// The action.
        action: ActionId,
    },
    /// A policy has no action for a non-terminal state.
    #[error("policy has no action for non-terminal state {state}")]
    MissingAction {
        /// The state.
        state: StateId,
    },
    /// A stochastic policy's row is not a distribution over the available actions.
    #[error(
        "policy row of state {state} sums to {sum}, not 1 over the available actions (tolerance {PROBABILITY_TOLERANCE:e})"
    )]
    PolicyRowSum {
        /// The state.
        state: StateId,
        /// The sum found.
        sum: f64,
    },
    /// A stochastic policy gives an invalid probability.
    #[error("policy gives action {action} in state {state} probability {prob}")]
    PolicyProbability {
        /// The state.
        state: StateId,
        /// The action.
        action: ActionId,
        /// The offending probability.
        prob: f64,
    },
    /// An option's termination probability is outside `[0, 1]`.
    #[error("termination probability in state {state} is {beta}, not in [0, 1]")]
    Termination {
        /// The state.
        state: StateId,
        /// The offending probability.
        beta: f64,
    },
    /// An option's initiation set holds a terminal state, where no action can be taken.
    #[error("the option's initiation set holds terminal state {state}")]
    InitiationTerminal {
        /// The terminal state.
        state: StateId,
    },
    /// An option has an empty initiation set.
    #[error("the option's initiation set is empty")]
    EmptyInitiation,
    /// An option is chosen in a state outside its initiation set, or does not exist.
    #[error("option {option} cannot start in state {state}")]
    OptionUnavailable {
        /// The state.
        state: StateId,
        /// The option.
        option: OptionId,
    },
    /// Something is wrong with one option of an SMDP.
    ///
    /// The message ends with the message of `error`, which is therefore not also its
    /// [`source`](std::error::Error::source): a chain of causes names the fault once.
    #[error("option {option}: {error}")]
    InOption {
        /// The option.
        option: OptionId,
        /// What is wrong with it.
        error: Box<MdpError>,
    },
    /// A linear system of a dense solver is singular (for example `γ = 1` with a policy
    /// that never terminates).
    #[error("the linear system of {what} is singular")]
    Singular {
        /// Which system.
        what: &'static str,
    },
    /// A dense solver was asked for a problem too large for it.
    #[error("{what}: {n} states is more than the dense solver's limit of {limit}")]
    TooLarge {
        /// Which solver.
        what: &'static str,
        /// The size asked for.
        n: usize,
        /// The limit.
        limit: usize,
    },
    /// A model too large to hold: more states or actions than 32-bit ids can name, or more
    /// `(state, action)` pairs than memory can hold.
    #[error("an MDP of {n_states} states and {n_actions} actions is too large: {limit}")]
    ModelTooLarge {
        /// The number of states given.
        n_states: usize,
        /// The number of actions given.
        n_actions: usize,
        /// The limit exceeded.
        limit: &'static str,
    },
    /// A partition was given an empty block.
    #[error("block {block} of the partition is empty")]
    EmptyBlock {
        /// The block.
        block: BlockId,
    },
    /// A state was put in two blocks of a partition.
    #[error("state {state} is in both block {first} and block {second}")]
    StateInTwoBlocks {
        /// The state.
        state: StateId,
        /// The first block holding it.
        first: BlockId,
        /// The second block holding it.
        second: BlockId,
    },
    /// A state is in no block of a partition.
    #[error("state {state} is in no block of the partition")]
    StateNotCovered {
        /// The state.
        state: StateId,
    },
    /// A row of a tabular spec is malformed.
    ///
    /// The message ends with the message of `error`, which is therefore not also its
    /// [`source`](std::error::Error::source): a chain of causes names the fault once.
    #[error("transition row {row}: {error}")]
    Row {
        /// The zero-based index of the row in the `transitions` list.
        row: usize,
        /// What is wrong with it.
        error: Box<MdpError>,
    },
    /// A document could not be parsed.
    #[error("{format} line {line}, column {column}: {message}")]
    Parse {
        /// The format being read.
        format: Format,
        /// One-based line of the error (0 when unknown).
        line: usize,
        /// One-based column of the error (0 when unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
}

/// Result type of `hirl-mdp`.
pub type Result<T, E = MdpError> = std::result::Result<T, E>;

/// Checks that `value` lies in `[lo, hi]` and is not NaN.
pub(crate) fn check_range(name: &'static str, value: f64, lo: f64, hi: f64, expected: &'static str) -> Result<()> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(MdpError::InvalidParameter { name, value, expected })
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MdpError::InvalidParameter {
            name,
            value,
            expected: "must be finite and > 0",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message of `e` and of each of its sources, joined as the command line prints them.
    fn chain(e: &dyn std::error::Error) -> String {
        let mut text = e.to_string();
        let mut cause = e.source();
        while let Some(c) = cause {
            text = format!("{text}: {c}");
            cause = c.source();
        }
        text
    }

    #[test]
    fn wrapped_errors_are_described_once() {
        let inner = MdpError::StateWithoutAction { state: StateId(1) };
        let row = MdpError::Row {
            row: 3,
            error: Box::new(inner.clone()),
        };
        assert_eq!(
            chain(&row),
            "transition row 3: state 1 is not terminal but has no available action"
        );
        let option = MdpError::InOption {
            option: OptionId(2),
            error: Box::new(inner),
        };
        assert_eq!(
            chain(&option),
            "option 2: state 1 is not terminal but has no available action"
        );
    }
}
