//! `hirl subgoals`: subgoal discovery from a given or a learned policy.

use crate::io::{ModelFile, load_model, print_json, read_text};
use anyhow::{Context, Result, bail};
use hirl_gridworld::{Arm, GridState, GridWorld, Place};
use hirl_mdp::{
    ActionId, AnyPolicy, DeterministicPolicy, Mdp, QLearner, QLearning, StateId, StochasticPolicy, rng_stream,
};
use hirl_subgoals::{SubgoalDiscovery, SubgoalParams};
use rand::RngExt;
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How to learn the policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Learner {
    /// Tabular Q-learning (γ 0.99, α 0.1, ε-greedy with ε 0.1, episodes of at most
    /// 10 000 steps from uniformly drawn non-terminal states).
    QLearning,
}

/// Arguments of `hirl subgoals`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["policy", "learn"])))]
pub(crate) struct Args {
    /// The MDP: Gymnasium tabular JSON, the tabular RON spec, or a grid domain (a RON
    /// document `Grid(...)`, as in fixtures/domains/).
    #[arg(long, value_name = "FILE")]
    mdp: PathBuf,
    /// The policy, JSON: one action id (or null in terminal states) per state, one row of
    /// action probabilities per state, or an object with such a "policy" field (the
    /// output of `hirl solve`).
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    /// Learn the policy instead (seeded by --seed), then use its greedy policy.
    #[arg(long, value_enum, requires = "episodes")]
    learn: Option<Learner>,
    /// Episodes of learning.
    #[arg(long, value_name = "N")]
    episodes: Option<usize>,
    /// Monte Carlo discovery with N sampled paths; without it, the exhaustive method.
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// The threshold ρ > 1; without it, the mean plus two standard deviations of the
    /// ratios.
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    rho: Option<f64>,
    /// Seed of learning (stream 0) and sampling (stream 1).
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
}

#[derive(Serialize)]
struct Output {
    /// Subgoal state ids, increasing.
    subgoals: Vec<StateId>,
    /// Ratio of every state that has one.
    ratio: BTreeMap<u32, f64>,
    /// Sampled paths (0: exhaustive).
    samples: usize,
    /// The threshold used.
    rho: f64,
    /// `exhaustive` or `monte-carlo`.
    method: &'static str,
    /// Grid domains only: what each subgoal state is.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    subgoal_states: Vec<String>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    if let Some(rho) = args.rho {
        SubgoalParams::new(rho).check()?;
    }
    if args.samples == Some(0) {
        bail!("--samples must be at least 1");
    }
    if args.episodes == Some(0) {
        bail!("--episodes must be at least 1");
    }
    if args.episodes.is_some() && args.learn.is_none() {
        bail!("--episodes goes with --learn");
    }
    match load_model(&args.mdp)? {
        ModelFile::Grid(world) => {
            let describe = |s: StateId| describe(&world, s);
            discover(&world, args, &describe)
        }
        ModelFile::Table(mdp) => discover(&mdp, args, &|_| None),
    }
}

fn discover<M: Mdp>(model: &M, args: &Args, describe: &dyn Fn(StateId) -> Option<String>) -> Result<()> {
    let policy = match (&args.policy, args.learn) {
        (Some(path), _) => load_policy(path, model)?,
        (None, Some(Learner::QLearning)) => {
            learn(model, args.episodes.unwrap_or(1), args.seed).with_context(|| args.mdp.display().to_string())?
        }
        (None, None) => bail!("give --policy FILE or --learn q-learning"),
    };
    let d = SubgoalDiscovery::new(model, &policy, SubgoalParams::new(args.rho.unwrap_or(2.0)))?;
    let found = match args.samples {
        None => d.exhaustive()?,
        Some(n) => d.monte_carlo(n, &mut rng_stream(args.seed, 1))?,
    };
    let rho = args.rho.unwrap_or_else(|| found.spread_threshold(2.0));
    let found = found.with_rho(rho)?;
    let subgoals: Vec<StateId> = found.subgoals.iter().collect();
    print_json(&Output {
        subgoal_states: subgoals.iter().filter_map(|&s| describe(s)).collect(),
        subgoals,
        ratio: found
            .ratios
            .iter()
            .enumerate()
            .filter_map(|(s, r)| r.map(|r| (s as u32, r)))
            .collect(),
        samples: found.samples,
        rho,
        method: if args.samples.is_some() {
            "monte-carlo"
        } else {
            "exhaustive"
        },
    })
}

/// The greedy policy of Q-learning with exploring starts.
fn learn<M: Mdp>(model: &M, episodes: usize, seed: u64) -> Result<AnyPolicy> {
    let starts: Vec<StateId> = StateId::all(model.n_states())
        .filter(|&s| !model.is_terminal(s))
        .collect();
    if starts.is_empty() {
        bail!("every state of the model is terminal: nothing to learn");
    }
    let mut agent = QLearner::new(model, QLearning::default())?;
    let mut rng = rng_stream(seed, 0);
    for _ in 0..episodes {
        let s = starts[rng.random_range(0..starts.len())];
        agent.episode_from(s, &mut rng);
    }
    Ok(agent.q().greedy().into())
}

/// Reads a policy file (see `Args::policy`) and checks it against the model.
fn load_policy<M: Mdp>(path: &Path, model: &M) -> Result<AnyPolicy> {
    let text = read_text(path)?;
    let at = || path.display().to_string();
    let doc: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", at()))?;
    let table = match &doc {
        Value::Object(map) => map
            .get("policy")
            .with_context(|| format!("{}: an object needs a \"policy\" field", at()))?,
        other => other,
    };
    let Value::Array(rows) = table else {
        bail!("{}: the policy must be a list with one entry per state", at());
    };
    let n_actions = model.n_actions();
    let policy: AnyPolicy = if rows.iter().any(Value::is_array) {
        let mut probs = Vec::with_capacity(rows.len() * n_actions);
        for (s, row) in rows.iter().enumerate() {
            let Value::Array(row) = row else {
                bail!("{}: state {s}: a row of {n_actions} probabilities expected", at());
            };
            if row.len() != n_actions {
                bail!(
                    "{}: state {s}: {} probabilities, the MDP has {n_actions} actions",
                    at(),
                    row.len()
                );
            }
            for p in row {
                probs.push(
                    p.as_f64()
                        .with_context(|| format!("{}: state {s}: {p} is not a probability", at()))?,
                );
            }
        }
        if rows.len() != model.n_states() {
            bail!(
                "{}: the policy has {} states, the MDP {}",
                at(),
                rows.len(),
                model.n_states()
            );
        }
        StochasticPolicy::for_model(model, probs).with_context(at)?.into()
    } else {
        let actions = rows
            .iter()
            .enumerate()
            .map(|(s, a)| match a {
                Value::Null => Ok(None),
                _ => a
                    .as_u64()
                    .filter(|&a| (a as usize) < n_actions)
                    .map(|a| Some(ActionId::new(a as usize)))
                    .with_context(|| format!("{}: state {s}: {a} is not an action id below {n_actions}", at())),
            })
            .collect::<Result<Vec<_>>>()?;
        DeterministicPolicy::for_model(model, actions).with_context(at)?.into()
    };
    Ok(policy)
}

/// "floor f row r col c" (with the hand in pick-and-drop worlds) or a stairway step.
fn describe(world: &GridWorld, s: StateId) -> Option<String> {
    let state = world.state(s)?;
    let GridState::At { place, hand } = state else {
        return Some("delivered".to_owned());
    };
    let mut text = match place {
        Place::Cell(c) => format!("floor {} row {} col {}", c.floor, c.row, c.col),
        Place::Stair { stairway, step } => format!("stairway {stairway} step {step}"),
    };
    if world.layers() > 1 {
        let arm = if hand.arm == Arm::Open { "open" } else { "closed" };
        text += &format!(", arm {arm}, {}", if hand.holding { "holding" } else { "empty" });
    }
    Some(format!("{s}: {text}"))
}
