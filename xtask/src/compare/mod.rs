//! `cargo xtask compare-peers WHAT`: the same problems through hirl and the references.

mod betweenness;
mod dijkstra;
mod maxent;
mod vi;

use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `compare-peers`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// What to compare.
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Value iteration against pymdptoolbox.
    Vi(vi::Args),
    /// Betweenness centrality against networkx.
    Betweenness(betweenness::Args),
    /// MaxEnt IRL iterations against the numpy reference.
    Maxent(maxent::Args),
    /// Dijkstra on the 100×100 cost grid against scipy's csgraph.dijkstra.
    Dijkstra(dijkstra::Args),
}

pub(crate) fn run(args: &Args) -> Result<()> {
    match &args.what {
        What::Vi(a) => vi::run(a),
        What::Betweenness(a) => betweenness::run(a),
        What::Maxent(a) => maxent::run(a),
        What::Dijkstra(a) => dijkstra::run(a),
    }
}

/// One row of a comparison, in the layout every `compare-peers` file shares.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Case {
    pub(crate) case: String,
    pub(crate) ours_s: f64,
    pub(crate) reference_s: f64,
    /// reference / ours: how many times faster hirl is.
    pub(crate) ratio: f64,
    pub(crate) max_abs_diff: f64,
    /// Anything else worth recording about the case.
    #[serde(flatten)]
    pub(crate) extra: serde_json::Map<String, serde_json::Value>,
}

/// The comparison file `target/experiments/compare-peers/WHAT.json`.
#[derive(Debug, Serialize)]
pub(crate) struct Comparison {
    pub(crate) cases: Vec<Case>,
}

/// Prints a comparison as a markdown table.
pub(crate) fn print_table(title: &str, cases: &[Case]) {
    println!("\n{title}\n");
    println!("| case | hirl s | reference s | ratio (reference / hirl) | max abs diff |");
    println!("|---|---|---|---|---|");
    for c in cases {
        println!(
            "| {} | {:.6} | {:.6} | {:.1} | {:.1e} |",
            c.case, c.ours_s, c.reference_s, c.ratio, c.max_abs_diff
        );
    }
}

/// The output directory of comparisons.
pub(crate) fn out_dir(out: Option<&PathBuf>) -> PathBuf {
    crate::output_dir(out, "compare-peers")
}
