//! Learning on the abstract space with refinement (section V of the subgoal paper).
//!
//! The paper's learner has "access to the original actions as well as all options, but
//! makes decisions only based on the abstract partition space information". It decides
//! on blocks: in state `s` it looks up the block
//! `B = block(s)` and picks among the block's choices — every option in use and every
//! primitive action that all states of `B` can start — by ε-greedy SMDP Q-learning on
//! `Q_P(B, c)`. Each block also has a *stability set*: the choices it has been made
//! δ-stable and ε-homogeneous for. At first that is the options in use (the partition
//! was derived from them alone).
//!
//! Beside `Q_P` the learner keeps a value function on the original states, `Q(s, ·)` over
//! primitive actions and options, learned from the same experience: every primitive step
//! updates `Q(s_t, a_t)` (Q-learning is off-policy, so steps taken inside an option
//! count), and every executed option updates `Q(s, o)` by the SMDP rule. An entry of `Q`
//! starts, when first updated, from the block's entry for the same choice: the abstract
//! values are the prior of the original ones (the paper's "previously learned value
//! function as a starting point"), so the two differ only where experience in `s`
//! contradicts its block.
//!
//! After each decision in `s`, once `s` has been the source of `min_visits` primitive
//! steps and `warmup_steps` primitive steps have been taken in all (whether or not any
//! episode has ended: in a large task the first episodes may all be cut off, and a
//! warm-up that waited for an ended episode would then never pass), the learner compares the best abstract value
//! with the best original value (see [`Disagreement`]). When they differ by more than
//! the bound of theorem 2, `2 ε_P / (1 − γ)` for the tolerance `ε_P` the caller sets, the
//! primitive action with the highest learned `Q(s, a)` joins `B`'s stability set and `B`
//! is refined for it: cut (sort-and-cut, as in phases 1 and 2) until every piece is
//! ε-homogeneous in reward and δ-stable with respect to every block for every choice of
//! its stability set. The pieces inherit the stability set and, as
//! [`PartitionLearning::piece_values`] says, `Q_P(B, ·)` or the means of their own states'
//! learned `Q(s, ·)`. Only the
//! block that disagreed is refined; the others keep their blocks, so refinement stays
//! local to where the abstraction failed. Where the state's best primitive is in the
//! stability set already, the paper's rule has nothing to add; such disagreements are
//! counted, or, with [`PartitionLearning::tighten`], answered by halving the block's own
//! δ and ε and refining it again.
//!
//! Steps are counted in primitive actions, learning curves are per episode
//! ([`LearnerEpisode`]), and [`PartitionLearner::value_report`] and
//! [`PartitionLearner::theorem3`] give the value loss against the bound and theorem 3's
//! condition.

use crate::abstraction::AbstractSmdp;
use crate::dynamics::{Dynamics, merge_row};
use crate::error::{PartitionError, Result, as_parameter_error, check_non_negative, check_range};
use crate::evaluate::{evaluate_choices, expected_value};
use crate::options::OptionSet;
use crate::refine::TRANSITION_TOLERANCE;
use crate::stability::REWARD_TOLERANCE;
use crate::theorems::{Theorem2, Theorem3, theorem2, theorem2_bound, theorem3};
use hirl_mdp::{
    ActionId, BlockId, Choice, LearningRate, Mdp, MdpError, OptionId, Partition, Policy, QLearning, StateId, StateSet,
    Termination, learn::finite_initial, sample_from, step,
};
use rand::{Rng, RngExt};
use serde::Serialize;

/// How the learner explores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Exploration {
    /// A uniformly random choice among the block's choices (plain ε-greedy on `Q_P`).
    Uniform,
    /// The best choice of the value function on the original states, over everything the
    /// state allows (ties broken at random): entries never updated keep their initial
    /// value, so an optimistic `initial_q` makes exploration systematic, as in flat
    /// Q-learning.
    OriginalGreedy,
    /// A uniformly random primitive action among the block's choices (uniform among all
    /// of them where the block has none), as flat Q-learning explores: an exploratory
    /// option is a long jump to its subgoal, and with many options such jumps come every
    /// few decisions and hold the learner near the subgoals.
    Primitives,
}

/// Which two values the refinement test compares (the paper's sentence admits both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Disagreement {
    /// `max Q(s, ·) − Q(s, c*)`: at the state itself, the best learned value of the
    /// original space against the learned value of the block's greedy choice `c*`. Both
    /// are learned from the same experience in `s`, so learning lag does not show up as
    /// disagreement.
    SameState,
    /// `|max_c Q_P(B, c) − max Q(s, ·)|`: the block's best value against the state's.
    /// The block's entries are updated on every decision in the block and move faster
    /// than any one state's, so early in learning this reports lag as disagreement.
    BlockValue,
}

/// Where the entries `Q_P(B', ·)` of the blocks made by a refinement start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PieceValues {
    /// Every piece takes its parent's learned entries.
    #[default]
    Parent,
    /// Every piece takes, for each choice, the mean of the original-space entries
    /// `Q(s, c)` over its states that have been updated at least once (the parent's entry
    /// where none has): the pieces start from what the experience in their own states
    /// says, the value function on the original space the learner keeps for that test.
    States,
}

/// Parameters of [`PartitionLearner`].
#[derive(Debug, Clone, PartialEq)]
pub struct PartitionLearning {
    /// Discount, in `(0, 1)`; must equal the discount of the option models.
    pub gamma: f64,
    /// Step size of both value functions.
    pub learning_rate: LearningRate,
    /// Probability of an exploratory choice, in `[0, 1]`.
    pub exploration: f64,
    /// How exploratory choices are made.
    pub explore: Exploration,
    /// Primitive steps after which an episode is cut off (≥ 1).
    pub max_steps: usize,
    /// Initial value of every Q entry (finite).
    pub initial_q: f64,
    /// The tolerance `ε_P` of theorem 2: blocks are refined where abstract and original
    /// values differ by more than `2 ε_P / (1 − γ)` (≥ 0).
    pub epsilon_p: f64,
    /// Primitive steps taken from a state before its disagreement is acted on (≥ 1).
    pub min_visits: u32,
    /// Which values the refinement test compares.
    pub disagreement: Disagreement,
    /// Primitive steps, over all episodes, before the refinement test runs: the first
    /// learned values are transients whose differences say little about the
    /// abstraction. Counted in steps, not in ended episodes, so that the test starts
    /// even when no episode reaches the goal within `max_steps` (≥ 0).
    pub warmup_steps: u64,
    /// δ of equation 8 for refining blocks (≥ 0).
    pub delta: f64,
    /// ε of equation 9 for refining blocks (≥ 0).
    pub epsilon: f64,
    /// Whether to refine at all (without it the learner learns on the fixed partition).
    pub refine: bool,
    /// Where the pieces of a refined block start.
    pub piece_values: PieceValues,
    /// What a disagreement does that adding the state's best primitive action cannot
    /// resolve (the action is in the block's stability set already): with `false` it is
    /// only counted ([`PartitionLearner::unresolved`]); with `true` the block's own
    /// tolerances, δ and ε to begin with, are halved (set to 0 once below 1/1024 of
    /// their start) and the block is refined again for its stability set, so that a block
    /// the approximation lumps too coarsely is cut finer where, and only where, its values
    /// disagree.
    pub tighten: bool,
}

impl Default for PartitionLearning {
    fn default() -> Self {
        Self {
            gamma: 0.95,
            learning_rate: LearningRate::Constant(0.1),
            exploration: 0.1,
            explore: Exploration::Uniform,
            max_steps: 10_000,
            initial_q: 0.0,
            epsilon_p: 0.1,
            min_visits: 10,
            disagreement: Disagreement::SameState,
            warmup_steps: 1000,
            delta: 0.0,
            epsilon: 0.0,
            refine: true,
            piece_values: PieceValues::Parent,
            tighten: false,
        }
    }
}

impl PartitionLearning {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`PartitionError::InvalidParameter`] naming the one out of range.
    pub fn check(&self) -> Result<()> {
        check_range(
            "gamma",
            self.gamma,
            f64::MIN_POSITIVE,
            1.0 - f64::EPSILON,
            "must be in (0, 1)",
        )?;
        // learning rate, exploration, step cap and initial value as Q-learning has them
        let q_learning = QLearning {
            gamma: self.gamma,
            learning_rate: self.learning_rate,
            exploration: self.exploration,
            max_steps: self.max_steps,
            initial_q: self.initial_q,
        };
        q_learning.check().map_err(as_parameter_error)?;
        check_non_negative("epsilon_p", self.epsilon_p)?;
        if self.min_visits == 0 {
            return Err(PartitionError::InvalidParameter {
                name: "min_visits",
                value: 0.0,
                expected: "must be >= 1",
            });
        }
        check_non_negative("delta", self.delta)?;
        check_non_negative("epsilon", self.epsilon)?;
        Ok(())
    }

    fn alpha(&self, visits: u32) -> f64 {
        self.learning_rate.alpha(visits)
    }
}

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LearnerEpisode {
    /// The state it started in.
    pub start: StateId,
    /// Sum of rewards.
    pub total_reward: f64,
    /// `Σ γ^k r_{k+1}`.
    pub discounted_return: f64,
    /// Primitive steps.
    pub steps: usize,
    /// Decisions taken (choices executed).
    pub decisions: usize,
    /// Whether it ended or was cut off.
    pub termination: Termination,
    /// Primitive steps over all episodes so far, this one included.
    pub total_steps: u64,
    /// Blocks after the episode.
    pub n_blocks: usize,
    /// Refinements so far.
    pub refinements: usize,
}

/// One refinement: a primitive action added to a block that disagreed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RefinementEvent {
    /// Episode (0-based) in which it happened.
    pub episode: usize,
    /// Primitive steps taken before it.
    pub total_steps: u64,
    /// The state whose values disagreed.
    pub state: StateId,
    /// The block (learner's numbering) that was refined.
    pub block: usize,
    /// The action added to its stability set.
    pub action: ActionId,
    /// `max_c Q_P(B, c)` at the time.
    pub abstract_value: f64,
    /// `max Q(s, ·)` at the time.
    pub original_value: f64,
    /// Blocks the refined block became (itself included).
    pub pieces: usize,
}

/// The value loss of a learner against theorem 2, see [`PartitionLearner::value_report`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValueReport {
    /// Theorem 2 on the learner's final abstract SMDP (its blocks and action sets).
    pub theorem2: Theorem2,
    /// `Σ_s d₀(s) V*(s)` over the initial distribution.
    pub optimal_value: f64,
    /// The same for the greedy policy on the blocks.
    pub policy_value: f64,
    /// `optimal_value − policy_value`.
    pub policy_loss: f64,
    /// Whether the policy evaluation converged.
    pub policy_evaluation_converged: bool,
}

/// SMDP Q-learning on the blocks of a partition, with a value function on the original
/// states and refinement where they disagree (see the module documentation).
///
/// Choice slots are numbered as in [`hirl_mdp::Smdp`] with primitives: actions `0..A`,
/// then options `A..A+O`; they are also the indices of [`PartitionLearner::dynamics`].
///
/// # Example
/// ```
/// use hirl_mdp::{FiniteMdp, OptionId, StateId, StateSet, ValueIteration, rng_stream};
/// use hirl_partition::*;
///
/// // a corridor 0 … 5: right (0) and left (1) cost 1, entering the goal 5 pays 10
/// let mut b = FiniteMdp::builder(6, 2);
/// for s in 0..5usize {
///     let r = if s == 4 { 9.0 } else { -1.0 };
///     b.transition(s, 0, s + 1, 1.0, r).transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
/// }
/// b.terminal(5).initial_state(0);
/// let mdp = b.build()?;
/// // an option to the subgoal 3, and the partition for it and the task's rewards
/// let goals = StateSet::from_states(6, [StateId(3)])?;
/// let options = OptionSet::to_subgoals(&mdp, &goals, &SubgoalOptions::new(0.9))?;
/// let d = options.dynamics(&mdp, false)?;
/// let p = build_partition(&d, &[0], &PartitionParams { delta: 0.5, epsilon: Some(5.0) })?;
/// let params = PartitionLearning { gamma: 0.9, ..PartitionLearning::default() };
/// let mut learner = PartitionLearner::new(&mdp, &options, p.blocks.partition(), &[OptionId(0)], params)?;
/// let mut rng = rng_stream(7, 0);
/// for _ in 0..300 {
///     learner.episode(&mut rng)?;
/// }
/// let v = evaluate_choices(learner.dynamics(), &learner.greedy_indices(), 1e-10, 10_000, None)?;
/// let v_star = ValueIteration::new(0.9).epsilon(1e-12).solve(&mdp)?.values;
/// assert!((v.values[0] - v_star[0]).abs() <= 0.05 * v_star[0].abs());
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
pub struct PartitionLearner<'m, M: Mdp + ?Sized> {
    mdp: &'m M,
    options: &'m OptionSet,
    dynamics: Dynamics,
    params: PartitionLearning,
    n_actions: usize,
    width: usize,
    threshold: f64,
    /// The rounding allowance added to ε in reward comparisons.
    reward_tolerance: f64,
    block_of: Vec<u32>,
    blocks: Vec<Vec<StateId>>,
    terminal_block: Vec<bool>,
    stable: Vec<bool>,
    /// Per block, the factor on δ and ε its refinement uses (1 at first, see
    /// [`PartitionLearning::tighten`]).
    block_scale: Vec<f64>,
    tightenings: u64,
    qp: Vec<f64>,
    qp_visits: Vec<u32>,
    qo: Vec<f64>,
    qo_visits: Vec<u32>,
    state_visits: Vec<u32>,
    start: Vec<(StateId, f64)>,
    steps: u64,
    history: Vec<LearnerEpisode>,
    events: Vec<RefinementEvent>,
    unresolved: u64,
}

/// What executing one choice did.
struct Executed {
    next: StateId,
    reward: f64,
    total_reward: f64,
    discount: f64,
    steps: usize,
    done: bool,
}

impl<'m, M: Mdp + ?Sized> PartitionLearner<'m, M> {
    /// A fresh learner on `mdp` (the task), with the options of `options` (built or
    /// carried over to this model, see [`OptionSet::for_model`]), starting from the
    /// blocks of `partition` made stable for the options of `in_use`.
    ///
    /// Blocks are first split so that each holds only terminal or only non-terminal
    /// states and its states agree on which primitive actions are available. A block's
    /// choices are then the options of `in_use` and the primitive actions that all its
    /// states can start; its stability set is the options of `in_use` among them.
    ///
    /// # Errors
    /// Invalid parameters; `gamma` different from the options' discount;
    /// [`PartitionError::StateCount`] for a partition or options of another model;
    /// [`PartitionError::UnknownChoice`] for an option id not in `options`;
    /// [`PartitionError::BlockWithoutChoice`] for a block of non-terminal states without
    /// any choice available in all its states.
    pub fn new(
        mdp: &'m M,
        options: &'m OptionSet,
        partition: &Partition,
        in_use: &[OptionId],
        params: PartitionLearning,
    ) -> Result<Self> {
        let init = params.initial_q;
        Self::with_initial_values(mdp, options, partition, in_use, params, |_, _| init)
    }

    /// As [`PartitionLearner::new`], with the initial values given per state and choice
    /// instead of `params.initial_q` (which is not used): `Q_P(B, c)` starts from the mean
    /// of `initial(s, c)` over the states of `B` (every state of a block can start each of
    /// its choices), and an entry `Q(s, c)` of the original states holds `initial(s, c)`
    /// until its first update (which starts from the block's entry, see the module
    /// documentation; [`Exploration::OriginalGreedy`] reads the entries never updated). With `initial(s, c) =
    /// R(s, c)`, the reward of the choice's multi-time model (equation 2 of the subgoal
    /// paper, [`ChoiceModel::reward`](crate::ChoiceModel::reward) of
    /// [`PartitionLearner::dynamics`]), every entry starts from the value of executing its
    /// choice once with the future taken as 0, and a block's entry from the mean of its
    /// states' (the block's reward in phase 2 differs from each state's by at most ε).
    /// Blocks made by refinement start as [`PartitionLearning::piece_values`] says, as with
    /// `new`.
    ///
    /// # Errors
    /// As [`PartitionLearner::new`]; [`PartitionError::InvalidParameter`] naming
    /// `initial_q` when `initial` gives a value that is not finite for an available pair.
    ///
    /// # Complexity
    /// One call of `initial` per available `(s, c)` and one per state of each block for
    /// each of the block's choices.
    pub fn with_initial_values(
        mdp: &'m M,
        options: &'m OptionSet,
        partition: &Partition,
        in_use: &[OptionId],
        params: PartitionLearning,
        initial: impl Fn(StateId, Choice) -> f64,
    ) -> Result<Self> {
        params.check()?;
        let initial = |s: StateId, c: Choice| -> Result<f64> {
            finite_initial(initial(s, c), "must be finite for every available (state, choice)")
                .map_err(as_parameter_error)
        };
        let block_mean = |b: &[StateId], c: Choice| -> Result<f64> {
            let mut sum = 0.0;
            for &s in b {
                sum += initial(s, c)?;
            }
            Ok(sum / b.len() as f64)
        };
        if (params.gamma - options.gamma()).abs() > 1e-12 {
            return Err(PartitionError::InvalidParameter {
                name: "gamma",
                value: params.gamma,
                expected: "must equal the discount of the option models",
            });
        }
        let n = mdp.n_states();
        if partition.n_states() != n {
            return Err(PartitionError::StateCount {
                what: "partition",
                expected: n,
                found: partition.n_states(),
            });
        }
        for &o in in_use {
            if o.index() >= options.len() {
                return Err(PartitionError::UnknownChoice {
                    choice: o.index(),
                    n_choices: options.len(),
                });
            }
        }
        let dynamics = options.dynamics(mdp, true)?;
        let n_actions = mdp.n_actions();
        let width = n_actions + options.len();
        // blocks split by terminal flag and primitive availability
        let mut blocks: Vec<Vec<StateId>> = Vec::new();
        for b in partition.blocks() {
            let mut keyed: Vec<(Vec<bool>, StateId)> = b
                .iter()
                .map(|&s| {
                    let mut key = vec![mdp.is_terminal(s)];
                    key.extend(ActionId::all(n_actions).map(|a| !mdp.is_terminal(s) && mdp.is_available(s, a)));
                    (key, s)
                })
                .collect();
            keyed.sort();
            let mut i = 0;
            while i < keyed.len() {
                let mut j = i;
                while j < keyed.len() && keyed[j].0 == keyed[i].0 {
                    j += 1;
                }
                let mut piece: Vec<StateId> = keyed[i..j].iter().map(|e| e.1).collect();
                piece.sort_unstable();
                blocks.push(piece);
                i = j;
            }
        }
        blocks.sort_by_key(|b| b[0]);
        let mut block_of = vec![0u32; n];
        for (i, b) in blocks.iter().enumerate() {
            for &s in b {
                block_of[s.index()] = i as u32;
            }
        }
        let terminal_block: Vec<bool> = blocks.iter().map(|b| mdp.is_terminal(b[0])).collect();
        let nb = blocks.len();
        let mut qp = vec![f64::NEG_INFINITY; nb * width];
        let mut stable = vec![false; nb * width];
        for (i, b) in blocks.iter().enumerate() {
            if terminal_block[i] {
                continue;
            }
            let mut any = false;
            for &o in in_use {
                let opt = &options.options()[o.index()];
                if b.iter().all(|&s| opt.can_start(s)) {
                    qp[i * width + n_actions + o.index()] = block_mean(b, Choice::Option(o))?;
                    stable[i * width + n_actions + o.index()] = true;
                    any = true;
                }
            }
            for a in ActionId::all(n_actions) {
                if mdp.is_available(b[0], a) {
                    qp[i * width + a.index()] = block_mean(b, Choice::Primitive(a))?;
                    any = true;
                }
            }
            if !any {
                return Err(PartitionError::BlockWithoutChoice {
                    block: BlockId::new(i),
                    state: b[0],
                });
            }
        }
        let mut qo = vec![f64::NEG_INFINITY; n * width];
        for s in StateId::all(n) {
            if mdp.is_terminal(s) {
                continue;
            }
            for a in mdp.actions(s) {
                qo[s.index() * width + a.index()] = initial(s, Choice::Primitive(a))?;
            }
            for (o, opt) in options.options().iter().enumerate() {
                if opt.can_start(s) {
                    qo[s.index() * width + n_actions + o] = initial(s, Choice::Option(OptionId::new(o)))?;
                }
            }
        }
        let scale = dynamics
            .choices()
            .iter()
            .flat_map(|m| m.available().iter().map(move |s| m.reward(s).abs()))
            .fold(1.0f64, f64::max);
        Ok(Self {
            mdp,
            options,
            threshold: theorem2_bound(params.epsilon_p, params.gamma),
            reward_tolerance: REWARD_TOLERANCE * scale,
            dynamics,
            params,
            n_actions,
            width,
            block_of,
            blocks,
            terminal_block,
            stable,
            block_scale: vec![1.0; nb],
            tightenings: 0,
            qp,
            qp_visits: vec![0; nb * width],
            qo_visits: vec![0; n * width],
            qo,
            state_visits: vec![0; n],
            start: mdp.initial_distribution(),
            steps: 0,
            history: Vec::new(),
            events: Vec::new(),
            unresolved: 0,
        })
    }

    /// Runs one episode from a start state drawn from the model's initial distribution.
    ///
    /// # Errors
    /// An option whose policy has no action in a state it reaches (which
    /// [`hirl_mdp::MarkovOption::new`] rules out).
    pub fn episode(&mut self, rng: &mut impl Rng) -> Result<LearnerEpisode> {
        let s = sample_from(&self.start, rng);
        self.episode_from(s, rng)
    }

    /// Runs one episode from `start`, at most `max_steps` primitive steps long.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] for a start the model does not have; otherwise as
    /// [`PartitionLearner::episode`].
    pub fn episode_from(&mut self, start: StateId, rng: &mut impl Rng) -> Result<LearnerEpisode> {
        let n_states = self.mdp.n_states();
        if start.index() >= n_states {
            return Err(MdpError::StateOutOfRange {
                state: start.index() as u64,
                n_states,
            }
            .into());
        }
        let p = self.params.clone();
        let mut ep = LearnerEpisode {
            start,
            total_reward: 0.0,
            discounted_return: 0.0,
            steps: 0,
            decisions: 0,
            termination: Termination::Truncated,
            total_steps: self.steps,
            n_blocks: self.blocks.len(),
            refinements: self.events.len(),
        };
        let mut s = start;
        let mut discount = 1.0;
        if self.mdp.is_terminal(s) {
            ep.termination = Termination::Terminated;
        }
        while ep.termination == Termination::Truncated && ep.steps < p.max_steps {
            let b = self.block_of[s.index()] as usize;
            let slot = self.choose(s, b, rng);
            let out = self.execute(s, slot, p.max_steps - ep.steps, rng)?;
            // SMDP update of the original-space value of an option
            if slot >= self.n_actions {
                let target = out.reward
                    + if out.done {
                        0.0
                    } else {
                        out.discount * self.original_value(out.next)
                    };
                let k = s.index() * self.width + slot;
                if self.qo_visits[k] == 0 {
                    self.qo[k] = self.prior(s, slot);
                }
                self.qo_visits[k] = self.qo_visits[k].saturating_add(1);
                let alpha = p.alpha(self.qo_visits[k]);
                self.qo[k] += alpha * (target - self.qo[k]);
            }
            // SMDP update on the blocks, when the choice belongs to the block's action set
            let k = b * self.width + slot;
            if self.qp[k] != f64::NEG_INFINITY {
                let next_block = self.block_of[out.next.index()] as usize;
                let target = out.reward
                    + if out.done {
                        0.0
                    } else {
                        out.discount * self.block_value(next_block)
                    };
                self.qp_visits[k] = self.qp_visits[k].saturating_add(1);
                let alpha = p.alpha(self.qp_visits[k]);
                self.qp[k] += alpha * (target - self.qp[k]);
            }
            if p.refine && self.steps >= p.warmup_steps {
                self.check_disagreement(s, ep_index(&self.history));
            }
            ep.total_reward += out.total_reward;
            ep.discounted_return += discount * out.reward;
            discount *= out.discount;
            ep.steps += out.steps;
            ep.decisions += 1;
            s = out.next;
            if out.done {
                ep.termination = Termination::Terminated;
            }
        }
        ep.total_steps = self.steps;
        ep.n_blocks = self.blocks.len();
        ep.refinements = self.events.len();
        self.history.push(ep);
        Ok(ep)
    }

    /// ε-greedy on the block's values; exploratory choices as [`Exploration`] says.
    fn choose(&self, s: StateId, b: usize, rng: &mut impl Rng) -> usize {
        let row = &self.qp[b * self.width..(b + 1) * self.width];
        if self.params.exploration > 0.0 && rng.random::<f64>() < self.params.exploration {
            match self.params.explore {
                Exploration::Uniform => {
                    let live = row.iter().filter(|q| **q != f64::NEG_INFINITY).count();
                    let k = rng.random_range(0..live);
                    if let Some((i, _)) = row.iter().enumerate().filter(|(_, q)| **q != f64::NEG_INFINITY).nth(k) {
                        return i;
                    }
                }
                Exploration::Primitives => {
                    let live = row[..self.n_actions]
                        .iter()
                        .filter(|q| **q != f64::NEG_INFINITY)
                        .count();
                    let pool = if live > 0 { &row[..self.n_actions] } else { row };
                    let live = pool.iter().filter(|q| **q != f64::NEG_INFINITY).count();
                    let k = rng.random_range(0..live);
                    if let Some((i, _)) = pool.iter().enumerate().filter(|(_, q)| **q != f64::NEG_INFINITY).nth(k) {
                        return i;
                    }
                }
                Exploration::OriginalGreedy => {
                    return greedy_slot(&self.qo[s.index() * self.width..(s.index() + 1) * self.width], rng);
                }
            }
        }
        greedy_slot(row, rng)
    }

    /// Runs choice `slot` from `s`; every primitive step updates the original-space value.
    fn execute(&mut self, s: StateId, slot: usize, budget: usize, rng: &mut impl Rng) -> Result<Executed> {
        let gamma = self.params.gamma;
        let mut out = Executed {
            next: s,
            reward: 0.0,
            total_reward: 0.0,
            discount: 1.0,
            steps: 0,
            done: false,
        };
        let mut cur = s;
        loop {
            let a = if slot < self.n_actions {
                ActionId::new(slot)
            } else {
                self.options.options()[slot - self.n_actions]
                    .policy()
                    .sample(cur, rng)
                    .ok_or(MdpError::MissingAction { state: cur })?
            };
            let st = step(self.mdp, cur, a, rng)?;
            // Q-learning on the original states
            let target = st.reward
                + if st.done {
                    0.0
                } else {
                    gamma * self.original_value(st.next)
                };
            let k = cur.index() * self.width + a.index();
            if self.qo_visits[k] == 0 {
                self.qo[k] = self.prior(cur, a.index());
            }
            self.qo_visits[k] = self.qo_visits[k].saturating_add(1);
            let alpha = self.params.alpha(self.qo_visits[k]);
            self.qo[k] += alpha * (target - self.qo[k]);
            self.state_visits[cur.index()] = self.state_visits[cur.index()].saturating_add(1);
            out.reward += out.discount * st.reward;
            out.total_reward += st.reward;
            out.discount *= gamma;
            out.steps += 1;
            self.steps += 1;
            out.next = st.next;
            cur = st.next;
            if st.done {
                out.done = true;
                return Ok(out);
            }
            let stop = if slot < self.n_actions {
                true
            } else {
                let beta = self.options.options()[slot - self.n_actions].beta(cur);
                beta >= 1.0 || (beta > 0.0 && rng.random::<f64>() < beta)
            };
            if stop || out.steps >= budget {
                return Ok(out);
            }
        }
    }

    /// `max Q(s, ·)` over the entries updated at least once; where none is, the value of
    /// the state's block (the abstraction is the prior of the original values); 0 in
    /// terminal states.
    fn original_value(&self, s: StateId) -> f64 {
        if self.mdp.is_terminal(s) {
            return 0.0;
        }
        match self.learned_original(s) {
            Some((_, v)) => v,
            None => self.block_value(self.block_of[s.index()] as usize),
        }
    }

    /// The value an original entry starts from when first updated: the block's entry for
    /// the same choice when the block has it, else the block's value.
    fn prior(&self, s: StateId, slot: usize) -> f64 {
        let b = self.block_of[s.index()] as usize;
        let q = self.qp[b * self.width + slot];
        if q != f64::NEG_INFINITY { q } else { self.block_value(b) }
    }

    /// The best entry of `Q(s, ·)` that has been updated, with its slot.
    fn learned_original(&self, s: StateId) -> Option<(usize, f64)> {
        let base = s.index() * self.width;
        let mut best: Option<(usize, f64)> = None;
        for i in 0..self.width {
            if self.qo_visits[base + i] > 0 && best.is_none_or(|(_, v)| self.qo[base + i] > v) {
                best = Some((i, self.qo[base + i]));
            }
        }
        best
    }

    /// The best learned primitive action in `s`.
    fn best_primitive(&self, s: StateId) -> Option<ActionId> {
        let base = s.index() * self.width;
        let mut best: Option<(usize, f64)> = None;
        for a in 0..self.n_actions {
            if self.qo_visits[base + a] > 0 && best.is_none_or(|(_, v)| self.qo[base + a] > v) {
                best = Some((a, self.qo[base + a]));
            }
        }
        best.map(|(a, _)| ActionId::new(a))
    }

    /// `max_c Q_P(B, c)`, 0 for terminal blocks.
    fn block_value(&self, b: usize) -> f64 {
        if self.terminal_block[b] {
            return 0.0;
        }
        self.qp[b * self.width..(b + 1) * self.width]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn check_disagreement(&mut self, s: StateId, episode: usize) {
        if self.state_visits[s.index()] < self.params.min_visits {
            return;
        }
        let b = self.block_of[s.index()] as usize;
        let Some((_, original)) = self.learned_original(s) else {
            return;
        };
        let abstract_value = match self.params.disagreement {
            Disagreement::BlockValue => self.block_value(b),
            Disagreement::SameState => {
                let row = &self.qp[b * self.width..(b + 1) * self.width];
                let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let Some(c) = row.iter().position(|&q| q == best) else {
                    return;
                };
                let k = s.index() * self.width + c;
                if self.qo_visits[k] == 0 {
                    return;
                }
                self.qo[k]
            }
        };
        if (abstract_value - original).abs() <= self.threshold {
            return;
        }
        let Some(a) = self.best_primitive(s) else {
            return;
        };
        if self.qp[b * self.width + a.index()] == f64::NEG_INFINITY {
            self.unresolved += 1;
            return;
        }
        if self.stable[b * self.width + a.index()] {
            if self.params.tighten && self.block_scale[b] > 0.0 {
                self.tighten_block(b);
            } else {
                self.unresolved += 1;
            }
            return;
        }
        self.stable[b * self.width + a.index()] = true;
        let pieces = self.refine_locally(b);
        self.events.push(RefinementEvent {
            episode,
            total_steps: self.steps,
            state: s,
            block: b,
            action: a,
            abstract_value,
            original_value: original,
            pieces,
        });
    }

    /// Halves the tolerances of block `b` (to 0 below 1/1024) and refines it again.
    fn tighten_block(&mut self, b: usize) {
        let half = self.block_scale[b] / 2.0;
        self.block_scale[b] = if half < 1.0 / 1024.0 { 0.0 } else { half };
        self.tightenings += 1;
        self.refine_locally(b);
    }

    /// A new block holding `states`, with the action set and values of block `parent`.
    fn new_block(&mut self, parent: usize, states: Vec<StateId>) -> usize {
        let id = self.blocks.len();
        for &s in &states {
            self.block_of[s.index()] = id as u32;
        }
        self.blocks.push(states);
        self.terminal_block.push(self.terminal_block[parent]);
        let (lo, hi) = (parent * self.width, (parent + 1) * self.width);
        self.qp.extend_from_within(lo..hi);
        self.qp_visits.extend_from_within(lo..hi);
        self.stable.extend_from_within(lo..hi);
        self.block_scale.push(self.block_scale[parent]);
        id
    }

    /// Splits block `b` until each piece is ε-homogeneous and δ-stable for every choice of
    /// its stability set; returns the number of pieces.
    fn refine_locally(&mut self, b: usize) -> usize {
        let mut pieces = vec![b];
        loop {
            let mut split = None;
            for (i, &p) in pieces.iter().enumerate() {
                if let Some(groups) = self.find_split(p) {
                    split = Some((i, groups));
                    break;
                }
            }
            let Some((i, mut groups)) = split else {
                if self.params.piece_values == PieceValues::States {
                    for &p in &pieces {
                        self.values_from_states(p);
                    }
                }
                return pieces.len();
            };
            let p = pieces[i];
            let first = groups.remove(0);
            self.blocks[p] = first;
            for g in groups {
                let id = self.new_block(p, g);
                pieces.push(id);
            }
        }
    }

    /// Sets `Q_P(p, c)`, for every choice of block `p`, to the mean of `Q(s, c)` over its
    /// states `s` where that entry has been updated (left as it is where none has).
    fn values_from_states(&mut self, p: usize) {
        for slot in 0..self.width {
            let k = p * self.width + slot;
            if self.qp[k] == f64::NEG_INFINITY {
                continue;
            }
            let (mut sum, mut n) = (0.0, 0usize);
            for s in &self.blocks[p] {
                let j = s.index() * self.width + slot;
                if self.qo_visits[j] > 0 {
                    sum += self.qo[j];
                    n += 1;
                }
            }
            if n > 0 {
                self.qp[k] = sum / n as f64;
            }
        }
    }

    /// The first cut that block `p` needs for its stability set: by reward, then by the
    /// mass into each target block.
    fn find_split(&self, p: usize) -> Option<Vec<Vec<StateId>>> {
        let members = &self.blocks[p];
        if members.len() < 2 {
            return None;
        }
        let thr_f = self.block_scale[p] * self.params.delta + TRANSITION_TOLERANCE;
        let thr_r = self.block_scale[p] * self.params.epsilon + self.reward_tolerance;
        for slot in 0..self.width {
            if !self.stable[p * self.width + slot] {
                continue;
            }
            let m = self.dynamics.choice(slot);
            let vals: Vec<(f64, StateId)> = members.iter().map(|&s| (m.reward(s), s)).collect();
            let groups = sort_and_cut(vals, thr_r);
            if groups.len() > 1 {
                return Some(groups);
            }
            let mut weights: Vec<(u32, f64, StateId)> = Vec::new();
            let mut row: Vec<(u32, f64)> = Vec::new();
            for &s in members {
                row.clear();
                row.extend(m.row(s).iter().map(|&(x, f)| (self.block_of[x.index()], f)));
                merge_row(&mut row);
                weights.extend(row.iter().map(|&(t, w)| (t, w, s)));
            }
            weights.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
            let mut i = 0;
            while i < weights.len() {
                let t = weights[i].0;
                let mut j = i;
                while j < weights.len() && weights[j].0 == t {
                    j += 1;
                }
                let lo = if j - i < members.len() { 0.0 } else { weights[i].1 };
                if weights[j - 1].1 - lo > thr_f {
                    let vals: Vec<(f64, StateId)> = members
                        .iter()
                        .map(|&s| {
                            let w = weights[i..j].iter().find(|e| e.2 == s).map_or(0.0, |e| e.1);
                            (w, s)
                        })
                        .collect();
                    return Some(sort_and_cut(vals, thr_f));
                }
                i = j;
            }
        }
        None
    }

    /// The greedy choice in `s`: the first best entry of its block's action set.
    pub fn greedy(&self, s: StateId) -> Option<Choice> {
        if self.mdp.is_terminal(s) {
            return None;
        }
        let b = self.block_of[s.index()] as usize;
        let row = &self.qp[b * self.width..(b + 1) * self.width];
        let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        row.iter().position(|&q| q == best).map(|i| self.slot_choice(i))
    }

    fn slot_choice(&self, i: usize) -> Choice {
        if i < self.n_actions {
            Choice::Primitive(ActionId::new(i))
        } else {
            Choice::Option(OptionId::new(i - self.n_actions))
        }
    }

    /// The greedy policy on every state.
    pub fn greedy_policy(&self) -> Vec<Option<Choice>> {
        StateId::all(self.mdp.n_states()).map(|s| self.greedy(s)).collect()
    }

    /// The greedy policy as indices of [`PartitionLearner::dynamics`].
    pub fn greedy_indices(&self) -> Vec<Option<usize>> {
        StateId::all(self.mdp.n_states())
            .map(|s| {
                self.greedy(s).map(|c| match c {
                    Choice::Primitive(a) => a.index(),
                    Choice::Option(o) => self.n_actions + o.index(),
                })
            })
            .collect()
    }

    /// The dynamics of the task: primitives `0..A`, then the options.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// The refinement threshold `2 ε_P / (1 − γ)`.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Number of blocks now.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The current blocks as a partition (numbered by smallest state).
    ///
    /// # Panics
    /// Never for a learner built by [`PartitionLearner::new`] (its blocks always cover the
    /// states exactly once).
    pub fn partition(&self) -> Partition {
        match Partition::from_blocks(self.mdp.n_states(), &self.blocks) {
            Ok(p) => p,
            Err(e) => unreachable!("the learner's blocks are a partition: {e}"),
        }
    }

    /// The choices the block of `s` has been made stable for.
    ///
    /// # Panics
    /// If `s` is not a state of the model.
    pub fn stability_set(&self, s: StateId) -> Vec<Choice> {
        let b = self.block_of[s.index()] as usize;
        (0..self.width)
            .filter(|&i| self.stable[b * self.width + i])
            .map(|i| self.slot_choice(i))
            .collect()
    }

    /// The choices of the block of `s`.
    ///
    /// # Panics
    /// If `s` is not a state of the model.
    pub fn action_set(&self, s: StateId) -> Vec<Choice> {
        let b = self.block_of[s.index()] as usize;
        (0..self.width)
            .filter(|&i| self.qp[b * self.width + i] != f64::NEG_INFINITY)
            .map(|i| self.slot_choice(i))
            .collect()
    }

    /// The abstract SMDP of the current blocks and action sets.
    ///
    /// # Errors
    /// None for a learner built by [`PartitionLearner::new`]; the errors of
    /// [`AbstractSmdp::with_choices`] otherwise.
    pub fn abstract_smdp(&self) -> Result<AbstractSmdp> {
        let p = self.partition();
        let sets: Vec<Vec<usize>> = p
            .blocks()
            .iter()
            .map(|block| {
                let b = self.block_of[block[0].index()] as usize;
                (0..self.width)
                    .filter(|&i| self.qp[b * self.width + i] != f64::NEG_INFINITY)
                    .collect()
            })
            .collect();
        AbstractSmdp::with_choices(&self.dynamics, &p, &sets)
    }

    /// Primitive steps over all episodes.
    pub fn total_steps(&self) -> u64 {
        self.steps
    }

    /// One entry per episode run: the learning curve.
    pub fn history(&self) -> &[LearnerEpisode] {
        &self.history
    }

    /// The refinements, in order.
    pub fn refinements(&self) -> &[RefinementEvent] {
        &self.events
    }

    /// Disagreements above the threshold that the paper's rule cannot act on: the state's
    /// best primitive action is already in the block's stability set (nothing to add; not
    /// counted when tightening acted on it instead), or is not among the block's choices.
    pub fn unresolved(&self) -> u64 {
        self.unresolved
    }

    /// Disagreements acted on by halving a block's tolerances
    /// ([`PartitionLearning::tighten`]).
    pub fn tightenings(&self) -> u64 {
        self.tightenings
    }

    /// `max_c Q_P(block(s), c)`.
    ///
    /// # Panics
    /// If `s` is not a state of the model.
    pub fn abstract_value(&self, s: StateId) -> f64 {
        self.block_value(self.block_of[s.index()] as usize)
    }

    /// `Q_P(block(s), c)`, or `None` when `c` is not in the action set of `s`'s block (or
    /// is not a choice of this learner, or `s` not a state of the model).
    pub fn abstract_q(&self, s: StateId, c: Choice) -> Option<f64> {
        let slot = match c {
            Choice::Primitive(a) if a.index() < self.n_actions => a.index(),
            Choice::Option(o) if o.index() < self.width - self.n_actions => self.n_actions + o.index(),
            _ => return None,
        };
        let v = self.qp[*self.block_of.get(s.index())? as usize * self.width + slot];
        (v != f64::NEG_INFINITY).then_some(v)
    }

    /// `max Q(s, ·)` over the learned entries (the initial value where none is learned).
    pub fn value_on_states(&self, s: StateId) -> f64 {
        self.original_value(s)
    }

    /// The value loss against theorem 2: theorem 2 on the final abstract SMDP for the
    /// optimal values `v_star` of the task, and the loss of the greedy block policy at the
    /// initial distribution (evaluated exactly with the choice models, to `tolerance`).
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for `v_star` of the wrong length; invalid tolerance.
    pub fn value_report(&self, v_star: &[f64], tolerance: f64) -> Result<ValueReport> {
        let smdp = self.abstract_smdp()?;
        let t2 = theorem2(&self.dynamics, &smdp, v_star, tolerance)?;
        let eval = evaluate_choices(&self.dynamics, &self.greedy_indices(), tolerance, 1_000_000, None)?;
        let optimal_value = expected_value(v_star, &self.start);
        let policy_value = expected_value(&eval.values, &self.start);
        Ok(ValueReport {
            theorem2: t2,
            optimal_value,
            policy_value,
            policy_loss: optimal_value - policy_value,
            policy_evaluation_converged: eval.converged,
        })
    }

    /// Theorem 3's condition on the current abstract space: for every state with a path
    /// to `goal`, whether the choices of the blocks allow reaching `goal` with discounted
    /// probability `> δ` (see [`theorem3`]).
    ///
    /// # Errors
    /// As [`theorem3`].
    pub fn theorem3(&self, goal: &StateSet, delta: f64) -> Result<Theorem3> {
        let sets: Vec<Vec<Choice>> = StateId::all(self.mdp.n_states())
            .map(|s| {
                if self.mdp.is_terminal(s) {
                    Vec::new()
                } else {
                    self.action_set(s)
                }
            })
            .collect();
        theorem3(self.mdp, self.options.options(), &sets, goal, self.params.gamma, delta)
    }

    /// The same condition for the greedy block policy alone.
    ///
    /// # Errors
    /// As [`theorem3`].
    pub fn greedy_reach(&self, goal: &StateSet, delta: f64) -> Result<Theorem3> {
        let sets: Vec<Vec<Choice>> = self
            .greedy_policy()
            .into_iter()
            .map(|c| c.into_iter().collect())
            .collect();
        theorem3(self.mdp, self.options.options(), &sets, goal, self.params.gamma, delta)
    }
}

/// The best entry of a row (not `-∞`), ties broken uniformly at random.
fn greedy_slot(row: &[f64], rng: &mut impl Rng) -> usize {
    let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties = row.iter().filter(|q| **q == best).count();
    let k = if ties > 1 { rng.random_range(0..ties) } else { 0 };
    match row.iter().enumerate().filter(|(_, q)| **q == best).nth(k) {
        Some((i, _)) => i,
        None => unreachable!("every non-terminal state and block has a choice"),
    }
}

fn ep_index(history: &[LearnerEpisode]) -> usize {
    history.len()
}

/// Sort-and-cut of `(value, state)` pairs: groups of states, each of width at most `thr`.
fn sort_and_cut(mut vals: Vec<(f64, StateId)>, thr: f64) -> Vec<Vec<StateId>> {
    vals.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut groups: Vec<Vec<StateId>> = Vec::new();
    let mut start = f64::NEG_INFINITY;
    for (v, s) in vals {
        if groups.is_empty() || v - start > thr {
            groups.push(Vec::new());
            start = v;
        }
        if let Some(g) = groups.last_mut() {
            g.push(s);
        }
    }
    for g in &mut groups {
        g.sort_unstable();
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SubgoalOptions;
    use hirl_mdp::FiniteMdp;

    /// A corridor 0 … 4 (4 terminal): right (0) costs 1, entering 4 pays 9; left (1) costs 1.
    fn corridor() -> FiniteMdp {
        let mut b = FiniteMdp::builder(5, 2);
        for s in 0..4usize {
            let r = if s == 3 { 9.0 } else { -1.0 };
            b.transition(s, 0, s + 1, 1.0, r)
                .transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
        }
        b.terminal(4).initial_state(0);
        b.build().unwrap()
    }

    /// The corridor, the option to 2 (γ = 0.9) and the blocks {0, 1}, {2, 3}, {4}.
    fn corridor_with_blocks() -> (FiniteMdp, OptionSet, Partition) {
        let mdp = corridor();
        let goals = StateSet::from_states(5, [StateId(2)]).unwrap();
        let options = OptionSet::to_subgoals(&mdp, &goals, &SubgoalOptions::new(0.9)).unwrap();
        let partition = Partition::from_labels(&[0, 0, 1, 1, 2]).unwrap();
        (mdp, options, partition)
    }

    #[test]
    fn initial_values_of_blocks_are_the_means_over_their_states() {
        let (mdp, options, partition) = corridor_with_blocks();
        let params = PartitionLearning {
            gamma: 0.9,
            ..PartitionLearning::default()
        };
        let mut learner = PartitionLearner::new(&mdp, &options, &partition, &[OptionId(0)], params.clone()).unwrap();
        let d = learner.dynamics().clone();
        let reward = |s: StateId, c: Choice| d.choice(d.index_of(c).unwrap()).reward(s);
        learner =
            PartitionLearner::with_initial_values(&mdp, &options, &partition, &[OptionId(0)], params.clone(), reward)
                .unwrap();
        let right = Choice::Primitive(ActionId(0));
        let to_goal = Choice::Option(OptionId(0));
        // right: −1 in 0, 1 and 2, +9 in 3
        assert_eq!(learner.abstract_q(StateId(1), right), Some(-1.0));
        assert_eq!(learner.abstract_q(StateId(2), right), Some(4.0));
        // the option to 2 starts in 0 and 1 (two steps and one step of −1)
        let expected = (reward(StateId(0), to_goal) + reward(StateId(1), to_goal)) / 2.0;
        assert!((expected + 1.45).abs() < 1e-9, "{expected}");
        assert!((learner.abstract_q(StateId(0), to_goal).unwrap() - expected).abs() < 1e-12);
        assert_eq!(learner.abstract_q(StateId(4), right), None);
        assert_eq!(learner.abstract_q(StateId(0), Choice::Option(OptionId(1))), None);
        // the constant start, and values that are not finite
        let constant = PartitionLearner::new(
            &mdp,
            &options,
            &partition,
            &[OptionId(0)],
            PartitionLearning {
                initial_q: 2.0,
                ..params.clone()
            },
        )
        .unwrap();
        assert_eq!(constant.abstract_q(StateId(2), right), Some(2.0));
        let bad =
            PartitionLearner::with_initial_values(&mdp, &options, &partition, &[OptionId(0)], params, |_, _| f64::NAN);
        assert!(matches!(
            bad,
            Err(PartitionError::InvalidParameter { name: "initial_q", .. })
        ));
    }

    #[test]
    fn refined_pieces_start_from_their_parent_or_from_their_states() {
        let (mdp, options, partition) = corridor_with_blocks();
        let right = Choice::Primitive(ActionId(0));
        let left = Choice::Primitive(ActionId(1));
        let d = options.dynamics(&mdp, true).unwrap();
        let reward = |s: StateId, c: Choice| d.choice(d.index_of(c).unwrap()).reward(s);
        let run = |piece_values| {
            let params = PartitionLearning {
                gamma: 0.9,
                piece_values,
                ..PartitionLearning::default()
            };
            let mut l =
                PartitionLearner::with_initial_values(&mdp, &options, &partition, &[OptionId(0)], params, reward)
                    .unwrap();
            // learned values of "right" in states 2 and 3 (block 1), none of "left"
            let w = l.width;
            for (s, q) in [(2usize, -5.0), (3, 8.0)] {
                l.qo[s * w] = q;
                l.qo_visits[s * w] = 3;
            }
            let b = l.block_of[2] as usize;
            assert_eq!(l.block_of[3] as usize, b);
            l.stable[b * w] = true;
            // "right" pays −1 in 2 and +9 in 3: the block is cut in two
            assert_eq!(l.refine_locally(b), 2);
            assert_ne!(l.block_of[2], l.block_of[3]);
            [
                l.abstract_q(StateId(2), right).unwrap(),
                l.abstract_q(StateId(3), right).unwrap(),
                l.abstract_q(StateId(2), left).unwrap(),
                l.abstract_q(StateId(3), left).unwrap(),
            ]
        };
        // the parent's entries: the mean rewards over {2, 3}
        assert_eq!(run(PieceValues::Parent), [4.0, 4.0, -1.0, -1.0]);
        // each piece's own learned entries, the parent's where its states have none
        assert_eq!(run(PieceValues::States), [-5.0, 8.0, -1.0, -1.0]);
    }

    #[test]
    fn a_disagreement_the_stability_set_cannot_resolve_tightens_the_block_when_asked() {
        let (mdp, options, partition) = corridor_with_blocks();
        let run = |tighten| {
            // δ = 1 lets "right" from 0 (into {0, 1}) and from 1 (out of it) share a block,
            // ε = 1 the option to 2 from 0 (two steps) and from 1 (one step)
            let params = PartitionLearning {
                gamma: 0.9,
                delta: 1.0,
                epsilon: 1.0,
                tighten,
                ..PartitionLearning::default()
            };
            let mut l = PartitionLearner::new(&mdp, &options, &partition, &[OptionId(0)], params).unwrap();
            let (w, b) = (l.width, l.block_of[0] as usize);
            assert_eq!(l.block_of[1] as usize, b);
            l.stable[b * w] = true;
            assert_eq!(l.refine_locally(b), 1);
            // in state 0 "right" is learned far above the block's greedy "left"
            l.state_visits[0] = l.params.min_visits;
            for (slot, q) in [(0, 5.0), (1, -20.0)] {
                l.qo[slot] = q;
                l.qo_visits[slot] = 1;
            }
            l.qp[b * w] = 0.0;
            l.qp[b * w + 1] = 10.0;
            l.qp[b * w + 2] = -100.0;
            l.check_disagreement(StateId(0), 0);
            (
                l.unresolved(),
                l.tightenings(),
                l.block_of[0] == l.block_of[1],
                l.refinements().len(),
            )
        };
        // counted only
        assert_eq!(run(false), (1, 0, true, 0));
        // δ halved to 0.5: the block is cut for "right"
        assert_eq!(run(true), (0, 1, false, 0));
    }
}
