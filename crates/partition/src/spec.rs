//! The options file read by `hirl partition --options FILE`, in JSON or RON.
//!
//! An options file lists subgoals (an option to each is learned off-line, as
//! [`OptionSet::to_subgoals`] does), options given in full (initiation set, deterministic
//! policy, termination probabilities), and whether the primitive actions are partitioned
//! for as well. JSON:
//!
//! ```json
//! {"subgoals": [2],
//!  "options": [{"name": "right to 3", "initiation": [0, 1, 2],
//!               "policy": [[0, 0], [1, 0], [2, 0]], "termination": [[3, 1.0]]}],
//!  "primitives": false}
//! ```
//!
//! RON:
//!
//! ```ron
//! // what this file is for
//! (
//!     subgoals: [2],
//!     options: [(name: "right to 3", initiation: [0, 1, 2],
//!                policy: [(0, 0), (1, 0), (2, 0)], termination: [(3, 1.0)])],
//!     primitives: false,
//! )
//! ```
//!
//! Every key is optional but at least one option must result. `policy` pairs are
//! `(state, action)`, one per state the option can be in control of (its initiation set
//! and every state it reaches without stopping); `termination` pairs are
//! `(state, β)`, with `β = 0` for states not listed (terminal states always stop).
//! `docs/formats.md` has the full rules. Options files deserialize into [`OptionsSpec`],
//! which [`OptionsSpec::build`] turns into a checked [`OptionSet`].

use crate::error::{PartitionError, Result};
use crate::options::{OptionSet, SubgoalOptions};
use hirl_mdp::{ActionId, DeterministicPolicy, Format, MarkovOption, Mdp, MdpError, OptionId, StateId, StateSet};
use serde::{Deserialize, Serialize};

/// One option given in full.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionSpec {
    /// A name, for people.
    #[serde(default)]
    pub name: String,
    /// The states where it can start.
    pub initiation: Vec<u64>,
    /// `(state, action)` for every state it can be in control of.
    pub policy: Vec<(u64, u64)>,
    /// `(state, β)`; unlisted states have `β = 0`.
    #[serde(default)]
    pub termination: Vec<(u64, f64)>,
}

/// The options file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionsSpec {
    /// Subgoal states: an option to each is learned by value iteration.
    #[serde(default)]
    pub subgoals: Vec<u64>,
    /// Options given in full.
    #[serde(default)]
    pub options: Vec<OptionSpec>,
    /// Whether the primitive actions are choices of the partition too.
    #[serde(default)]
    pub primitives: bool,
}

/// An options file turned into options over a model.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltOptions {
    /// The subgoal options (in increasing subgoal order), then the given ones (in file
    /// order).
    pub set: OptionSet,
    /// Whether the primitive actions are choices of the partition too.
    pub primitives: bool,
}

impl OptionsSpec {
    /// Parses the JSON form.
    ///
    /// # Errors
    /// [`MdpError::Parse`] with line and column.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| {
            let full = e.to_string();
            let message = match full.rfind(" at line ") {
                Some(i) => full[..i].to_owned(),
                None => full,
            };
            PartitionError::Mdp(MdpError::Parse {
                format: Format::Json,
                line: e.line(),
                column: e.column(),
                message,
            })
        })
    }

    /// Parses the RON form.
    ///
    /// # Errors
    /// [`MdpError::Parse`] with line and column.
    pub fn from_ron(text: &str) -> Result<Self> {
        ron::from_str(text).map_err(|e: ron::error::SpannedError| {
            PartitionError::Mdp(MdpError::Parse {
                format: Format::Ron,
                line: e.span.start.line,
                column: e.span.start.col,
                message: e.code.to_string(),
            })
        })
    }

    /// The options over `mdp`: options to the subgoals learned with `params`, then the
    /// given options, checked against `mdp`.
    ///
    /// # Errors
    /// [`PartitionError::EmptyOptions`] when the file yields no choice at all; a subgoal
    /// out of range, terminal or unreachable; for a given option, wrapped in
    /// [`PartitionError::InOption`] with its position: states or actions out of range,
    /// states listed twice, and every error of [`MarkovOption::new`] (a policy that
    /// misses a state the option can reach, an unavailable action, `β` outside `[0, 1]`).
    pub fn build<M: Mdp + ?Sized>(&self, mdp: &M, params: &SubgoalOptions) -> Result<BuiltOptions> {
        if self.subgoals.is_empty() && self.options.is_empty() && !self.primitives {
            return Err(PartitionError::EmptyOptions);
        }
        params.check()?;
        let n = mdp.n_states();
        let subgoals = states(n, &self.subgoals, "subgoals")?;
        let mut set = OptionSet::to_subgoals(mdp, &StateSet::from_states(n, subgoals)?, params)?;
        for (i, o) in self.options.iter().enumerate() {
            let option = o.to_option(mdp).map_err(|e| PartitionError::InOption {
                option: OptionId::new(i),
                error: Box::new(e),
            })?;
            set.push_option(mdp, option).map_err(|e| PartitionError::InOption {
                option: OptionId::new(i),
                error: Box::new(e),
            })?;
        }
        Ok(BuiltOptions {
            set,
            primitives: self.primitives,
        })
    }
}

impl OptionSpec {
    fn to_option<M: Mdp + ?Sized>(&self, mdp: &M) -> Result<MarkovOption> {
        let n = mdp.n_states();
        let initiation = StateSet::from_states(n, states(n, &self.initiation, "initiation")?)?;
        let mut actions: Vec<Option<ActionId>> = vec![None; n];
        for &(s, a) in &self.policy {
            let state = state(n, s, "policy")?;
            if a >= mdp.n_actions() as u64 {
                return Err(PartitionError::ActionOutOfRange {
                    state,
                    action: ActionId(u32::try_from(a).unwrap_or(u32::MAX)),
                    n_actions: mdp.n_actions(),
                });
            }
            if actions[state.index()].replace(ActionId::new(a as usize)).is_some() {
                return Err(PartitionError::DuplicateState { what: "policy", state });
            }
        }
        let mut beta = vec![0.0; n];
        let mut seen = StateSet::empty(n);
        for &(s, b) in &self.termination {
            let state = state(n, s, "termination")?;
            if !seen.insert(state) {
                return Err(PartitionError::DuplicateState {
                    what: "termination",
                    state,
                });
            }
            beta[state.index()] = b;
        }
        Ok(MarkovOption::new(
            mdp,
            initiation,
            DeterministicPolicy::new(actions),
            beta,
        )?)
    }
}

/// State `s` of the list `field`, checked to be below `n`.
fn state(n: usize, s: u64, field: &'static str) -> Result<StateId> {
    if s < n as u64 {
        Ok(StateId::new(s as usize))
    } else {
        Err(MdpError::StateOutOfRangeIn {
            field,
            state: s,
            n_states: n,
        }
        .into())
    }
}

fn states(n: usize, list: &[u64], what: &'static str) -> Result<Vec<StateId>> {
    let mut seen = StateSet::empty(n);
    list.iter()
        .map(|&s| {
            let st = state(n, s, what)?;
            if !seen.insert(st) {
                return Err(PartitionError::DuplicateState { what, state: st });
            }
            Ok(st)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::FiniteMdp;

    /// 0 - 1 - 2 - 3 (terminal): action 0 right, action 1 left.
    fn corridor() -> FiniteMdp {
        let mut b = FiniteMdp::builder(4, 2);
        for s in 0..3usize {
            b.transition(s, 0, s + 1, 1.0, -1.0)
                .transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
        }
        b.terminal(3);
        b.build().unwrap()
    }

    #[test]
    fn json_and_ron_forms_build_the_same_options() {
        let json = r#"{"subgoals": [2], "options": [{"initiation": [0, 1],
            "policy": [[0, 0], [1, 0], [2, 0]], "termination": [[3, 1.0]]}]}"#;
        let ron = "// test\n(subgoals: [2], options: [(initiation: [0, 1], policy: [(0, 0), (1, 0), (2, 0)], termination: [(3, 1.0)])])";
        let a = OptionsSpec::from_json(json).unwrap();
        let b = OptionsSpec::from_ron(ron).unwrap();
        assert_eq!(a, b);
        let m = corridor();
        let built = a.build(&m, &SubgoalOptions::new(0.9)).unwrap();
        assert_eq!(built.set.len(), 2);
        assert!(!built.primitives);
        assert_eq!(built.set.subgoal(OptionId(0)), Some(StateId(2)));
        // the given option runs right to the terminal state: from 0, F(3) = γ³
        let f = built.set.models()[1].transitions(StateId(0));
        assert_eq!(f.len(), 1);
        assert!((f[0].1 - 0.729).abs() < 1e-9);
    }

    #[test]
    fn bad_files_name_the_option_state_and_value() {
        let m = corridor();
        let p = SubgoalOptions::new(0.9);
        let build = |json: &str| OptionsSpec::from_json(json).and_then(|s| s.build(&m, &p)).unwrap_err();
        assert_eq!(build("{}"), PartitionError::EmptyOptions);
        assert_eq!(
            build(r#"{"subgoals": [9]}"#).to_string(),
            "subgoals: state 9 is out of range: the MDP has 4 states"
        );
        assert_eq!(
            build(r#"{"options": [{"initiation": [8], "policy": [[0, 0]]}]}"#).to_string(),
            "option 0: initiation: state 8 is out of range: the MDP has 4 states"
        );
        assert_eq!(
            build(r#"{"subgoals": [1, 1]}"#),
            PartitionError::DuplicateState {
                what: "subgoals",
                state: StateId(1)
            }
        );
        let e = build(r#"{"options": [{"initiation": [0], "policy": [[0, 0]]}]}"#);
        assert_eq!(e.to_string(), "option 0: policy has no action for non-terminal state 1");
        let e = build(r#"{"options": [{"initiation": [0], "policy": [[0, 5]], "termination": [[1, 1.0]]}]}"#);
        assert_eq!(
            e.to_string(),
            "option 0: state 0: action 5 is out of range: the MDP has 2 actions"
        );
        let e = build(r#"{"options": [{"initiation": [0], "policy": [[0, 0]], "termination": [[1, 1.5]]}]}"#);
        assert_eq!(
            e.to_string(),
            "option 0: termination probability in state 1 is 1.5, not in [0, 1]"
        );
        let e = OptionsSpec::from_json("{\"subgoals\": [1],\n \"colour\": 3}").unwrap_err();
        assert!(matches!(
            e,
            PartitionError::Mdp(MdpError::Parse {
                format: Format::Json,
                line: 2,
                ..
            })
        ));
        assert!(matches!(
            OptionsSpec::from_ron("(subgoals: [1], colour: 3)"),
            Err(PartitionError::Mdp(MdpError::Parse {
                format: Format::Ron,
                ..
            }))
        ));
    }
}
