//! [`MaxEntProblem`]: a model, features and demonstrations, checked and compiled once;
//! [`MaxEntProblem::evaluate`] gives the log-likelihood and its gradient at any weights.

use crate::demo::Demonstration;
use crate::dynamics::{Dynamics, Graph, NO_ACTION};
use crate::error::{MaxEntError, Result, check_tables};
use crate::ext::Ext;
use crate::features::{FeatureKind, Features, Reward};
use crate::kernel::extended::{self, ExtBackward, ExtRewards};
use crate::kernel::log::{self, LogBackward, LogRewards};
use crate::kernel::plain::{self, PlainBackward, PlainRewards};
use crate::kernel::{Accumulator, Start};
use crate::params::{FinalState, Kernel, Lengths, MaxEntParams};
use crate::policy::SoftPolicy;
use hirl_mdp::{ActionId, Mdp, StateId};
use rayon::prelude::*;
use std::sync::{Mutex, OnceLock};

/// The Euclidean norm; where the plain sum of squares overflows (entries of 1e160) or
/// underflows, it is taken again scaled by the largest entry. NaN when an entry is.
pub(crate) fn norm(x: &[f64]) -> f64 {
    let plain = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if plain.is_nan() {
        return plain;
    }
    if plain.is_finite() && (plain > 1e-150 || x.iter().all(|&v| v == 0.0)) {
        return plain;
    }
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * x.iter().map(|v| (v / scale) * (v / scale)).sum::<f64>().sqrt()
}

/// The largest span of values, in nats, that the fast kernels are used for: their binary
/// exponents are machine integers, exact far beyond this, and a problem whose rewards times
/// steps could exceed it is computed in log space instead.
pub const FAST_SPAN_LIMIT: f64 = 1e8;

/// The rewards `rows = Φθ` per action slot of `d`, for the log-space kernel.
pub(crate) fn log_rewards(d: &Dynamics, kind: FeatureKind, rows: &[f64], final_state: FinalState) -> LogRewards {
    let slot = (0..d.n_states)
        .flat_map(|s| d.slots(s).map(move |k| (s, k)))
        .map(|(s, k)| match kind {
            FeatureKind::State => rows[s],
            FeatureKind::StateAction => rows[s * d.n_actions + d.act_id[k] as usize],
        })
        .collect();
    let final_value = (final_state == FinalState::Rewarded && kind == FeatureKind::State).then(|| rows.to_vec());
    LogRewards { slot, final_value }
}

/// A checked demonstration, as the passes use it.
#[derive(Debug, Clone)]
struct DemoInfo {
    start: usize,
    horizon: usize,
    group: usize,
    /// `Σ γ^t φ` over the counted steps (the gradient's empirical part).
    counts: Vec<f64>,
    /// The same over decision steps only (the log-likelihood's).
    counts_ll: Vec<f64>,
    /// Decisions taken in live states.
    steps: usize,
    /// `(state, γ^t)` of every counted live step.
    visits: Vec<(usize, f64)>,
}

/// Demonstrations of one goal (or of none).
#[derive(Debug, Clone)]
struct Group {
    goal: Option<usize>,
    k_max: usize,
    starts: Vec<Start>,
    demos: Vec<usize>,
    /// Fast kernel: the largest steps-to-go at which each node's value is needed.
    needed: Option<Vec<i64>>,
}

/// The value of the objective at some weights, and everything computed on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Mean over demonstrations of the per-demonstration log-likelihood (see
    /// [`MaxEntProblem::evaluate`]).
    pub log_likelihood: f64,
    /// What the optimisers maximise: `log_likelihood − (λ/2)‖θ‖²` with `λ` =
    /// [`MaxEntParams::l2`]; equal to `log_likelihood` without a prior.
    pub objective: f64,
    /// Gradient of the objective: `empirical_features − expected_features − λθ`.
    pub gradient: Vec<f64>,
    /// Euclidean norm of the gradient.
    pub grad_norm: f64,
    /// Mean discounted feature counts of the demonstrations.
    pub empirical_features: Vec<f64>,
    /// Mean discounted feature expectation of the soft-optimal policy from the same starts.
    pub expected_features: Vec<f64>,
    /// Log-likelihood of each demonstration, in input order.
    pub demo_log_likelihoods: Vec<f64>,
    /// Decisions of each demonstration in live states (padding in a self-absorbing state
    /// included), in input order: `demo_log_likelihoods[i] / demo_steps[i]` is its
    /// log-likelihood per step.
    pub demo_steps: Vec<usize>,
    /// Expected visitation `Σ_t γ^t D_t(s)` over the counted steps, mean over
    /// demonstrations, one entry per state (terminal states and goals hold 0).
    pub visitation: Vec<f64>,
    /// For state-action features, `Σ_t γ^t D_t(s) π_t(a|s)` at `s · A + a`.
    pub state_action_visitation: Option<Vec<f64>>,
    /// Per goal group (in order of first appearance), the number of steps to go from which
    /// the backward pass found the policy stationary.
    pub stationary_at: Vec<Option<usize>>,
    /// Per goal group, whether the fast kernel ran in extended range because the values of
    /// a step spread too far for plain doubles (always `false` for the log-space kernel).
    pub extended_range: Vec<bool>,
}

impl Evaluation {
    /// Total log-likelihood over total decisions.
    pub fn log_likelihood_per_step(&self) -> f64 {
        let steps: usize = self.demo_steps.iter().sum();
        if steps == 0 {
            return 0.0;
        }
        self.demo_log_likelihoods.iter().sum::<f64>() / steps as f64
    }
}

/// The state distributions `D_t`, `t = 0..=h`, of one demonstration's start, goal and
/// horizon under the soft-optimal policy.
#[derive(Debug, Clone, PartialEq)]
pub struct Distributions {
    /// `states[t][s] = D_t(s)`; mass in terminal states and the goal stays there.
    pub states: Vec<Vec<f64>>,
    /// Mass of episodes ended by a `done` outcome by step `t`.
    pub ended: Vec<f64>,
}

/// Per weight vector, the rewards laid out for the kernel that runs.
enum Prepared {
    Fast(Box<FastPrepared>),
    Log(LogRewards),
}

/// The rewards of the fast kernel: for plain doubles when they fit, and for extended range,
/// laid out only if a pass needs it.
struct FastPrepared {
    plain: Option<PlainRewards>,
    ext: OnceLock<ExtRewards>,
    best: Vec<f64>,
    w: Vec<f64>,
    /// `ln w` per edge for state-action rewards (`None`: the logs of the multiplicities).
    ln_w: Option<Vec<f64>>,
}

impl FastPrepared {
    fn ext(&self, g: &Graph, fixed: &[bool]) -> &ExtRewards {
        self.ext.get_or_init(|| {
            // ln 0 = −∞ (padding); the kernel reads `ln w` only for weights too small for
            // a double, which a multiplicity of 1 or more never is
            let ln_w = self
                .ln_w
                .clone()
                .unwrap_or_else(|| g.edge_mult.iter().map(|&m| m.ln()).collect());
            ExtRewards::new(g, fixed, &self.best, &self.w, ln_w)
        })
    }
}

enum Backward {
    Plain(PlainBackward),
    Extended(ExtBackward),
    Log(LogBackward),
}

impl Backward {
    fn value(&self, k: usize, s: usize) -> f64 {
        match self {
            Backward::Plain(b) => b.value(k, s),
            Backward::Extended(b) => b.value(k, s),
            Backward::Log(b) => b.value(k, s),
        }
    }

    fn stationary_at(&self) -> Option<usize> {
        match self {
            Backward::Plain(b) => b.stationary_at,
            Backward::Extended(b) => b.stationary_at,
            Backward::Log(b) => b.stationary_at,
        }
    }
}

struct GroupResult {
    acc: Accumulator,
    start_values: Vec<(usize, f64)>,
    stationary_at: Option<usize>,
    extended: bool,
}

/// Maximum (causal) entropy IRL on a model, a feature matrix and demonstrations.
///
/// Built once (validation, grouping, compiled dynamics), then evaluated at any weights.
/// See the crate documentation for the recursion and its conventions.
///
/// # Example
/// ```
/// use hirl_maxent::{Demonstration, Features, MaxEntParams, MaxEntProblem};
/// use hirl_mdp::{DeterministicMdp, StateId};
///
/// // a corridor 0 - 1 - 2 with actions left / right (walls stay put), 2 absorbing
/// let next = [0, 1, 0, 2, 2, 2].map(StateId).to_vec();
/// let mdp = DeterministicMdp::new(2, next, vec![0.0; 6], vec![false; 3])?;
/// let phi = Features::state(3, 1, vec![-1.0, -1.0, 0.0])?; // a step cost off the goal
/// let demo = Demonstration::new(vec![StateId(0), StateId(1), StateId(2)])?;
/// let problem = MaxEntProblem::new(&mdp, &phi, &[demo], &MaxEntParams::new(4))?;
/// let at0 = problem.evaluate(&[0.0])?;
/// // under the uniform policy the walker spends more than two steps off the goal
/// assert!(at0.expected_features[0] < -2.0 && at0.gradient[0] > 0.0);
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
pub struct MaxEntProblem<'a, M: Mdp + ?Sized> {
    model: &'a M,
    features: &'a Features,
    params: MaxEntParams,
    dynamics: Dynamics,
    graph: Option<Graph>,
    /// Fast kernel: terminal states and the sink.
    fixed_nodes: Vec<bool>,
    live_nodes: Vec<bool>,
    demos: Vec<DemoInfo>,
    groups: Vec<Group>,
    /// Value histories of finished passes, reused by the next ones (no allocation and no
    /// page faults per evaluation).
    pool_fast: Mutex<Vec<Vec<Ext>>>,
    pool_plain: Mutex<Vec<Vec<f64>>>,
    pool_log: Mutex<Vec<Vec<f64>>>,
}

/// The bytes of one step's values in the largest of the kernels' tables, for `n` states
/// (and the sink node of the fast kernels).
fn value_row_bytes(n: usize) -> usize {
    extended::pitch(n.saturating_add(1)).saturating_mul(size_of::<Ext>().max(size_of::<f64>()))
}

/// Takes a buffer from `pool` (an empty one if none is left or the lock is poisoned).
fn take<T>(pool: &Mutex<Vec<Vec<T>>>) -> Vec<T> {
    pool.lock().ok().and_then(|mut p| p.pop()).unwrap_or_default()
}

/// Returns a buffer to `pool`.
fn give<T>(pool: &Mutex<Vec<Vec<T>>>, buffer: Vec<T>) {
    if let Ok(mut p) = pool.lock() {
        p.push(buffer);
    }
}

impl<M: Mdp + ?Sized> std::fmt::Debug for MaxEntProblem<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MaxEntProblem")
            .field("n_states", &self.dynamics.n_states)
            .field("n_features", &self.features.n_features())
            .field("demonstrations", &self.demos.len())
            .field("goal_groups", &self.groups.len())
            .field("fast_kernel", &self.graph.is_some())
            .field("params", &self.params)
            .finish()
    }
}

impl<'a, M: Mdp + ?Sized> MaxEntProblem<'a, M> {
    /// Checks and compiles a problem.
    ///
    /// # Arguments
    /// - `model`: the dynamics (its rewards are ignored: the reward is `Φθ`).
    /// - `features`: state features for every state, or state-action features for every
    ///   state and action of `model`.
    /// - `demos`: at least one demonstration; with state-action features every one needs
    ///   its actions.
    /// - `params`: horizon, discount and conventions.
    ///
    /// # Errors
    /// Invalid parameters; features that do not fit the model; any demonstration that the
    /// model cannot produce (ids out of range, an unavailable action, an impossible step,
    /// a step past the end of its episode, a start where the episode has ended), that is
    /// longer than the horizon, or that cannot be padded exactly under [`Lengths::Pad`].
    /// Errors name the demonstration, the position and the state. [`MaxEntError::TooLarge`]
    /// for a horizon whose value tables cannot be allocated.
    ///
    /// # Complexity
    /// O(transitions + Σ demonstration lengths · K).
    pub fn new(model: &'a M, features: &'a Features, demos: &[Demonstration], params: &MaxEntParams) -> Result<Self> {
        params.check()?;
        let (n, n_actions) = (model.n_states(), model.n_actions());
        let shape_ok = features.n_states() == n
            && match features.kind() {
                FeatureKind::State => true,
                FeatureKind::StateAction => features.n_actions() == Some(n_actions),
            };
        if !shape_ok {
            return Err(MaxEntError::FeatureShape {
                features_states: features.n_states(),
                features_actions: features.n_actions().unwrap_or(n_actions),
                model_states: n,
                model_actions: n_actions,
            });
        }
        if features.kind() == FeatureKind::StateAction && params.final_state.counts_final() {
            return Err(MaxEntError::FinalStateNeedsStateFeatures {
                convention: params.final_state.name(),
            });
        }
        if demos.is_empty() {
            return Err(MaxEntError::NoDemonstrations);
        }
        let dynamics = Dynamics::compile(model);
        let fast = params.kernel != Kernel::LogSpace && dynamics.deterministic && params.discount == 1.0;
        let graph = fast.then(|| Graph::build(&dynamics, features.kind()));
        check_tables(params.horizon, n, value_row_bytes(n))?;
        let mut fixed_nodes = dynamics.terminal.clone();
        fixed_nodes.push(true);
        let live_nodes = fixed_nodes.iter().map(|f| !f).collect();
        let mut problem = Self {
            model,
            features,
            params: params.clone(),
            dynamics,
            graph,
            fixed_nodes,
            live_nodes,
            demos: Vec::with_capacity(demos.len()),
            groups: Vec::new(),
            pool_fast: Mutex::new(Vec::new()),
            pool_plain: Mutex::new(Vec::new()),
            pool_log: Mutex::new(Vec::new()),
        };
        let weight = 1.0 / demos.len() as f64;
        for (i, demo) in demos.iter().enumerate() {
            let info = problem.check_demo(i, demo)?;
            let goal = demo.goal().map(StateId::index);
            let g = match problem.groups.iter().position(|g| g.goal == goal) {
                Some(g) => g,
                None => {
                    problem.groups.push(Group {
                        goal,
                        k_max: 0,
                        starts: Vec::new(),
                        demos: Vec::new(),
                        needed: None,
                    });
                    problem.groups.len() - 1
                }
            };
            let group = &mut problem.groups[g];
            group.k_max = group.k_max.max(info.horizon);
            group.demos.push(i);
            let start = match group.starts.iter().position(|s| s.horizon == info.horizon) {
                Some(k) => &mut group.starts[k],
                None => {
                    group.starts.push(Start {
                        horizon: info.horizon,
                        starts: Vec::new(),
                        dist: None,
                    });
                    group.starts.last_mut().unwrap_or_else(|| unreachable!("just pushed"))
                }
            };
            match start.starts.iter_mut().find(|(s, _)| *s == info.start) {
                Some(entry) => entry.1 += weight,
                None => start.starts.push((info.start, weight)),
            }
            problem.demos.push(DemoInfo { group: g, ..info });
        }
        for group in &mut problem.groups {
            group.starts.sort_by_key(|s| s.horizon);
            for s in &mut group.starts {
                s.starts.sort_by_key(|&(state, _)| state);
            }
            if let Some(graph) = &problem.graph {
                for s in &mut group.starts {
                    let states: Vec<usize> = s.starts.iter().map(|&(state, _)| state).collect();
                    s.dist = Some(extended::distances(graph, &states, group.goal));
                }
                let pairs: Vec<(usize, &[u32])> = group
                    .starts
                    .iter()
                    .filter_map(|s| s.dist.as_deref().map(|d| (s.horizon, d)))
                    .collect();
                group.needed = Some(extended::slack(&pairs, graph.n_nodes));
            }
        }
        Ok(problem)
    }

    /// Validates demonstration `i` and computes its feature counts.
    fn check_demo(&self, i: usize, demo: &Demonstration) -> Result<DemoInfo> {
        let d = &self.dynamics;
        let (n, n_actions) = (d.n_states, d.n_actions);
        let states = demo.states();
        let actions = demo.actions();
        let horizon = self.params.horizon;
        let sa = self.features.kind() == FeatureKind::StateAction;
        if sa && actions.is_none() {
            return Err(MaxEntError::ActionsRequired { demo: i });
        }
        for (position, s) in states.iter().enumerate() {
            if s.index() >= n {
                return Err(MaxEntError::DemoStateOutOfRange {
                    demo: i,
                    position,
                    state: u64::from(s.0),
                    n_states: n,
                });
            }
        }
        if let Some(acts) = actions {
            if acts.len() + 1 != states.len() {
                return Err(MaxEntError::ActionsLength {
                    demo: i,
                    states: states.len(),
                    actions: acts.len(),
                });
            }
            for (position, a) in acts.iter().enumerate() {
                if a.index() >= n_actions {
                    return Err(MaxEntError::DemoActionOutOfRange {
                        demo: i,
                        position,
                        action: u64::from(a.0),
                        n_actions,
                    });
                }
            }
        }
        let goal = match demo.goal() {
            Some(g) if g.index() >= n => {
                return Err(MaxEntError::GoalOutOfRange {
                    demo: i,
                    goal: u64::from(g.0),
                    n_states: n,
                });
            }
            g => g.map(StateId::index),
        };
        let ends_here = |s: usize| d.terminal[s] || Some(s) == goal;
        let start = states[0].index();
        if ends_here(start) {
            return Err(MaxEntError::DemoStartsAtEnd {
                demo: i,
                state: states[0],
            });
        }
        let transitions = states.len() - 1;
        if transitions > horizon {
            return Err(MaxEntError::DemoTooLong {
                demo: i,
                transitions,
                horizon,
            });
        }
        // walk the path: which steps the dynamics allow, and whether the last state is
        // still live (not terminal, not the goal, not entered by a `done` outcome)
        let mut slots: Vec<Option<usize>> = Vec::with_capacity(transitions);
        let mut last_live = true;
        for t in 0..transitions {
            let (s, next) = (states[t].index(), states[t + 1].index());
            if ends_here(s) || !last_live {
                return Err(MaxEntError::DemoPastEnd {
                    demo: i,
                    position: t,
                    state: states[t],
                });
            }
            let candidates: Vec<usize> = match actions {
                Some(acts) => match d.slot_of(s, acts[t]) {
                    Some(k) => vec![k],
                    None => {
                        return Err(MaxEntError::DemoUnavailableAction {
                            demo: i,
                            position: t,
                            state: states[t],
                            action: acts[t],
                        });
                    }
                },
                None => d.slots(s).collect(),
            };
            let sink = n as u32;
            let continues = candidates
                .iter()
                .any(|&k| d.outcomes(k).any(|j| d.row_next[j] == next as u32));
            let ends = candidates.iter().any(|&k| {
                d.outcomes(k)
                    .any(|j| d.row_next[j] == sink && d.row_named[j] == next as u32)
            });
            if !continues && !ends {
                return Err(MaxEntError::DemoImpossibleStep {
                    demo: i,
                    position: t,
                    state: states[t],
                    next: states[t + 1],
                    action: actions.map(|a| a[t]),
                });
            }
            last_live = continues && !ends_here(next);
            slots.push(actions.map(|_| candidates[0]));
        }
        let last = states[transitions].index();
        let (h, padded_live) = match self.params.lengths {
            Lengths::PerDemonstration => (transitions, false),
            Lengths::Pad if transitions == horizon => (horizon, false),
            Lengths::Pad => {
                if !last_live {
                    (horizon, false)
                } else if d.is_self_absorbing(last) {
                    if actions.is_some() {
                        return Err(MaxEntError::DemoPaddingNeedsActions {
                            demo: i,
                            state: states[transitions],
                        });
                    }
                    (horizon, true)
                } else {
                    return Err(MaxEntError::DemoNotAbsorbing {
                        demo: i,
                        transitions,
                        horizon,
                        state: states[transitions],
                    });
                }
            }
        };
        // discounted feature counts over the (padded) path
        let k_features = self.features.n_features();
        let mut counts = vec![0.0; k_features];
        let mut counts_ll = vec![0.0; k_features];
        let mut steps = 0;
        let mut visits = Vec::new();
        let mut discount = 1.0;
        let counts_final = self.params.final_state.counts_final();
        for t in 0..=h {
            let (s, live) = if t <= transitions {
                let live = if t < transitions { true } else { last_live };
                (states[t], live)
            } else {
                (states[transitions], padded_live)
            };
            if live && (t < h || counts_final) {
                let row = match (actions, slots.get(t)) {
                    (Some(acts), Some(_)) => self.features.row(s, acts[t]),
                    _ => self.features.state_row(s),
                };
                for (c, f) in counts.iter_mut().zip(row) {
                    *c += discount * f;
                }
                visits.push((s.index(), discount));
                if t < h {
                    steps += 1;
                    for (c, f) in counts_ll.iter_mut().zip(row) {
                        *c += discount * f;
                    }
                } else if self.params.final_state == FinalState::Rewarded {
                    for (c, f) in counts_ll.iter_mut().zip(row) {
                        *c += discount * f;
                    }
                }
            }
            discount *= self.params.discount;
        }
        Ok(DemoInfo {
            start,
            horizon: h,
            group: 0,
            counts,
            counts_ll,
            steps,
            visits,
        })
    }

    /// Number of features.
    pub fn n_features(&self) -> usize {
        self.features.n_features()
    }

    /// Number of demonstrations.
    pub fn n_demonstrations(&self) -> usize {
        self.demos.len()
    }

    /// The distinct goals (`None`: the model as it is), in order of first appearance: one
    /// backward pass each.
    pub fn goals(&self) -> Vec<Option<StateId>> {
        self.groups.iter().map(|g| g.goal.map(StateId::new)).collect()
    }

    /// The horizon of demonstration `i` (the common horizon under [`Lengths::Pad`]).
    ///
    /// # Panics
    /// If `i` is not below [`MaxEntProblem::n_demonstrations`].
    pub fn horizon_of(&self, i: usize) -> usize {
        self.demos[i].horizon
    }

    /// The demonstrations' visitation: mean over demonstrations of `Σ_t γ^t [s_t = s]`
    /// over the counted steps in live states (padding included), the empirical
    /// counterpart of [`Evaluation::visitation`].
    pub fn empirical_visitation(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.dynamics.n_states];
        let weight = 1.0 / self.demos.len() as f64;
        for demo in &self.demos {
            for &(s, g) in &demo.visits {
                v[s] += weight * g;
            }
        }
        v
    }

    /// Whether the fast kernel (deterministic dynamics, discount 1) runs.
    pub fn uses_fast_kernel(&self) -> bool {
        self.graph.is_some()
    }

    /// The parameters.
    pub fn params(&self) -> &MaxEntParams {
        &self.params
    }

    /// The model.
    pub fn model(&self) -> &M {
        self.model
    }

    /// The features.
    pub fn features(&self) -> &Features {
        self.features
    }

    /// The rewards of `theta` laid out for the kernel, for passes of up to `steps` steps.
    ///
    /// The fast kernels keep binary exponents in machine integers; where the values could
    /// reach [`FAST_SPAN_LIMIT`] nats (the largest reward magnitude times `steps + 1`), the
    /// log-space kernel is used instead, whatever kernel was asked for.
    fn prepare(&self, theta: &[f64], steps: usize) -> Result<Prepared> {
        self.features.check_weights(theta)?;
        let rows = self.features.dot_rows(theta);
        let d = &self.dynamics;
        let largest = rows
            .iter()
            .filter(|r| r.is_finite())
            .fold(0.0f64, |m, r| m.max(r.abs()));
        let graph = self
            .graph
            .as_ref()
            .filter(|_| largest * (steps as f64 + 1.0) <= FAST_SPAN_LIMIT);
        let sa = self.features.kind() == FeatureKind::StateAction;
        let slot_reward = |s: usize, k: usize| {
            if sa {
                rows[s * d.n_actions + d.act_id[k] as usize]
            } else {
                rows[s]
            }
        };
        Ok(match graph {
            Some(g) => {
                let mut best = vec![0.0; g.n_nodes];
                for s in 0..d.n_states {
                    best[s] = if sa {
                        d.slots(s).map(|k| slot_reward(s, k)).fold(f64::NEG_INFINITY, f64::max)
                    } else {
                        rows[s]
                    };
                    if !best[s].is_finite() {
                        best[s] = 0.0;
                    }
                }
                // ln w_e: r(s,a) − r̄(s) for state-action rewards; for state rewards the log
                // of the multiplicity, taken only when the extended kernel needs it. An edge
                // without an action is the sink's or padding (multiplicity 0, ln 0 = −∞).
                let ln_w: Option<Vec<f64>> = sa.then(|| {
                    (0..g.n_nodes)
                        .flat_map(|s| g.edges(s).map(move |e| (s, e)))
                        .map(|(s, e)| match g.edge_slot[e] {
                            NO_ACTION => g.edge_mult[e].ln(),
                            slot => slot_reward(s, slot as usize) - best[s],
                        })
                        .collect()
                });
                let w: Vec<f64> = match &ln_w {
                    Some(ln_w) => ln_w.iter().map(|x| x.exp()).collect(),
                    None => g.edge_mult.clone(),
                };
                let plain = (self.params.kernel == Kernel::Auto)
                    .then(|| {
                        let rewarded = (self.params.final_state == FinalState::Rewarded).then_some(rows.as_slice());
                        let (out, inc) = extended::links(g, &w);
                        PlainRewards::new(g, &self.fixed_nodes, &best, out, inc, rewarded)
                    })
                    .flatten();
                Prepared::Fast(Box::new(FastPrepared {
                    plain,
                    ext: OnceLock::new(),
                    best,
                    w,
                    ln_w,
                }))
            }
            None => Prepared::Log(log_rewards(d, self.features.kind(), &rows, self.params.final_state)),
        })
    }

    /// The backward pass of `goal` up to `k_max` steps to go; with `needed`, only the
    /// values some demonstration of the group can use.
    fn backward(&self, prep: &Prepared, goal: Option<usize>, k_max: usize, needed: Option<&[i64]>) -> Backward {
        let tol = self.params.stationarity_tolerance;
        match (prep, &self.graph) {
            (Prepared::Fast(fp), Some(g)) => {
                if let Some(prw) = &fp.plain {
                    let buffer = take(&self.pool_plain);
                    match plain::backward(g, prw, &self.fixed_nodes, goal, k_max, tol, needed, buffer) {
                        Ok(b) => return Backward::Plain(b),
                        // a step's values spread too far for doubles: the extended kernel
                        Err(buffer) => give(&self.pool_plain, buffer),
                    }
                }
                Backward::Extended(extended::backward(
                    g,
                    fp.ext(g, &self.fixed_nodes),
                    &self.fixed_nodes,
                    goal,
                    k_max,
                    self.params.final_state == FinalState::Rewarded,
                    tol,
                    needed,
                    take(&self.pool_fast),
                ))
            }
            (Prepared::Log(rw), _) => Backward::Log(log::backward(
                &self.dynamics,
                rw,
                self.params.discount,
                goal,
                k_max,
                tol,
                take(&self.pool_log),
            )),
            (Prepared::Fast(..), None) => unreachable!("fast rewards are prepared only with a graph"),
        }
    }

    /// The forward pass of one start group.
    fn forward(
        &self,
        prep: &Prepared,
        back: &Backward,
        goal: Option<usize>,
        start: &Start,
        acc: &mut Accumulator,
        record: Option<&mut Vec<Vec<f64>>>,
    ) {
        let counts_final = self.params.final_state.counts_final();
        let per_slot = self.features.kind() == FeatureKind::StateAction;
        match (prep, back, &self.graph) {
            (Prepared::Fast(fp), Backward::Plain(b), Some(graph)) => {
                let Some(rw) = &fp.plain else {
                    unreachable!("a plain backward pass comes from plain rewards")
                };
                let spec = plain::ForwardSpec {
                    graph,
                    live: &self.live_nodes,
                    goal,
                    counts_final,
                    per_slot,
                };
                plain::forward(&spec, rw, b, start, start.dist.as_deref(), acc, record);
            }
            (Prepared::Fast(fp), Backward::Extended(b), Some(graph)) => {
                let rw = fp.ext(graph, &self.fixed_nodes);
                let spec = extended::ForwardSpec {
                    graph,
                    live: &self.live_nodes,
                    goal,
                    counts_final,
                    per_slot,
                };
                extended::forward(&spec, rw, b, start, start.dist.as_deref(), acc, record);
            }
            (Prepared::Log(rw), Backward::Log(b), _) => {
                let spec = log::ForwardSpec {
                    dynamics: &self.dynamics,
                    gamma: self.params.discount,
                    goal,
                    counts_final,
                    per_slot,
                };
                log::forward(&spec, rw, b, start, acc, record);
            }
            _ => unreachable!("backward and forward of the same kernel"),
        }
    }

    /// Returns the history of `back` to the pool.
    fn recycle(&self, back: Backward) {
        match back {
            Backward::Plain(b) => give(&self.pool_plain, b.values),
            Backward::Extended(b) => give(&self.pool_fast, b.values),
            Backward::Log(b) => give(&self.pool_log, b.values),
        }
    }

    fn run_group(&self, prep: &Prepared, group: &Group) -> GroupResult {
        let n_slots = (self.features.kind() == FeatureKind::StateAction).then_some(self.dynamics.act_id.len());
        let mut acc = Accumulator::new(self.dynamics.n_states, n_slots);
        let back = self.backward(prep, group.goal, group.k_max, group.needed.as_deref());
        for start in &group.starts {
            self.forward(prep, &back, group.goal, start, &mut acc, None);
        }
        let start_values = group
            .demos
            .iter()
            .map(|&i| (i, back.value(self.demos[i].horizon, self.demos[i].start)))
            .collect();
        let stationary_at = back.stationary_at();
        let extended = matches!(back, Backward::Extended(_));
        self.recycle(back);
        GroupResult {
            acc,
            start_values,
            stationary_at,
            extended,
        }
    }

    /// The log-likelihood of the demonstrations at weights `theta`, its gradient, and the
    /// expected visitation.
    ///
    /// The log-likelihood of demonstration `i` of horizon `h` is
    /// `ℓ_i(θ) = Σ_{t<h} γ^t θᵀφ(s_t, a_t) − V_h(s_0)` (plus `γ^h θᵀφ(s_h)` under
    /// [`FinalState::Rewarded`]), the causal log-likelihood in the dual form of Ziebart
    /// (2010), whose gradient is exactly feature matching:
    /// `∇ (1/n) Σ ℓ_i = f̃ − E_π[Σ_t γ^t φ]`. On deterministic dynamics with the
    /// demonstrations' actions it equals `Σ_t γ^t log π_t(a_t|s_t)`; for a path of states
    /// only it is the log-probability of the path minus the θ-independent
    /// `Σ_t γ^t log m_t` (`m_t`: the number of actions that lead from `s_t` to `s_{t+1}`).
    /// Under [`FinalState::CountedUnrewarded`] the gradient also counts the last state,
    /// as the reference does, and is no longer that of `ℓ`.
    ///
    /// # Errors
    /// Weights of the wrong length or not finite; [`MaxEntError::NonFiniteObjective`].
    ///
    /// # Complexity
    /// Per distinct goal, one backward pass of the longest horizon `T`: O(T · outcomes)
    /// (fewer once stationary); per distinct (goal, horizon), one forward pass:
    /// O(h · outcomes). Memory O(T · S) per goal being processed. Goals run in parallel,
    /// and the states of a pass too above 4 096 states; the result does not depend on the
    /// number of threads.
    pub fn evaluate(&self, theta: &[f64]) -> Result<Evaluation> {
        let prep = self.prepare(theta, self.params.horizon)?;
        let results: Vec<GroupResult> = if self.groups.len() > 1 && rayon::current_num_threads() > 1 {
            self.groups.par_iter().map(|g| self.run_group(&prep, g)).collect()
        } else {
            self.groups.iter().map(|g| self.run_group(&prep, g)).collect()
        };
        let n = self.dynamics.n_states;
        let k = self.features.n_features();
        let mut visitation = vec![0.0; n];
        let mut slots =
            (self.features.kind() == FeatureKind::StateAction).then(|| vec![0.0; self.dynamics.act_id.len()]);
        let mut start_value = vec![0.0; self.demos.len()];
        for r in &results {
            for (v, x) in visitation.iter_mut().zip(&r.acc.visitation) {
                *v += x;
            }
            if let (Some(total), Some(part)) = (slots.as_mut(), r.acc.slots.as_ref()) {
                for (v, x) in total.iter_mut().zip(part) {
                    *v += x;
                }
            }
            for &(i, v) in &r.start_values {
                start_value[i] = v;
            }
        }
        let (expected, sa_visitation) = self.expectation(&visitation, slots.as_deref());
        let weight = 1.0 / self.demos.len() as f64;
        let mut empirical = vec![0.0; k];
        let mut lls = Vec::with_capacity(self.demos.len());
        for (i, demo) in self.demos.iter().enumerate() {
            for (e, c) in empirical.iter_mut().zip(&demo.counts) {
                *e += weight * c;
            }
            let reward: f64 = demo.counts_ll.iter().zip(theta).map(|(c, w)| c * w).sum();
            lls.push(reward - start_value[i]);
        }
        let log_likelihood = lls.iter().sum::<f64>() * weight;
        if !log_likelihood.is_finite() {
            return Err(MaxEntError::NonFiniteObjective { value: log_likelihood });
        }
        let lambda = self.params.l2;
        let (objective, gradient): (f64, Vec<f64>) = if lambda > 0.0 {
            let penalty = 0.5 * lambda * theta.iter().map(|w| w * w).sum::<f64>();
            let g = empirical
                .iter()
                .zip(&expected)
                .zip(theta)
                .map(|((a, b), w)| a - b - lambda * w)
                .collect();
            (log_likelihood - penalty, g)
        } else {
            (
                log_likelihood,
                empirical.iter().zip(&expected).map(|(a, b)| a - b).collect(),
            )
        };
        if !objective.is_finite() {
            return Err(MaxEntError::NonFiniteObjective { value: objective });
        }
        if let Some((feature, &value)) = gradient.iter().enumerate().find(|(_, g)| !g.is_finite()) {
            return Err(MaxEntError::NonFiniteGradient { feature, value });
        }
        let grad_norm = norm(&gradient);
        Ok(Evaluation {
            log_likelihood,
            objective,
            gradient,
            grad_norm,
            empirical_features: empirical,
            expected_features: expected,
            demo_log_likelihoods: lls,
            demo_steps: self.demos.iter().map(|d| d.steps).collect(),
            visitation,
            state_action_visitation: sa_visitation,
            stationary_at: results.iter().map(|r| r.stationary_at).collect(),
            extended_range: results.iter().map(|r| r.extended).collect(),
        })
    }

    /// `Σ_s v(s) φ(s)` (state features) or `Σ_{s,a} v(s,a) φ(s,a)`, and for state-action
    /// features the dense `S · A` visitation.
    fn expectation(&self, visitation: &[f64], slots: Option<&[f64]>) -> (Vec<f64>, Option<Vec<f64>>) {
        let d = &self.dynamics;
        let n = d.n_states;
        let mut expected = vec![0.0; self.features.n_features()];
        match slots {
            None => {
                for (s, &v) in visitation.iter().enumerate() {
                    if v != 0.0 {
                        for (e, f) in expected.iter_mut().zip(self.features.state_row(StateId::new(s))) {
                            *e += v * f;
                        }
                    }
                }
                (expected, None)
            }
            Some(slots) => {
                let mut dense = vec![0.0; n * d.n_actions];
                for s in 0..n {
                    for slot in d.slots(s) {
                        let v = slots[slot];
                        let a = d.act_id[slot] as usize;
                        dense[s * d.n_actions + a] = v;
                        if v != 0.0 {
                            let row = self.features.row(StateId::new(s), ActionId::new(a));
                            for (e, f) in expected.iter_mut().zip(row) {
                                *e += v * f;
                            }
                        }
                    }
                }
                (expected, Some(dense))
            }
        }
    }

    /// The expected discounted feature counts `E[Σ_t γ^t φ]` of the soft-optimal policy of
    /// `theta` for `goal` over `horizon` steps, from the start distribution `starts`
    /// (weights as given; they need not sum to one).
    ///
    /// # Errors
    /// Weights as in [`MaxEntProblem::evaluate`]; a horizon of 0 or above the problem's; a
    /// goal or start out of range; a start in a terminal state or at the goal.
    pub fn expected_features_from(
        &self,
        theta: &[f64],
        goal: Option<StateId>,
        horizon: usize,
        starts: &[(StateId, f64)],
    ) -> Result<Vec<f64>> {
        let n = self.dynamics.n_states;
        if horizon == 0 || horizon > self.params.horizon {
            return Err(MaxEntError::InvalidParameter {
                name: "horizon",
                value: horizon as f64,
                expected: "must be in 1..=the problem's horizon",
            });
        }
        if let Some(g) = goal.filter(|g| g.index() >= n) {
            return Err(MaxEntError::GoalOutOfRange {
                demo: 0,
                goal: u64::from(g.0),
                n_states: n,
            });
        }
        let goal = goal.map(StateId::index);
        for (position, &(s, w)) in starts.iter().enumerate() {
            if s.index() >= n {
                return Err(MaxEntError::DemoStateOutOfRange {
                    demo: 0,
                    position,
                    state: u64::from(s.0),
                    n_states: n,
                });
            }
            if self.dynamics.terminal[s.index()] || Some(s.index()) == goal {
                return Err(MaxEntError::DemoStartsAtEnd { demo: 0, state: s });
            }
            crate::error::check_non_negative("start weight", w)?;
        }
        let prep = self.prepare(theta, self.params.horizon)?;
        let back = self.backward(&prep, goal, horizon, None);
        let start = Start {
            horizon,
            starts: starts.iter().map(|&(s, w)| (s.index(), w)).collect(),
            dist: None,
        };
        let n_slots = (self.features.kind() == FeatureKind::StateAction).then_some(self.dynamics.act_id.len());
        let mut acc = Accumulator::new(n, n_slots);
        self.forward(&prep, &back, goal, &start, &mut acc, None);
        Ok(self.expectation(&acc.visitation, acc.slots.as_deref()).0)
    }

    /// The reward `Φθ` of weights `theta` (per state, or per state and action).
    ///
    /// # Errors
    /// Weights of the wrong length or not finite.
    pub fn rewards(&self, theta: &[f64]) -> Result<Reward> {
        self.features.rewards(theta)
    }

    /// The time-dependent soft-optimal policy of `theta` for `goal` (`None`: the model as it
    /// is) over the problem's horizon.
    ///
    /// # Errors
    /// As [`SoftPolicy::new`].
    pub fn soft_policy(&self, theta: &[f64], goal: Option<StateId>) -> Result<SoftPolicy> {
        SoftPolicy::new(self.model, self.features, theta, &self.params, goal)
    }

    /// The state distributions `D_0, …, D_h` of demonstration `demo`'s start, goal and
    /// horizon under the soft-optimal policy of `theta` (`D_0` = its start).
    ///
    /// # Errors
    /// [`MaxEntError::NoSuchDemonstration`]; weights as in [`MaxEntProblem::evaluate`].
    pub fn distributions(&self, theta: &[f64], demo: usize) -> Result<Distributions> {
        let info = self.demos.get(demo).ok_or(MaxEntError::NoSuchDemonstration {
            demo,
            n_demos: self.demos.len(),
        })?;
        let prep = self.prepare(theta, self.params.horizon)?;
        let goal = self.groups[info.group].goal;
        let back = self.backward(&prep, goal, info.horizon, None);
        let start = Start {
            horizon: info.horizon,
            starts: vec![(info.start, 1.0)],
            dist: None,
        };
        // only the recorded distributions are returned: no per-slot sums are kept
        let mut acc = Accumulator::new(self.dynamics.n_states, None);
        let mut rec = Vec::with_capacity(info.horizon + 1);
        self.forward(&prep, &back, goal, &start, &mut acc, Some(&mut rec));
        let n = self.dynamics.n_states;
        let ended = rec.iter().map(|row| row[n]).collect();
        let states = rec.into_iter().map(|mut row| {
            row.truncate(n);
            row
        });
        Ok(Distributions {
            states: states.collect(),
            ended,
        })
    }

    /// `V_k(s)` for `k = 0..=k_max` steps to go under the rewards of `theta` and `goal`,
    /// `values[k][s]`.
    ///
    /// # Errors
    /// Weights as in [`MaxEntProblem::evaluate`]; a goal out of range; a `k_max` that does
    /// not fit in 32 bits, as for the horizon; [`MaxEntError::TooLarge`].
    pub fn values(&self, theta: &[f64], goal: Option<StateId>, k_max: usize) -> Result<Vec<Vec<f64>>> {
        if k_max > u32::MAX as usize {
            return Err(MaxEntError::InvalidParameter {
                name: "k_max",
                value: k_max as f64,
                expected: "must fit in 32 bits",
            });
        }
        let n = self.dynamics.n_states;
        if let Some(g) = goal.filter(|g| g.index() >= n) {
            return Err(MaxEntError::GoalOutOfRange {
                demo: 0,
                goal: u64::from(g.0),
                n_states: n,
            });
        }
        check_tables(k_max, n, value_row_bytes(n))?;
        let prep = self.prepare(theta, k_max)?;
        let back = self.backward(&prep, goal.map(StateId::index), k_max, None);
        Ok((0..=k_max)
            .map(|k| (0..n).map(|s| back.value(k, s)).collect())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::norm;

    #[test]
    fn the_norm_is_the_plain_one_unless_it_overflows_or_underflows() {
        assert_eq!(norm(&[3.0, 4.0]), 5.0);
        // bit for bit the plain sum of squares where it is representable (scaling by the
        // largest entry would give 5.71839138219832)
        let x = [-3.7, 3.5, 2.6];
        assert_eq!(norm(&x), (3.7f64 * 3.7 + 3.5 * 3.5 + 2.6 * 2.6).sqrt());
        assert_eq!(norm(&x), 5.718391382198319);
        // squares that overflow or are subnormal: scaled
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b;
        assert!(close(norm(&[3e160, 4e160]), 5e160), "{}", norm(&[3e160, 4e160]));
        assert!(close(norm(&[3e-160, 4e-160]), 5e-160), "{}", norm(&[3e-160, 4e-160]));
        assert_eq!(norm(&[1e-200]), 1e-200);
        assert_eq!(norm(&[-1e-200, 0.0]), 1e-200);
        // zeros, nothing, infinities and NaN
        assert_eq!(norm(&[0.0, -0.0]), 0.0);
        assert_eq!(norm(&[]), 0.0);
        assert_eq!(norm(&[f64::INFINITY, 1.0]), f64::INFINITY);
        assert_eq!(norm(&[1.0, f64::NEG_INFINITY]), f64::INFINITY);
        assert!(norm(&[f64::NAN, 1.0]).is_nan());
        assert!(norm(&[f64::NAN]).is_nan());
        assert!(norm(&[f64::INFINITY, f64::NAN]).is_nan());
    }
}
