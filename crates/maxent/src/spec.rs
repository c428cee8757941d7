//! The problem file of `hirl irl --problem FILE`: a deterministic next-state table, state
//! features and demonstrated paths, in the layout of `../shared/peers/data/maxent_grid32.json`
//! (see `docs/formats.md`).
//!
//! ```json
//! {"n_states": 4, "n_actions": 2, "horizon": 5,
//!  "next_state": [[1, 0], [2, 0], [3, 1], [3, 3]],
//!  "features": [[-1.0], [-1.0], [-1.0], [0.0]],
//!  "demos": [[0, 1, 2, 3]],
//!  "goal": 3,
//!  "reference": {"lr": 0.02, "iters": 50, "grad_at_w0": [...], "w_final": [...]}}
//! ```
//!
//! Other keys (`description`, `N`, `obstacles`, …) are ignored. The recursion is the
//! reference's ([`MaxEntParams::reference`]): discount 1, demonstrations padded with their
//! last state, which must be absorbing (every action stays), visitation summed over
//! `t = 0..T`.

use crate::demo::Demonstration;
use crate::error::{MaxEntError, Result};
use crate::features::Features;
use crate::params::MaxEntParams;
use hirl_mdp::{DeterministicMdp, StateId};
use serde::{Deserialize, Serialize};

/// The reference result stored with a problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceSpec {
    /// Learning rate of the fixed steps.
    pub lr: f64,
    /// Number of fixed steps.
    pub iters: usize,
    /// The gradient at the zero weights.
    pub grad_at_w0: Vec<f64>,
    /// The weights after `iters` steps.
    pub w_final: Vec<f64>,
}

/// The document as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableProblemSpec {
    /// Number of states.
    pub n_states: usize,
    /// Number of actions.
    pub n_actions: usize,
    /// Horizon `T`.
    pub horizon: usize,
    /// `next_state[s][a]`.
    pub next_state: Vec<Vec<u64>>,
    /// `features[s][k]`.
    pub features: Vec<Vec<f64>>,
    /// Demonstrated paths of states.
    pub demos: Vec<Vec<u64>>,
    /// The goal cell, if any (checked to be in range and absorbing).
    #[serde(default)]
    pub goal: Option<u64>,
    /// Feature names.
    #[serde(default)]
    pub feature_names: Option<Vec<String>>,
    /// The weights the demonstrations were made with.
    #[serde(default)]
    pub true_weights: Option<Vec<f64>>,
    /// A reference result.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
}

/// A checked problem file.
#[derive(Debug, Clone, PartialEq)]
pub struct TableProblem {
    /// The dynamics.
    pub model: DeterministicMdp,
    /// State features.
    pub features: Features,
    /// The demonstrations (paths of states, no goal: the goal is a cell of the table).
    pub demonstrations: Vec<Demonstration>,
    /// Horizon `T`.
    pub horizon: usize,
    /// The goal cell.
    pub goal: Option<StateId>,
    /// The true weights, if given.
    pub true_weights: Option<Vec<f64>>,
    /// The reference result, if given.
    pub reference: Option<ReferenceSpec>,
}

impl TableProblem {
    /// The parameters of the reference recursion at this horizon.
    pub fn params(&self) -> MaxEntParams {
        MaxEntParams::reference(self.horizon)
    }
}

fn field(field: &'static str, index: usize, message: String) -> MaxEntError {
    MaxEntError::Field { field, index, message }
}

impl TryFrom<TableProblemSpec> for TableProblem {
    type Error = MaxEntError;

    fn try_from(spec: TableProblemSpec) -> Result<Self> {
        let (n, a) = (spec.n_states, spec.n_actions);
        if spec.next_state.len() != n {
            return Err(field(
                "next_state",
                spec.next_state.len().min(n),
                format!("{} rows for {n} states", spec.next_state.len()),
            ));
        }
        // sized by the rows given, not by `n_actions`, which a small file can make huge
        let mut next = Vec::with_capacity(spec.next_state.iter().map(Vec::len).sum());
        for (s, row) in spec.next_state.iter().enumerate() {
            if row.len() != a {
                return Err(field("next_state", s, format!("{} entries for {a} actions", row.len())));
            }
            for (k, &x) in row.iter().enumerate() {
                if x >= n as u64 {
                    return Err(field(
                        "next_state",
                        s,
                        format!("action {k} leads to state {x}, out of range ({n} states)"),
                    ));
                }
                next.push(StateId::new(x as usize));
            }
        }
        if spec.features.len() != n {
            return Err(field(
                "features",
                spec.features.len().min(n),
                format!("{} rows for {n} states", spec.features.len()),
            ));
        }
        let model = DeterministicMdp::new(a, next, vec![0.0; n * a], vec![false; n])?;
        let mut features = Features::from_state_rows(&spec.features).map_err(|e| match e {
            MaxEntError::Length { expected, found, .. } => field(
                "features",
                spec.features.iter().position(|r| r.len() != expected).unwrap_or(0),
                format!("{found} entries, the first row has {expected}"),
            ),
            other => other,
        })?;
        if let Some(names) = spec.feature_names {
            features = features.with_names(names)?;
        }
        let goal = match spec.goal {
            Some(g) if g >= n as u64 => {
                return Err(field("goal", 0, format!("state {g} is out of range ({n} states)")));
            }
            Some(g) => {
                let row = &spec.next_state[g as usize];
                if row.iter().any(|&x| x != g) {
                    return Err(field(
                        "goal",
                        0,
                        format!("goal {g} is not absorbing: next_state[{g}] = {row:?}"),
                    ));
                }
                Some(StateId::new(g as usize))
            }
            None => None,
        };
        let mut demonstrations = Vec::with_capacity(spec.demos.len());
        for (i, path) in spec.demos.iter().enumerate() {
            if let Some(&x) = path.iter().find(|&&x| x >= n as u64) {
                return Err(field("demos", i, format!("state {x} is out of range ({n} states)")));
            }
            let states = path.iter().map(|&x| StateId::new(x as usize)).collect();
            demonstrations.push(Demonstration::new(states).map_err(|_| field("demos", i, "empty path".into()))?);
        }
        let k = features.n_features();
        for (name, v) in [
            ("true_weights", spec.true_weights.as_ref()),
            ("reference.grad_at_w0", spec.reference.as_ref().map(|r| &r.grad_at_w0)),
            ("reference.w_final", spec.reference.as_ref().map(|r| &r.w_final)),
        ] {
            if let Some(v) = v.filter(|v| v.len() != k) {
                return Err(field(
                    if name == "true_weights" {
                        "true_weights"
                    } else {
                        "reference"
                    },
                    0,
                    format!("{name} has {} entries for {k} features", v.len()),
                ));
            }
        }
        Ok(Self {
            model,
            features,
            demonstrations,
            horizon: spec.horizon,
            goal,
            true_weights: spec.true_weights,
            reference: spec.reference,
        })
    }
}

/// Parses a problem document.
///
/// # Errors
/// [`MaxEntError::Parse`] with line and column for malformed JSON or missing keys;
/// [`MaxEntError::Field`] naming the field and row of an inconsistent one.
pub fn parse_table_problem(text: &str) -> Result<TableProblem> {
    let spec: TableProblemSpec = serde_json::from_str(text).map_err(|e| MaxEntError::Parse {
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    TableProblem::try_from(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = r#"{"n_states": 4, "n_actions": 2, "horizon": 5,
        "next_state": [[1, 0], [2, 0], [3, 1], [3, 3]],
        "features": [[-1.0], [-1.0], [-1.0], [0.0]],
        "demos": [[0, 1, 2, 3]], "goal": 3, "description": "ignored"}"#;

    #[test]
    fn parses_the_reference_layout() {
        let p = parse_table_problem(SMALL).unwrap();
        assert_eq!(p.horizon, 5);
        assert_eq!(p.goal, Some(StateId(3)));
        assert_eq!(p.demonstrations[0].transitions(), 3);
        assert_eq!(p.features.n_features(), 1);
    }

    #[test]
    fn names_the_field_at_fault() {
        let bad = SMALL.replace("[2, 0]", "[9, 0]");
        let e = parse_table_problem(&bad).unwrap_err();
        assert!(e.to_string().contains("next_state, entry 1"), "{e}");
        let bad = SMALL.replace("\"goal\": 3", "\"goal\": 2");
        assert!(
            parse_table_problem(&bad)
                .unwrap_err()
                .to_string()
                .contains("not absorbing")
        );
        for goal in ["4", "18446744073709551615"] {
            let bad = SMALL.replace("\"goal\": 3", &format!("\"goal\": {goal}"));
            assert_eq!(
                parse_table_problem(&bad).unwrap_err().to_string(),
                format!("field goal, entry 0: state {goal} is out of range (4 states)")
            );
        }
        // a field of the wrong length is named as such
        let bad = SMALL.replace("\"goal\": 3", "\"goal\": 3, \"true_weights\": [1.0, 2.0]");
        assert_eq!(
            parse_table_problem(&bad).unwrap_err().to_string(),
            "field true_weights, entry 0: true_weights has 2 entries for 1 features"
        );
        let bad = SMALL.replace("[[0, 1, 2, 3]]", "[[0, 7]]");
        assert!(
            parse_table_problem(&bad)
                .unwrap_err()
                .to_string()
                .contains("demos, entry 0")
        );
        let bad = SMALL.replace("[0.0]]", "[0.0, 1.0]]");
        assert!(
            parse_table_problem(&bad)
                .unwrap_err()
                .to_string()
                .contains("features, entry 3")
        );
        let e = parse_table_problem("{\"n_states\": 4,\n \"n_actions\": }").unwrap_err();
        assert!(matches!(e, MaxEntError::Parse { line: 2, .. }), "{e}");
    }

    #[test]
    fn a_huge_number_of_actions_is_an_error_not_an_abort() {
        for n_actions in ["1099511627776", "9223372036854775807"] {
            let text = format!(
                r#"{{"n_states": 1, "n_actions": {n_actions}, "horizon": 5, "next_state": [[0]],
                    "features": [[1.0]], "demos": [[0]]}}"#
            );
            assert_eq!(
                parse_table_problem(&text).unwrap_err().to_string(),
                format!("field next_state, entry 0: 1 entries for {n_actions} actions")
            );
        }
    }
}
