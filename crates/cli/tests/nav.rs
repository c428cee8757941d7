//! `hirl nav learn` and `hirl nav plan` end to end: the documented keys, a model that plans
//! around the furniture, and one-line errors with exit status 2 and no output file left
//! behind.

mod common;

use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A scratch folder `name` unique to this test run.
fn scratch_sub(name: &str) -> PathBuf {
    let dir = scratch_dir().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn as_str(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// A new folder with the short task-1 fixture recording only (one per call: tests run in
/// parallel, and copying into a folder another test reads from would truncate its file).
fn recordings() -> PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = scratch_sub(&format!("recordings-{k}"));
    std::fs::copy(
        fixtures().join("recordings/task1_short.csv"),
        dir.join("task1_short.csv"),
    )
    .unwrap();
    dir
}

/// Learns a model (a few updates) and returns its path.
fn learned_model(name: &str) -> PathBuf {
    let out = scratch_sub("models").join(name);
    let scene = fixtures().join("scenes/lab.ron");
    let (code, stdout, stderr) = hirl(&[
        "nav",
        "learn",
        "--recordings",
        path_str(&recordings()),
        "--scene",
        path_str(&scene),
        "--out",
        path_str(&out),
        "--max-iterations",
        "3",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["recordings"], 1);
    // --max-iterations is the learner's budget: 3 updates, not yet converged
    assert_eq!(
        (v["iterations"].as_u64(), v["converged"].as_bool()),
        (Some(3), Some(false)),
        "{v}"
    );
    assert!(v["paths"].as_u64().unwrap() >= 1, "{v}");
    assert!(v["nll_per_step"].as_f64().unwrap() > 0.0);
    let weights = v["weights"].as_array().unwrap();
    assert_eq!(weights.len(), 25);
    assert!(weights.iter().all(|w| w["weight"].as_f64().unwrap() > 0.0));
    assert_eq!(v["out"], path_str(&out));
    out
}

#[test]
fn learn_then_plan_prints_the_documented_keys() {
    let model = learned_model("nav.ron");
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("format: \"hirl-nav-model\"") && text.contains("version: 1"));
    // from near the big shelf to near the small shelf, metres in the scene's frame
    let (code, stdout, stderr) = hirl(&[
        "nav",
        "plan",
        "--model",
        path_str(&model),
        "--from",
        "0.9,2.5",
        "--to",
        "3.22,0.9",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys.len(), 3, "{keys:?}");
    for k in ["cells", "polyline", "length_m"] {
        assert!(keys.contains(&k), "missing {k}");
    }
    let cells = v["cells"].as_array().unwrap();
    let line = v["polyline"].as_array().unwrap();
    assert_eq!(cells.len(), line.len());
    // the cells of the two points (4 cm cells) at the ends
    assert_eq!(cells[0], serde_json::json!([22, 62]));
    assert_eq!(*cells.last().unwrap(), serde_json::json!([80, 22]));
    // 8-connected, and the length is the polyline's
    let xy = |p: &Value| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
    let mut length = 0.0;
    for w in line.windows(2) {
        let ((x0, y0), (x1, y1)) = (xy(&w[0]), xy(&w[1]));
        let d = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        assert!(d > 0.039 && d < 0.0566, "{d}");
        length += d;
    }
    let l = v["length_m"].as_f64().unwrap();
    assert!((l - length).abs() < 1e-9, "{l} vs {length}");
    let straight = ((3.22f64 - 0.9).powi(2) + (0.9f64 - 2.5).powi(2)).sqrt();
    assert!(l >= straight - 0.06 && l < 1.5 * straight, "{l}");
}

#[test]
fn an_output_named_without_a_folder_is_written_in_the_working_folder() {
    let dir = scratch_sub("bare");
    let scene = fixtures().join("scenes/lab.ron");
    let recordings = recordings();
    let args = [
        "nav",
        "learn",
        "--recordings",
        path_str(&recordings),
        "--scene",
        path_str(&scene),
    ];
    let out = command(&[&args[..], &["--out", "bare.ron", "--max-iterations", "1"]].concat())
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // the model and nothing else: the temporary file was renamed in place
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["bare.ron"]);
    let text = std::fs::read_to_string(dir.join("bare.ron")).unwrap();
    assert!(text.contains("format: \"hirl-nav-model\""), "{text}");
}

#[test]
fn bad_inputs_give_one_line_errors_and_no_output_file() {
    let scene = fixtures().join("scenes/lab.ron");
    let empty = scratch_sub("empty");
    let out = scratch_sub("bad").join("never.ron");
    let learn = |dir: &Path, scene: &Path| {
        vec![
            "nav".to_owned(),
            "learn".to_owned(),
            "--recordings".to_owned(),
            path_str(dir).to_owned(),
            "--scene".to_owned(),
            path_str(scene).to_owned(),
            "--out".to_owned(),
            path_str(&out).to_owned(),
        ]
    };
    check_error(&as_str(&learn(&empty, &scene)), &["no recordings"]);
    check_error(
        &as_str(&learn(&scratch_sub("missing").join("nope"), &scene)),
        &["cannot read"],
    );
    let bad_scene = scratch("scene.ron", "(name: \"x\")");
    check_error(&as_str(&learn(&recordings(), &bad_scene)), &["scene.ron"]);
    let junk = scratch_sub("junk");
    std::fs::write(junk.join("a.csv"), "not,a,recording\n").unwrap();
    check_error(&as_str(&learn(&junk, &scene)), &["a.csv"]);
    let mut zero = learn(&recordings(), &scene);
    zero.extend(["--horizon".to_owned(), "0".to_owned()]);
    check_error(&as_str(&zero), &["horizon"]);
    let mut short = learn(&recordings(), &scene);
    short.extend(["--horizon".to_owned(), "3".to_owned()]);
    check_error(&as_str(&short), &["horizon 3"]);
    assert!(!out.exists(), "no output file after a failure");
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap()).unwrap().collect();
    assert!(leftovers.is_empty(), "no temporary file left behind: {leftovers:?}");

    let model = learned_model("for_errors.ron");
    let m = path_str(&model);
    check_error(
        &["nav", "plan", "--model", m, "--from", "0.9", "--to", "1,1"],
        &["--from", "X,Y"],
    );
    check_error(
        &["nav", "plan", "--model", m, "--from", "a,1", "--to", "1,1"],
        &["not a number"],
    );
    check_error(
        &["nav", "plan", "--model", m, "--from", "1,1", "--to", "inf,1"],
        &["not finite"],
    );
    check_error(
        &["nav", "plan", "--model", m, "--from", "-1,1", "--to", "1,1"],
        &["outside"],
    );
    // the middle of the table
    check_error(
        &["nav", "plan", "--model", m, "--from", "1,1", "--to", "2.6,2.5"],
        &["obstacle"],
    );
    check_error(
        &[
            "nav",
            "plan",
            "--model",
            "/nonexistent/nav.ron",
            "--from",
            "1,1",
            "--to",
            "2,1",
        ],
        &["cannot read"],
    );
    let text = std::fs::read_to_string(&model).unwrap();
    let v2 = scratch("v2.ron", text.replace("version: 1,", "version: 2,"));
    check_error(
        &["nav", "plan", "--model", path_str(&v2), "--from", "1,1", "--to", "2,1"],
        &["v2.ron", "version 2"],
    );
    let cut = scratch("cut.ron", &text[..text.len() / 3]);
    check_error(
        &["nav", "plan", "--model", path_str(&cut), "--from", "1,1", "--to", "2,1"],
        &["cut.ron", "line"],
    );
    check_error(&["nav", "plan", "--model", m], &["--from"]);
    check_error(&["nav"], &[]);
}

/// `--out` through a symbolic link writes the file it points to and keeps the link; a path
/// that is not a regular file is refused before any learning.
#[cfg(unix)]
#[test]
fn out_follows_a_link_and_refuses_what_is_not_a_file() {
    let dir = scratch_sub("links");
    let real = dir.join("real.ron");
    std::fs::write(&real, "old").unwrap();
    let link = dir.join("link.ron");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let scene = fixtures().join("scenes/lab.ron");
    let recordings = recordings();
    let learn = |out: &Path| {
        vec![
            "nav".to_owned(),
            "learn".to_owned(),
            "--recordings".to_owned(),
            path_str(&recordings).to_owned(),
            "--scene".to_owned(),
            path_str(&scene).to_owned(),
            "--out".to_owned(),
            path_str(out).to_owned(),
            "--max-iterations".to_owned(),
            "2".to_owned(),
        ]
    };
    let (code, _, stderr) = hirl(&as_str(&learn(&link)));
    assert_eq!(code, 0, "{stderr}");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&real).unwrap().contains("version"));
    // a folder, and a FIFO made by mkfifo where the system has it
    let folder = scratch_sub("links/folder.ron");
    check_error(&as_str(&learn(&folder)), &["folder.ron", "not a regular file"]);
    assert!(folder.is_dir());
    let fifo = dir.join("pipe");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    if made {
        check_error(&as_str(&learn(&fifo)), &["pipe", "not a regular file"]);
        assert!(!std::fs::metadata(&fifo).unwrap().is_file());
    }
    let dangling = dir.join("dangling.ron");
    std::os::unix::fs::symlink(dir.join("nowhere.ron"), &dangling).unwrap();
    check_error(&as_str(&learn(&dangling)), &["dangling.ron", "does not exist"]);
}
