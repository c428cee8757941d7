//! `cargo xtask compare-peers maxent`: seconds per MaxEnt IRL iteration against the numpy
//! reference of `../shared/peers/bench_maxent.py`, on its own problems, in one run.

use super::{Case, Comparison, out_dir, print_table};
use crate::peers::{PeerRun, run_peer};
use crate::util::write_json;
use anyhow::{Context, Result};
use hirl_maxent::{MaxEntProblem, parse_table_problem};
use serde::Deserialize;
use std::ffi::OsStr;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `compare-peers maxent`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Grid sizes N (N × N, 8-connected, K = 25, T = 200).
    #[arg(long, num_args = 1.., default_values_t = [32, 64, 100])]
    sizes: Vec<usize>,
    /// Fixed gradient steps timed per size, from w = 0 (the reference's are slow: about
    /// 0.3 s each at N = 100).
    #[arg(long, default_value_t = 5)]
    iters: usize,
    /// Times hirl runs the same steps (every step timed; median reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Output directory (default target/experiments/compare-peers).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Deserialize)]
struct PeerFile {
    cases: Vec<PeerCase>,
}

#[derive(Deserialize)]
struct PeerCase {
    case: String,
    n: usize,
    problem: String,
    reference_s: f64,
    reference_iterations: usize,
    lr: f64,
    grad_at_w0: Vec<f64>,
    w_final: Vec<f64>,
}

/// What hirl measured on one problem with one thread count.
struct Run {
    median_s: f64,
    grad_at_w0: Vec<f64>,
    w_final: Vec<f64>,
    fast_kernel: bool,
    stationary_at: Vec<Option<usize>>,
    extended_range: bool,
}

/// `repeats` times the reference's `iters` fixed steps from zero, every evaluation timed.
fn run_steps(
    problem: &MaxEntProblem<'_, hirl_mdp::DeterministicMdp>,
    iters: usize,
    lr: f64,
    repeats: usize,
) -> Result<Run> {
    let k = problem.n_features();
    let mut times = Vec::with_capacity(iters * repeats);
    let (mut grad_at_w0, mut w_final, mut stationary_at) = (Vec::new(), Vec::new(), Vec::new());
    let mut extended_range = false;
    // one untimed evaluation first, as the reference builds its solver before timing
    problem.evaluate(&vec![0.0; k])?;
    for _ in 0..repeats.max(1) {
        let mut w = vec![0.0; k];
        for it in 0..iters {
            let t0 = Instant::now();
            let e = problem.evaluate(&w)?;
            times.push(t0.elapsed().as_secs_f64());
            if it == 0 {
                grad_at_w0 = e.gradient.clone();
            }
            stationary_at = e.stationary_at.clone();
            extended_range |= e.extended_range.iter().any(|&x| x);
            for (wi, g) in w.iter_mut().zip(&e.gradient) {
                *wi += lr * g;
            }
        }
        w_final = w;
    }
    times.sort_by(f64::total_cmp);
    Ok(Run {
        median_s: times[times.len() / 2],
        grad_at_w0,
        w_final,
        fast_kernel: problem.uses_fast_kernel(),
        stationary_at,
        extended_range,
    })
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let out = out_dir(args.out.as_ref());
    let sizes: Vec<String> = args.sizes.iter().map(ToString::to_string).collect();
    let iters = args.iters.max(1).to_string();
    let mut script_args: Vec<&OsStr> = vec![OsStr::new("--sizes")];
    script_args.extend(sizes.iter().map(OsStr::new));
    script_args.extend([OsStr::new("--iters"), OsStr::new(&iters)]);
    let PeerRun {
        scratch,
        measured: peer,
        ..
    } = run_peer::<PeerFile>("maxent", &out, &script_args)?;

    let threads = std::thread::available_parallelism().map(usize::from).unwrap_or(1);
    let mut cases = Vec::new();
    for pc in &peer.cases {
        let path = scratch.join(&pc.problem);
        let text = std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?;
        let p = parse_table_problem(&text).with_context(|| path.display().to_string())?;
        let problem = MaxEntProblem::new(&p.model, &p.features, &p.demonstrations, &p.params())?;
        let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build();
        let all = pool(threads)?.install(|| run_steps(&problem, pc.reference_iterations, pc.lr, args.repeats))?;
        let one = pool(1)?.install(|| run_steps(&problem, pc.reference_iterations, pc.lr, args.repeats))?;
        let mut extra = serde_json::Map::new();
        extra.insert("n".into(), pc.n.into());
        extra.insert("states".into(), (pc.n * pc.n).into());
        extra.insert("features".into(), pc.grad_at_w0.len().into());
        extra.insert("horizon".into(), p.horizon.into());
        extra.insert("iterations_timed".into(), pc.reference_iterations.into());
        extra.insert("threads".into(), threads.into());
        extra.insert("ours_single_thread_s".into(), one.median_s.into());
        extra.insert("ratio_single_thread".into(), (pc.reference_s / one.median_s).into());
        extra.insert(
            "grad_at_w0_max_rel_diff".into(),
            max_rel_diff(&all.grad_at_w0, &pc.grad_at_w0).into(),
        );
        extra.insert("fast_kernel".into(), all.fast_kernel.into());
        extra.insert("extended_range".into(), all.extended_range.into());
        extra.insert(
            "stationary_at_last_iteration".into(),
            serde_json::to_value(&all.stationary_at)?,
        );
        extra.insert(
            "single_thread_identical".into(),
            (one.w_final == all.w_final && one.grad_at_w0 == all.grad_at_w0).into(),
        );
        cases.push(Case {
            case: pc.case.clone(),
            ours_s: all.median_s,
            reference_s: pc.reference_s,
            ratio: pc.reference_s / all.median_s,
            max_abs_diff: max_abs_diff(&all.w_final, &pc.w_final),
            extra,
        });
    }
    print_table(
        "MaxEnt IRL, seconds per iteration (K = 25, T = 200, 20 demonstrations; max abs diff: weights after the steps)",
        &cases,
    );
    println!("\n| case | hirl 1 thread s | ratio 1 thread | gradient at 0, max rel diff | threads |");
    println!("|---|---|---|---|---|");
    for c in &cases {
        println!(
            "| {} | {:.6} | {:.1} | {:.1e} | {} |",
            c.case,
            c.extra["ours_single_thread_s"].as_f64().unwrap_or(f64::NAN),
            c.extra["ratio_single_thread"].as_f64().unwrap_or(f64::NAN),
            c.extra["grad_at_w0_max_rel_diff"].as_f64().unwrap_or(f64::NAN),
            c.extra["threads"],
        );
    }
    let path = out.join("maxent.json");
    write_json(&path, &Comparison { cases })?;
    println!("\nwrote {}", path.display());
    Ok(())
}
