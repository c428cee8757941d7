//! [`MaxEntError`]: everything that can be wrong with a MaxEnt IRL problem.

use hirl_mdp::{ActionId, MdpError, StateId};

/// Everything that can be wrong with features, demonstrations, parameters, weights or a
/// problem file. Variants carry the ids and numbers at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MaxEntError {
    /// An error of the underlying model.
    #[error(transparent)]
    Mdp(#[from] MdpError),
    /// A feature matrix with no rows or no columns.
    #[error("the feature matrix is empty ({rows} rows, {features} features)")]
    NoFeatures {
        /// Number of rows given.
        rows: usize,
        /// Number of features given.
        features: usize,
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
    /// A feature value is NaN or infinite.
    #[error("feature {feature} of state {state}{} is {value}, not finite", action.map(|a| format!(", action {a}")).unwrap_or_default())]
    NonFiniteFeature {
        /// The state of the row.
        state: StateId,
        /// The action of the row (state-action features).
        action: Option<ActionId>,
        /// The feature (column).
        feature: usize,
        /// The value.
        value: f64,
    },
    /// A feature name list of the wrong length.
    #[error("{found} feature names given for {expected} features")]
    FeatureNames {
        /// Number of features.
        expected: usize,
        /// Number of names.
        found: usize,
    },
    /// The features do not fit the model.
    #[error(
        "the features are for {features_states} states and {features_actions} actions, the model has {model_states} states and {model_actions} actions"
    )]
    FeatureShape {
        /// States of the feature matrix.
        features_states: usize,
        /// Actions of the feature matrix (the model's for state features).
        features_actions: usize,
        /// States of the model.
        model_states: usize,
        /// Actions of the model.
        model_actions: usize,
    },
    /// A weight vector of the wrong length.
    #[error("weights: expected {expected} entries (one per feature), found {found}")]
    WeightsLength {
        /// Number of features.
        expected: usize,
        /// Number of weights given.
        found: usize,
    },
    /// A weight is NaN or infinite.
    #[error("weight {feature} is {value}, not finite")]
    NonFiniteWeight {
        /// The feature.
        feature: usize,
        /// The value.
        value: f64,
    },
    /// A parameter out of its range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        expected: &'static str,
    },
    /// The tables of a pass over the horizon are larger than memory can hold.
    #[error(
        "a horizon of {horizon} steps over {n_states} states needs {}, more than can be allocated",
        bytes.map_or_else(|| "more bytes than a machine address holds".to_owned(), |b| format!("{b} bytes"))
    )]
    TooLarge {
        /// The horizon asked for.
        horizon: usize,
        /// States of the model.
        n_states: usize,
        /// The bytes needed (`None` when they overflow a machine word).
        bytes: Option<usize>,
    },
    /// A convention that needs state features was asked of state-action features.
    #[error("final-state convention {convention} needs state features: a final state takes no action")]
    FinalStateNeedsStateFeatures {
        /// The convention's name.
        convention: &'static str,
    },
    /// No demonstrations were given.
    #[error("no demonstrations given")]
    NoDemonstrations,
    /// A demonstration without states.
    #[error("demonstration {demo} has no states")]
    EmptyDemonstration {
        /// Index of the demonstration.
        demo: usize,
    },
    /// A demonstration with actions whose count does not match its states.
    #[error("demonstration {demo}: {states} states need {} actions, found {actions}", states.saturating_sub(1))]
    ActionsLength {
        /// Index of the demonstration.
        demo: usize,
        /// Number of states.
        states: usize,
        /// Number of actions.
        actions: usize,
    },
    /// A demonstration names a state the model does not have.
    #[error(
        "demonstration {demo}, position {position}: state {state} is out of range: the model has {n_states} states"
    )]
    DemoStateOutOfRange {
        /// Index of the demonstration.
        demo: usize,
        /// Position in the demonstration.
        position: usize,
        /// The state as given.
        state: u64,
        /// States of the model.
        n_states: usize,
    },
    /// A demonstration names an action the model does not have.
    #[error(
        "demonstration {demo}, position {position}: action {action} is out of range: the model has {n_actions} actions"
    )]
    DemoActionOutOfRange {
        /// Index of the demonstration.
        demo: usize,
        /// Position in the demonstration.
        position: usize,
        /// The action as given.
        action: u64,
        /// Actions of the model.
        n_actions: usize,
    },
    /// A demonstration takes an action that is not available.
    #[error("demonstration {demo}, position {position}: action {action} is not available in state {state}")]
    DemoUnavailableAction {
        /// Index of the demonstration.
        demo: usize,
        /// Position in the demonstration.
        position: usize,
        /// The state.
        state: StateId,
        /// The action.
        action: ActionId,
    },
    /// A demonstration step the dynamics cannot produce.
    #[error("demonstration {demo}, position {position}: the model cannot go from state {state} to state {next}{}", action.map(|a| format!(" with action {a}")).unwrap_or_default())]
    DemoImpossibleStep {
        /// Index of the demonstration.
        demo: usize,
        /// Position of the step's first state.
        position: usize,
        /// The state.
        state: StateId,
        /// The next state.
        next: StateId,
        /// The action, when given.
        action: Option<ActionId>,
    },
    /// A demonstration goes on from a state where the episode has ended.
    #[error(
        "demonstration {demo}, position {position}: state {state} ends the episode (terminal, its goal, or reached by a done transition) but the demonstration goes on"
    )]
    DemoPastEnd {
        /// Index of the demonstration.
        demo: usize,
        /// Position of the state.
        position: usize,
        /// The state.
        state: StateId,
    },
    /// A demonstration with more transitions than the horizon.
    #[error("demonstration {demo} has {transitions} transitions, more than the horizon {horizon}")]
    DemoTooLong {
        /// Index of the demonstration.
        demo: usize,
        /// Its number of transitions.
        transitions: usize,
        /// The horizon.
        horizon: usize,
    },
    /// A demonstration shorter than the horizon that cannot be padded exactly.
    #[error(
        "demonstration {demo} ends after {transitions} of {horizon} steps in state {state}, which is not absorbing: absorbing padding needs a terminal state, a goal or a state every action of which stays put (or use per-demonstration horizons)"
    )]
    DemoNotAbsorbing {
        /// Index of the demonstration.
        demo: usize,
        /// Its number of transitions.
        transitions: usize,
        /// The horizon.
        horizon: usize,
        /// Its last state.
        state: StateId,
    },
    /// An action-labelled demonstration that would be padded in a non-terminal state, whose
    /// padded actions are unknown.
    #[error(
        "demonstration {demo} has actions and ends early in non-terminal state {state}: the actions of its padding are unknown (use per-demonstration horizons)"
    )]
    DemoPaddingNeedsActions {
        /// Index of the demonstration.
        demo: usize,
        /// Its last state.
        state: StateId,
    },
    /// State-action features with a demonstration of states only.
    #[error("demonstration {demo} has no actions, which state-action features need")]
    ActionsRequired {
        /// Index of the demonstration.
        demo: usize,
    },
    /// A goal the model does not have.
    #[error("demonstration {demo}: goal {goal} is out of range: the model has {n_states} states")]
    GoalOutOfRange {
        /// Index of the demonstration.
        demo: usize,
        /// The goal as given.
        goal: u64,
        /// States of the model.
        n_states: usize,
    },
    /// A demonstration that starts where its episode has already ended.
    #[error("demonstration {demo} starts in state {state}, where the episode has already ended (terminal or its goal)")]
    DemoStartsAtEnd {
        /// Index of the demonstration.
        demo: usize,
        /// The state.
        state: StateId,
    },
    /// A requested demonstration index that does not exist.
    #[error("demonstration {demo} does not exist: the problem has {n_demos}")]
    NoSuchDemonstration {
        /// The index asked for.
        demo: usize,
        /// Number of demonstrations.
        n_demos: usize,
    },
    /// Exponentiated gradient needs positive starting weights.
    #[error("exponentiated gradient keeps the sign of every weight and needs them > 0: weight {feature} is {value}")]
    NonPositiveWeight {
        /// The feature.
        feature: usize,
        /// Its starting weight.
        value: f64,
    },
    /// The objective is not finite at some weights.
    #[error("the log-likelihood is {value} at these weights (rewards too large for the horizon?)")]
    NonFiniteObjective {
        /// The value.
        value: f64,
    },
    /// The gradient is not finite at some weights.
    #[error("gradient entry {feature} is {value} at these weights (features too large?)")]
    NonFiniteGradient {
        /// The feature.
        feature: usize,
        /// The value.
        value: f64,
    },
    /// A problem document could not be parsed.
    #[error("line {line}, column {column}: {message}")]
    Parse {
        /// One-based line.
        line: usize,
        /// One-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A field of a problem document is inconsistent.
    #[error("field {field}, entry {index}: {message}")]
    Field {
        /// The field.
        field: &'static str,
        /// The entry (row) at fault.
        index: usize,
        /// What is wrong.
        message: String,
    },
}

/// Result type of `hirl-maxent`.
pub type Result<T, E = MaxEntError> = std::result::Result<T, E>;

/// Checks that `value` is finite and `> 0`.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MaxEntError::InvalidParameter {
            name,
            value,
            expected: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn check_non_negative(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(MaxEntError::InvalidParameter {
            name,
            value,
            expected: "must be finite and >= 0",
        })
    }
}

/// Checks a count parameter is at least `min`.
pub(crate) fn check_count(name: &'static str, value: usize, min: usize, expected: &'static str) -> Result<()> {
    if value >= min {
        Ok(())
    } else {
        Err(MaxEntError::InvalidParameter {
            name,
            value: value as f64,
            expected,
        })
    }
}

/// Checks that `horizon + 1` tables of `bytes_per_step` bytes each can be allocated, so that
/// a horizon from a file or a command line gives [`MaxEntError::TooLarge`] rather than
/// aborting the process (the allocation is asked for and given back at once; the pages are
/// never touched).
pub(crate) fn check_tables(horizon: usize, n_states: usize, bytes_per_step: usize) -> Result<()> {
    let too_large = |bytes| MaxEntError::TooLarge {
        horizon,
        n_states,
        bytes,
    };
    let bytes = horizon
        .checked_add(1)
        .and_then(|steps| steps.checked_mul(bytes_per_step))
        .ok_or(too_large(None))?;
    let mut probe: Vec<u8> = Vec::new();
    probe.try_reserve_exact(bytes).map_err(|_| too_large(Some(bytes)))
}
