//! Benchmarks of reading a recording (hirl-scene): the Motive CSV fixture as it is, and the
//! fixture's first frame repeated for 1000 and 5000 frames at 120 Hz with the Hip track
//! stepping 0.1 m to the side and back every frame, so that every sample is a piece of its
//! own for spike removal (the worst case of its per-piece tests).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hirl_scene::{ReadParams, Recording, Scene};
use std::hint::black_box;

#[path = "../tests/support/hip_track.rs"]
mod hip_track;
use hip_track::{fixture_csv, hip_offsets_csv};

/// `frames` frames at 120 Hz, the Hip's X alternating by 0.1 m.
fn alternating(frames: usize) -> String {
    let offsets: Vec<f64> = (0..frames).map(|f| if f % 2 == 1 { 0.1 } else { 0.0 }).collect();
    hip_offsets_csv(&offsets)
}

fn read(c: &mut Criterion) {
    let scene = Scene::lab();
    let params = ReadParams::default();
    let mut g = c.benchmark_group("read");
    g.sample_size(10);
    let text = fixture_csv();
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
