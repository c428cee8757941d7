//! `cargo xtask`: the workspace's experiments, peer comparisons and checks.
//!
//! - `cargo xtask experiment NAME [--seed S] [--out DIR]` reproduces an experiment of the
//!   documents and writes `report.md`, `metrics.json` and figures to
//!   `target/experiments/NAME/`;
//! - `cargo xtask compare-peers WHAT` runs the same problems through hirl and the Python
//!   references of `../shared/peers` in one run and prints the ratios;
//! - `cargo xtask check-architecture` checks `docs/ARCHITECTURE.md` and the layering
//!   against the crates;
//! - `cargo xtask demos --seed S --out DIR` writes a synthetic dataset of the 16 tasks.

mod arch;
mod compare;
mod demos;
mod experiments;
mod peers;
#[allow(dead_code)] // drawn by the experiments as they are added
mod plot;
mod util;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "cargo xtask", about = "Experiments, peer comparisons and checks of hirl")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Reproduce one experiment of the documents.
    Experiment(experiments::Args),
    /// Run hirl and the Python references on the same problems, in one run.
    ComparePeers(compare::Args),
    /// Check docs/ARCHITECTURE.md and the crate layering.
    CheckArchitecture,
    /// Write a synthetic dataset of the 16 tasks (Motive CSV and a manifest).
    Demos(demos::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: Result<()> = match cli.command {
        Command::Experiment(args) => experiments::run(&args),
        Command::ComparePeers(args) => compare::run(&args),
        Command::CheckArchitecture => arch::check(&util::workspace_root()).map(|report| println!("{report}")),
        Command::Demos(args) => demos::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            std::process::ExitCode::from(2)
        }
    }
}

/// Where an output directory goes: `--out DIR`, or `target/experiments/NAME`.
fn output_dir(out: Option<&PathBuf>, name: &str) -> PathBuf {
    out.cloned()
        .unwrap_or_else(|| util::workspace_root().join("target").join("experiments").join(name))
}
