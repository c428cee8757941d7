//! `hirl solve`: value iteration on a tabular MDP.

use crate::io::{load_mdp, print_json};
use anyhow::{Context, Result};
use hirl_mdp::{ActionId, ValueIteration, q_values};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `hirl solve`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The MDP: Gymnasium tabular JSON, the tabular RON spec, or a grid domain (a RON
    /// document `Grid(...)`, as in fixtures/domains/).
    #[arg(long, value_name = "FILE")]
    mdp: PathBuf,
    /// Discount factor, in [0, 1].
    #[arg(long, default_value_t = 0.99, allow_negative_numbers = true)]
    gamma: f64,
    /// Stop when the sup-norm residual is at most this.
    #[arg(long, default_value_t = 1e-8, allow_negative_numbers = true)]
    epsilon: f64,
    /// Give up after this many sweeps (reported as "converged": false).
    #[arg(long, default_value_t = 100_000)]
    max_iterations: usize,
}

#[derive(Serialize)]
struct Output {
    values: Vec<f64>,
    policy: Vec<Option<ActionId>>,
    q: Vec<Vec<Option<f64>>>,
    iterations: usize,
    residual: f64,
    converged: bool,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let solver = ValueIteration::new(args.gamma)
        .epsilon(args.epsilon)
        .max_iterations(args.max_iterations);
    solver.check()?;
    let mdp = load_mdp(&args.mdp)?;
    let sol = solver.solve(&mdp).with_context(|| args.mdp.display().to_string())?;
    let q = q_values(&mdp, &sol.values, args.gamma).to_rows();
    print_json(&Output {
        values: sol.values,
        policy: sol.policy.actions().to_vec(),
        q,
        iterations: sol.iterations,
        residual: sol.residual,
        converged: sol.converged,
    })
}
