//! The error type of `hirl-subgoals`.

use hirl_mdp::MdpError;

/// Everything that can be wrong with a subgoal-discovery request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SubgoalError {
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
    /// Every state of the model is terminal: no path can start.
    #[error("every state of the model is terminal: there is no state to start a path from")]
    NoStartState,
    /// An edge of a graph names a node that does not exist.
    #[error("edge {from} -> {to}: the graph has {n_nodes} nodes")]
    EdgeOutOfRange {
        /// The edge's source.
        from: usize,
        /// The edge's target.
        to: usize,
        /// Number of nodes.
        n_nodes: usize,
    },
    /// A vector has the wrong length for the model or graph it goes with.
    #[error("{what}: expected {expected} entries, found {found}")]
    Length {
        /// What the vector holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A path given to the Monte Carlo method is not a path of the policy chain.
    #[error("path {path}, position {position}: {problem}")]
    InvalidPath {
        /// The path's index among those given.
        path: usize,
        /// The position in the path (0 is the start).
        position: usize,
        /// What is wrong there.
        problem: String,
    },
    /// The figure of equation 7 is out of range: more paths than 64 bits count, or an `ε`
    /// that is not a finite number.
    #[error("equation 7 gives {what} = {value:e}: {limit}")]
    BoundOutOfRange {
        /// `samples` or `epsilon`.
        what: &'static str,
        /// The figure.
        value: f64,
        /// The range it leaves.
        limit: &'static str,
    },
    /// An error of the core crate (an invalid policy, for example).
    #[error(transparent)]
    Mdp(#[from] MdpError),
}

/// Result type of `hirl-subgoals`.
pub type Result<T, E = SubgoalError> = std::result::Result<T, E>;

pub(crate) fn check_range(name: &'static str, value: f64, ok: bool, expected: &'static str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(SubgoalError::InvalidParameter { name, value, expected })
    }
}
