//! The `hirl` command line: every capability of the workspace on the user's own files.
//!
//! Every subcommand reads files, writes JSON to stdout, and on bad input prints one line
//! `error: ...` to stderr and exits with status 2, never leaving a partial output file.

mod commands;
mod io;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Hierarchical reinforcement learning and hierarchical inverse reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "hirl", version, about, long_about = None)]
struct Cli {
    /// Worker threads for parallel solvers (default: all cores; at most 1024). Results do
    /// not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve a tabular MDP by value iteration.
    Solve(commands::solve::Args),
    /// Discover subgoals from a given or a learned policy (count metric, gradient ratio).
    Subgoals(commands::subgoals::Args),
    /// Partition the states of an MDP for its actions or options (δ-stable, ε-reward).
    Partition(commands::partition::Args),
    /// Learn reward weights from demonstrations by MaxEnt IRL.
    Irl(commands::irl::Args),
    /// Print the state sequences of a motion-capture recording (Motive CSV or C3D).
    Inspect(commands::inspect::Args),
    /// Navigation: learn a cost map from recorded walks (`learn`), plan paths on it (`plan`).
    Nav(commands::nav::Args),
    /// The whole model: train H1 and H2 on recordings with an H3 model, run it from a
    /// world state (`run`), or evaluate it by leave-one-out (`evaluate`).
    Hierarchy(commands::hierarchy::Args),
}

/// The most worker threads `--threads` accepts: more than the cores of any machine the
/// solvers run on, few enough that starting the pool cannot exhaust the system.
const MAX_THREADS: usize = 1024;

fn run(cli: Cli) -> anyhow::Result<()> {
    if let Some(n) = cli.threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        anyhow::ensure!(
            n <= MAX_THREADS,
            "--threads {n} is more than the limit of {MAX_THREADS}"
        );
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global()?;
    }
    match cli.command {
        Command::Solve(args) => commands::solve::run(&args),
        Command::Subgoals(args) => commands::subgoals::run(&args),
        Command::Partition(args) => commands::partition::run(&args),
        Command::Irl(args) => commands::irl::run(&args),
        Command::Inspect(args) => commands::inspect::run(&args),
        Command::Nav(args) => commands::nav::run(&args),
        Command::Hierarchy(args) => commands::hierarchy::run(&args),
    }
}

/// `text` on one line: line breaks as spaces, any other control or line-separator
/// character (from a file's bytes quoted in a message) escaped as `\u{..}`.
fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\n' => out.push(' '),
            c if c.is_control() || matches!(c, '\u{2028}' | '\u{2029}') => {
                out.push_str(&format!("\\u{{{:x}}}", u32::from(c)));
            }
            c => out.push(c),
        }
    }
    out
}

/// The message of a clap error up to its usage section, on one line.
fn one_line_clap_error(text: &str) -> String {
    let head = text.split("\n\n").next().unwrap_or(text);
    let head = head.strip_prefix("error: ").unwrap_or(head);
    head.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        let msg = info.to_string().replace('\n', " ");
        eprintln!("error: internal error: {msg}");
        std::process::exit(2);
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprintln!("error: no subcommand given (see `hirl --help`)");
                return ExitCode::from(2);
            }
            eprintln!("error: {}", one_line_clap_error(&e.to_string()));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&format!("{e:#}")));
            ExitCode::from(2)
        }
    }
}
