//! `hirl irl`: MaxEnt IRL on a problem file (the layout of the reference grid).

use crate::io::{print_json, read_text};
use anyhow::{Context, Result, bail};
use hirl_maxent::{
    ExponentiatedGradient, GradientAscent, Lbfgs, MaxEntProblem, Optimizer, Stopping, parse_table_problem,
};
use serde::Serialize;
use std::path::PathBuf;

/// The optimiser of `hirl irl` when no fixed step is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum OptimizerName {
    /// L-BFGS, unconstrained weights.
    Lbfgs,
    /// Exponentiated gradient with Kitani's step rule; weights stay > 0.
    ExponentiatedGradient,
}

/// Arguments of `hirl irl`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// The problem: next-state table, features, demonstrations, horizon (JSON; see
    /// docs/formats.md).
    #[arg(long, value_name = "FILE")]
    problem: PathBuf,
    /// Plain gradient ascent with this fixed step, as the reference (no early stop unless
    /// --tolerance is given).
    #[arg(long, value_name = "LR", allow_negative_numbers = true, conflicts_with = "optimizer")]
    fixed_step: Option<f64>,
    /// Updates at most (default 50 with --fixed-step, else 500).
    #[arg(long, value_name = "N")]
    iterations: Option<usize>,
    /// The optimiser without --fixed-step.
    #[arg(long, value_enum, default_value_t = OptimizerName::Lbfgs)]
    optimizer: OptimizerName,
    /// Converged when the gradient norm is at most this (default 1e-6; 0 with
    /// --fixed-step).
    #[arg(long, value_name = "G", allow_negative_numbers = true)]
    tolerance: Option<f64>,
    /// Every starting weight (default 0; 1 for exponentiated gradient, which needs > 0).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    initial_weight: Option<f64>,
}

#[derive(Serialize)]
struct Output {
    weights: Vec<f64>,
    iterations: usize,
    grad_norm: f64,
    log_likelihood: f64,
    converged: bool,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let fixed = args.fixed_step;
    let iterations = args.iterations.unwrap_or(if fixed.is_some() { 50 } else { 500 });
    let tolerance = args.tolerance.unwrap_or(if fixed.is_some() { 0.0 } else { 1e-6 });
    let stopping = Stopping {
        max_iterations: iterations,
        gradient_tolerance: tolerance,
        ll_tolerance: if fixed.is_some() {
            0.0
        } else {
            Stopping::default().ll_tolerance
        },
    };
    let optimizer = match (fixed, args.optimizer) {
        (Some(step), _) => Optimizer::GradientAscent(GradientAscent { step, stopping }),
        (None, OptimizerName::Lbfgs) => Optimizer::Lbfgs(Lbfgs {
            stopping,
            ..Lbfgs::default()
        }),
        (None, OptimizerName::ExponentiatedGradient) => Optimizer::ExponentiatedGradient(ExponentiatedGradient {
            stopping,
            ..ExponentiatedGradient::default()
        }),
    };
    match &optimizer {
        Optimizer::GradientAscent(o) => o.check()?,
        Optimizer::ExponentiatedGradient(o) => o.check()?,
        Optimizer::Lbfgs(o) => o.check()?,
    }
    let initial = args.initial_weight.unwrap_or(match optimizer {
        Optimizer::ExponentiatedGradient(_) => 1.0,
        _ => 0.0,
    });
    if !initial.is_finite() {
        bail!("--initial-weight must be finite, not {initial}");
    }
    let text = read_text(&args.problem)?;
    let display = args.problem.display().to_string();
    let p = parse_table_problem(&text).with_context(|| display.clone())?;
    let problem =
        MaxEntProblem::new(&p.model, &p.features, &p.demonstrations, &p.params()).with_context(|| display.clone())?;
    let theta0 = vec![initial; p.features.n_features()];
    let fit = optimizer.fit(&problem, &theta0).with_context(|| display)?;
    print_json(&Output {
        weights: fit.theta,
        iterations: fit.iterations,
        grad_norm: fit.grad_norm,
        log_likelihood: fit.evaluation.log_likelihood,
        converged: fit.converged,
    })
}
