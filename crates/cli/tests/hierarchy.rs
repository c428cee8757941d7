//! `hirl hierarchy run` and `hirl hierarchy evaluate` on synthetic recordings.

mod common;

use common::{check_error, check_error_is, run_ok, scratch_dir};
use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_nav::NavModel;
use hirl_scene::{Scene, Task, WorldState};
use std::path::PathBuf;

/// A folder of recordings of `task` (seeds `seeds`), and an H3 model file beside it.
fn setup(name: &str, task: Task, seeds: std::ops::Range<u64>) -> (PathBuf, PathBuf) {
    let scene = Scene::lab();
    let dir = scratch_dir().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    for seed in seeds {
        let initial = random_initial(&scene, task, &mut rng(seed, 9));
        let demo = demonstrate(&scene, task, initial, seed).unwrap();
        let csv = demo
            .motive_csv(&scene, &RecordingStyle::plain(&scene, "take"), &NoiseParams::default())
            .unwrap();
        std::fs::write(dir.join(format!("r{seed:02}.csv")), csv).unwrap();
    }
    let nav = NavModel::with_constant_weights(Scene::lab_ron(), 0.5).unwrap();
    let nav_path = scratch_dir().join(format!("{name}_nav.ron"));
    std::fs::write(&nav_path, nav.to_ron().unwrap()).unwrap();
    (dir, nav_path)
}

#[test]
fn run_sets_the_table_and_evaluate_scores_every_recording() {
    let (dir, nav) = setup("task1", Task::TableForOne, 0..6);
    let (d, n) = (dir.to_str().unwrap(), nav.to_str().unwrap());
    let v = run_ok(&[
        "hierarchy",
        "run",
        "--recordings",
        d,
        "--nav",
        n,
        "--task",
        "1",
        "--state",
        "2,2,2,2,1,1,1,1,1,1,2",
    ]);
    assert_eq!(v["task"], 1);
    assert_eq!(v["initial"], serde_json::json!([2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 2]));
    assert_eq!(v["reached_goal"], true, "{v}");
    let values: Vec<u8> = v["final_state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as u8)
        .collect();
    let final_state = WorldState::from_values(&values).unwrap();
    assert!(Task::TableForOne.goal().is_satisfied(&final_state));
    // everything on the shelves: one cup, one plate, one of the jug and bowl to the table
    let macros: Vec<&str> = v["macro_actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(macros.len(), 3, "{macros:?}");
    for m in ["H24", "H25", "H26"] {
        assert!(macros.contains(&m), "{macros:?}");
    }
    assert!(v["walked_m"].as_f64().unwrap() > 0.0);
    assert_eq!(v["episode"]["macros"].as_array().unwrap().len(), 3);

    let e = run_ok(&[
        "hierarchy",
        "evaluate",
        "--recordings",
        d,
        "--nav",
        n,
        "--task",
        "1",
        "--features",
        "euclidean",
    ]);
    assert_eq!(e["recordings"], 6);
    let folds = e["folds"].as_array().unwrap();
    assert_eq!(folds.len(), 6);
    assert!(folds[0]["recording"].as_str().unwrap().ends_with("r00.csv"));
    let reached = folds.iter().filter(|f| f["fold"]["reached_goal"] == true).count();
    assert_eq!(e["reached_goal"].as_f64().unwrap(), reached as f64 / 6.0);
}

#[test]
fn bad_input_gives_one_error_line_naming_what_is_wrong() {
    let (dir, nav) = setup("bad", Task::TableForOne, 10..12);
    let (d, n) = (dir.to_str().unwrap(), nav.to_str().unwrap());
    let base = ["hierarchy", "run", "--recordings", d, "--nav", n];
    let with = |extra: &[&'static str]| -> Vec<&str> { base.iter().copied().chain(extra.iter().copied()).collect() };
    check_error(
        &with(&["--task", "17", "--state", "2,2,2,2,1,1,1,1,1,1,2"]),
        &["--task 17"],
    );
    check_error(&with(&["--task", "1", "--state", "2,2,2"]), &["--state", "11"]);
    check_error(
        &with(&["--task", "1", "--state", "3,2,2,2,1,1,1,1,1,1,2"]),
        &["--state", "has an object in the hand"],
    );
    check_error(
        &[
            "hierarchy",
            "run",
            "--recordings",
            d,
            "--nav",
            d,
            "--task",
            "1",
            "--state",
            "2,2,2,2,1,1,1,1,1,1,2",
        ],
        &[d],
    );
    // two recordings are enough for leave-one-out; other files and folders are not
    // recordings, whatever their names
    std::fs::write(dir.join("notes.txt"), "not a recording").unwrap();
    std::fs::create_dir_all(dir.join("old.csv")).unwrap();
    let two = run_ok(&["hierarchy", "evaluate", "--recordings", d, "--nav", n, "--task", "1"]);
    assert_eq!(two["recordings"], 2);
    assert_eq!(two["folds"].as_array().unwrap().len(), 2);
    // a recording of another task is not a plan to task 1's goal: the file is named
    let (other, _) = setup("other", Task::ClearTable, 20..21);
    std::fs::copy(other.join("r20.csv"), dir.join("r99.csv")).unwrap();
    check_error(
        &with(&["--task", "1", "--state", "2,2,2,2,1,1,1,1,1,1,2"]),
        &["r99.csv", "H1"],
    );
    let one = scratch_dir().join("one");
    std::fs::create_dir_all(&one).unwrap();
    std::fs::copy(dir.join("r10.csv"), one.join("r10.csv")).unwrap();
    check_error(
        &[
            "hierarchy",
            "evaluate",
            "--recordings",
            one.to_str().unwrap(),
            "--nav",
            n,
            "--task",
            "1",
        ],
        &[one.to_str().unwrap(), "at least 2 recordings, found 1"],
    );
}

#[test]
fn a_trained_model_file_runs_as_the_model_trained_in_place() {
    let (dir, nav) = setup("saved", Task::TableForOne, 30..35);
    let (d, n) = (dir.to_str().unwrap(), nav.to_str().unwrap());
    let out = scratch_dir().join("saved_model.ron");
    let o = out.to_str().unwrap();
    let summary = run_ok(&[
        "hierarchy",
        "train",
        "--recordings",
        d,
        "--nav",
        n,
        "--task",
        "1",
        "--out",
        o,
    ]);
    assert_eq!(summary["task"], 1);
    assert_eq!(summary["h1"]["demonstrations"], 5);
    assert_eq!(summary["h2"].as_array().unwrap().len(), 6);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("// hirl-hierarchy model"));
    // path-length features unless told otherwise; --features reaches the file
    assert!(text.contains("h2_features: path_length"), "{text}");
    let other = scratch_dir().join("saved_model_euclidean.ron");
    let train = ["hierarchy", "train", "--recordings", d, "--nav", n, "--task", "1"];
    let out_euclidean = ["--features", "euclidean", "--out", other.to_str().unwrap()];
    run_ok(&[&train[..], &out_euclidean[..]].concat());
    let text_euclidean = std::fs::read_to_string(&other).unwrap();
    assert!(text_euclidean.contains("h2_features: euclidean"), "{text_euclidean}");
    for state in [
        "2,2,2,2,1,1,1,1,1,1,2",
        "0,0,0,0,0,0,0,0,0,0,0",
        "0,0,0,0,1,1,1,1,1,0,1",
    ] {
        let saved = run_ok(&["hierarchy", "run", "--model", o, "--state", state]);
        let fresh = run_ok(&[
            "hierarchy",
            "run",
            "--recordings",
            d,
            "--nav",
            n,
            "--task",
            "1",
            "--state",
            state,
        ]);
        assert_eq!(saved, fresh, "from {state}");
    }
    check_error(
        &[
            "hierarchy",
            "run",
            "--model",
            o,
            "--task",
            "1",
            "--state",
            "2,2,2,2,1,1,1,1,1,1,2",
        ],
        &["--model", "--task"],
    );
    check_error(
        &["hierarchy", "run", "--state", "2,2,2,2,1,1,1,1,1,1,2"],
        &["give --model FILE"],
    );
    let broken = scratch_dir().join("broken_model.ron");
    std::fs::write(&broken, text.replacen("version: 1", "version: 9", 1)).unwrap();
    check_error(
        &[
            "hierarchy",
            "run",
            "--model",
            broken.to_str().unwrap(),
            "--state",
            "2,2,2,2,1,1,1,1,1,1,2",
        ],
        &["broken_model.ron", "version 9"],
    );
    // an error of a level is said once, with the level and the file
    let h1 = text.find("h1: (").unwrap();
    let start = h1 + text[h1..].find("weights: [").unwrap() + "weights: [".len();
    let start = start + text[start..].find(|c: char| c == '-' || c.is_ascii_digit()).unwrap();
    let end = start + text[start..].find(',').unwrap();
    let mut nan = text.clone();
    nan.replace_range(start..end, "NaN");
    let nan_path = scratch_dir().join("nan_model.ron");
    std::fs::write(&nan_path, nan).unwrap();
    let p = nan_path.to_str().unwrap();
    check_error_is(
        &["hierarchy", "run", "--model", p, "--state", "2,2,2,2,1,1,1,1,1,1,2"],
        &format!("error: {p}: H1: weight 0 is NaN, not finite"),
    );
    check_error(
        &[
            "hierarchy",
            "run",
            "--model",
            o,
            "--features",
            "none",
            "--state",
            "2,2,2,2,1,1,1,1,1,1,2",
        ],
        &["--model", "--features"],
    );
}

#[test]
fn the_recordings_of_the_task_found_again_among_the_segments_are_read_once() {
    let (dir, nav) = setup("once", Task::TableForOne, 50..54);
    let (d, n) = (dir.to_str().unwrap(), nav.to_str().unwrap());
    let (others, _) = setup("once_others", Task::ClearTable, 60..62);
    // the segment folder: copies of two recordings of the task beside two of another task
    let mixed = scratch_dir().join("once_mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    for (from, to) in [
        (others.join("r60.csv"), "a60.csv"),
        (others.join("r61.csv"), "a61.csv"),
        (dir.join("r50.csv"), "b50.csv"),
        (dir.join("r53.csv"), "b53.csv"),
    ] {
        std::fs::copy(from, mixed.join(to)).unwrap();
    }
    let evaluate = |segments: &std::path::Path| {
        run_ok(&[
            "hierarchy",
            "evaluate",
            "--recordings",
            d,
            "--nav",
            n,
            "--task",
            "1",
            "--features",
            "none",
            "--segments",
            segments.to_str().unwrap(),
        ])
    };
    assert_eq!(evaluate(&mixed), evaluate(&others));
}

#[test]
fn a_segment_the_scene_forbids_is_named_by_its_file() {
    // an H3 model whose scene lets no cup onto the small shelf, and recordings in which
    // cups are there: the first recording at fault is named by its file
    let (dir, nav) = setup("forbid", Task::TableForOne, 40..44);
    let text = std::fs::read_to_string(&nav).unwrap();
    let forbidding = text.replacen("accepts: Some([Cup, JugBowl])", "accepts: Some([JugBowl])", 1);
    assert!(forbidding != text);
    let nav2 = scratch_dir().join("forbid_nav2.ron");
    std::fs::write(&nav2, forbidding).unwrap();
    let args = [
        "hierarchy",
        "run",
        "--recordings",
        dir.to_str().unwrap(),
        "--nav",
        nav2.to_str().unwrap(),
        "--task",
        "1",
        "--state",
        "2,2,2,2,1,1,1,1,1,1,2",
    ];
    check_error(&args, &["forbid/r4", ".csv: H2: H2", "cups it does not take"]);
}
