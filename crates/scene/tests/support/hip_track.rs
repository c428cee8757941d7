//! A Motive CSV built from the fixture `task1_short.csv`: its header and first frame, repeated
//! at 120 Hz with the Hip's X moved by a given offset per frame. Shared by the reader's tests
//! and its benchmark.

/// The text of `fixtures/recordings/task1_short.csv`.
pub fn fixture_csv() -> String {
    let path = format!(
        "{}/../../fixtures/recordings/task1_short.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The fixture's first frame for `offsets.len()` frames at 120 Hz, the Hip's X at frame `f`
/// moved by `offsets[f]` metres.
pub fn hip_offsets_csv(offsets: &[f64]) -> String {
    let fixture = fixture_csv();
    let lines: Vec<&str> = fixture.lines().collect();
    let names: Vec<&str> = lines[3].split(',').collect();
    let kinds: Vec<&str> = lines[5].split(',').collect();
    let hip_x = (0..names.len())
        .find(|&c| names[c] == "Hip" && kinds[c] == "Position")
        .unwrap();
    let first: Vec<String> = lines[7].split(',').map(str::to_owned).collect();
    let x0: f64 = first[hip_x].parse().unwrap();
    let mut text = lines[0]
        .replace("Export Frame Rate,30.000000", "Export Frame Rate,120.000000")
        .replace(
            "Total Exported Frames,268",
            &format!("Total Exported Frames,{}", offsets.len()),
        );
    text.push('\n');
    for l in &lines[1..7] {
        text.push_str(l);
        text.push('\n');
    }
    for (f, dx) in offsets.iter().enumerate() {
        let mut row = first.clone();
        row[0] = f.to_string();
        row[1] = format!("{:.6}", f as f64 / 120.0);
        row[hip_x] = format!("{:.6}", x0 + dx);
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}
