//! `hirl solve` end to end: outputs, and one-line errors with exit status 2 on bad input.

mod common;

use common::*;

use serde_json::Value;

#[test]
fn solve_prints_the_documented_keys_and_matches_the_reference() {
    let env = fixtures().join("envs/frozenlake4x4.json");
    let (code, stdout, stderr) = hirl(&["solve", "--mdp", path_str(&env), "--gamma", "0.9", "--epsilon", "1e-12"]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    for k in ["values", "policy", "q", "iterations", "residual", "converged"] {
        assert!(keys.contains(&k), "missing {k}");
    }
    assert_eq!(v["converged"], Value::Bool(true));
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(fixtures().join("expected/vi_frozenlake4x4_gamma0.9.json")).unwrap(),
    )
    .unwrap();
    for (a, b) in v["values"]
        .as_array()
        .unwrap()
        .iter()
        .zip(expected["values"].as_array().unwrap())
    {
        assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6);
    }
    assert_eq!(v["q"].as_array().unwrap().len(), 16);
    assert_eq!(v["policy"].as_array().unwrap().len(), 16);
}

#[test]
fn solve_reads_the_ron_spec_and_reports_terminal_states_as_null() {
    let ron = fixtures().join("mdps/corridor.ron");
    let (code, stdout, stderr) = hirl(&["solve", "--mdp", path_str(&ron), "--gamma", "1"]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["policy"], serde_json::json!([0, 0, 0, null]));
    assert_eq!(v["q"][3], serde_json::json!([null, null]));
    // undiscounted: from cell 2, E[cost] = -1 per failed try; V(2) = 0.8·10 + 0.2·(−1 + V(2)) → V(2) = 9.75
    assert!((v["values"][2].as_f64().unwrap() - 9.75).abs() < 1e-6);
}

#[test]
fn solve_reads_a_grid_domain() {
    // four deterministic moves along one row, −1 per move and +10 on reaching the goal: at
    // γ = 1 the cells before the goal are worth 9, 8 and 7
    let domain = scratch(
        "corridor_domain.ron",
        "Grid(task: Navigate, moves: Four, rewards: (step: -1.0, goal: 10.0), floors: [[\"S..G\"]])",
    );
    let v = run_ok(&["solve", "--mdp", path_str(&domain), "--gamma", "1"]);
    assert_eq!(v["values"], serde_json::json!([7.0, 8.0, 9.0, 0.0]));
    assert_eq!(v["policy"][3], Value::Null);
    // the two-room world solves as the same model written in the Gymnasium layout does
    let two_rooms = fixtures().join("domains/two_rooms.ron");
    let json = scratch("two_rooms.json", gymnasium_layout_of(&two_rooms));
    let from_domain = hirl(&["solve", "--mdp", path_str(&two_rooms)]);
    let from_json = hirl(&["solve", "--mdp", path_str(&json)]);
    assert_eq!(from_domain.0, 0, "{}", from_domain.2);
    assert_eq!(from_domain.1, from_json.1);
    // a broken domain is named with its file and place
    let broken = scratch(
        "broken_domain.ron",
        "Grid(task: Navigate, moves: Four, rewards: (step: -1.0, goal: 10.0), floors: [[\"S.?G\"]])",
    );
    check_error(
        &["solve", "--mdp", path_str(&broken)],
        &["broken_domain.ron", "floor 0 row 0 col 2", "'?'"],
    );
}

#[test]
fn solve_output_is_byte_identical_across_runs_and_thread_counts() {
    let env = fixtures().join("envs/frozenlake8x8.json");
    let a = hirl(&["solve", "--mdp", path_str(&env)]);
    let b = hirl(&["--threads", "1", "solve", "--mdp", path_str(&env)]);
    assert_eq!(a.0, 0);
    assert_eq!(a.1, b.1);
}

#[test]
fn bad_inputs_give_one_error_line_and_status_2() {
    let ok = fixtures().join("envs/frozenlake4x4.json");
    let ok = path_str(&ok);
    check_error(
        &["solve", "--mdp", "/nonexistent/mdp.json"],
        &["/nonexistent/mdp.json", "cannot read"],
    );
    let malformed = scratch("malformed.json", "{\"n_states\": 2,\n \"n_actions\": [}");
    check_error(
        &["solve", "--mdp", path_str(&malformed)],
        &["malformed.json", "JSON line 2"],
    );
    let row_sum = scratch(
        "rowsum.json",
        r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, 0.5, 1, 0.0, false], [1, 0, 1.0, 1, 0.0, false]]}"#,
    );
    check_error(
        &["solve", "--mdp", path_str(&row_sum)],
        &["rowsum.json", "state 0, action 0", "sum to 0.5"],
    );
    let negative = scratch(
        "negative.json",
        r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, -0.5, 1, 0.0, false], [0, 0, 1.5, 0, 0.0, false], [1, 0, 1.0, 1, 0.0, false]]}"#,
    );
    check_error(
        &["solve", "--mdp", path_str(&negative)],
        &["transition row 0", "probability -0.5"],
    );
    let no_action = scratch(
        "noaction.json",
        r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, 1.0, 1, 0.0, false]]}"#,
    );
    check_error(
        &["solve", "--mdp", path_str(&no_action)],
        &["state 1 is not terminal but has no available action"],
    );
    let bad_ron = scratch("bad.ron", "(n_states: 2, n_actions: 1, transitions: [(state: 0)])");
    check_error(&["solve", "--mdp", path_str(&bad_ron)], &["bad.ron", "RON line 1"]);
    check_error(&["solve", "--mdp", ok, "--gamma", "1.5"], &["gamma = 1.5", "[0, 1]"]);
    check_error(&["solve", "--mdp", ok, "--gamma", "-0.1"], &["gamma = -0.1"]);
    check_error(&["solve", "--mdp", ok, "--epsilon", "0"], &["epsilon = 0"]);
    check_error(&["solve", "--mdp", ok, "--gamma", "abc"], &["invalid value 'abc'"]);
    check_error(&["solve"], &["--mdp"]);
    check_error(&["solve", "--mdp", ok, "--threads", "0"], &["--threads"]);
}

#[test]
fn non_convergence_is_reported_not_an_error() {
    let env = fixtures().join("envs/frozenlake8x8.json");
    let (code, stdout, _) = hirl(&["solve", "--mdp", path_str(&env), "--max-iterations", "3"]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["converged"], Value::Bool(false));
    assert_eq!(v["iterations"], Value::from(3));
}

#[test]
fn an_invalid_row_is_described_once() {
    let negative = scratch(
        "negative_once.json",
        r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, -0.5, 1, 0.0, false], [0, 0, 1.5, 1, 0.0, false]], "terminal_states": [1]}"#,
    );
    let p = path_str(&negative);
    check_error_is(
        &["solve", "--mdp", p],
        &format!(
            "error: {p}: transition row 0: state 0, action 0, next state 1: probability -0.5 is not a number in [0, 1]"
        ),
    );
}

#[test]
fn values_that_overflow_are_an_error_not_convergence() {
    // 1e308 + 0.99 · 1e308 is beyond the largest f64: the second sweep gives +inf
    let overflow = scratch(
        "overflow.json",
        r#"{"n_states": 1, "n_actions": 1, "transitions": [[0, 0, 1.0, 0, 1e308, false]]}"#,
    );
    let p = path_str(&overflow);
    check_error_is(
        &["solve", "--mdp", p],
        &format!(
            "error: {p}: value iteration: the value of state 0 is inf after sweep 2: \
             the rewards are too large for the values to stay finite"
        ),
    );
}

#[test]
fn a_huge_number_of_actions_is_an_error_not_an_abort() {
    let actions = scratch(
        "huge_actions.json",
        r#"{"n_states": 1, "n_actions": 1099511627776, "transitions": [[0, 0, 1.0, 0, 0.0, false]]}"#,
    );
    let p = path_str(&actions);
    check_error_is(
        &["solve", "--mdp", p],
        &format!(
            "error: {p}: an MDP of 1 states and 1099511627776 actions is too large: \
             action ids are 32-bit, so at most 4294967295 actions"
        ),
    );
    // (2^32 − 1)² (state, action) pairs fit in a usize, their table of offsets not in memory
    let table = scratch(
        "huge_table.json",
        r#"{"n_states": 4294967295, "n_actions": 4294967295, "transitions": [[0, 0, 1.0, 0, 0.0, false]]}"#,
    );
    let p = path_str(&table);
    check_error_is(
        &["solve", "--mdp", p],
        &format!(
            "error: {p}: an MDP of 4294967295 states and 4294967295 actions is too large: \
             its table of one entry per (state, action) pair cannot be allocated"
        ),
    );
}

#[test]
fn too_many_threads_is_an_error_not_a_hang() {
    let env = fixtures().join("envs/frozenlake4x4.json");
    check_error_is(
        &["--threads", "100000000", "solve", "--mdp", path_str(&env)],
        "error: --threads 100000000 is more than the limit of 1024",
    );
    check_error_is(
        &["--threads", "1025", "solve", "--mdp", path_str(&env)],
        "error: --threads 1025 is more than the limit of 1024",
    );
}

#[test]
fn states_out_of_range_name_their_field() {
    // (file, contents, the message after the file name)
    let cases = [
        (
            "terminal_range.json",
            r#"{"n_states": 2, "n_actions": 1, "transitions": [[0, 0, 1.0, 1, 0, false]], "terminal_states": [5]}"#,
            "terminal_states: state 5 is out of range: the MDP has 2 states",
        ),
        (
            "terminal_range.ron",
            "(n_states: 2, n_actions: 1, terminal: [5], transitions: [(state: 0, action: 0, next: 1, prob: 1.0, reward: 0.0)])",
            "terminal: state 5 is out of range: the MDP has 2 states",
        ),
        (
            "initial_range.ron",
            "(n_states: 2, n_actions: 1, terminal: [1], initial: [(7, 1.0)], transitions: [(state: 0, action: 0, next: 1, prob: 1.0, reward: 0.0)])",
            "initial: state 7 is out of range: the MDP has 2 states",
        ),
    ];
    for (name, contents, message) in cases {
        let file = scratch(name, contents);
        let p = path_str(&file);
        check_error_is(&["solve", "--mdp", p], &format!("error: {p}: {message}"));
    }
}

/// Runs `hirl solve` on the 4×4 lake with its stdout sent to `stdout`; returns (exit code,
/// stderr).
fn solve_into(stdout: std::process::Stdio) -> (i32, String) {
    let env = fixtures().join("envs/frozenlake4x4.json");
    let out = command(&["solve", "--mdp", path_str(&env), "--gamma", "0.9"])
        .stdout(stdout)
        .output()
        .expect("run hirl");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn a_closed_pipe_is_not_an_error_but_a_full_disk_is() {
    // a pipe whose reader is gone before the command starts (`hirl ... | head`)
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let (code, stderr) = solve_into(writer.into());
    assert_eq!((code, stderr.as_str()), (0, ""));
    // every other write error is one: /dev/full refuses every write with ENOSPC
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let (code, stderr) = solve_into(full.into());
        assert_eq!(code, 2, "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.starts_with("error: cannot write to stdout"), "{stderr}");
    }
}
