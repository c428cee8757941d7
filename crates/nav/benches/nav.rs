//! Benchmarks of hirl-nav: single-source Dijkstra (grid kernel and petgraph) on seeded cost
//! grids of side 32, 100 and 316, and one MaxEnt IRL evaluation (backward and forward passes
//! and the gradient, the work of one update) on the walking paths of 21 synthetic task-1
//! recordings, on the lab's grid at 8 cm (50 × 50) and 4 cm (100 × 100).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_mdp::rng_stream;
use hirl_nav::learn::conditioned;
use hirl_nav::paths::recording_paths;
use hirl_nav::{CostMap, FeatureSet, GridGraph, NavMdp, NavPath, Terrain, shortest_paths};
use hirl_scene::{Cell, Scene, Task};
use rand::RngExt;
use std::hint::black_box;

/// A seeded grid: costs 1 + a uniform draw in [0, 4), 8% obstacles, the centre free.
fn grid(n: usize, seed: u64) -> CostMap {
    let mut r = rng_stream(seed, n as u64);
    let cost = (0..n * n).map(|_| 1.0 + 4.0 * r.random::<f64>()).collect();
    let mut blocked: Vec<bool> = (0..n * n).map(|_| r.random_bool(0.08)).collect();
    blocked[(n / 2) * n + n / 2] = false;
    CostMap::new(n, n, 0.04, cost, blocked).unwrap()
}

fn dijkstra(c: &mut Criterion) {
    let mut g = c.benchmark_group("dijkstra");
    for n in [32usize, 100, 316] {
        let map = grid(n, 7);
        let src = Cell::new((n / 2) as u16, (n / 2) as u16);
        g.bench_with_input(BenchmarkId::new("grid kernel", n), &map, |b, m| {
            b.iter(|| shortest_paths(black_box(m), src).unwrap())
        });
        let graph = GridGraph::new(&map);
        g.bench_with_input(BenchmarkId::new("petgraph", n), &graph, |b, gr| {
            b.iter(|| gr.distances(black_box(src)).unwrap())
        });
    }
    g.finish();
}

/// The walking paths of the 21 task-1 recordings (seeds 0..21), read on `scene`.
fn walks(scene: &Scene, terrain: &Terrain) -> Vec<NavPath> {
    let lab = Scene::lab();
    let uniform = terrain.uniform_cost_map().unwrap();
    (0..21u64)
        .flat_map(|seed| {
            let initial = random_initial(&lab, Task::TableForOne, &mut rng(seed, 9));
            let demo = demonstrate(&lab, Task::TableForOne, initial, seed).unwrap();
            let style = RecordingStyle::plain(&lab, "bench");
            let csv = demo.motive_csv(&lab, &style, &NoiseParams::default()).unwrap();
            recording_paths(scene, terrain, &uniform, csv.as_bytes()).unwrap()
        })
        .collect()
}

fn irl_iteration(c: &mut Criterion) {
    let mut g = c.benchmark_group("irl_iteration_21_recordings");
    g.sample_size(10);
    for cell in ["0.08", "0.04"] {
        let text = Scene::lab_ron().replace("cell_size: 0.04", &format!("cell_size: {cell}"));
        let scene = Scene::from_ron(&text).unwrap();
        let terrain = Terrain::new(&scene);
        let uniform = terrain.uniform_cost_map().unwrap();
        let cond = conditioned(&scene, &uniform, &walks(&scene, &terrain)).unwrap();
        let horizon = 2 * terrain.grid().nx();
        let mdp = NavMdp::new(&terrain, FeatureSet::Scene).unwrap();
        let problem = mdp.problem(&cond, horizon).unwrap();
        let theta = vec![0.5; 25];
        let side = terrain.grid().nx();
        g.bench_function(BenchmarkId::new("grid", format!("{side}x{side}")), |b| {
            b.iter(|| problem.evaluate(black_box(&theta)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, dijkstra, irl_iteration);
criterion_main!(benches);
