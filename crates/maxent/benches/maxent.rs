//! One MaxEnt IRL evaluation (backward pass, forward pass, gradient) on N × N grids shaped
//! like the reference benchmark: 8-connected, K = 25 blob features (class 0 obstacles), an
//! absorbing goal, 20 shortest-path demonstrations, T = 200, the reference conventions.
//! Seeded: the same problems every run.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hirl_maxent::grid::{Grid8, blob_features};
use hirl_maxent::{Demonstration, Features, Kernel, MaxEntParams, MaxEntProblem};
use hirl_mdp::StateId;
use std::hint::black_box;

struct Bench {
    grid: Grid8,
    features: Features,
    demos: Vec<Demonstration>,
}

fn problem(n: usize) -> Bench {
    let (features, masks) = blob_features(n, n, 8, &[3.0, 5.0, 10.0], 0).unwrap();
    let free: Vec<StateId> = StateId::all(n * n).filter(|&s| !masks[0][s.index()]).collect();
    let goal = free[free.len() / 2];
    let grid = Grid8::new(n, n)
        .unwrap()
        .with_obstacles(masks[0].clone())
        .unwrap()
        .with_absorbing(goal)
        .unwrap();
    let demos = free
        .iter()
        .step_by(free.len() / 40 + 1)
        .filter_map(|&s| grid.shortest_path(s, goal))
        .filter(|p| p.len() > 1 && p.len() <= 201)
        .take(20)
        .map(|p| Demonstration::new(p).unwrap())
        .collect();
    Bench { grid, features, demos }
}

fn evaluate(c: &mut Criterion) {
    let mut group = c.benchmark_group("maxent_evaluate");
    group.sample_size(10);
    for n in [32, 64, 100] {
        let b = problem(n);
        let params = MaxEntParams::reference(200);
        let p = MaxEntProblem::new(&b.grid, &b.features, &b.demos, &params).unwrap();
        // weights after one reference step from zero (0 gives a trivially stationary policy)
        let g0 = p.evaluate(&vec![0.0; b.features.n_features()]).unwrap().gradient;
        let theta: Vec<f64> = g0.iter().map(|g| 0.02 * g).collect();
        group.bench_with_input(BenchmarkId::new("fast", n), &theta, |bench, t| {
            bench.iter(|| black_box(p.evaluate(t).unwrap()))
        });
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        group.bench_with_input(BenchmarkId::new("fast_1_thread", n), &theta, |bench, t| {
            bench.iter(|| one.install(|| black_box(p.evaluate(t).unwrap())))
        });
        if n <= 64 {
            let log =
                MaxEntProblem::new(&b.grid, &b.features, &b.demos, &params.clone().kernel(Kernel::LogSpace)).unwrap();
            group.bench_with_input(BenchmarkId::new("log_space", n), &theta, |bench, t| {
                bench.iter(|| black_box(log.evaluate(t).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, evaluate);
criterion_main!(benches);
