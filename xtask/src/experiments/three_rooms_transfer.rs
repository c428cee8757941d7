//! `three-rooms-transfer`: options and partitions from the first task of the stairway
//! world, then new tasks learned three ways (sections IV–VI of the subgoal paper).
//!
//! The first task (the marks of `three_rooms.ron`) is learned by Q-learning as in the
//! `three-rooms` experiment; subgoals are discovered on its greedy policy by Monte Carlo
//! sampling; one option per subgoal is learned off-line; phase 1 of the partitioning
//! runs on the first task. Then new tasks (object and drop cells drawn at random, same
//! start) are learned by (a) flat Q-learning, (b) SMDP Q-learning with the options added
//! to the primitive actions, and (c) the learner on the partition space with refinement
//! of `hirl-partition`. Every learner counts the primitive steps it takes, option steps
//! included; work done on the model (options, their models, the partitions, the
//! refinement's splits, the evaluation of greedy policies for the curves) takes no steps.
//!
//! "Near-optimal" is measured from the worst value a policy can have (−1 per step
//! forever, `V_min = −1/(1−γ)`): the greedy policy is near-optimal once
//! `V − V_min ≥ (1 − 0.05)(V* − V_min)` at the start. A plain `|V − V*| ≤ 0.05 |V*|` is
//! meaningless here, because `V*` at the start is close to 0 for tasks whose object and
//! drop cells are near the start.
//!
//! For trials, the environment variable `THREE_ROOMS_TRANSFER_TRIAL` shrinks or changes
//! the settings, as comma-separated `key=value` pairs among `tasks`, `seeds`, `episodes`,
//! `initial_q` (`model` or a number), the partition's `delta`, `epsilon` and
//! `epsilon_p` (non-negative numbers), `piece_values` (`parent` or `states`, see
//! [`PieceValues`]) and `subgoal_hands` (`discovered`: options to the discovered states;
//! `all`: to their places with each of the four hands), `first_task` (`pick_and_drop`: the
//! map's task; `navigate`: from the start to the drop cell without the arm, the paper's
//! "move from a fixed starting location to a particular goal point", see
//! [`FirstTaskKind`]), `tighten` (`0` or `1`, see
//! `PartitionLearning::tighten`), `primitive_rewards` (`0` or `1`: phase 2 also
//! ε-homogeneous in the primitive actions' rewards), `learning_rate` (the constant step size of all three
//! learners) and `alpha_exponent` (in `(0.5, 1]`: step sizes `1/n^ω` per entry instead of
//! the constant, for all three), for example
//! `THREE_ROOMS_TRANSFER_TRIAL=tasks=20,seeds=3,episodes=3000,initial_q=model`; the pairs
//! are recorded in `config.json` (`trial`). The reported figures use none.

use super::Context;
use super::subgoal_common::{Learning, domain, learn, num, quantile};
use crate::plot::{self, LineChart, Series};
use anyhow::{Result, bail};
use hirl_gridworld::{Cell, GridAction, GridState, GridWorld, Hand, Place, Task};
use hirl_mdp::{
    Choice, LearningRate, Mdp, OptionId, QLearner, QLearning, Smdp, SmdpExploration, SmdpQLearner, StateId, StateSet,
    ValueIteration, rng_stream,
};
use hirl_partition::{
    AbstractSmdp, CanonicalPartition, Disagreement, Dynamics, Exploration, OptionSet, PartitionLearner,
    PartitionLearning, Phase1, PieceValues, SubgoalOptions, choice_indices, evaluate_choices, expected_value, refine,
    reward_refinement, split_by_rewards,
};
use hirl_subgoals::{SubgoalDiscovery, SubgoalParams};
use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;

/// The three learners, in the order they are reported.
const LEARNERS: [&str; 3] = ["flat", "options", "partition"];

/// Everything the experiment does, resolved (written to `config.json`).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Settings {
    /// The seed of every random choice.
    seed: u64,
    /// Discount of the new tasks, the options and the partitions.
    gamma: f64,
    /// Q-learning of the first task (as in `three-rooms`, stream 0).
    first_task: Learning,
    /// ρ = mean + `spread` standard deviations of the exhaustive ratios.
    spread: f64,
    /// Monte Carlo paths of the subgoal discovery (stream 1).
    mc_samples: usize,
    /// Which task the subgoals are discovered on.
    first_task_kind: FirstTaskKind,
    /// Whether the options go to the discovered states themselves or to their places
    /// with every hand.
    subgoal_hands: SubgoalHands,
    /// New tasks (object and drop cells drawn from stream 2).
    tasks: usize,
    /// Learning seeds per task.
    seeds: usize,
    /// Episodes per learning run.
    episodes: usize,
    /// Shared by the three learners.
    learner: LearnerSettings,
    /// Of the partition learner and the partitions.
    partition: PartitionSettings,
    /// "near-optimal": within this fraction of `V* − V_min` of the optimal value.
    near_optimal_fraction: f64,
    /// The greedy policy is evaluated after every `eval_every`-th episode (and the last).
    eval_every: usize,
    /// Tolerance of the policy evaluations behind the learning curves.
    evaluation_tolerance: f64,
    /// Episodes averaged per point of the return figure.
    smoothing: usize,
    /// How learning runs get their random numbers.
    rng_streams: &'static str,
    /// The `THREE_ROOMS_TRANSFER_TRIAL` overrides applied, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    trial: Option<String>,
}

/// Where every Q entry of the three learners starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum InitialQ {
    /// The same value for every entry.
    Constant(f64),
    /// `Q₀(s, c) = R(s, c)`, the expected discounted reward of executing choice `c` once
    /// from `s` with the future taken as 0: the expected immediate reward of a primitive,
    /// the multi-time model's reward (eq. 2) of an option; for the partition learner the
    /// mean of `R(s, c)` over a block's states.
    Model,
}

/// The task whose learned policy the subgoals are discovered on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum FirstTaskKind {
    /// The pick-and-drop task of the map's marks (start, object, drop cell).
    PickAndDrop,
    /// As the subgoal paper's section VI words it, "move from a fixed starting location to
    /// a particular goal point": navigation from the map's start to its drop cell on the
    /// same layout, dynamics and rewards without the arm (one state per place). Its
    /// subgoals are places; an option goes to such a place with the empty closed hand
    /// (`subgoal_hands=discovered`) or with every hand (`all`).
    Navigate,
}

/// Which states the options go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum SubgoalHands {
    /// The discovered subgoal states.
    Discovered,
    /// The places of the discovered subgoals, each with all four hands.
    All,
}

/// Exploration and step sizes, the same for the three learners.
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct LearnerSettings {
    learning_rate: f64,
    /// With `Some(ω)`, the step size of an entry's n-th update is `1/n^ω` instead of
    /// `learning_rate` (`LearningRate::Visits`).
    alpha_exponent: Option<f64>,
    exploration: f64,
    initial_q: InitialQ,
    max_steps: usize,
}

/// The partitions (δ of eq. 8, ε of eq. 9) and the refinement of the partition learner.
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct PartitionSettings {
    delta: f64,
    epsilon: f64,
    epsilon_p: f64,
    min_visits: u32,
    warmup_steps: u64,
    explore: Exploration,
    disagreement: Disagreement,
    piece_values: PieceValues,
    tighten: bool,
    /// Whether phase 2 also makes the blocks ε-homogeneous in the rewards of the primitive
    /// actions (the refinement after it stays the options'): a block then never lumps a
    /// state where Drop delivers with one where it does not.
    primitive_rewards: bool,
}

impl Settings {
    /// The reported configuration.
    pub(crate) fn full(seed: u64) -> Self {
        Self {
            seed,
            gamma: 0.99,
            first_task: super::three_rooms::first_task_learning(),
            spread: 2.0,
            mc_samples: 1000,
            first_task_kind: FirstTaskKind::PickAndDrop,
            subgoal_hands: SubgoalHands::Discovered,
            tasks: 20,
            seeds: 10,
            episodes: 10_000,
            learner: LearnerSettings {
                learning_rate: 0.1,
                alpha_exponent: None,
                exploration: 0.1,
                initial_q: InitialQ::Model,
                max_steps: 2000,
            },
            partition: PartitionSettings {
                delta: 0.4,
                epsilon: 3.0,
                epsilon_p: 0.03,
                min_visits: 10,
                warmup_steps: 2000,
                explore: Exploration::Primitives,
                disagreement: Disagreement::SameState,
                piece_values: PieceValues::Parent,
                tighten: false,
                primitive_rewards: false,
            },
            near_optimal_fraction: 0.05,
            eval_every: 10,
            evaluation_tolerance: 1e-3,
            smoothing: 50,
            rng_streams: "first task 0, subgoal sampling 1, task cells 2, run (task t, seed k, learner l) \
                          10000 + 3 (t · seeds + k) + l",
            trial: None,
        }
    }

    /// The least start value of a near-optimal policy on a task whose optimal start value
    /// is `v_star` (see [`near_optimal_floor`]).
    fn near_optimal_floor(&self, v_star: f64) -> f64 {
        near_optimal_floor(v_star, worst_value(self.gamma), self.near_optimal_fraction)
    }

    /// Applies the `key=value` overrides of `THREE_ROOMS_TRANSFER_TRIAL` (see the module
    /// documentation).
    fn with_trial(mut self, spec: &str) -> Result<Self> {
        for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((key, value)) = pair.split_once('=') else {
                bail!("trial setting {pair:?} is not key=value");
            };
            let count = || -> Result<usize> {
                match value.parse::<usize>() {
                    Ok(n) if n > 0 => Ok(n),
                    _ => bail!("trial setting {key} must be a positive integer, not {value:?}"),
                }
            };
            // a number for which `ok` holds, `what` saying which
            let number = |ok: fn(f64) -> bool, what: &str| -> Result<f64> {
                match value.parse::<f64>() {
                    Ok(x) if ok(x) => Ok(x),
                    _ => bail!("trial setting {key} must be {what}, not {value:?}"),
                }
            };
            let non_negative = || number(|x| x.is_finite() && x >= 0.0, "a non-negative number");
            match key {
                "delta" => self.partition.delta = non_negative()?,
                "epsilon" => self.partition.epsilon = non_negative()?,
                "epsilon_p" => self.partition.epsilon_p = non_negative()?,
                "piece_values" => {
                    self.partition.piece_values = one_of(
                        key,
                        value,
                        &[("parent", PieceValues::Parent), ("states", PieceValues::States)],
                    )?
                }
                "subgoal_hands" => {
                    self.subgoal_hands = one_of(
                        key,
                        value,
                        &[("discovered", SubgoalHands::Discovered), ("all", SubgoalHands::All)],
                    )?
                }
                "first_task" => {
                    self.first_task_kind = one_of(
                        key,
                        value,
                        &[
                            ("pick_and_drop", FirstTaskKind::PickAndDrop),
                            ("navigate", FirstTaskKind::Navigate),
                        ],
                    )?
                }
                "tighten" => {
                    self.partition.tighten = one_of(
                        key,
                        value,
                        &[("0", false), ("false", false), ("1", true), ("true", true)],
                    )?
                }
                "primitive_rewards" => {
                    self.partition.primitive_rewards = one_of(
                        key,
                        value,
                        &[("0", false), ("false", false), ("1", true), ("true", true)],
                    )?
                }
                "learning_rate" => self.learner.learning_rate = number(|x| x > 0.0 && x <= 1.0, "in (0, 1]")?,
                "alpha_exponent" => self.learner.alpha_exponent = Some(number(|x| x > 0.5 && x <= 1.0, "in (0.5, 1]")?),
                "tasks" => self.tasks = count()?,
                "seeds" => self.seeds = count()?,
                "episodes" => self.episodes = count()?,
                "initial_q" => {
                    self.learner.initial_q = match value {
                        "model" => InitialQ::Model,
                        v => match v.parse::<f64>() {
                            Ok(q) if q.is_finite() => InitialQ::Constant(q),
                            _ => bail!("trial setting initial_q must be \"model\" or a number, not {v:?}"),
                        },
                    }
                }
                _ => bail!(
                    "unknown trial setting {key:?} (tasks, seeds, episodes, initial_q, delta, epsilon, epsilon_p, \
                     piece_values, subgoal_hands, first_task, tighten, primitive_rewards, learning_rate, \
                     alpha_exponent)"
                ),
            }
        }
        self.trial = Some(spec.to_string());
        Ok(self)
    }
}

/// The value `options` pairs with the word `value`, else an error naming trial setting
/// `key` and the words it takes.
fn one_of<T: Copy>(key: &str, value: &str, options: &[(&str, T)]) -> Result<T> {
    match options.iter().find(|(word, _)| *word == value) {
        Some(&(_, t)) => Ok(t),
        None => {
            let words: Vec<&str> = options.iter().map(|(w, _)| *w).collect();
            bail!("trial setting {key} must be one of {words:?}, not {value:?}")
        }
    }
}

/// The first task's results that the new tasks build on.
struct Prepared {
    world: GridWorld,
    options: OptionSet,
    phase1: CanonicalPartition,
    d1: Dynamics,
}

/// What the first task cost and produced (reported).
#[derive(Debug, Clone, Serialize)]
struct FirstTask {
    q_learning_steps: u64,
    policy_value_start: f64,
    optimal_value_start: f64,
    rho: f64,
    subgoals_exhaustive: usize,
    subgoals_mc: usize,
    mc_equals_exhaustive: bool,
    mc_paths: usize,
    subgoals: Vec<SubgoalRow>,
    options: usize,
    phase1_blocks: usize,
}

#[derive(Debug, Clone, Serialize)]
struct SubgoalRow {
    state: StateId,
    place: String,
    arm_open: bool,
    holding: bool,
    ratio: f64,
    initiation_first_task: usize,
}

/// One new task, ready to learn.
struct NewTask {
    spec: TaskSpec,
    model: GridWorld,
    options: OptionSet,
    partition: hirl_mdp::Partition,
    v_star: Vec<f64>,
    /// The choice models of the primitives and the options (for the learners' initial
    /// values and the greedy policies' evaluations), built once per task.
    dynamics: Dynamics,
}

#[derive(Debug, Clone, Serialize)]
struct TaskSpec {
    index: usize,
    object: Cell,
    drop: Cell,
    optimal_value_start: f64,
    /// Whether the options' transitions were those of the first task (phase 1 reused).
    phase1_reused: bool,
    phase1_blocks: usize,
    /// Blocks after phase 2 for the task's rewards (the partition learner's start).
    initial_blocks: usize,
    /// States that left the options' initiation sets in this task, summed over options.
    options_dropped_starts: usize,
    /// What partitions of this task allow at best, for a grid of tolerances.
    ceilings: Vec<Ceiling>,
    /// What the blocks (c) starts from allow at best.
    start_ceiling: StartCeiling,
    /// Whether no policy constant on the blocks (c) starts from can deliver
    /// ([`delivery_locked`]).
    delivery_locked: bool,
}

/// Whether a partition locks delivery out for every policy constant on its blocks. Only
/// Drop in the state "drop cell, arm open, holding" delivers, and no move leaves or enters
/// that state (a load is carried only in a closed hand: a move with a loaded open arm
/// leaves the agent in place): a decision is taken there only after OpenArm in "drop cell, arm closed, holding" or at
/// the end of an option. Where the two states share a block and no option ends in the open
/// one, the block's one choice is either OpenArm, which repeats in the open state as a
/// no-op for ever, or not OpenArm, which never opens the arm there.
fn delivery_locked(model: &GridWorld, dynamics: &Dynamics, partition: &hirl_mdp::Partition) -> Result<bool> {
    let Task::PickAndDrop { drop, .. } = *model.task() else {
        return Ok(false);
    };
    let at = |hand: Hand| {
        model
            .state_id(GridState::At {
                place: Place::Cell(drop),
                hand,
            })
            .ok_or_else(|| anyhow::anyhow!("the drop cell {drop} has no state"))
    };
    let (closed, open) = (at(Hand::ALL[3])?, at(Hand::ALL[2])?);
    let options_end_there = dynamics
        .choices()
        .iter()
        .filter(|m| matches!(m.choice(), Choice::Option(_)))
        .any(|m| StateId::all(dynamics.n_states()).any(|s| m.row(s).iter().any(|&(x, _)| x == open)));
    Ok(partition.block_of(closed) == partition.block_of(open) && !options_end_there)
}

/// What one partition allows at best, without learning: the optimal policy of its abstract
/// SMDP (every block offering every choice, primitive or option, that all its states can
/// start; models averaged uniformly over the block's states), lifted to the states and
/// evaluated exactly at the start.
#[derive(Debug, Clone, Serialize)]
struct Ceiling {
    /// The choices phases 1 and 2 made the partition stable for: `options` (as the
    /// partition learner starts), `options_and_arm` (the options and the four arm actions,
    /// which do not move but see the object and drop cells) or `primitives` (the task's
    /// own actions).
    stable_for: &'static str,
    delta: f64,
    epsilon: f64,
    blocks: usize,
    /// `V*(start) − V^π(start)` of the lifted abstract optimum.
    loss_start: f64,
    near_optimal: bool,
    /// The same for the best block policy [`best_blockwise`] finds.
    blockwise_loss_start: f64,
    blockwise_near_optimal: bool,
}

/// [`Ceiling`] of the partition the learner starts from, and beside it the loss of the best
/// policy constant on its blocks that block-wise policy iteration finds
/// ([`best_blockwise`]).
#[derive(Debug, Clone, Serialize)]
struct StartCeiling {
    blocks: usize,
    loss_start: f64,
    near_optimal: bool,
    improved_loss_start: f64,
}

/// The optimal policy of `smdp`, lifted to the states, and its exact value at `start`
/// (evaluated afresh to `CEILING_TOLERANCE`).
fn lifted_optimum(
    dynamics: &Dynamics,
    smdp: &AbstractSmdp,
    start: &[(StateId, f64)],
) -> Result<(Vec<Option<usize>>, f64)> {
    let solution = smdp.value_iteration(1e-10, 1_000_000)?;
    if !solution.converged {
        bail!(
            "value iteration on an abstract SMDP did not converge (residual {})",
            solution.residual
        );
    }
    let value =
        StartValue::new(dynamics, start.to_vec(), CEILING_TOLERANCE).evaluate(&smdp.lift_policy(&solution.policy))?;
    Ok((solution.policy, value))
}

/// [`StartCeiling`] of `partition`, every block offering every choice all its states can
/// start.
fn start_ceiling(
    dynamics: &Dynamics,
    partition: &hirl_mdp::Partition,
    model: &GridWorld,
    v_star: &[f64],
    settings: &Settings,
) -> Result<StartCeiling> {
    let start = model.initial_distribution();
    let v_star_start = expected_value(v_star, &start);
    let every: Vec<usize> = (0..dynamics.n_choices()).collect();
    let smdp = AbstractSmdp::new(dynamics, partition, &every)?;
    let (policy, value) = lifted_optimum(dynamics, &smdp, &start)?;
    let improved = best_blockwise(dynamics, &smdp, &start, policy, v_star)?;
    Ok(StartCeiling {
        blocks: partition.n_blocks(),
        loss_start: v_star_start - value,
        near_optimal: value >= settings.near_optimal_floor(v_star_start),
        improved_loss_start: v_star_start - improved,
    })
}

/// The tolerances of the ceiling grid: every δ with every ε.
const CEILING_DELTAS: [f64; 4] = [0.0, 0.1, 0.2, 0.4];
const CEILING_EPSILONS: [f64; 4] = [0.0, 0.5, 1.0, 3.0];
/// Residual at which the ceilings' policy evaluations stop.
const CEILING_TOLERANCE: f64 = 1e-6;

/// The discounted occupancy of the decision states under the state policy `policy` from
/// `start`: `d = d₀ + F_πᵀ d`.
fn occupancy(dynamics: &Dynamics, policy: &[Option<usize>], start: &[(StateId, f64)]) -> Vec<f64> {
    let n = dynamics.n_states();
    let terminal = dynamics.terminal();
    let mut d = vec![0.0; n];
    let mut next = vec![0.0; n];
    for _ in 0..1_000_000 {
        next.iter_mut().for_each(|x| *x = 0.0);
        for &(s, p) in start {
            next[s.index()] += p;
        }
        for s in StateId::all(n) {
            let w = d[s.index()];
            if w == 0.0 || terminal.contains(s) {
                continue;
            }
            if let Some(c) = policy[s.index()] {
                for &(x, f) in dynamics.choice(c).row(s) {
                    next[x.index()] += w * f;
                }
            }
        }
        let change = d.iter().zip(&next).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        std::mem::swap(&mut d, &mut next);
        if change <= 1e-12 {
            break;
        }
    }
    d
}

/// One block-wise improvement step: every non-terminal block of `smdp` takes the choice
/// (among those all its states can start) with the largest `Σ_{s∈B} d(s) Q(s, c)`, where
/// `d` is the occupancy under the state policy `policy` and `Q(s, c) = R(s, c) + Σ F(x|s, c)
/// values(x)`; `current` (if any) wins ties.
fn block_step(
    dynamics: &Dynamics,
    smdp: &AbstractSmdp,
    start: &[(StateId, f64)],
    policy: &[Option<usize>],
    values: &[f64],
    current: Option<&[Option<usize>]>,
) -> Vec<Option<usize>> {
    let d = occupancy(dynamics, policy, start);
    (0..smdp.n_blocks())
        .map(|b| {
            let block = hirl_mdp::BlockId::new(b);
            if smdp.is_terminal(block) {
                return None;
            }
            let states = smdp.states(block);
            let score = |c: usize| -> f64 {
                let m = dynamics.choice(c);
                states.iter().map(|&s| d[s.index()] * m.backup(s, values)).sum()
            };
            let mut best: Option<(usize, f64)> = current.and_then(|p| p[b]).map(|c| (c, score(c)));
            for choice in smdp.choices(block) {
                let q = score(choice.choice);
                if best.is_none_or(|(_, top)| q > top + 1e-12) {
                    best = Some((choice.choice, q));
                }
            }
            best.map(|(c, _)| c)
        })
        .collect()
}

/// Block-wise policy iteration on the original MDP: evaluate the lifted `block_policy` on
/// every state and apply [`block_step`] with its values and occupancy, until no block
/// changes or for at most `IMPROVE_ROUNDS` rounds. A policy constant on blocks is not
/// improved monotonically by this rule, so the best start value seen is returned.
fn improve_blockwise(
    dynamics: &Dynamics,
    smdp: &AbstractSmdp,
    start: &[(StateId, f64)],
    mut block_policy: Vec<Option<usize>>,
) -> Result<f64> {
    let mut best = f64::NEG_INFINITY;
    let mut warm: Option<Vec<f64>> = None;
    for _ in 0..IMPROVE_ROUNDS {
        let lifted = smdp.lift_policy(&block_policy);
        let eval = evaluate_choices(dynamics, &lifted, CEILING_TOLERANCE, 1_000_000, warm.as_deref())?;
        if !eval.converged {
            bail!("policy evaluation did not converge (residual {})", eval.residual);
        }
        best = best.max(expected_value(&eval.values, start));
        let next = block_step(dynamics, smdp, start, &lifted, &eval.values, Some(&block_policy));
        warm = Some(eval.values);
        if next == block_policy {
            break;
        }
        block_policy = next;
    }
    Ok(best)
}

/// Rounds of [`improve_blockwise`] at most.
const IMPROVE_ROUNDS: usize = 50;

/// The best start value of a policy constant on the blocks of `smdp` that block-wise policy
/// iteration finds from two starts: the lifted abstract optimum `abstract_policy`, and the
/// optimal policy projected on the blocks (each block takes the choice with the largest
/// occupancy-weighted `Q*` under the optimal policy, [`block_step`] with `V*`).
fn best_blockwise(
    dynamics: &Dynamics,
    smdp: &AbstractSmdp,
    start: &[(StateId, f64)],
    abstract_policy: Vec<Option<usize>>,
    v_star: &[f64],
) -> Result<f64> {
    let optimal: Vec<Option<usize>> = StateId::all(dynamics.n_states())
        .map(|s| {
            if dynamics.terminal().contains(s) {
                return None;
            }
            let mut best: Option<(usize, f64)> = None;
            for (c, m) in dynamics.choices().iter().enumerate() {
                if m.available().contains(s) {
                    let q = m.backup(s, v_star);
                    if best.is_none_or(|(_, top)| q > top) {
                        best = Some((c, q));
                    }
                }
            }
            best.map(|(c, _)| c)
        })
        .collect();
    let projected = block_step(dynamics, smdp, start, &optimal, v_star, None);
    let a = improve_blockwise(dynamics, smdp, start, abstract_policy)?;
    let b = improve_blockwise(dynamics, smdp, start, projected)?;
    Ok(a.max(b))
}

/// [`Ceiling`] of every partition of the grid, for the options (`options`, without the
/// primitives), for the options and arm actions of `dynamics` (which has both) and for
/// its primitives.
fn ceilings(
    options: &Dynamics,
    dynamics: &Dynamics,
    model: &GridWorld,
    v_star: &[f64],
    settings: &Settings,
) -> Result<Vec<Ceiling>> {
    let v_star_start = expected_value(v_star, &model.initial_distribution());
    let option_ids: Vec<usize> = (0..options.n_choices()).collect();
    let primitive_ids: Vec<usize> = (0..dynamics.n_choices())
        .filter(|&c| matches!(dynamics.choice(c).choice(), Choice::Primitive(_)))
        .collect();
    // the options of `dynamics` and its arm actions (which do not move)
    let arm_ids: Vec<usize> = (0..dynamics.n_choices())
        .filter(|&c| match dynamics.choice(c).choice() {
            Choice::Option(_) => true,
            Choice::Primitive(a) => matches!(
                model.action(a),
                Some(GridAction::OpenArm | GridAction::CloseArm | GridAction::Pickup | GridAction::Drop)
            ),
        })
        .collect();
    let every: Vec<usize> = (0..dynamics.n_choices()).collect();
    let floor = settings.near_optimal_floor(v_star_start);
    let start = model.initial_distribution();
    let mut rows = Vec::new();
    for (stable_for, base, ids) in [
        ("options", options, &option_ids),
        ("options_and_arm", dynamics, &arm_ids),
        ("primitives", dynamics, &primitive_ids),
    ] {
        for delta in CEILING_DELTAS {
            let p1 = Phase1::new(delta)?.combine(base, ids)?;
            for epsilon in CEILING_EPSILONS {
                let partition = reward_refinement(base, ids, &p1, epsilon, delta)?.into_partition();
                let smdp = AbstractSmdp::new(dynamics, &partition, &every)?;
                let (policy, value) = lifted_optimum(dynamics, &smdp, &start)?;
                // the primitives' partitions are the states themselves: nothing to search
                let blockwise = if stable_for == "primitives" {
                    value
                } else {
                    best_blockwise(dynamics, &smdp, &start, policy, v_star)?
                };
                rows.push(Ceiling {
                    stable_for,
                    delta,
                    epsilon,
                    blocks: partition.n_blocks(),
                    loss_start: v_star_start - value,
                    near_optimal: value >= floor,
                    blockwise_loss_start: v_star_start - blockwise,
                    blockwise_near_optimal: blockwise >= floor,
                });
            }
        }
    }
    Ok(rows)
}

/// One learning run.
#[derive(Debug, Clone, Serialize)]
struct RunResult {
    task: usize,
    seed: usize,
    learner: &'static str,
    steps_to_near_optimal: Option<u64>,
    total_steps: u64,
    final_value_start: f64,
    #[serde(skip)]
    returns: Vec<f64>,
    /// `(primitive steps so far, V^greedy(start))` at each evaluation.
    #[serde(skip)]
    curve: Vec<(u64, f64)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    partition: Option<PartitionReport>,
}

#[derive(Debug, Clone, Serialize)]
struct PartitionReport {
    initial_blocks: usize,
    final_blocks: usize,
    refinements: usize,
    unresolved: u64,
    tightenings: u64,
    policy_loss: f64,
    theorem2_loss: f64,
    theorem2_bound: f64,
    theorem2_epsilon_p: f64,
    theorem2_within_bound: bool,
    blocks_without_common_optimum: usize,
    refinement_threshold: f64,
    theorem3_holds: bool,
    theorem3_min_reach: f64,
    /// Theorem 3's condition on the blocks and action sets the learner starts from.
    theorem3_holds_start: bool,
    /// [`Ceiling`]'s loss at the start for the final blocks and their action sets.
    ceiling_loss_start: f64,
    ceiling_near_optimal: bool,
    /// The same for the best block policy that [`best_blockwise`] finds on those blocks.
    blockwise_loss_start: f64,
    blockwise_near_optimal: bool,
}

/// The lowest value any policy can have: −1 per step forever.
fn worst_value(gamma: f64) -> f64 {
    -1.0 / (1.0 - gamma)
}

/// The first step count at which the greedy policy's value is within `fraction` of the
/// optimal value, measured from the worst value: `V − V_min ≥ (1 − fraction)(V* − V_min)`.
fn near_optimal(curve: &[(u64, f64)], v_star: f64, v_min: f64, fraction: f64) -> Option<u64> {
    let floor = near_optimal_floor(v_star, v_min, fraction);
    curve.iter().find(|&&(_, v)| v >= floor).map(|&(k, _)| k)
}

/// The least value a near-optimal policy has: `V* − fraction (V* − V_min)`.
fn near_optimal_floor(v_star: f64, v_min: f64, fraction: f64) -> f64 {
    v_star - fraction * (v_star - v_min)
}

/// Options to `subgoals` and the phase-1 partition of the first task.
fn build(world: GridWorld, subgoals: &StateSet, settings: &Settings) -> Result<Prepared> {
    let options = OptionSet::to_subgoals(&world, subgoals, &SubgoalOptions::new(settings.gamma))?;
    let d1 = options.dynamics(&world, false)?;
    let ids: Vec<usize> = (0..options.len()).collect();
    let phase1 = Phase1::new(settings.partition.delta)?.combine(&d1, &ids)?;
    Ok(Prepared {
        world,
        options,
        phase1,
        d1,
    })
}

/// The navigation task of the first task's layout: from its start to its drop cell, with
/// the same moves, slips and rewards and no arm.
fn navigation_task(world: &GridWorld) -> Result<GridWorld> {
    let goal = match *world.task() {
        Task::PickAndDrop { drop, .. } => drop,
        Task::Navigate { goal, .. } => goal,
    };
    let task = Task::Navigate {
        start: world.task().start(),
        goal,
    };
    Ok(GridWorld::new(
        world.name(),
        world.layout().clone(),
        world.moves(),
        world.slip(),
        world.rewards(),
        task,
    )?)
}

fn prepare(settings: &Settings) -> Result<(Prepared, FirstTask)> {
    let seed = settings.seed;
    let world = domain("three_rooms.ron")?;
    let navigate = settings.first_task_kind == FirstTaskKind::Navigate;
    let first_world = if navigate {
        navigation_task(&world)?
    } else {
        world.clone()
    };
    let learned = learn(&first_world, &settings.first_task, seed, 0)?;
    let discovery = SubgoalDiscovery::new(&first_world, &learned.policy, SubgoalParams::new(settings.spread))?;
    let exhaustive = discovery.exhaustive()?;
    let rho = exhaustive.spread_threshold(settings.spread);
    let exhaustive = exhaustive.with_rho(rho)?;
    let mc = discovery
        .monte_carlo(settings.mc_samples, &mut rng_stream(seed, 1))?
        .with_rho(rho)?;
    if mc.subgoals.is_empty() {
        bail!("no subgoals found on the first task's policy");
    }
    // a discovered state of the first task as a state of the pick-and-drop world with `hand`
    // (its own hand where `None`)
    let lift = |s: StateId, hand: Option<Hand>| match first_world.state(s) {
        Some(GridState::At { place, hand: own }) => world.state_id(GridState::At {
            place,
            hand: hand.unwrap_or(own),
        }),
        _ => None,
    };
    let targets = match (settings.subgoal_hands, navigate) {
        (SubgoalHands::Discovered, false) => mc.subgoals.clone(),
        (SubgoalHands::Discovered, true) => {
            StateSet::from_states(world.n_states(), mc.subgoals.iter().filter_map(|s| lift(s, None)))?
        }
        (SubgoalHands::All, _) => StateSet::from_states(
            world.n_states(),
            mc.subgoals
                .iter()
                .flat_map(|s| Hand::ALL.into_iter().filter_map(move |h| lift(s, Some(h)))),
        )?,
    };
    // the ratio of the first task's state a target comes from
    let ratio_of = |t: StateId| {
        let origin = match world.state(t) {
            Some(GridState::At { place, .. }) if navigate => first_world.state_id(GridState::At {
                place,
                hand: Hand::EMPTY,
            }),
            Some(g) => first_world.state_id(g),
            None => None,
        };
        origin.and_then(|s| mc.ratio(s)).unwrap_or(0.0)
    };
    let ratios: Vec<f64> = targets.iter().map(ratio_of).collect();
    let p = build(world, &targets, settings)?;
    let subgoals = targets
        .iter()
        .zip(p.options.options())
        .zip(ratios)
        .map(|((s, o), ratio)| {
            let (place, arm_open, holding) = match p.world.state(s) {
                Some(GridState::At { place, hand }) => {
                    (place.to_string(), hand.arm == hirl_gridworld::Arm::Open, hand.holding)
                }
                _ => ("delivered".into(), false, false),
            };
            SubgoalRow {
                state: s,
                place,
                arm_open,
                holding,
                ratio,
                initiation_first_task: o.initiation().len(),
            }
        })
        .collect();
    let first = FirstTask {
        q_learning_steps: learned.total_steps,
        policy_value_start: learned.value_start,
        optimal_value_start: learned.optimal_value_start,
        rho,
        subgoals_exhaustive: exhaustive.subgoals.len(),
        subgoals_mc: mc.subgoals.len(),
        mc_equals_exhaustive: mc.subgoals == exhaustive.subgoals,
        mc_paths: mc.samples,
        subgoals,
        options: p.options.len(),
        phase1_blocks: p.phase1.n_blocks(),
    };
    Ok((p, first))
}

/// The free cells of the layout (stairway steps excluded), in place order.
fn free_cells(world: &GridWorld) -> Vec<Cell> {
    (0..world.layout().n_places())
        .filter_map(|p| world.layout().place(p).and_then(|p| p.cell()))
        .collect()
}

/// `n` tasks with object and drop cells drawn uniformly (distinct) from `stream`.
fn draw_tasks(world: &GridWorld, n: usize, seed: u64, stream: u64) -> Vec<(Cell, Cell)> {
    let free = free_cells(world);
    let mut rng = rng_stream(seed, stream);
    (0..n)
        .map(|_| {
            let object = free[rng.random_range(0..free.len())];
            let mut drop = free[rng.random_range(0..free.len())];
            while drop == object {
                drop = free[rng.random_range(0..free.len())];
            }
            (object, drop)
        })
        .collect()
}

fn new_task(p: &Prepared, settings: &Settings, index: usize, object: Cell, drop: Cell) -> Result<NewTask> {
    let start = p.world.task().start();
    let model = p.world.with_task(Task::PickAndDrop { start, object, drop })?;
    let options = p.options.for_model(&model)?;
    let dropped: usize = p
        .options
        .options()
        .iter()
        .zip(options.options())
        .map(|(a, b)| a.initiation().len() - b.initiation().len())
        .sum();
    let d = options.dynamics(&model, false)?;
    let ids: Vec<usize> = (0..options.len()).collect();
    let delta = settings.partition.delta;
    let reused = p.d1.same_transitions(&d, &ids)?;
    let p1 = if reused {
        p.phase1.clone()
    } else {
        Phase1::new(delta)?.combine(&d, &ids)?
    };
    let v_star = ValueIteration::new(settings.gamma).epsilon(1e-10).solve(&model)?.values;
    let optimal_value_start = expected_value(&v_star, &model.initial_distribution());
    let dynamics = options.dynamics(&model, true)?;
    let refined = if settings.partition.primitive_rewards {
        // the options' and the primitives' rewards, then δ-stability for the options
        let every: Vec<usize> = (0..dynamics.n_choices()).collect();
        let in_dynamics: Vec<usize> = every
            .iter()
            .copied()
            .filter(|&c| matches!(dynamics.choice(c).choice(), Choice::Option(_)))
            .collect();
        let split = split_by_rewards(&dynamics, &every, &p1, settings.partition.epsilon)?;
        refine(&dynamics, &in_dynamics, &split, delta)?.blocks
    } else {
        reward_refinement(&d, &ids, &p1, settings.partition.epsilon, delta)?
    };
    let ceilings = ceilings(&d, &dynamics, &model, &v_star, settings)?;
    let partition = refined.into_partition();
    let delivery_locked = delivery_locked(&model, &dynamics, &partition)?;
    let start_ceiling = start_ceiling(&dynamics, &partition, &model, &v_star, settings)?;
    let spec = TaskSpec {
        index,
        object,
        drop,
        optimal_value_start,
        phase1_reused: reused,
        phase1_blocks: p1.n_blocks(),
        initial_blocks: partition.n_blocks(),
        options_dropped_starts: dropped,
        ceilings,
        start_ceiling,
        delivery_locked,
    };
    Ok(NewTask {
        spec,
        model,
        options,
        partition,
        v_star,
        dynamics,
    })
}

fn q_params(settings: &Settings) -> QLearning {
    QLearning {
        gamma: settings.gamma,
        learning_rate: learning_rate(settings),
        exploration: settings.learner.exploration,
        max_steps: settings.learner.max_steps,
        initial_q: constant_q(settings),
    }
}

/// The constant initial value, 0 where the values come from the models (then unused).
fn constant_q(settings: &Settings) -> f64 {
    match settings.learner.initial_q {
        InitialQ::Constant(q) => q,
        InitialQ::Model => 0.0,
    }
}

/// `Q₀(s, c)` as `settings` says, with the choices' models in `dynamics` (primitives and
/// options): the constant, or `R(s, c)`.
fn initial_q<'a>(settings: &Settings, dynamics: &'a Dynamics) -> impl Fn(StateId, Choice) -> f64 + 'a {
    let init = settings.learner.initial_q;
    move |s, c| match init {
        InitialQ::Constant(q) => q,
        // a choice without a model gives NaN, which the learners reject
        InitialQ::Model => dynamics.index_of(c).map_or(f64::NAN, |i| dynamics.choice(i).reward(s)),
    }
}

/// `V^π(start)` of policies over choices, for learning curves: the value depends only on
/// the decision states reachable from the start under `π` (through the rows of the chosen
/// choices), so only those are evaluated — Gauss–Seidel sweeps, warm-started from the
/// previous policy's values — and a policy equal to the previous one on that set has the
/// previous value without any sweep.
struct StartValue<'a> {
    dynamics: &'a Dynamics,
    start: Vec<(StateId, f64)>,
    tolerance: f64,
    values: Vec<f64>,
    policy: Vec<Option<usize>>,
    value: Option<f64>,
    seen: Vec<bool>,
    order: Vec<StateId>,
}

impl<'a> StartValue<'a> {
    fn new(dynamics: &'a Dynamics, start: Vec<(StateId, f64)>, tolerance: f64) -> Self {
        let n = dynamics.n_states();
        Self {
            dynamics,
            start,
            tolerance,
            values: vec![0.0; n],
            policy: vec![None; n],
            value: None,
            seen: vec![false; n],
            order: Vec::new(),
        }
    }

    /// `Σ_s d₀(s) V^π(s)` for `policy` (indices of the dynamics' choices).
    fn evaluate(&mut self, policy: &[Option<usize>]) -> Result<f64> {
        let terminal = self.dynamics.terminal();
        for &s in &self.order {
            self.seen[s.index()] = false;
        }
        self.order.clear();
        for &(s, _) in &self.start {
            if !terminal.contains(s) && !self.seen[s.index()] {
                self.seen[s.index()] = true;
                self.order.push(s);
            }
        }
        let mut i = 0;
        while i < self.order.len() {
            let s = self.order[i];
            i += 1;
            let Some(c) = policy[s.index()] else {
                bail!("no choice in the reachable state {s}");
            };
            let m = self.dynamics.choice(c);
            if !m.available().contains(s) {
                bail!("choice {c} cannot start in {s}");
            }
            for &(x, _) in m.row(s) {
                if !terminal.contains(x) && !self.seen[x.index()] {
                    self.seen[x.index()] = true;
                    self.order.push(x);
                }
            }
        }
        let unchanged = self.order.iter().all(|s| policy[s.index()] == self.policy[s.index()]);
        if let (true, Some(v)) = (unchanged, self.value) {
            return Ok(v);
        }
        // far states first: values flow back towards the start
        let mut sweeps = 0usize;
        loop {
            let mut residual = 0.0f64;
            for &s in self.order.iter().rev() {
                let c = policy[s.index()].unwrap_or_default();
                let v = self.dynamics.choice(c).backup(s, &self.values);
                residual = residual.max((v - self.values[s.index()]).abs());
                self.values[s.index()] = v;
            }
            sweeps += 1;
            if residual <= self.tolerance {
                break;
            }
            if sweeps >= 1_000_000 {
                bail!("policy evaluation did not converge (residual {residual})");
            }
        }
        for &s in &self.order {
            self.policy[s.index()] = policy[s.index()];
        }
        let v = expected_value(&self.values, &self.start);
        self.value = Some(v);
        Ok(v)
    }
}

/// The learning curve bookkeeping shared by the three learners.
struct Tracker<'a> {
    eval: StartValue<'a>,
    every: usize,
    episodes: usize,
    returns: Vec<f64>,
    curve: Vec<(u64, f64)>,
}

impl<'a> Tracker<'a> {
    fn new(dynamics: &'a Dynamics, model: &GridWorld, settings: &Settings) -> Self {
        Self {
            eval: StartValue::new(dynamics, model.initial_distribution(), settings.evaluation_tolerance),
            every: settings.eval_every.max(1),
            episodes: settings.episodes,
            returns: Vec::with_capacity(settings.episodes),
            curve: Vec::new(),
        }
    }

    /// Records an episode's return and, every `eval_every` episodes, the value of the
    /// greedy policy (`policy` gives it as indices of the dynamics' choices).
    fn record(
        &mut self,
        total_reward: f64,
        steps: u64,
        policy: impl FnOnce() -> Result<Vec<Option<usize>>>,
    ) -> Result<()> {
        self.returns.push(total_reward);
        let e = self.returns.len();
        if e.is_multiple_of(self.every) || e == self.episodes {
            let v = self.eval.evaluate(&policy()?)?;
            self.curve.push((steps, v));
        }
        Ok(())
    }

    fn finish(self, t: &NewTask, settings: &Settings, seed: usize, learner: &'static str, total: u64) -> RunResult {
        RunResult {
            task: t.spec.index,
            seed,
            learner,
            steps_to_near_optimal: near_optimal(
                &self.curve,
                t.spec.optimal_value_start,
                worst_value(settings.gamma),
                settings.near_optimal_fraction,
            ),
            total_steps: total,
            final_value_start: self.curve.last().map_or(f64::NAN, |c| c.1),
            returns: self.returns,
            curve: self.curve,
            partition: None,
        }
    }
}

/// The stream of learning run `seed` of `learner` on task `task`: its own for every run.
fn run_stream(settings: &Settings, task: usize, seed: usize, learner: usize) -> u64 {
    10_000 + 3 * (task * settings.seeds + seed) as u64 + learner as u64
}

fn run_flat(t: &NewTask, settings: &Settings, seed: usize) -> Result<RunResult> {
    let dynamics = &t.dynamics;
    let init = initial_q(settings, dynamics);
    let mut q = QLearner::with_initial_values(&t.model, q_params(settings), |s, a| init(s, Choice::Primitive(a)))?;
    let mut rng = rng_stream(settings.seed, run_stream(settings, t.spec.index, seed, 0));
    let mut tr = Tracker::new(dynamics, &t.model, settings);
    for _ in 0..settings.episodes {
        let ep = q.episode(&mut rng);
        tr.record(ep.total_reward, q.total_steps(), || {
            Ok(q.q().greedy().actions().iter().map(|a| a.map(|a| a.index())).collect())
        })?;
    }
    Ok(tr.finish(t, settings, seed, "flat", q.total_steps()))
}

/// SMDP Q-learning over the primitives and the options. Exploratory choices are primitive
/// actions only, as flat Q-learning's: an exploratory option would be a long jump to its
/// subgoal, and with ε = 0.1 over 10 primitives and 14 options such jumps come every few
/// decisions and keep the learner near the subgoals.
fn run_options(t: &NewTask, settings: &Settings, seed: usize) -> Result<RunResult> {
    let dynamics = &t.dynamics;
    let smdp = Smdp::new(&t.model, t.options.options().to_vec(), true)?;
    let n = t.model.n_states();
    let mut q = SmdpQLearner::with_initial_values(&smdp, q_params(settings), initial_q(settings, dynamics))?
        .exploring(SmdpExploration::Primitives);
    let mut rng = rng_stream(settings.seed, run_stream(settings, t.spec.index, seed, 1));
    let mut tr = Tracker::new(dynamics, &t.model, settings);
    for _ in 0..settings.episodes {
        let total = q.episode(&mut rng)?.total_reward;
        tr.record(total, q.total_steps(), || {
            let greedy: Vec<Option<Choice>> = StateId::all(n).map(|s| q.greedy(s)).collect();
            Ok(choice_indices(dynamics, &greedy)?)
        })?;
    }
    Ok(tr.finish(t, settings, seed, "options", q.total_steps()))
}

/// The step size of the three learners.
fn learning_rate(settings: &Settings) -> LearningRate {
    match settings.learner.alpha_exponent {
        Some(exponent) => LearningRate::Visits { exponent },
        None => LearningRate::Constant(settings.learner.learning_rate),
    }
}

fn partition_params(settings: &Settings) -> PartitionLearning {
    let ps = settings.partition;
    PartitionLearning {
        gamma: settings.gamma,
        learning_rate: learning_rate(settings),
        exploration: settings.learner.exploration,
        explore: ps.explore,
        max_steps: settings.learner.max_steps,
        initial_q: constant_q(settings),
        epsilon_p: ps.epsilon_p,
        min_visits: ps.min_visits,
        disagreement: ps.disagreement,
        warmup_steps: ps.warmup_steps,
        delta: ps.delta,
        epsilon: ps.epsilon,
        refine: true,
        piece_values: ps.piece_values,
        tighten: ps.tighten,
    }
}

fn run_partition(t: &NewTask, settings: &Settings, seed: usize) -> Result<RunResult> {
    let in_use: Vec<OptionId> = (0..t.options.len()).map(OptionId::new).collect();
    let dynamics = &t.dynamics;
    let mut l = PartitionLearner::with_initial_values(
        &t.model,
        &t.options,
        &t.partition,
        &in_use,
        partition_params(settings),
        initial_q(settings, dynamics),
    )?;
    let initial_blocks = l.n_blocks();
    let goal = StateSet::from_mask(
        StateId::all(t.model.n_states())
            .map(|s| t.model.is_terminal(s))
            .collect(),
    );
    let t3_start = l.theorem3(&goal, 0.0)?;
    let mut rng = rng_stream(settings.seed, run_stream(settings, t.spec.index, seed, 2));
    let mut tr = Tracker::new(dynamics, &t.model, settings);
    for _ in 0..settings.episodes {
        let ep = l.episode(&mut rng)?;
        tr.record(ep.total_reward, l.total_steps(), || Ok(l.greedy_indices()))?;
    }
    let report = l.value_report(&t.v_star, 1e-10)?;
    let t3 = l.theorem3(&goal, 0.0)?;
    // what the final blocks and action sets allow at best (see `Ceiling`)
    let smdp = l.abstract_smdp()?;
    let start = t.model.initial_distribution();
    let (abstract_policy, ceiling_value) = lifted_optimum(dynamics, &smdp, &start)?;
    let blockwise_value = best_blockwise(dynamics, &smdp, &start, abstract_policy, &t.v_star)?;
    let floor = settings.near_optimal_floor(t.spec.optimal_value_start);
    let mut r = tr.finish(t, settings, seed, "partition", l.total_steps());
    r.partition = Some(PartitionReport {
        initial_blocks,
        final_blocks: l.n_blocks(),
        refinements: l.refinements().len(),
        unresolved: l.unresolved(),
        tightenings: l.tightenings(),
        policy_loss: report.policy_loss,
        theorem2_loss: report.theorem2.loss,
        theorem2_bound: report.theorem2.bound,
        theorem2_epsilon_p: report.theorem2.epsilon_p,
        theorem2_within_bound: report.theorem2.within_bound,
        blocks_without_common_optimum: report.theorem2.blocks_without_common_optimum,
        refinement_threshold: l.threshold(),
        theorem3_holds: t3.holds,
        theorem3_min_reach: t3.min_reach,
        theorem3_holds_start: t3_start.holds,
        ceiling_loss_start: t.spec.optimal_value_start - ceiling_value,
        ceiling_near_optimal: ceiling_value >= floor,
        blockwise_loss_start: t.spec.optimal_value_start - blockwise_value,
        blockwise_near_optimal: blockwise_value >= floor,
    });
    Ok(r)
}

/// Everything measured, before it is summarised.
struct Outcome {
    tasks: Vec<TaskSpec>,
    /// `runs[learner][task * seeds + seed]`.
    runs: [Vec<RunResult>; 3],
}

/// Learns every new task with the three learners (in parallel; the result does not depend
/// on the number of threads, since every run has its own random stream).
fn learn_tasks(p: &Prepared, settings: &Settings) -> Result<Outcome> {
    let cells = draw_tasks(&p.world, settings.tasks, settings.seed, 2);
    let tasks: Vec<NewTask> = cells
        .par_iter()
        .enumerate()
        .map(|(i, &(o, d))| new_task(p, settings, i, o, d))
        .collect::<Result<_>>()?;
    // longest runs first, so that the last jobs are short
    let jobs: Vec<(usize, usize, usize)> = [2usize, 1, 0]
        .into_iter()
        .flat_map(|l| (0..tasks.len()).flat_map(move |t| (0..settings.seeds).map(move |s| (l, t, s))))
        .collect();
    let results: Vec<RunResult> = jobs
        .par_iter()
        .map(|&(l, t, s)| match l {
            0 => run_flat(&tasks[t], settings, s),
            1 => run_options(&tasks[t], settings, s),
            _ => run_partition(&tasks[t], settings, s),
        })
        .collect::<Result<_>>()?;
    let mut runs: [Vec<RunResult>; 3] = Default::default();
    for r in results {
        let l = LEARNERS.iter().position(|&n| n == r.learner).unwrap_or(0);
        runs[l].push(r);
    }
    for r in &mut runs {
        r.sort_by_key(|r| (r.task, r.seed));
    }
    Ok(Outcome {
        tasks: tasks.into_iter().map(|t| t.spec).collect(),
        runs,
    })
}

/// Two-sided 95% quantile of Student's t with `df` degrees of freedom.
fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        d if d <= 30 => T[d - 1],
        _ => 1.96,
    }
}

/// Mean and 95% confidence interval of the mean (Student's t) of `xs`.
fn mean_band(xs: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, mean, mean);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let h = t95(xs.len() - 1) * (var / n).sqrt();
    (mean, mean - h, mean + h)
}

/// Median of step counts where `None` (never near-optimal) counts as infinite; `None` when
/// the median itself is infinite.
fn median_steps(steps: &[Option<u64>]) -> Option<f64> {
    quantile_steps(steps, 0.5)
}

fn quantile_steps(steps: &[Option<u64>], q: f64) -> Option<f64> {
    let mut v: Vec<f64> = steps.iter().map(|s| s.map_or(f64::INFINITY, |s| s as f64)).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    if !v[hi].is_finite() {
        return None;
    }
    Some(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}

/// Returns per episode, averaged over tasks per seed, in windows of `smoothing` episodes:
/// `(episode, mean, lower, upper)` over seeds.
fn return_curve(runs: &[RunResult], seeds: usize, episodes: usize, smoothing: usize) -> Vec<(f64, f64, f64, f64)> {
    let w = smoothing.max(1);
    let mut out = Vec::new();
    let mut e0 = 0;
    while e0 < episodes {
        let e1 = (e0 + w).min(episodes);
        let per_seed: Vec<f64> = (0..seeds)
            .map(|k| {
                let rs: Vec<&RunResult> = runs.iter().filter(|r| r.seed == k).collect();
                let sum: f64 = rs.iter().map(|r| r.returns[e0..e1].iter().sum::<f64>()).sum();
                sum / (rs.len() * (e1 - e0)) as f64
            })
            .collect();
        let (m, lo, hi) = mean_band(&per_seed);
        out.push(((e0 + e1) as f64 / 2.0, m, lo, hi));
        e0 = e1;
    }
    out
}

/// The greedy policy's normalised value `(V − V_min)/(V* − V_min)` at the start against
/// primitive steps, on `grid`, averaged over tasks per seed: `(steps, mean, lower, upper)`.
fn value_curve(runs: &[RunResult], tasks: &[TaskSpec], settings: &Settings, grid: &[u64]) -> Vec<(f64, f64, f64, f64)> {
    let v_min = worst_value(settings.gamma);
    grid.iter()
        .map(|&x| {
            let per_seed: Vec<f64> = (0..settings.seeds)
                .map(|k| {
                    let rs: Vec<&RunResult> = runs.iter().filter(|r| r.seed == k).collect();
                    let sum: f64 = rs
                        .iter()
                        .map(|r| {
                            let v_star = tasks[r.task].optimal_value_start;
                            let v = r.curve.iter().take_while(|c| c.0 <= x).last().map_or(v_min, |c| c.1);
                            (v - v_min) / (v_star - v_min)
                        })
                        .sum();
                    sum / rs.len() as f64
                })
                .collect();
            let (m, lo, hi) = mean_band(&per_seed);
            (x as f64, m, lo, hi)
        })
        .collect()
}

/// `n` step counts spaced geometrically from `lo` to `hi` (both included, deduplicated).
fn log_grid(lo: u64, hi: u64, n: usize) -> Vec<u64> {
    let (a, b) = ((lo.max(1) as f64).ln(), (hi.max(lo).max(1) as f64).ln());
    let mut g: Vec<u64> = (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n.max(2) - 1) as f64).exp().round() as u64)
        .collect();
    g.dedup();
    g
}

fn series(name: &str, curve: &[(f64, f64, f64, f64)]) -> Series {
    Series {
        name: name.into(),
        points: curve.iter().map(|c| (c.0, c.1)).collect(),
        band: Some(curve.iter().map(|c| (c.0, c.2, c.3)).collect()),
    }
}

/// Per learner: the summary of its runs.
#[derive(Debug, Clone, Serialize)]
struct LearnerSummary {
    runs: usize,
    reached: usize,
    steps_median: Option<f64>,
    steps_quartiles: [Option<f64>; 2],
    total_steps_median: f64,
    final_normalised_value_mean: f64,
    /// Runs whose last evaluation is near-optimal.
    near_optimal_at_end: usize,
    /// Over the runs that became near-optimal, the mean share of the evaluations after the
    /// first near-optimal one that are near-optimal too (how steadily the greedy policy
    /// stays there once it got there; `None` when no run did).
    near_optimal_share_after: Option<f64>,
}

/// Of a learning curve and the value a near-optimal policy reaches: whether the last
/// evaluation is near-optimal, and the share of the evaluations after the first
/// near-optimal one that are too (1 when it is the last; `None` when there is none).
fn steadiness(curve: &[(u64, f64)], floor: f64) -> (bool, Option<f64>) {
    let at_end = curve.last().is_some_and(|&(_, v)| v >= floor);
    let share = curve.iter().position(|&(_, v)| v >= floor).map(|first| {
        let later = &curve[first + 1..];
        if later.is_empty() {
            1.0
        } else {
            later.iter().filter(|&&(_, v)| v >= floor).count() as f64 / later.len() as f64
        }
    });
    (at_end, share)
}

fn summarise(runs: &[RunResult], tasks: &[TaskSpec], settings: &Settings) -> LearnerSummary {
    let steps: Vec<Option<u64>> = runs.iter().map(|r| r.steps_to_near_optimal).collect();
    let mut totals: Vec<f64> = runs.iter().map(|r| r.total_steps as f64).collect();
    totals.sort_by(f64::total_cmp);
    let v_min = worst_value(settings.gamma);
    let normalised: f64 = runs
        .iter()
        .map(|r| (r.final_value_start - v_min) / (tasks[r.task].optimal_value_start - v_min))
        .sum::<f64>()
        / runs.len().max(1) as f64;
    let floor = |r: &RunResult| settings.near_optimal_floor(tasks[r.task].optimal_value_start);
    let steady: Vec<(bool, Option<f64>)> = runs.iter().map(|r| steadiness(&r.curve, floor(r))).collect();
    let near_optimal_at_end = steady.iter().filter(|s| s.0).count();
    let shares: Vec<f64> = steady.iter().filter_map(|s| s.1).collect();
    let near_optimal_share_after = (!shares.is_empty()).then(|| shares.iter().sum::<f64>() / shares.len() as f64);
    LearnerSummary {
        near_optimal_at_end,
        near_optimal_share_after,
        runs: runs.len(),
        reached: steps.iter().filter(|s| s.is_some()).count(),
        steps_median: median_steps(&steps),
        steps_quartiles: [quantile_steps(&steps, 0.25), quantile_steps(&steps, 0.75)],
        total_steps_median: quantile(&totals, 0.5),
        final_normalised_value_mean: normalised,
    }
}

/// One cell of the ceiling grid over the tasks.
#[derive(Debug, Clone, Serialize)]
struct CeilingSummary {
    stable_for: &'static str,
    delta: f64,
    epsilon: f64,
    blocks_median: f64,
    loss_start_median: f64,
    tasks_near_optimal: usize,
    blockwise_loss_start_median: f64,
    tasks_blockwise_near_optimal: usize,
}

/// The ceilings of the tasks, cell by cell of the grid (every task has the same grid).
fn summarise_ceilings(tasks: &[TaskSpec]) -> Vec<CeilingSummary> {
    let Some(first) = tasks.first() else {
        return Vec::new();
    };
    (0..first.ceilings.len())
        .map(|i| {
            let cells: Vec<&Ceiling> = tasks.iter().map(|t| &t.ceilings[i]).collect();
            CeilingSummary {
                stable_for: cells[0].stable_for,
                delta: cells[0].delta,
                epsilon: cells[0].epsilon,
                blocks_median: median_of(cells.iter().map(|c| c.blocks as f64).collect()),
                loss_start_median: median_of(cells.iter().map(|c| c.loss_start).collect()),
                tasks_near_optimal: cells.iter().filter(|c| c.near_optimal).count(),
                blockwise_loss_start_median: median_of(cells.iter().map(|c| c.blockwise_loss_start).collect()),
                tasks_blockwise_near_optimal: cells.iter().filter(|c| c.blockwise_near_optimal).count(),
            }
        })
        .collect()
}

fn median_of(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    quantile(&v, 0.5)
}

fn opt(x: Option<f64>) -> String {
    x.map_or("never (median run not near-optimal)".into(), num)
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let mut settings = Settings::full(ctx.seed);
    if let Ok(spec) = std::env::var("THREE_ROOMS_TRANSFER_TRIAL") {
        settings = settings.with_trial(&spec)?;
    }
    ctx.write_json("config.json", &settings)?;
    let (p, first) = prepare(&settings)?;
    let out = learn_tasks(&p, &settings)?;
    let n_states = p.world.n_states();

    let summaries: Vec<LearnerSummary> = out.runs.iter().map(|r| summarise(r, &out.tasks, &settings)).collect();
    let part: Vec<&PartitionReport> = out.runs[2].iter().filter_map(|r| r.partition.as_ref()).collect();
    let n_blocks = median_of(part.iter().map(|r| r.final_blocks as f64).collect());
    let initial_blocks = median_of(part.iter().map(|r| r.initial_blocks as f64).collect());
    let value_loss = median_of(part.iter().map(|r| r.theorem2_loss).collect());
    let bound = median_of(part.iter().map(|r| r.theorem2_bound).collect());
    let max_loss = part.iter().map(|r| r.theorem2_loss).fold(f64::NEG_INFINITY, f64::max);
    let within = part.iter().filter(|r| r.theorem2_within_bound).count();
    let policy_loss = median_of(part.iter().map(|r| r.policy_loss).collect());
    let no_common = part.iter().filter(|r| r.blocks_without_common_optimum > 0).count();
    let theorem3 = part.iter().filter(|r| r.theorem3_holds).count();
    let theorem3_start = part.iter().filter(|r| r.theorem3_holds_start).count();
    let speedup = |a: usize, b: usize| match (summaries[a].steps_median, summaries[b].steps_median) {
        (Some(x), Some(y)) if y > 0.0 => Some(x / y),
        _ => None,
    };
    let speedup_pf = speedup(0, 2);
    let speedup_of = speedup(0, 1);
    let ceiling = summarise_ceilings(&out.tasks);
    let locked = out.tasks.iter().filter(|t| t.delivery_locked).count();
    let final_ceiling_loss = median_of(part.iter().map(|r| r.ceiling_loss_start).collect());
    let final_ceiling_near = part.iter().filter(|r| r.ceiling_near_optimal).count();
    let final_blockwise_loss = median_of(part.iter().map(|r| r.blockwise_loss_start).collect());
    let final_blockwise_near = part.iter().filter(|r| r.blockwise_near_optimal).count();

    let metrics = serde_json::json!({
        "steps_to_near_optimal": {
            "flat": summaries[0].steps_median,
            "options": summaries[1].steps_median,
            "partition": summaries[2].steps_median,
        },
        "speedup_partition_vs_flat": speedup_pf,
        "speedup_options_vs_flat": speedup_of,
        "n_blocks": n_blocks,
        "n_blocks_initial": initial_blocks,
        "n_states": n_states,
        "value_loss": value_loss,
        "value_loss_max": max_loss,
        "bound": bound,
        "runs_within_bound": within,
        "policy_loss_start": policy_loss,
        "runs_theorem3_holds": theorem3,
        "runs_theorem3_holds_start": theorem3_start,
        "runs_with_blocks_without_common_optimum": no_common,
        "learners": {
            "flat": summaries[0],
            "options": summaries[1],
            "partition": summaries[2],
        },
        "abstract_optimum": ceiling,
        "abstract_optimum_start": {
            "blocks_median": median_of(out.tasks.iter().map(|t| t.start_ceiling.blocks as f64).collect()),
            "loss_start_median": median_of(out.tasks.iter().map(|t| t.start_ceiling.loss_start).collect()),
            "improved_loss_start_median": median_of(out.tasks.iter().map(|t| t.start_ceiling.improved_loss_start).collect()),
            "tasks_near_optimal": out.tasks.iter().filter(|t| t.start_ceiling.near_optimal).count(),
        },
        "tasks_delivery_locked": locked,
        "abstract_optimum_final": {
            "loss_start_median": final_ceiling_loss,
            "runs_near_optimal": final_ceiling_near,
            "blockwise_loss_start_median": final_blockwise_loss,
            "blockwise_runs_near_optimal": final_blockwise_near,
        },
        "first_task": first,
        "tasks": out.tasks,
    });
    ctx.write_json("metrics.json", &metrics)?;
    let all: Vec<&RunResult> = out.runs.iter().flatten().collect();
    ctx.write_json("runs.json", &all)?;

    // figures
    let names = [
        "(a) flat Q-learning",
        "(b) Q-learning with options",
        "(c) partition space with refinement",
    ];
    let returns: Vec<Series> = out
        .runs
        .iter()
        .zip(names)
        .map(|(r, n)| {
            series(
                n,
                &return_curve(r, settings.seeds, settings.episodes, settings.smoothing),
            )
        })
        .collect();
    plot::save(
        ctx.dir(),
        "transfer_returns",
        &LineChart {
            title: &format!(
                "Return per episode (mean over {} tasks; mean and 95% band over {} seeds)",
                settings.tasks, settings.seeds
            ),
            x_label: "episode",
            y_label: "return",
            series: &returns,
            log_x: false,
        },
    )?;
    let max_steps = all.iter().map(|r| r.total_steps).max().unwrap_or(1);
    let grid = log_grid(10_000, max_steps, 200);
    let values: Vec<Series> = out
        .runs
        .iter()
        .zip(names)
        .map(|(r, n)| series(n, &value_curve(r, &out.tasks, &settings, &grid)))
        .collect();
    plot::save(
        ctx.dir(),
        "transfer_values",
        &LineChart {
            title: "Greedy policy's value at the start, (V − V_min)/(V* − V_min)",
            x_label: "primitive steps",
            y_label: "normalised value",
            series: &values,
            log_x: true,
        },
    )?;

    // report
    let mut r = String::new();
    writeln!(r, "# three-rooms-transfer (seed {})\n", settings.seed)?;
    writeln!(
        r,
        "Subgoal paper, sections IV–VI. The paper's transfer figure is lost in the scan and its text \
         gives no numbers for this experiment: it says only that the approach \"significantly \
         accelerates learning of even complex task strategies while maintaining the quality of the \
         found solution within predetermined bounds\". The paper's column below is therefore mostly \
         empty.\n"
    )?;
    writeln!(r, "## First task\n")?;
    writeln!(r, "| quantity | measured | paper |\n| --- | --- | --- |")?;
    writeln!(r, "| Q-learning steps | {} | — |", first.q_learning_steps)?;
    writeln!(
        r,
        "| greedy value at the start / optimal | {} / {} | — |",
        num(first.policy_value_start),
        num(first.optimal_value_start)
    )?;
    writeln!(
        r,
        "| subgoals (Monte Carlo, {} paths) / exhaustive | {} / {} (same set: {}) | \"doorways, entry points of stairways\" |",
        first.mc_paths, first.subgoals_mc, first.subgoals_exhaustive, first.mc_equals_exhaustive
    )?;
    writeln!(r, "| options | {} | — |", first.options)?;
    writeln!(
        r,
        "| phase-1 blocks (δ = {}) | {} | — |\n",
        settings.partition.delta, first.phase1_blocks
    )?;
    writeln!(
        r,
        "Subgoals (the options go to these states):\n\n| state | place | arm | holding | ratio |\n| --- | --- | --- | --- | --- |"
    )?;
    for s in &first.subgoals {
        writeln!(
            r,
            "| {} | {} | {} | {} | {} |",
            s.state,
            s.place,
            if s.arm_open { "open" } else { "closed" },
            s.holding,
            num(s.ratio)
        )?;
    }
    writeln!(
        r,
        "\n## New tasks: {} tasks × {} seeds × 3 learners, {} episodes each\n",
        settings.tasks, settings.seeds, settings.episodes
    )?;
    writeln!(
        r,
        "Steps until the greedy policy is near-optimal (`V − V_min ≥ 0.95 (V* − V_min)` at the start, \
         `V_min = {}`), evaluated every {} episodes; median over all runs, a run that never gets there \
         counting as infinite.\n",
        num(worst_value(settings.gamma)),
        settings.eval_every
    )?;
    writeln!(
        r,
        "| learner | runs near-optimal | median steps | quartiles | median steps taken | mean final normalised value | near-optimal at the end | share of later evaluations near-optimal | paper |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for (l, s) in summaries.iter().enumerate() {
        writeln!(
            r,
            "| {} | {} / {} | {} | {} – {} | {} | {} | {} / {} | {} | — |",
            names[l],
            s.reached,
            s.runs,
            opt(s.steps_median),
            opt(s.steps_quartiles[0]),
            opt(s.steps_quartiles[1]),
            num(s.total_steps_median),
            num(s.final_normalised_value_mean),
            s.near_optimal_at_end,
            s.runs,
            s.near_optimal_share_after.map_or("—".into(), num)
        )?;
    }
    writeln!(r, "\n| quantity | measured | goal / paper |\n| --- | --- | --- |")?;
    writeln!(
        r,
        "| speedup (c) vs (a), ratio of medians | {} | goal ≥ 5; paper: \"significantly accelerates\" |",
        speedup_pf.map_or("undefined".into(), num)
    )?;
    writeln!(
        r,
        "| speedup (b) vs (a) | {} | — |",
        speedup_of.map_or("undefined".into(), num)
    )?;
    writeln!(
        r,
        "| abstract states (median over runs): after phase 2 / final | {} / {} of {} states | — |",
        num(initial_blocks),
        num(n_blocks),
        n_states
    )?;
    writeln!(
        r,
        "| ‖V* − V*_P‖∞ of the final abstract SMDP (median, max) | {}, {} | — |",
        num(value_loss),
        num(max_loss)
    )?;
    writeln!(
        r,
        "| theorem 2 bound 2 ε_P/(1−γ) (median) | {} | \"within predetermined bounds\" |",
        num(bound)
    )?;
    writeln!(r, "| runs within the bound | {within} / {} | — |", part.len())?;
    writeln!(
        r,
        "| runs with a block that breaks condition (C) | {no_common} / {} | — |",
        part.len()
    )?;
    writeln!(
        r,
        "| loss of the greedy block policy at the start (median) | {} | — |",
        num(policy_loss)
    )?;
    writeln!(
        r,
        "| runs where theorem 3's condition holds (δ = 0): at the end / at the start, each state choosing \
         among its block's choices | {theorem3} / {} and {theorem3_start} / {} | — |\n",
        part.len(),
        part.len()
    )?;
    writeln!(r, "## What the partitions allow at best\n")?;
    writeln!(
        r,
        "No learning: for each task, the partition of phases 1 and 2 for the tolerances below, stable for \
         the options (as (c) starts), for the options and the four arm actions, or for the primitive \
         actions; the optimal policy of its abstract SMDP \
         (every block offering every primitive and option that all its states can start, models averaged \
         over the block's states), lifted to the states and evaluated exactly at the start. Medians over \
         the {} tasks; near-optimal as above.\n",
        out.tasks.len()
    )?;
    writeln!(
        r,
        "| stable for | δ | ε | blocks (median) | lifted optimum: loss at the start (median) | tasks near-optimal | \
         block-wise search: loss at the start (median) | tasks near-optimal |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for c in &ceiling {
        writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} / {} | {} | {} / {} |",
            c.stable_for,
            c.delta,
            c.epsilon,
            num(c.blocks_median),
            num(c.loss_start_median),
            c.tasks_near_optimal,
            out.tasks.len(),
            num(c.blockwise_loss_start_median),
            c.tasks_blockwise_near_optimal,
            out.tasks.len()
        )?;
    }
    {
        let of = |f: fn(&StartCeiling) -> f64| median_of(out.tasks.iter().map(|t| f(&t.start_ceiling)).collect());
        writeln!(
            r,
            "\nThe partition (c) starts from ({} blocks, median): its lifted abstract optimum loses {} at the \
             start (median), near-optimal in {} of {} tasks; the best policy constant on its blocks that \
             block-wise policy iteration finds, from the lifted optimum and from the optimal policy projected \
             on the blocks, loses {}; in {} of {} tasks the drop cell's closed and open loaded hands share a \
             block and no option ends in the open one, so that no policy constant on the blocks can deliver.",
            num(of(|c| c.blocks as f64)),
            num(of(|c| c.loss_start)),
            out.tasks.iter().filter(|t| t.start_ceiling.near_optimal).count(),
            out.tasks.len(),
            num(of(|c| c.improved_loss_start)),
            locked,
            out.tasks.len()
        )?;
    }
    writeln!(
        r,
        "\nThe same for (c)'s final blocks and action sets: loss at the start {} (median over runs), \
         near-optimal in {} of {} runs; the best block policy block-wise policy iteration finds there: \
         loss {}, near-optimal in {} of {} ((c)'s greedy policy at the end: {} of {}).\n",
        num(final_ceiling_loss),
        final_ceiling_near,
        part.len(),
        num(final_blockwise_loss),
        final_blockwise_near,
        part.len(),
        summaries[2].near_optimal_at_end,
        summaries[2].runs
    )?;
    writeln!(r, "## Per task (median steps to near-optimal over seeds)\n")?;
    writeln!(
        r,
        "| task | object | drop | V* | blocks after phase 2 | flat | options | partition |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for t in &out.tasks {
        let med = |l: usize| {
            let s: Vec<Option<u64>> = out.runs[l]
                .iter()
                .filter(|r| r.task == t.index)
                .map(|r| r.steps_to_near_optimal)
                .collect();
            median_steps(&s).map_or("—".into(), num)
        };
        writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            t.index,
            t.object,
            t.drop,
            num(t.optimal_value_start),
            t.initial_blocks,
            med(0),
            med(1),
            med(2)
        )?;
    }
    writeln!(
        r,
        "\nFigures: `transfer_returns.svg/png` (return per episode), `transfer_values.svg/png` (greedy \
         value against primitive steps). Every run: `runs.json`."
    )?;
    ctx.write_text("report.md", &r)?;
    println!("{r}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_optimal_is_measured_from_the_worst_value() {
        // V* = 0, V_min = −100: the floor is −5
        let curve = [(10, -60.0), (20, -5.5), (30, -4.9), (40, -1.0)];
        assert_eq!(near_optimal(&curve, 0.0, -100.0, 0.05), Some(30));
        assert_eq!(near_optimal(&curve[..2], 0.0, -100.0, 0.05), None);
    }

    #[test]
    fn steadiness_counts_the_evaluations_after_the_first_near_optimal_one() {
        let curve = [(10, -50.0), (20, -9.0), (30, -30.0), (40, -8.0), (50, -40.0)];
        // near-optimal first at 20; of the three evaluations after it only the one at 40 is
        let (at_end, share) = steadiness(&curve, -10.0);
        assert!(!at_end);
        assert!((share.unwrap() - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(steadiness(&curve[..2], -10.0), (true, Some(1.0)));
        assert_eq!(steadiness(&curve[..1], -10.0), (false, None));
        assert_eq!(steadiness(&[], -10.0), (false, None));
    }

    #[test]
    fn unreached_runs_count_as_infinite_in_the_median() {
        assert_eq!(median_steps(&[Some(10), Some(30), None]), Some(30.0));
        assert_eq!(median_steps(&[Some(10), None, None]), None);
        assert_eq!(quantile_steps(&[Some(10), Some(20)], 0.5), Some(15.0));
        assert_eq!(log_grid(10, 1000, 3), vec![10, 100, 1000]);
        let (m, lo, hi) = mean_band(&[1.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (hi - m - 12.706).abs() < 1e-9 && (m - lo - 12.706).abs() < 1e-9);
    }

    #[test]
    fn every_run_has_its_own_stream() {
        let s = Settings::full(0);
        let mut streams: Vec<u64> = (0..s.tasks)
            .flat_map(|t| (0..s.seeds).flat_map(move |k| (0..3).map(move |l| (t, k, l))))
            .map(|(t, k, l)| run_stream(&s, t, k, l))
            .collect();
        let n = streams.len();
        streams.sort_unstable();
        streams.dedup();
        assert_eq!(streams.len(), n);
        assert!(streams[0] > 2);
    }

    #[test]
    fn trial_settings_override_and_are_recorded() {
        let s = Settings::full(0)
            .with_trial("tasks=4, seeds=3,episodes=3000,initial_q=-2.5")
            .unwrap();
        assert_eq!((s.tasks, s.seeds, s.episodes), (4, 3, 3000));
        assert_eq!(s.learner.initial_q, InitialQ::Constant(-2.5));
        assert_eq!(
            s.trial.as_deref(),
            Some("tasks=4, seeds=3,episodes=3000,initial_q=-2.5")
        );
        assert_eq!(Settings::full(0).learner.initial_q, InitialQ::Model);
        let m = Settings::full(0)
            .with_trial("initial_q=0")
            .unwrap()
            .with_trial("initial_q=model");
        assert_eq!(m.unwrap().learner.initial_q, InitialQ::Model);
        let full = Settings::full(0);
        assert_eq!(full.partition.piece_values, PieceValues::Parent);
        assert_eq!(full.subgoal_hands, SubgoalHands::Discovered);
        assert_eq!(full.first_task_kind, FirstTaskKind::PickAndDrop);
        assert!(!full.partition.tighten);
        assert!(!full.partition.primitive_rewards);
        let v = full
            .with_trial("piece_values=states,subgoal_hands=all,tighten=1,first_task=navigate,primitive_rewards=1")
            .unwrap();
        assert!(v.partition.primitive_rewards);
        assert_eq!(v.first_task_kind, FirstTaskKind::Navigate);
        assert_eq!(v.partition.piece_values, PieceValues::States);
        assert_eq!(v.subgoal_hands, SubgoalHands::All);
        assert!(v.partition.tighten);
        assert_eq!(Settings::full(0).learner.alpha_exponent, None);
        let a = Settings::full(0)
            .with_trial("alpha_exponent=0.6,learning_rate=0.05")
            .unwrap();
        assert_eq!(a.learner.learning_rate, 0.05);
        assert_eq!(a.learner.alpha_exponent, Some(0.6));
        assert_eq!(learning_rate(&a), LearningRate::Visits { exponent: 0.6 });
        for bad in [
            "alpha_exponent=0.5",
            "learning_rate=0",
            "tighten=yes",
            "primitive_rewards=2",
            "piece_values=own",
            "subgoal_hands=2",
            "first_task=navigation",
            "tasks=0",
            "seeds=x",
            "episodes",
            "initial_q=inf",
            "alpha=0.2",
            "delta=-1",
            "epsilon=x",
        ] {
            assert!(Settings::full(0).with_trial(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_navigation_first_task_goes_from_the_start_to_the_drop_cell_on_the_same_layout() {
        let world = domain("three_rooms.ron").unwrap();
        let nav = navigation_task(&world).unwrap();
        let Task::PickAndDrop { start, drop, .. } = *world.task() else {
            panic!("the map's task is pick-and-drop");
        };
        assert_eq!(*nav.task(), Task::Navigate { start, goal: drop });
        // one state per place, the moves and stairways without the arm's four actions
        assert_eq!(nav.n_states(), world.layout().n_places());
        assert_eq!(nav.n_actions(), world.n_actions() - 4);
        assert_eq!(
            (nav.moves(), nav.slip(), nav.rewards()),
            (world.moves(), world.slip(), world.rewards())
        );
        let goal = nav.state_of_cell(drop).unwrap();
        assert!(nav.is_terminal(goal));
        assert_eq!(StateId::all(nav.n_states()).filter(|&s| nav.is_terminal(s)).count(), 1);
    }

    /// A small run of the three learners on one task: steps counted, curves ordered and
    /// ending at the run's total, greedy values never above the optimum, the partition
    /// report filled in, and the same seed giving the same runs.
    #[test]
    fn delivery_is_locked_where_the_loaded_hands_of_the_drop_cell_share_a_block() {
        let world = domain("three_rooms.ron").unwrap();
        let Task::PickAndDrop { drop, .. } = *world.task() else {
            panic!("three_rooms.ron is a pick-and-drop world")
        };
        let dynamics = Dynamics::with_primitives(&world, 0.99).unwrap();
        let n = world.n_states();
        let at = |layer: usize| {
            world
                .state_id(GridState::At {
                    place: Place::Cell(drop),
                    hand: Hand::ALL[layer],
                })
                .unwrap()
        };
        let singletons = hirl_mdp::Partition::discrete(n).unwrap();
        assert!(!delivery_locked(&world, &dynamics, &singletons).unwrap());
        // the two loaded hands on the drop cell in one block, every other state alone
        let mut labels: Vec<usize> = (0..n).collect();
        labels[at(2).index()] = at(3).index();
        let lumped = hirl_mdp::Partition::from_labels(&labels).unwrap();
        assert!(delivery_locked(&world, &dynamics, &lumped).unwrap());
        // and, as the rule says, no policy constant on those blocks delivers: the best one
        // (value iteration on the states with the two choices tied) never ends
        let smdp = AbstractSmdp::new(&dynamics, &lumped, &(0..dynamics.n_choices()).collect::<Vec<_>>()).unwrap();
        let v_star = ValueIteration::new(0.99).epsilon(1e-10).solve(&world).unwrap().values;
        let start = world.initial_distribution();
        let abstract_policy = smdp.value_iteration(1e-10, 1_000_000).unwrap().policy;
        let best = best_blockwise(&dynamics, &smdp, &start, abstract_policy, &v_star).unwrap();
        assert!((best - worst_value(0.99)).abs() < 1e-3, "{best}");
        // the empty hands on the drop cell in one block lock nothing
        let mut labels: Vec<usize> = (0..n).collect();
        labels[at(1).index()] = at(0).index();
        let other = hirl_mdp::Partition::from_labels(&labels).unwrap();
        assert!(!delivery_locked(&world, &dynamics, &other).unwrap());
        let smdp = AbstractSmdp::new(&dynamics, &other, &(0..dynamics.n_choices()).collect::<Vec<_>>()).unwrap();
        let abstract_policy = smdp.value_iteration(1e-10, 1_000_000).unwrap().policy;
        let best = best_blockwise(&dynamics, &smdp, &start, abstract_policy, &v_star).unwrap();
        assert!(best > worst_value(0.99) + 10.0, "{best}");
    }

    #[test]
    fn small_transfer_run_counts_steps_and_reports_the_bound() {
        let mut s = Settings::full(3);
        s.tasks = 1;
        s.seeds = 2;
        s.episodes = 30;
        s.eval_every = 5;
        s.learner.max_steps = 300;
        let world = domain("three_rooms.ron").unwrap();
        let door = world.state_of_cell(Cell::new(1, 5, 2)).unwrap();
        let subgoals = StateSet::from_states(world.n_states(), [door, StateId::new(door.index() + 3)]).unwrap();
        let p = build(world, &subgoals, &s).unwrap();
        let out = learn_tasks(&p, &s).unwrap();
        assert_eq!(out.tasks.len(), 1);
        for (l, runs) in out.runs.iter().enumerate() {
            assert_eq!(runs.len(), 2);
            for r in runs {
                assert_eq!(r.learner, LEARNERS[l]);
                assert_eq!(r.returns.len(), 30);
                assert_eq!(r.curve.len(), 6);
                assert!(r.curve.windows(2).all(|w| w[0].0 <= w[1].0));
                assert_eq!(r.curve.last().unwrap().0, r.total_steps);
                assert!(r.final_value_start <= out.tasks[0].optimal_value_start + 1e-2);
            }
        }
        let pr = out.runs[2][0].partition.as_ref().unwrap();
        assert!(pr.final_blocks >= pr.initial_blocks);
        assert!(pr.theorem2_bound >= 0.0 && pr.theorem2_loss >= 0.0);
        // no lifted policy beats the optimum, and the exact bisimulation of the task
        // (primitives, δ = ε = 0) keeps it: its abstract optimum loses nothing
        let task = &out.tasks[0];
        assert_eq!(task.ceilings.len(), 3 * CEILING_DELTAS.len() * CEILING_EPSILONS.len());
        for c in &task.ceilings {
            assert!(c.loss_start >= -1e-2, "{c:?}");
            assert!(c.blocks >= 1 && c.blocks <= 1025, "{c:?}");
        }
        let exact = task
            .ceilings
            .iter()
            .find(|c| c.stable_for == "primitives" && c.delta == 0.0 && c.epsilon == 0.0)
            .unwrap();
        assert!(exact.loss_start.abs() < 1e-4 && exact.near_optimal, "{exact:?}");
        assert!(pr.ceiling_loss_start >= -1e-2);
        // the same seed gives the same runs
        let again = learn_tasks(&p, &s).unwrap();
        assert_eq!(again.runs[2][1].returns, out.runs[2][1].returns);
        assert_eq!(again.runs[0][0].curve, out.runs[0][0].curve);
    }
}
