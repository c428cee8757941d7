//! `cargo xtask compare-peers vi`: value iteration against pymdptoolbox.

use super::{Case, Comparison, out_dir, print_table};
use crate::peers::{PeerRun, run_peer};
use crate::util::{median_time, write_json};
use anyhow::Result;
use hirl_mdp::{DeterministicMdp, Mdp, StateId, ValueIteration, parse_json};
use serde::Deserialize;
use std::ffi::OsStr;
use std::path::PathBuf;

/// Arguments of `compare-peers vi`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Grid sizes N (N × N, 8-connected).
    #[arg(long, num_args = 1.., default_values_t = [32, 100, 316])]
    sizes: Vec<usize>,
    /// Timed repetitions per case (median reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Output directory (default target/experiments/compare-peers).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Deserialize)]
struct PeerFile {
    gamma: f64,
    threshold: f64,
    cases: Vec<PeerCase>,
}

#[derive(Deserialize)]
struct PeerCase {
    case: String,
    reference_s: f64,
    reference_iterations: usize,
    values: Vec<f64>,
    problem: Option<GridProblem>,
}

#[derive(Deserialize)]
struct GridProblem {
    n_states: usize,
    n_actions: usize,
    goal: usize,
    next_state: Vec<u32>,
    reward: Vec<f64>,
}

impl GridProblem {
    /// The grid as a deterministic model: reward `-cost[s]` for every action of `s`, the
    /// goal terminal (pymdptoolbox's absorbing zero-reward goal), obstacles stay in place
    /// with reward 0.
    fn to_mdp(&self) -> Result<DeterministicMdp> {
        let next = self.next_state.iter().map(|&x| StateId(x)).collect();
        let reward = (0..self.n_states * self.n_actions)
            .map(|k| self.reward[k / self.n_actions])
            .collect();
        let mut terminal = vec![false; self.n_states];
        terminal[self.goal] = true;
        Ok(DeterministicMdp::new(self.n_actions, next, reward, terminal)?)
    }
}

fn solve_timed<M: Mdp>(
    mdp: &M,
    vi: &ValueIteration,
    repeats: usize,
    threads: usize,
) -> Result<(f64, hirl_mdp::ValueSolution)> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let (t, sol) = pool.install(|| median_time(repeats, || vi.solve(mdp)));
    Ok((t, sol?))
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let out = out_dir(args.out.as_ref());
    let sizes: Vec<String> = args.sizes.iter().map(ToString::to_string).collect();
    let repeats = args.repeats.to_string();
    let mut script_args: Vec<&OsStr> = vec![OsStr::new("--sizes")];
    script_args.extend(sizes.iter().map(OsStr::new));
    script_args.extend([OsStr::new("--repeats"), OsStr::new(&repeats)]);
    let PeerRun {
        peers, measured: peer, ..
    } = run_peer::<PeerFile>("vi", &out, &script_args)?;

    // the same stopping threshold as pymdptoolbox's span rule, applied to the stricter
    // sup-norm residual
    let vi = ValueIteration::new(peer.gamma)
        .epsilon(peer.threshold)
        .max_iterations(1_000_000);
    let threads = std::thread::available_parallelism().map(usize::from).unwrap_or(1);
    let mut cases = Vec::new();
    for pc in &peer.cases {
        let (ours_s, ours_1_s, sol) = match &pc.problem {
            None => {
                let text = std::fs::read_to_string(peers.join("envs").join(format!("{}.json", pc.case)))?;
                let mdp = parse_json(&text)?;
                let reps = args.repeats.max(20);
                let (t, sol) = solve_timed(&mdp, &vi, reps, threads)?;
                let (t1, _) = solve_timed(&mdp, &vi, reps, 1)?;
                (t, t1, sol)
            }
            Some(grid) => {
                let mdp = grid.to_mdp()?;
                let (t, sol) = solve_timed(&mdp, &vi, args.repeats, threads)?;
                let (t1, _) = solve_timed(&mdp, &vi, args.repeats, 1)?;
                (t, t1, sol)
            }
        };
        let max_abs_diff = sol
            .values
            .iter()
            .zip(&pc.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let mut extra = serde_json::Map::new();
        extra.insert("ours_iterations".into(), sol.iterations.into());
        extra.insert("reference_iterations".into(), pc.reference_iterations.into());
        extra.insert("threads".into(), threads.into());
        extra.insert("ours_single_thread_s".into(), ours_1_s.into());
        extra.insert("ratio_single_thread".into(), (pc.reference_s / ours_1_s).into());
        cases.push(Case {
            case: pc.case.clone(),
            ours_s,
            reference_s: pc.reference_s,
            ratio: pc.reference_s / ours_s,
            max_abs_diff,
            extra,
        });
    }
    print_table(
        "value iteration, γ 0.99 (hirl: sup-norm residual ≤ pymdptoolbox's span threshold)",
        &cases,
    );
    println!("\n| case | hirl iterations | pymdptoolbox iterations | hirl 1 thread s | ratio 1 thread |");
    println!("|---|---|---|---|---|");
    for c in &cases {
        println!(
            "| {} | {} | {} | {:.6} | {:.1} |",
            c.case,
            c.extra["ours_iterations"],
            c.extra["reference_iterations"],
            c.extra["ours_single_thread_s"],
            c.extra["ratio_single_thread"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let path = out.join("vi.json");
    write_json(&path, &Comparison { cases })?;
    println!("\nwrote {}", path.display());
    Ok(())
}
