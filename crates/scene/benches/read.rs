//! Benchmarks of reading a recording (hirl-scene): the Motive CSV fixture as it is, and the
//! fixture's first frame repeated for 1000 and 5000 frames at 120 Hz with the Hip track
//! stepping 0.1 m to the side and back every frame, so that every sample is a piece of its
//! own for spike removal (the worst case of its per-piece tests).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hirl_scene::{ReadParams, Recording, Scene};
use std::hint::black_box;

fn fixture() -> String {
    let path = format!(
        "{}/../../fixtures/recordings/task1_short.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path).unwrap()
}

/// The fixture's header and first frame, `frames` frames at 120 Hz, the Hip's X alternating
/// by 0.1 m.
fn alternating(frames: usize) -> String {
    let fixture = fixture();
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
        .replace("Total Exported Frames,268", &format!("Total Exported Frames,{frames}"));
    text.push('\n');
    for l in &lines[1..7] {
        text.push_str(l);
        text.push('\n');
    }
    for f in 0..frames {
        let mut row = first.clone();
        row[0] = f.to_string();
        row[1] = format!("{:.6}", f as f64 / 120.0);
        row[hip_x] = format!("{:.6}", x0 + if f % 2 == 1 { 0.1 } else { 0.0 });
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

fn read(c: &mut Criterion) {
    let scene = Scene::lab();
    let params = ReadParams::default();
    let mut g = c.benchmark_group("read");
    g.sample_size(10);
    let text = fixture();
    g.bench_function("fixture", |b| {
        b.iter(|| Recording::parse(&scene, black_box(text.as_bytes()), &params).unwrap())
    });
    for frames in [1000usize, 5000] {
        let text = alternating(frames);
        g.bench_with_input(BenchmarkId::new("alternating hip", frames), &text, |b, t| {
            // every sample is a spike: the track is refused, after spike removal ran
            b.iter(|| Recording::parse(&scene, black_box(t.as_bytes()), &params).is_err())
        });
    }
    g.finish();
}

criterion_group!(benches, read);
criterion_main!(benches);
