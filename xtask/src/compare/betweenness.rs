//! `cargo xtask compare-peers betweenness`: Brandes betweenness against networkx.

use super::{Case, Comparison, out_dir, print_table};
use crate::peers::run_peer;
use crate::util::{median_time, write_json};
use anyhow::Result;
use hirl_subgoals::{TransitionGraph, betweenness};
use serde::Deserialize;
use std::ffi::OsStr;
use std::path::PathBuf;

/// Arguments of `compare-peers betweenness`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Sides N of the N × N two-room grids (besides the 10 × 6 two-room layout).
    #[arg(long, num_args = 0.., default_values_t = [20, 40])]
    sides: Vec<usize>,
    /// Timed repetitions per case (median reported).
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
    reference_s: f64,
    nodes: Vec<[usize; 2]>,
    edges: Vec<[usize; 2]>,
    values: Vec<f64>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let out = out_dir(args.out.as_ref());
    let sides: Vec<String> = args.sides.iter().map(ToString::to_string).collect();
    let repeats = args.repeats.to_string();
    let mut script_args: Vec<&OsStr> = vec![OsStr::new("--sides")];
    script_args.extend(sides.iter().map(OsStr::new));
    script_args.extend([OsStr::new("--repeats"), OsStr::new(&repeats)]);
    let peer: PeerFile = run_peer("betweenness", &out, &script_args)?.measured;
    let mut cases = Vec::new();
    for pc in &peer.cases {
        // networkx's undirected edges, read in both directions
        let edges: Vec<(usize, usize)> = pc.edges.iter().flat_map(|&[a, b]| [(a, b), (b, a)]).collect();
        let graph = TransitionGraph::from_edges(pc.nodes.len(), &edges)?;
        let (ours_s, values) = median_time(args.repeats.max(5), || betweenness(&graph));
        let max_abs_diff = values
            .iter()
            .zip(&pc.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let mut extra = serde_json::Map::new();
        extra.insert("nodes".into(), pc.nodes.len().into());
        extra.insert("edges".into(), pc.edges.len().into());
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
        "betweenness centrality, exact, normalised (hirl Brandes vs networkx)",
        &cases,
    );
    let path = out.join("betweenness.json");
    write_json(&path, &Comparison { cases })?;
    println!("\nwrote {}", path.display());
    Ok(())
}
