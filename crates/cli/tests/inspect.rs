//! `hirl inspect` end to end: the documented keys, the golden output of the fixture
//! recording, the same sequences from C3D, and one-line errors with exit status 2.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn hirl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hirl"))
        .args(args)
        .output()
        .expect("run hirl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn scratch(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hirl-cli-inspect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn check_error(args: &[&str], expected: &[&str]) {
    let (code, stdout, stderr) = hirl(args);
    assert_eq!(code, 2, "args {args:?}: stderr {stderr}");
    assert!(stdout.is_empty(), "args {args:?}: stdout {stdout}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "args {args:?}: stderr {stderr:?}");
    assert!(lines[0].starts_with("error: "), "{}", lines[0]);
    for frag in expected {
        assert!(lines[0].contains(frag), "{:?} lacks {frag:?}", lines[0]);
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn inspect(args: &[&str]) -> Value {
    let (code, stdout, stderr) = hirl(args);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).unwrap()
}

#[test]
fn inspect_prints_the_documented_keys_and_the_golden_sequences() {
    let rec = fixtures().join("recordings/task1_short.csv");
    let (code, stdout, stderr) = hirl(&["inspect", s(&rec)]);
    assert_eq!(code, 0, "{stderr}");
    // the keys in the documented order
    let keys = ["frames", "rate_hz", "world_states", "h1", "events", "warnings"];
    let at: Vec<usize> = keys
        .iter()
        .map(|k| stdout.find(&format!("\"{k}\":")).unwrap())
        .collect();
    assert!(
        stdout.starts_with("{\"frames\":") && at.windows(2).all(|w| w[0] < w[1]),
        "{stdout}"
    );
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v.as_object().unwrap().len(), keys.len());
    let golden: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("expected/inspect_task1_short.json")).unwrap())
            .unwrap();
    assert_eq!(v, golden);
    assert_eq!(
        v["h1"].as_array().unwrap().last().unwrap()["state"],
        serde_json::json!([1, 3, 1, 3, 1, 1])
    );
    let with_scene = inspect(&["inspect", s(&rec), "--scene", s(&fixtures().join("scenes/lab.ron"))]);
    assert_eq!(with_scene, v);
}

#[test]
fn inspect_reads_c3d_to_the_same_events() {
    let csv = inspect(&["inspect", s(&fixtures().join("recordings/task1_short.csv"))]);
    for f in ["task1_short.c3d", "task1_short_int.c3d", "task1_short_ezc3d.c3d"] {
        let v = inspect(&["inspect", s(&fixtures().join("recordings").join(f))]);
        let types = |v: &Value| -> Vec<(String, String)> {
            v["events"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| (e["type"].to_string(), e["object"].to_string() + &e["to"].to_string()))
                .collect()
        };
        assert_eq!(types(&v), types(&csv), "{f}");
        assert_eq!(v["frames"], csv["frames"]);
    }
}

#[test]
fn inspect_errors_are_one_line_with_status_2() {
    let rec = fixtures().join("recordings/task1_short.csv");
    let text = std::fs::read(&rec).unwrap();
    check_error(
        &["inspect", "/nonexistent/take.csv"],
        &["/nonexistent/take.csv", "cannot read"],
    );
    let cut = scratch("cut.csv", &text[..text.len() / 2]);
    check_error(&["inspect", s(&cut)], &["cut.csv", "truncated", "frame"]);
    let garbage = scratch("garbage.csv", &[0xff, 0xfe, 0x00, 0x12, 0x80]);
    check_error(&["inspect", s(&garbage)], &["garbage.csv", "not a recording"]);
    let renamed: String = String::from_utf8(text.clone())
        .unwrap()
        .lines()
        .map(|l| if l.starts_with(",Name,") { l.replace(",jug", ",vase") } else { l.to_owned() } + "\n")
        .collect();
    let renamed = scratch("renamed.csv", renamed.as_bytes());
    check_error(
        &["inspect", s(&renamed)],
        &["renamed.csv", "unknown rigid body \"vase\""],
    );
    let bad_c3d = {
        let mut b = std::fs::read(fixtures().join("recordings/task1_short.c3d")).unwrap();
        b.truncate(3000);
        scratch("cut.c3d", &b)
    };
    check_error(&["inspect", s(&bad_c3d)], &["cut.c3d", "C3D, byte", "truncated"]);
    let scene = scratch("scene.ron", b"(name: \"x\", room: (width: 4.0))");
    check_error(&["inspect", s(&rec), "--scene", s(&scene)], &["scene.ron", "line 1"]);
    check_error(
        &["inspect", s(&rec), "--scene", "/nonexistent/scene.ron"],
        &["/nonexistent/scene.ron"],
    );
    check_error(&["inspect"], &["RECORDING"]);
}
