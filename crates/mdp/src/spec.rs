//! Tabular MDPs as documents: the JSON layout of Gymnasium's `env.unwrapped.P`, and the
//! project's own RON spec.
//!
//! Both deserialize into plain spec structs, which [`TryFrom`] turns into a checked
//! [`FiniteMdp`]. This module reads text handed to it; it knows nothing about files,
//! whose paths the caller adds to its errors.
//!
//! JSON (as exported from Gymnasium; extra keys are ignored):
//!
//! ```json
//! {"name": "FrozenLake-v1-4x4", "n_states": 16, "n_actions": 4,
//!  "transitions": [[state, action, prob, next_state, reward, done], ...],
//!  "initial_state_distribution": [1.0, 0.0, ...]}
//! ```
//!
//! RON (see `docs/formats.md`):
//!
//! ```ron
//! (
//!     name: "corridor",
//!     n_states: 3,
//!     n_actions: 1,
//!     terminal: [2],
//!     initial: [(0, 1.0)],
//!     transitions: [
//!         (state: 0, action: 0, next: 1, prob: 1.0, reward: -1.0),
//!         (state: 1, action: 0, next: 2, prob: 1.0, reward: 10.0, done: true),
//!     ],
//! )
//! ```

use crate::error::{Format, MdpError, Result};
use crate::finite::FiniteMdp;
use crate::model::Mdp;
use crate::{ActionId, StateId};
use serde::{Deserialize, Serialize};

/// The Gymnasium tabular layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TabularSpec {
    /// Environment name.
    #[serde(default)]
    pub name: String,
    /// Number of states.
    pub n_states: usize,
    /// Number of actions.
    pub n_actions: usize,
    /// `[state, action, prob, next_state, reward, done]` rows, as Gymnasium lists them.
    pub transitions: Vec<(u64, u64, f64, u64, f64, bool)>,
    /// Dense initial distribution, one entry per state (uniform over non-terminal
    /// states when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state_distribution: Option<Vec<f64>>,
    /// Terminal states (an extension: Gymnasium has none, it ends episodes through
    /// `done`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub terminal_states: Vec<u64>,
}

/// One transition row of the RON spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionSpec {
    /// Source state.
    pub state: u64,
    /// Action.
    pub action: u64,
    /// Next state.
    pub next: u64,
    /// Probability.
    pub prob: f64,
    /// Reward.
    pub reward: f64,
    /// Whether the episode ends with this transition.
    #[serde(default)]
    pub done: bool,
}

/// The project's RON spec of a finite MDP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MdpSpec {
    /// Name.
    #[serde(default)]
    pub name: String,
    /// Number of states.
    pub n_states: usize,
    /// Number of actions.
    pub n_actions: usize,
    /// Terminal states.
    #[serde(default)]
    pub terminal: Vec<u64>,
    /// Sparse initial distribution `(state, probability)`; uniform over non-terminal
    /// states when absent or empty.
    #[serde(default)]
    pub initial: Vec<(u64, f64)>,
    /// Transition rows.
    pub transitions: Vec<TransitionSpec>,
}

impl TabularSpec {
    /// Parses the JSON layout.
    ///
    /// # Errors
    /// [`MdpError::Parse`] with line and column.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| json_error(&e))
    }

    /// The spec of a stored model (rows merged as the model holds them).
    pub fn from_mdp(name: &str, mdp: &FiniteMdp) -> Self {
        let mut transitions = Vec::with_capacity(mdp.n_transitions());
        for s in StateId::all(mdp.n_states()) {
            for a in ActionId::all(mdp.n_actions()) {
                for t in mdp.row(s, a) {
                    transitions.push((
                        u64::from(s.0),
                        u64::from(a.0),
                        t.prob,
                        u64::from(t.next.0),
                        t.reward,
                        t.done,
                    ));
                }
            }
        }
        let mut dense = vec![0.0; mdp.n_states()];
        for (s, p) in mdp.initial_distribution() {
            dense[s.index()] = p;
        }
        Self {
            name: name.to_owned(),
            n_states: mdp.n_states(),
            n_actions: mdp.n_actions(),
            transitions,
            initial_state_distribution: Some(dense),
            terminal_states: mdp.terminal_states().map(|s| u64::from(s.0)).collect(),
        }
    }
}

impl MdpSpec {
    /// Parses the RON spec.
    ///
    /// # Errors
    /// [`MdpError::Parse`] with line and column.
    pub fn from_ron(text: &str) -> Result<Self> {
        ron::from_str(text).map_err(|e: ron::error::SpannedError| MdpError::Parse {
            format: Format::Ron,
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
    }
}

fn json_error(e: &serde_json::Error) -> MdpError {
    let full = e.to_string();
    let message = match full.rfind(" at line ") {
        Some(i) => full[..i].to_owned(),
        None => full,
    };
    MdpError::Parse {
        format: Format::Json,
        line: e.line(),
        column: e.column(),
        message,
    }
}

/// Checks one raw row against the sizes and the value rules, naming the row.
fn check_row(
    row: usize,
    (s, a, p, next, r): (u64, u64, f64, u64, f64),
    n_states: usize,
    n_actions: usize,
) -> Result<()> {
    crate::finite::check_row(s, a, next, p, r, n_states, n_actions).map_err(|e| MdpError::Row {
        row,
        error: Box::new(e),
    })
}

/// The states of `field`, each checked to be below `n_states`.
fn state_ids(field: &'static str, states: impl IntoIterator<Item = u64>, n_states: usize) -> Result<Vec<usize>> {
    states
        .into_iter()
        .map(|state| {
            if state < n_states as u64 {
                Ok(state as usize)
            } else {
                Err(MdpError::StateOutOfRangeIn { field, state, n_states })
            }
        })
        .collect()
}

impl TryFrom<&TabularSpec> for FiniteMdp {
    type Error = MdpError;

    fn try_from(spec: &TabularSpec) -> Result<Self> {
        let (n, m) = (spec.n_states, spec.n_actions);
        crate::finite::check_sizes(n, m)?;
        let mut b = FiniteMdp::builder(n, m);
        for (i, &(s, a, p, next, r, done)) in spec.transitions.iter().enumerate() {
            check_row(i, (s, a, p, next, r), n, m)?;
            b.transition_done(s as usize, a as usize, next as usize, p, r, done);
        }
        for s in state_ids("terminal_states", spec.terminal_states.iter().copied(), n)? {
            b.terminal(s);
        }
        if let Some(dense) = &spec.initial_state_distribution {
            if dense.len() != n {
                return Err(MdpError::Length {
                    what: "initial_state_distribution",
                    expected: n,
                    found: dense.len(),
                });
            }
            b.initial(dense.iter().copied().enumerate());
        }
        b.build()
    }
}

impl TryFrom<TabularSpec> for FiniteMdp {
    type Error = MdpError;

    fn try_from(spec: TabularSpec) -> Result<Self> {
        FiniteMdp::try_from(&spec)
    }
}

impl TryFrom<&MdpSpec> for FiniteMdp {
    type Error = MdpError;

    fn try_from(spec: &MdpSpec) -> Result<Self> {
        let (n, m) = (spec.n_states, spec.n_actions);
        crate::finite::check_sizes(n, m)?;
        let mut b = FiniteMdp::builder(n, m);
        for (i, t) in spec.transitions.iter().enumerate() {
            check_row(i, (t.state, t.action, t.prob, t.next, t.reward), n, m)?;
            b.transition_done(
                t.state as usize,
                t.action as usize,
                t.next as usize,
                t.prob,
                t.reward,
                t.done,
            );
        }
        for s in state_ids("terminal", spec.terminal.iter().copied(), n)? {
            b.terminal(s);
        }
        if !spec.initial.is_empty() {
            let states = state_ids("initial", spec.initial.iter().map(|&(s, _)| s), n)?;
            b.initial(states.into_iter().zip(spec.initial.iter().map(|&(_, p)| p)));
        }
        b.build()
    }
}

impl TryFrom<MdpSpec> for FiniteMdp {
    type Error = MdpError;

    fn try_from(spec: MdpSpec) -> Result<Self> {
        FiniteMdp::try_from(&spec)
    }
}

/// Parses a model from the Gymnasium JSON layout.
///
/// # Errors
/// [`MdpError::Parse`] for malformed JSON, otherwise the first rule the model breaks.
///
/// # Example
/// ```
/// let text = r#"{"n_states": 2, "n_actions": 1,
///   "transitions": [[0, 0, 1.0, 1, 1.0, true], [1, 0, 1.0, 1, 0.0, false]],
///   "initial_state_distribution": [1.0, 0.0]}"#;
/// let mdp = hirl_mdp::parse_json(text)?;
/// assert_eq!(hirl_mdp::Mdp::n_states(&mdp), 2);
/// # Ok::<(), hirl_mdp::MdpError>(())
/// ```
pub fn parse_json(text: &str) -> Result<FiniteMdp> {
    FiniteMdp::try_from(TabularSpec::from_json(text)?)
}

/// Parses a model from the RON spec.
///
/// # Errors
/// [`MdpError::Parse`] for malformed RON, otherwise the first rule the model breaks.
pub fn parse_ron(text: &str) -> Result<FiniteMdp> {
    FiniteMdp::try_from(MdpSpec::from_ron(text)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_states_must_be_below_the_state_count() {
        let text = |terminal: u32| {
            format!(
                r#"{{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, 1.0, 1, 0.0, false]], "terminal_states": [{terminal}]}}"#
            )
        };
        assert!(parse_json(&text(1)).unwrap().is_terminal(StateId(1)));
        assert_eq!(
            parse_json(&text(2)).unwrap_err(),
            MdpError::StateOutOfRangeIn {
                field: "terminal_states",
                state: 2,
                n_states: 2
            }
        );
    }

    #[test]
    fn json_rows_name_the_row() {
        let text = r#"{"n_states": 2, "n_actions": 1,
            "transitions": [[0, 0, 1.0, 1, 0.0, false], [1, 0, 1.0, 4, 0.0, false]]}"#;
        let err = parse_json(text).unwrap_err();
        assert_eq!(
            err.to_string(),
            "transition row 1: state 1, action 0: next state 4 is out of range: the MDP has 2 states"
        );
    }

    #[test]
    fn malformed_json_names_line_and_column() {
        let err = parse_json("{\"n_states\": 2,\n \"n_actions\": }").unwrap_err();
        match err {
            MdpError::Parse {
                format: Format::Json,
                line: 2,
                column,
                ..
            } => assert!(column > 0),
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn ron_spec_parses_and_rejects_unknown_fields() {
        let text = "// a corridor\n(n_states: 3, n_actions: 1, terminal: [2], initial: [(0, 1.0)],
            transitions: [(state: 0, action: 0, next: 1, prob: 1.0, reward: -1.0),
                          (state: 1, action: 0, next: 2, prob: 1.0, reward: 10.0, done: true)])";
        let m = parse_ron(text).unwrap();
        assert!(m.is_terminal(StateId(2)));
        assert!(m.row(StateId(1), ActionId(0))[0].done);
        let bad = "(n_states: 1, n_actions: 1, transitions: [], colour: 3)";
        assert!(matches!(
            parse_ron(bad),
            Err(MdpError::Parse {
                format: Format::Ron,
                line: 1,
                ..
            })
        ));
    }

    #[test]
    fn spec_round_trips_through_json() {
        let text = r#"{"name": "x", "n_states": 2, "n_actions": 2,
            "transitions": [[0, 0, 0.5, 1, 1.0, true], [0, 0, 0.5, 0, 0.0, false], [0, 1, 1.0, 1, 2.0, false]],
            "initial_state_distribution": [1.0, 0.0], "terminal_states": [1]}"#;
        let m = parse_json(text).unwrap();
        let spec = TabularSpec::from_mdp("x", &m);
        let again =
            FiniteMdp::try_from(&TabularSpec::from_json(&serde_json::to_string(&spec).unwrap()).unwrap()).unwrap();
        assert_eq!(m, again);
    }

    #[test]
    fn states_out_of_range_name_their_field() {
        let json = r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, 1.0, 1, 0.0, false]],
            "terminal_states": [5]}"#;
        assert_eq!(
            parse_json(json).unwrap_err().to_string(),
            "terminal_states: state 5 is out of range: the MDP has 2 states"
        );
        let row = "transitions: [(state: 0, action: 0, next: 1, prob: 1.0, reward: 0.0)]";
        assert_eq!(
            parse_ron(&format!("(n_states: 2, n_actions: 1, terminal: [5], {row})"))
                .unwrap_err()
                .to_string(),
            "terminal: state 5 is out of range: the MDP has 2 states"
        );
        assert_eq!(
            parse_ron(&format!(
                "(n_states: 2, n_actions: 1, terminal: [1], initial: [(7, 1.0)], {row})"
            ))
            .unwrap_err()
            .to_string(),
            "initial: state 7 is out of range: the MDP has 2 states"
        );
    }
}
