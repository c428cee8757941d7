//! `hirl partition` end to end: the documented keys, the coarsest bisimulation with and
//! without rewards, options files in JSON and RON, and one-line errors with exit status 2.

mod common;

use common::*;

use serde_json::Value;
use std::path::Path;

#[test]
fn exact_partition_with_rewards_is_the_coarsest_bisimulation() {
    let ring = fixtures().join("partition/ring.ron");
    let v = run_ok(&["partition", "--mdp", path_str(&ring), "--delta", "0", "--epsilon", "0"]);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys, vec!["blocks", "n_blocks", "stable"]);
    let expected: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("expected/partition_ring.json")).unwrap())
            .unwrap();
    assert_eq!(v, expected);
    // without rewards every state of the ring is equivalent
    let v = run_ok(&["partition", "--mdp", path_str(&ring)]);
    assert_eq!(v["n_blocks"], Value::from(1));
    assert_eq!(v["stable"], Value::Bool(true));
}

#[test]
fn a_grid_domain_is_partitioned_as_its_compiled_model() {
    let domain = fixtures().join("domains/four_rooms.ron");
    let json = scratch("four_rooms.json", gymnasium_layout_of(&domain));
    for extra in [
        &[][..],
        &["--epsilon", "0"][..],
        &["--delta", "0.2", "--epsilon", "1"][..],
    ] {
        let partition = |mdp: &Path| {
            let mut args = vec!["partition", "--mdp", path_str(mdp)];
            args.extend_from_slice(extra);
            run_ok(&args)
        };
        let a = partition(&domain);
        assert_eq!(a, partition(&json), "{extra:?}");
        let covered: usize = a["blocks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_array().unwrap().len())
            .sum();
        assert_eq!(covered, 104, "{extra:?}");
    }
}

#[test]
fn blocks_cover_the_states_of_a_gymnasium_model() {
    let env = fixtures().join("envs/frozenlake8x8.json");
    let v = run_ok(&["partition", "--mdp", path_str(&env), "--epsilon", "0"]);
    let blocks = v["blocks"].as_array().unwrap();
    assert_eq!(v["n_blocks"].as_u64().unwrap() as usize, blocks.len());
    let mut all: Vec<u64> = blocks
        .iter()
        .flat_map(|b| b.as_array().unwrap().iter().map(|s| s.as_u64().unwrap()))
        .collect();
    all.sort_unstable();
    assert_eq!(all, (0..64).collect::<Vec<u64>>());
    // a larger δ never gives more blocks here, and the result is still checked stable
    let coarse = run_ok(&[
        "partition",
        "--mdp",
        path_str(&env),
        "--delta",
        "0.3",
        "--epsilon",
        "0.5",
    ]);
    assert!(coarse["n_blocks"].as_u64() <= v["n_blocks"].as_u64());
    assert_eq!(coarse["stable"], Value::Bool(true));
    // the same input gives the same bytes
    assert_eq!(
        hirl(&["partition", "--mdp", path_str(&env), "--delta", "0.3"]).1,
        hirl(&["--threads", "1", "partition", "--mdp", path_str(&env), "--delta", "0.3"]).1
    );
}

#[test]
fn options_files_in_json_and_ron_give_the_same_partition() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let json = fixtures().join("partition/corridor_options.json");
    let ron = fixtures().join("partition/corridor_options.ron");
    let args = |opts: &Path| {
        let v = run_ok(&[
            "partition",
            "--mdp",
            path_str(&corridor),
            "--options",
            path_str(opts),
            "--delta",
            "0.5",
            "--gamma",
            "0.9",
        ]);
        assert_eq!(v["stable"], Value::Bool(true));
        v
    };
    let (a, b) = (args(&json), args(&ron));
    assert_eq!(a, b);
    // with δ = 0.5 the cells 0 and 1 are close enough for both options; 2 starts only one
    assert_eq!(a["blocks"], serde_json::json!([[0, 1], [2], [3]]));
}

#[test]
fn bad_inputs_give_one_error_line_and_status_2() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let ok = path_str(&corridor);
    check_error(
        &["partition", "--mdp", "/nonexistent/mdp.json"],
        &["/nonexistent/mdp.json", "cannot read"],
    );
    check_error(
        &["partition", "--mdp", ok, "--delta", "-0.1"],
        &["delta = -0.1", ">= 0"],
    );
    check_error(&["partition", "--mdp", ok, "--epsilon", "-2"], &["epsilon = -2"]);
    check_error(&["partition", "--mdp", ok, "--gamma", "1"], &["gamma = 1", "(0, 1)"]);
    check_error(&["partition", "--mdp", ok, "--delta", "x"], &["invalid value 'x'"]);
    check_error(&["partition"], &["--mdp"]);
    check_error(
        &["partition", "--mdp", ok, "--options", "/nonexistent/options.json"],
        &["/nonexistent/options.json", "cannot read"],
    );
    let malformed = scratch("malformed.json", "{\"subgoals\": [1],\n \"options\": [}");
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&malformed)],
        &["malformed.json", "JSON line 2"],
    );
    let unknown = scratch("unknown.ron", "(subgoals: [1], colour: 3)");
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&unknown)],
        &["unknown.ron", "RON line 1"],
    );
    let empty = scratch("empty.json", "{}");
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&empty)],
        &["empty.json", "defines no option"],
    );
    let out_of_range = scratch("range.json", r#"{"subgoals": [7]}"#);
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&out_of_range)],
        &["range.json", "state 7 is out of range", "4 states"],
    );
    let terminal = scratch("terminal.json", r#"{"subgoals": [3]}"#);
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&terminal)],
        &["subgoal 3 is a terminal state"],
    );
    let missing = scratch(
        "missing.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 0]]}]}"#,
    );
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&missing)],
        &["missing.json", "option 0", "no action for non-terminal state 1"],
    );
    let action = scratch(
        "action.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 9]], "termination": [[1, 1.0]]}]}"#,
    );
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&action)],
        &["option 0", "state 0", "action 9 is out of range"],
    );
    let beta = scratch(
        "beta.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 0]], "termination": [[1, 2.0]]}]}"#,
    );
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&beta)],
        &["option 0", "termination probability in state 1 is 2"],
    );
    let twice = scratch(
        "twice.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 0], [0, 1]], "termination": [[1, 1.0]]}]}"#,
    );
    check_error(
        &["partition", "--mdp", ok, "--options", path_str(&twice)],
        &["option 0", "policy: state 0 is listed twice"],
    );
}

#[test]
fn an_invalid_option_is_described_once() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let ok = path_str(&corridor);
    let action = scratch(
        "action_once.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 9]], "termination": [[1, 1.0]]}]}"#,
    );
    let p = path_str(&action);
    check_error_is(
        &["partition", "--mdp", ok, "--options", p],
        &format!("error: {p}: option 0: state 0: action 9 is out of range: the MDP has 2 actions"),
    );
    let missing = scratch(
        "missing_once.json",
        r#"{"options": [{"initiation": [0], "policy": [[0, 0]]}]}"#,
    );
    let p = path_str(&missing);
    check_error_is(
        &["partition", "--mdp", ok, "--options", p],
        &format!("error: {p}: option 0: policy has no action for non-terminal state 1"),
    );
}

#[test]
fn states_out_of_range_in_an_options_file_name_their_field() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let ok = path_str(&corridor);
    // (file, contents, the message after the file name)
    let cases = [
        (
            "subgoals_range.json",
            r#"{"subgoals": [9]}"#,
            "subgoals: state 9 is out of range: the MDP has 4 states",
        ),
        (
            "initiation_range.json",
            r#"{"options": [{"initiation": [8], "policy": [[0, 0]]}]}"#,
            "option 0: initiation: state 8 is out of range: the MDP has 4 states",
        ),
        (
            "policy_range.json",
            r#"{"options": [{"initiation": [0], "policy": [[6, 0]]}]}"#,
            "option 0: policy: state 6 is out of range: the MDP has 4 states",
        ),
        (
            "termination_range.json",
            r#"{"options": [{"initiation": [0], "policy": [[0, 0]], "termination": [[5, 1.0]]}]}"#,
            "option 0: termination: state 5 is out of range: the MDP has 4 states",
        ),
    ];
    for (name, contents, message) in cases {
        let file = scratch(name, contents);
        let p = path_str(&file);
        check_error_is(
            &["partition", "--mdp", ok, "--options", p],
            &format!("error: {p}: {message}"),
        );
    }
}
