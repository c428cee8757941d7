//! `hirl partition`: the action-dependent partition of an MDP's states.

use crate::io::{load_mdp, print_json, read_text};
use anyhow::{Context, Result};
use hirl_mdp::StateId;
use hirl_partition::spec::OptionsSpec;
use hirl_partition::{Dynamics, PartitionParams, SubgoalOptions, build_partition};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `hirl partition`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The MDP: Gymnasium tabular JSON, the tabular RON spec, or a grid domain (a RON
    /// document `Grid(...)`, as in fixtures/domains/).
    #[arg(long, value_name = "FILE")]
    mdp: PathBuf,
    /// The options to partition for (JSON, or RON for a `.ron` file; see docs/formats.md).
    /// Without it the primitive actions serve as the options.
    #[arg(long, value_name = "FILE")]
    options: Option<PathBuf>,
    /// δ of equation 8 (≥ 0); 0 gives the exact stochastic bisimulation.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    delta: f64,
    /// ε of equation 9 (≥ 0): refine by rewards too. Without it the partition does not
    /// depend on the rewards.
    #[arg(long, allow_negative_numbers = true)]
    epsilon: Option<f64>,
    /// Discount of the multi-time models F, R (and of the sub-tasks of subgoal options).
    #[arg(long, default_value_t = 0.99, allow_negative_numbers = true)]
    gamma: f64,
}

#[derive(Serialize)]
struct Output {
    blocks: Vec<Vec<StateId>>,
    n_blocks: usize,
    stable: bool,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let params = PartitionParams {
        delta: args.delta,
        epsilon: args.epsilon,
    };
    params.check()?;
    let sub = SubgoalOptions::new(args.gamma);
    sub.check()?;
    let mdp = load_mdp(&args.mdp)?;
    let dynamics = match &args.options {
        None => Dynamics::with_primitives(&mdp, args.gamma)?,
        Some(path) => {
            let text = read_text(path)?;
            let spec = match path.extension().and_then(|e| e.to_str()) {
                Some(ext) if ext.eq_ignore_ascii_case("ron") => OptionsSpec::from_ron(&text),
                _ => OptionsSpec::from_json(&text),
            };
            let built = spec
                .and_then(|s| s.build(&mdp, &sub))
                .with_context(|| path.display().to_string())?;
            built.set.dynamics(&mdp, built.primitives)?
        }
    };
    let choices: Vec<usize> = (0..dynamics.n_choices()).collect();
    let result = build_partition(&dynamics, &choices, &params)?;
    let p = result.blocks.partition();
    print_json(&Output {
        blocks: p.blocks().to_vec(),
        n_blocks: p.n_blocks(),
        stable: result.stable,
    })
}
