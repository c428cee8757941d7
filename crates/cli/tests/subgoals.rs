//! `hirl subgoals` end to end: outputs on the fixtures, determinism, and one-line errors
//! with exit status 2 on bad input.

mod common;

use common::*;

use serde_json::{Value, json};

#[test]
fn a_learned_two_room_policy_has_its_subgoal_at_the_doorway() {
    let domain = fixtures().join("domains/two_rooms.ron");
    let args = [
        "subgoals",
        "--mdp",
        path_str(&domain),
        "--learn",
        "q-learning",
        "--episodes",
        "2000",
        "--seed",
        "1",
    ];
    let v = run_ok(&args);
    for key in ["subgoals", "ratio", "samples", "rho", "method", "subgoal_states"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["samples"], json!(0));
    assert_eq!(v["method"], json!("exhaustive"));
    // state 22 is the doorway (row 2, col 4): 9 + 9 free cells in rows 0 and 1, then col 4
    let subgoals: Vec<u64> = v["subgoals"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert!(subgoals.contains(&22), "{subgoals:?}");
    assert!(
        v["subgoal_states"]
            .as_array()
            .unwrap()
            .contains(&json!("22: floor 0 row 2 col 4"))
    );
    // the doorway's ratio is the largest
    let ratio = v["ratio"].as_object().unwrap();
    let best = ratio
        .iter()
        .max_by(|a, b| a.1.as_f64().unwrap().total_cmp(&b.1.as_f64().unwrap()))
        .unwrap();
    assert_eq!(best.0, "22");
    // every subgoal is above the threshold printed
    let rho = v["rho"].as_f64().unwrap();
    for s in &subgoals {
        assert!(ratio[&s.to_string()].as_f64().unwrap() > rho);
    }
    // same seed, same bytes; Monte Carlo with a seed
    assert_eq!(hirl(&args).1, hirl(&args).1);
    let mut mc = args.to_vec();
    mc.extend(["--samples", "400", "--rho", "5"]);
    let a = hirl(&mc).1;
    let v: Value = serde_json::from_str(&a).unwrap();
    assert_eq!(v["samples"], json!(400));
    assert_eq!(v["method"], json!("monte-carlo"));
    assert_eq!(v["rho"], json!(5.0));
    assert_eq!(a, hirl(&mc).1);
    let mut other = mc.clone();
    other[8] = "2";
    assert_ne!(a, hirl(&other).1);
}

#[test]
fn a_given_policy_is_read_as_actions_rows_or_the_output_of_solve() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let c = path_str(&corridor);
    // right everywhere: C = (0, 1, 2, 3), every ratio 1, no subgoal above 1.5
    let actions = scratch("actions.json", "[0, 0, 0, null]");
    let v = run_ok(&["subgoals", "--mdp", c, "--policy", path_str(&actions), "--rho", "1.5"]);
    assert_eq!(v["subgoals"], json!([]));
    assert_eq!(v["ratio"], json!({"1": 1.0, "2": 1.0}));
    let rows = scratch("rows.json", "[[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]]");
    let w = run_ok(&["subgoals", "--mdp", c, "--policy", path_str(&rows), "--rho", "1.5"]);
    assert_eq!(v, w);
    let solved = hirl(&["solve", "--mdp", c]).1;
    let solved = scratch("solved.json", &solved);
    let x = run_ok(&["subgoals", "--mdp", c, "--policy", path_str(&solved), "--rho", "1.5"]);
    assert_eq!(v, x);
    // Gymnasium JSON works the same way
    let lake = fixtures().join("envs/frozenlake4x4.json");
    let solved = scratch("lake.json", &hirl(&["solve", "--mdp", path_str(&lake)]).1);
    let y = run_ok(&[
        "subgoals",
        "--mdp",
        path_str(&lake),
        "--policy",
        path_str(&solved),
        "--samples",
        "200",
    ]);
    assert_eq!(y["samples"], json!(200));
    assert!(y.get("subgoal_states").is_none());
}

#[test]
fn bad_inputs_give_one_error_line_and_status_2() {
    let corridor = fixtures().join("mdps/corridor.ron");
    let c = path_str(&corridor);
    let good = scratch("good.json", "[0, 0, 0, null]");
    let g = path_str(&good);
    check_error(&["subgoals", "--policy", g], &["--mdp"]);
    check_error(&["subgoals", "--mdp", c], &["--policy", "--learn"]);
    check_error(
        &[
            "subgoals",
            "--mdp",
            c,
            "--policy",
            g,
            "--learn",
            "q-learning",
            "--episodes",
            "5",
        ],
        &["--policy", "cannot be used with", "--learn"],
    );
    check_error(&["subgoals", "--mdp", c, "--learn", "q-learning"], &["--episodes"]);
    check_error(
        &["subgoals", "--mdp", c, "--episodes", "5", "--policy", g],
        &["--learn"],
    );
    check_error(
        &["subgoals", "--mdp", c, "--learn", "sarsa", "--episodes", "5"],
        &["sarsa"],
    );
    check_error(
        &["subgoals", "--mdp", c, "--learn", "q-learning", "--episodes", "0"],
        &["--episodes must be at least 1"],
    );
    check_error(
        &["subgoals", "--mdp", c, "--policy", g, "--samples", "0"],
        &["--samples must be at least 1"],
    );
    check_error(
        &["subgoals", "--mdp", c, "--policy", g, "--rho", "1"],
        &["rho = 1", "> 1"],
    );
    check_error(&["subgoals", "--mdp", c, "--policy", g, "--rho", "-3"], &["rho = -3"]);
    check_error(
        &["subgoals", "--mdp", c, "--policy", g, "--seed", "x"],
        &["invalid value 'x'"],
    );
    check_error(
        &["subgoals", "--mdp", "/nonexistent.ron", "--policy", g],
        &["/nonexistent.ron", "cannot read"],
    );
    check_error(
        &["subgoals", "--mdp", c, "--policy", "/nonexistent.json"],
        &["/nonexistent.json", "cannot read"],
    );
    let not_json = scratch("notjson.json", "[0, 0,");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&not_json)],
        &["notjson.json", "not JSON"],
    );
    let short = scratch("short.json", "[0, 0]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&short)],
        &["short.json", "policy: expected 4 entries, found 2"],
    );
    let bad_action = scratch("badaction.json", "[0, 7, 0, null]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&bad_action)],
        &["badaction.json", "state 1", "7 is not an action id below 2"],
    );
    let past_last = scratch("pastlast.json", "[0, 2, 0, null]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&past_last)],
        &["pastlast.json", "state 1", "2 is not an action id below 2"],
    );
    let terminal_action = scratch("terminal.json", "[0, 0, 0, 1]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&terminal_action)],
        &["terminal.json", "action 1 in state 3"],
    );
    let missing = scratch("missing.json", "[0, null, 0, null]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&missing)],
        &["missing.json", "no action for non-terminal state 1"],
    );
    let bad_rows = scratch("badrows.json", "[[0.5, 0.2], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&bad_rows)],
        &["badrows.json", "state 0 sums to 0.7"],
    );
    let ragged = scratch("ragged.json", "[[1.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]]");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&ragged)],
        &["ragged.json", "state 0: 1 probabilities, the MDP has 2 actions"],
    );
    let object = scratch("object.json", "{\"actions\": [0, 0, 0, null]}");
    check_error(
        &["subgoals", "--mdp", c, "--policy", path_str(&object)],
        &["object.json", "\"policy\" field"],
    );
    let bad_domain = scratch(
        "bad.ron",
        "// a domain with a stray character\nGrid(task: Navigate, moves: Four, rewards: (step: -1.0, goal: 1.0), floors: [[\"S?G\"]])",
    );
    check_error(
        &["subgoals", "--mdp", path_str(&bad_domain), "--policy", g],
        &["bad.ron", "floor 0 row 0 col 1", "unknown map character '?'"],
    );
    let syntax = scratch("syntax.ron", "Grid(task: Navigate,\n moves: Five)");
    check_error(
        &["subgoals", "--mdp", path_str(&syntax), "--policy", g],
        &["syntax.ron", "RON line 2"],
    );
}

#[test]
fn rewards_too_large_for_q_learning_are_an_error_not_a_panic() {
    let loop_ron = scratch(
        "huge_rewards.ron",
        "(n_states: 3, n_actions: 1, terminal: [2], transitions: [
            (state: 0, action: 0, next: 1, prob: 1.0, reward: 1e308),
            (state: 1, action: 0, next: 0, prob: 0.5, reward: 1e308),
            (state: 1, action: 0, next: 2, prob: 0.5, reward: 0.0)])",
    );
    let p = path_str(&loop_ron);
    check_error_is(
        &["subgoals", "--mdp", p, "--learn", "q-learning", "--episodes", "50"],
        &format!(
            "error: {p}: state 0, action 0, next state 1: reward 1e308 is too large for Q-learning \
             with gamma 0.99: values stay finite only for rewards up to 4.494e305 in magnitude"
        ),
    );
}

#[test]
fn subgoals_of_a_pick_and_drop_world_say_where_the_hand_is() {
    use hirl_gridworld::{Arm, GridState, parse_domain};
    let domain = fixtures().join("domains/three_rooms.ron");
    let d = path_str(&domain);
    let solved = scratch(
        "three_rooms_policy.json",
        hirl(&["solve", "--mdp", d, "--gamma", "0.99"]).1,
    );
    let v = run_ok(&["subgoals", "--mdp", d, "--policy", path_str(&solved)]);
    let world = parse_domain(&std::fs::read_to_string(&domain).unwrap()).unwrap();
    let texts = v["subgoal_states"].as_array().unwrap();
    assert_eq!(texts.len(), v["subgoals"].as_array().unwrap().len());
    let mut arms = Vec::new();
    for (text, s) in texts.iter().zip(v["subgoals"].as_array().unwrap()) {
        let text = text.as_str().unwrap();
        let s = s.as_u64().unwrap() as usize;
        assert!(text.starts_with(&format!("{s}: ")), "{text}");
        if let Some(GridState::At { hand, .. }) = world.state(hirl_mdp::StateId::new(s)) {
            let arm = if hand.arm == Arm::Open {
                "arm open"
            } else {
                "arm closed"
            };
            let holding = if hand.holding { "holding" } else { "empty" };
            assert!(text.ends_with(&format!(", {arm}, {holding}")), "{text}");
            arms.push(hand.arm);
        }
    }
    // both kinds of hand are among the subgoals
    assert!(arms.contains(&Arm::Open) && arms.contains(&Arm::Closed), "{texts:?}");
}
