//! `hirl irl` end to end: the reference's fixed steps, convergence, and one-line errors
//! with exit status 2 on bad input.

mod common;

use common::*;

use serde_json::Value;
use std::path::PathBuf;

fn grid32() -> PathBuf {
    fixtures().join("maxent/maxent_grid32.json")
}

#[test]
fn irl_fixed_steps_reproduce_the_reference_weights() {
    let problem = grid32();
    let (code, stdout, stderr) = hirl(&[
        "irl",
        "--problem",
        path_str(&problem),
        "--fixed-step",
        "0.02",
        "--iterations",
        "50",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        ["converged", "grad_norm", "iterations", "log_likelihood", "weights"]
    );
    assert!(stdout.starts_with("{\"weights\":"), "the documented order: {stdout}");
    assert_eq!(v["iterations"], Value::from(50));
    assert_eq!(v["converged"], Value::Bool(false));
    let file: Value = serde_json::from_str(&std::fs::read_to_string(&problem).unwrap()).unwrap();
    let expected = file["reference"]["w_final"].as_array().unwrap();
    let got = v["weights"].as_array().unwrap();
    assert_eq!(got.len(), expected.len());
    for (a, b) in got.iter().zip(expected) {
        assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6, "{a} vs {b}");
    }
    assert!(v["log_likelihood"].as_f64().unwrap() < 0.0);
}

#[test]
fn irl_lbfgs_converges_and_the_output_is_reproducible() {
    let problem = grid32();
    let args = ["irl", "--problem", path_str(&problem)];
    let (code, stdout, stderr) = hirl(&args);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["converged"], Value::Bool(true));
    assert!(v["grad_norm"].as_f64().unwrap() <= 1e-6);
    // the optimum is above the log-likelihood the 50 reference steps reach
    assert!(v["log_likelihood"].as_f64().unwrap() > -378.6);
    let again = hirl(&["--threads", "1", "irl", "--problem", path_str(&problem)]);
    assert_eq!(again.1, stdout);
}

#[test]
fn irl_exponentiated_gradient_keeps_weights_positive() {
    let problem = grid32();
    let args = [
        "irl",
        "--problem",
        path_str(&problem),
        "--optimizer",
        "exponentiated-gradient",
        "--iterations",
        "20",
    ];
    let (code, stdout, stderr) = hirl(&args);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["iterations"], Value::from(20));
    assert!(
        v["weights"]
            .as_array()
            .unwrap()
            .iter()
            .all(|w| w.as_f64().unwrap() > 0.0)
    );
}

const SMALL: &str = r#"{"n_states": 4, "n_actions": 2, "horizon": 5,
  "next_state": [[1, 0], [2, 0], [3, 1], [3, 3]],
  "features": [[-1.0], [-1.0], [-1.0], [0.0]],
  "demos": [[0, 1, 2, 3]], "goal": 3}"#;

#[test]
fn irl_bad_inputs_give_one_error_line_and_status_2() {
    check_error(
        &["irl", "--problem", "/nonexistent/problem.json"],
        &["/nonexistent/problem.json", "cannot read"],
    );
    let malformed = scratch("malformed.json", "{\"n_states\": 4,\n \"n_actions\": }");
    check_error(
        &["irl", "--problem", path_str(&malformed)],
        &["malformed.json", "line 2"],
    );
    let missing = scratch("missing.json", r#"{"n_states": 4, "n_actions": 2}"#);
    check_error(
        &["irl", "--problem", path_str(&missing)],
        &["missing.json", "missing field"],
    );
    let next = scratch("next.json", SMALL.replace("[2, 0]", "[9, 0]"));
    check_error(
        &["irl", "--problem", path_str(&next)],
        &["next.json", "field next_state, entry 1", "state 9"],
    );
    let goal = scratch("goal.json", SMALL.replace("\"goal\": 3", "\"goal\": 1"));
    check_error(&["irl", "--problem", path_str(&goal)], &["goal 1 is not absorbing"]);
    let impossible = scratch("impossible.json", SMALL.replace("[[0, 1, 2, 3]]", "[[0, 2, 3]]"));
    check_error(
        &["irl", "--problem", path_str(&impossible)],
        &[
            "impossible.json",
            "demonstration 0, position 0",
            "from state 0 to state 2",
        ],
    );
    let long = scratch("long.json", SMALL.replace("\"horizon\": 5", "\"horizon\": 2"));
    check_error(&["irl", "--problem", path_str(&long)], &["3 transitions", "horizon 2"]);
    let short = scratch("short.json", SMALL.replace("[[0, 1, 2, 3]]", "[[0, 1]]"));
    check_error(
        &["irl", "--problem", path_str(&short)],
        &["state 1, which is not absorbing"],
    );
    let ok = scratch("ok.json", SMALL);
    let ok = path_str(&ok);
    check_error(&["irl", "--problem", ok, "--fixed-step", "-1"], &["step = -1"]);
    check_error(&["irl", "--problem", ok, "--fixed-step", "0"], &["step = 0"]);
    check_error(
        &["irl", "--problem", ok, "--tolerance", "-1"],
        &["gradient_tolerance = -1"],
    );
    check_error(
        &[
            "irl",
            "--problem",
            ok,
            "--optimizer",
            "exponentiated-gradient",
            "--initial-weight",
            "0",
        ],
        &["needs them > 0", "weight 0 is 0"],
    );
    check_error(
        &["irl", "--problem", ok, "--fixed-step", "0.1", "--optimizer", "lbfgs"],
        &["cannot be used with"],
    );
    check_error(
        &["irl", "--problem", ok, "--optimizer", "newton"],
        &["invalid value 'newton'"],
    );
    check_error(&["irl"], &["--problem"]);
    // the valid one runs
    let (code, stdout, _) = hirl(&["irl", "--problem", ok]);
    assert_eq!(code, 0);
    assert!(stdout.contains("\"converged\":true"), "{stdout}");
}

#[test]
fn a_huge_number_of_actions_is_an_error_not_an_abort() {
    let tera = scratch(
        "huge_actions.json",
        r#"{"n_states": 1, "n_actions": 1099511627776, "horizon": 5, "next_state": [[0]],
            "features": [[1.0]], "demos": [[0]]}"#,
    );
    let p = path_str(&tera);
    check_error_is(
        &["irl", "--problem", p],
        &format!("error: {p}: field next_state, entry 0: 1 entries for 1099511627776 actions"),
    );
    let max = scratch(
        "max_actions.json",
        r#"{"n_states": 2, "n_actions": 9223372036854775807, "horizon": 5, "next_state": [[0], [1]],
            "features": [[1.0], [1.0]], "demos": [[0]]}"#,
    );
    let p = path_str(&max);
    check_error_is(
        &["irl", "--problem", p],
        &format!("error: {p}: field next_state, entry 0: 1 entries for 9223372036854775807 actions"),
    );
}
