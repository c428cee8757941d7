//! `hirl inspect` end to end: the documented keys, the golden output of the fixture
//! recording, the same sequences from C3D, and one-line errors with exit status 2.

mod common;

use common::*;
use serde_json::Value;

#[test]
fn inspect_prints_the_documented_keys_and_the_golden_sequences() {
    let rec = fixtures().join("recordings/task1_short.csv");
    let (code, stdout, stderr) = hirl(&["inspect", path_str(&rec)]);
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
    let with_scene = run_ok(&[
        "inspect",
        path_str(&rec),
        "--scene",
        path_str(&fixtures().join("scenes/lab.ron")),
    ]);
    assert_eq!(with_scene, v);
}

#[test]
fn inspect_reads_c3d_to_the_same_events() {
    let csv = run_ok(&["inspect", path_str(&fixtures().join("recordings/task1_short.csv"))]);
    for f in ["task1_short.c3d", "task1_short_int.c3d", "task1_short_ezc3d.c3d"] {
        let v = run_ok(&["inspect", path_str(&fixtures().join("recordings").join(f))]);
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
    check_error(&["inspect", path_str(&cut)], &["cut.csv", "truncated", "frame"]);
    let garbage = scratch("garbage.csv", [0xff, 0xfe, 0x00, 0x12, 0x80]);
    check_error(&["inspect", path_str(&garbage)], &["garbage.csv", "not a recording"]);
    let renamed: String = String::from_utf8(text.clone())
        .unwrap()
        .lines()
        .map(|l| if l.starts_with(",Name,") { l.replace(",jug", ",vase") } else { l.to_owned() } + "\n")
        .collect();
    let renamed = scratch("renamed.csv", renamed.as_bytes());
    check_error(
        &["inspect", path_str(&renamed)],
        &["renamed.csv", "unknown rigid body \"vase\""],
    );
    // a data row edited: frame 40 (the 41st data row, after the 7 header lines)
    let edit_row = |edit: &dyn Fn(&mut Vec<String>)| -> String {
        String::from_utf8(text.clone())
            .unwrap()
            .lines()
            .enumerate()
            .map(|(i, l)| {
                if i == 7 + 40 {
                    let mut cells: Vec<String> = l.split(',').map(str::to_owned).collect();
                    edit(&mut cells);
                    cells.join(",")
                } else {
                    l.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    // the Y position of cup_green (the fourth body: its position columns are 2 + 8·3 + 4..7)
    let nan = scratch("nan.csv", edit_row(&|c| c[2 + 8 * 3 + 5] = "NaN".into()).as_bytes());
    check_error(
        &["inspect", path_str(&nan)],
        &["nan.csv", "frame 40", "cup_green", "not finite"],
    );
    let back = scratch("back.csv", edit_row(&|c| c[1] = "0.000000".into()).as_bytes());
    check_error(
        &["inspect", path_str(&back)],
        &["back.csv", "frame 40", "time goes backwards"],
    );
    let bad_c3d = {
        let mut b = std::fs::read(fixtures().join("recordings/task1_short.c3d")).unwrap();
        b.truncate(3000);
        scratch("cut.c3d", &b)
    };
    check_error(&["inspect", path_str(&bad_c3d)], &["cut.c3d", "C3D, byte", "truncated"]);
    let scene = scratch("scene.ron", b"(name: \"x\", room: (width: 4.0))");
    check_error(
        &["inspect", path_str(&rec), "--scene", path_str(&scene)],
        &["scene.ron", "line 1"],
    );
    check_error(
        &["inspect", path_str(&rec), "--scene", "/nonexistent/scene.ron"],
        &["/nonexistent/scene.ron"],
    );
    check_error(&["inspect"], &["RECORDING"]);
}

#[test]
fn control_characters_from_a_file_are_escaped_in_the_error_line() {
    // a C3D parameter whose name holds a carriage return and whose dimensions exceed the
    // file: the message quotes the name
    let mut bytes = std::fs::read(fixtures().join("recordings/task1_short.c3d")).unwrap();
    let at = bytes.windows(6).position(|w| w == b"LABELS").unwrap();
    bytes[at + 3] = b'\r';
    bytes[at + 6 + 4] = 255;
    bytes[at + 6 + 5] = 255;
    let file = scratch("control.c3d", bytes);
    let (code, stdout, stderr) = hirl(&["inspect", path_str(&file)]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stdout.is_empty());
    assert!(
        !stderr.trim_end_matches('\n').chars().any(char::is_control),
        "{stderr:?}"
    );
    assert!(
        stderr.contains("parameter LAB\\u{d}LS: dimensions [255, 255] exceed the file"),
        "{stderr:?}"
    );
}
