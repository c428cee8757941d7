//! Options (Sutton, Precup & Singh 1999), their multi-time models, and SMDPs.
//!
//! An option `o = (I, π, β)` can start in any state of its initiation set `I`, then takes
//! actions by its policy `π` and, on entering each new state `s'`, stops with probability
//! `β(s')`. Its multi-time model (equations 1–2 of the subgoal paper) is
//!
//! ```text
//! F(s'|s,o) = Σ_k γ^k P(the option stops in s' after exactly k steps | s, o)        (1)
//! R(s,o)    = E[r_{t+1} + γ r_{t+2} + … + γ^{k−1} r_{t+k} | o started in s at t]  (2)
//! ```
//!
//! so that the SMDP Bellman equation reads `V(s) = max_o [R(s,o) + Σ_s' F(s'|s,o) V(s')]`.
//! A transition that ends the episode, or entering a terminal state, ends the option too;
//! a `done` outcome contributes its reward to `R` and no mass to `F`.

use crate::error::{MdpError, PROBABILITY_TOLERANCE, Result, check_positive, check_range};
use crate::model::Mdp;
use crate::policy::{AnyPolicy, DeterministicPolicy, Policy};
use crate::sample::step;
use crate::solve::check_dense;
use crate::space::StateSet;
use crate::{ActionId, OptionId, StateId};
use nalgebra::DMatrix;
use rand::{Rng, RngExt};

/// A Markov option `(I, π, β)` over the states of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkovOption {
    initiation: StateSet,
    policy: AnyPolicy,
    termination: Vec<f64>,
    domain: StateSet,
}

impl MarkovOption {
    /// An option checked against `model`.
    ///
    /// The option's *domain* — the states where it can be in control: its initiation set
    /// and every state it can reach without stopping — is computed here, and the policy
    /// must be a distribution over available actions in each of them. Elsewhere the
    /// policy is never consulted.
    ///
    /// # Errors
    /// [`MdpError::EmptyInitiation`], [`MdpError::InitiationTerminal`],
    /// [`MdpError::Length`] for tables of the wrong size, [`MdpError::Termination`] for
    /// `β` outside `[0, 1]`, and the policy errors of [`Policy::check`] for a domain
    /// state.
    ///
    /// # Complexity
    /// O(transitions of the domain).
    pub fn new<M: Mdp + ?Sized>(
        model: &M,
        initiation: StateSet,
        policy: impl Into<AnyPolicy>,
        termination: Vec<f64>,
    ) -> Result<Self> {
        let policy = policy.into();
        let n = model.n_states();
        if initiation.n_states() != n {
            return Err(MdpError::Length {
                what: "initiation set",
                expected: n,
                found: initiation.n_states(),
            });
        }
        if termination.len() != n {
            return Err(MdpError::Length {
                what: "termination probabilities",
                expected: n,
                found: termination.len(),
            });
        }
        if policy.n_states() != n {
            return Err(MdpError::Length {
                what: "option policy",
                expected: n,
                found: policy.n_states(),
            });
        }
        if let Some((s, &beta)) = termination.iter().enumerate().find(|(_, b)| !(0.0..=1.0).contains(*b)) {
            return Err(MdpError::Termination {
                state: StateId::new(s),
                beta,
            });
        }
        if initiation.is_empty() {
            return Err(MdpError::EmptyInitiation);
        }
        if let Some(s) = initiation.iter().find(|&s| model.is_terminal(s)) {
            return Err(MdpError::InitiationTerminal { state: s });
        }
        let mut domain = initiation.clone();
        let mut stack: Vec<StateId> = initiation.iter().collect();
        while let Some(s) = stack.pop() {
            check_policy_at(model, &policy, s)?;
            let mut found = Vec::new();
            policy.for_each_action(s, |a, pa| {
                if pa <= 0.0 {
                    return;
                }
                for t in model.transitions(s, a) {
                    let x = t.next;
                    if t.prob > 0.0
                        && !t.done
                        && !model.is_terminal(x)
                        && termination[x.index()] < 1.0
                        && !domain.contains(x)
                    {
                        found.push(x);
                    }
                }
            });
            for x in found {
                if domain.insert(x) {
                    stack.push(x);
                }
            }
        }
        Ok(Self {
            initiation,
            policy,
            termination,
            domain,
        })
    }

    /// The one-step option of primitive action `a`: it can start wherever `a` is
    /// available, takes `a`, and stops after one step.
    ///
    /// # Errors
    /// [`MdpError::EmptyInitiation`] when `a` is available nowhere.
    pub fn primitive<M: Mdp + ?Sized>(model: &M, a: ActionId) -> Result<Self> {
        let n = model.n_states();
        let mask: Vec<bool> = StateId::all(n)
            .map(|s| !model.is_terminal(s) && model.is_available(s, a))
            .collect();
        let actions = mask.iter().map(|&m| m.then_some(a)).collect();
        Self::new(
            model,
            StateSet::from_mask(mask),
            DeterministicPolicy::new(actions),
            vec![1.0; n],
        )
    }

    /// The initiation set `I`.
    pub fn initiation(&self) -> &StateSet {
        &self.initiation
    }

    /// Whether the option can start in `s`.
    #[inline]
    pub fn can_start(&self, s: StateId) -> bool {
        self.initiation.contains(s)
    }

    /// `β(s)`, the probability of stopping on entering `s`.
    #[inline]
    pub fn beta(&self, s: StateId) -> f64 {
        self.termination[s.index()]
    }

    /// The option's policy.
    pub fn policy(&self) -> &AnyPolicy {
        &self.policy
    }

    /// The states where the option can be in control.
    pub fn domain(&self) -> &StateSet {
        &self.domain
    }

    /// Number of states of the model the option was built for.
    pub fn n_states(&self) -> usize {
        self.termination.len()
    }
}

fn check_policy_at<M: Mdp + ?Sized, P: Policy>(model: &M, policy: &P, s: StateId) -> Result<()> {
    let (mut sum, mut count) = (0.0, 0);
    let mut bad = None;
    policy.for_each_action(s, |a, p| {
        count += 1;
        sum += p;
        if bad.is_none() && (a.index() >= model.n_actions() || !model.is_available(s, a)) {
            bad = Some(MdpError::UnavailableAction { state: s, action: a });
        }
    });
    if let Some(e) = bad {
        return Err(e);
    }
    if count == 0 {
        return Err(MdpError::MissingAction { state: s });
    }
    if (sum - 1.0).abs() > PROBABILITY_TOLERANCE {
        return Err(MdpError::PolicyRowSum { state: s, sum });
    }
    Ok(())
}

/// How [`OptionModel::compute`] solves equations 1–2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelMethod {
    /// Jacobi iteration of the defining recursions over sparse rows, until the largest
    /// change is at most `tolerance`. Works for any size; its cost per sweep is the
    /// number of transitions times the support of `F`.
    Iterative {
        /// Stop when no entry changes by more than this.
        tolerance: f64,
        /// Iteration limit.
        max_iterations: usize,
    },
    /// Direct LU solution of the linear system on the option's domain: exact up to
    /// rounding, for domains of at most [`DENSE_LIMIT`](crate::solve::DENSE_LIMIT) states.
    Dense,
}

impl Default for ModelMethod {
    fn default() -> Self {
        ModelMethod::Iterative {
            tolerance: 1e-13,
            max_iterations: 1_000_000,
        }
    }
}

/// The multi-time model `F(·|s,o)`, `R(s,o)` of one option, for every state of its domain
/// (empty rows and zero reward elsewhere).
#[derive(Debug, Clone, PartialEq)]
pub struct OptionModel {
    reward: Vec<f64>,
    rows: Vec<Vec<(StateId, f64)>>,
    /// Sweeps done (1 for [`ModelMethod::Dense`]).
    pub iterations: usize,
    /// Largest change of the last sweep (0 for [`ModelMethod::Dense`]).
    pub residual: f64,
    /// Whether the iteration met its tolerance (always true for the dense method).
    pub converged: bool,
}

impl OptionModel {
    /// Computes the model of `option` on `model` with discount `gamma`.
    ///
    /// The recursions solved are, with `β*(s') = 1` for terminal `s'` and `β(s')` else,
    ///
    /// ```text
    /// R(s) = Σ_a π(a|s) Σ_s' P(s'|s,a) [ r(s,a,s') + γ (1 − β*(s')) R(s') ]
    /// F(x|s) = γ Σ_a π(a|s) Σ_s' P(s'|s,a) [ β*(s') 1{s' = x} + (1 − β*(s')) F(x|s') ]
    /// ```
    ///
    /// where outcomes that end the episode keep their reward and drop the rest.
    ///
    /// # Errors
    /// Invalid `gamma` or tolerance; [`MdpError::Length`] when the option belongs to a
    /// model of another size; for the dense method, [`MdpError::TooLarge`] and
    /// [`MdpError::Singular`] (an option that can run forever with `γ = 1`).
    /// Non-convergence of the iterative method is reported in
    /// [`OptionModel::converged`].
    ///
    /// # Example
    /// ```
    /// use hirl_mdp::{FiniteMdp, MarkovOption, ModelMethod, OptionModel, StateId, ActionId, Mdp};
    ///
    /// let mut b = FiniteMdp::builder(2, 1);
    /// b.transition(0, 0, 0, 0.5, 1.0).transition(0, 0, 1, 0.5, 1.0).transition(1, 0, 1, 1.0, 0.0);
    /// let mdp = b.build()?;
    /// // the one-step option of action 0: F = γ P, R = R(s, a)
    /// let o = MarkovOption::primitive(&mdp, ActionId(0))?;
    /// let m = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::Dense)?;
    /// assert_eq!(m.transitions(StateId(0)), &[(StateId(0), 0.45), (StateId(1), 0.45)]);
    /// assert_eq!(m.reward(StateId(0)), 1.0);
    /// # Ok::<(), hirl_mdp::MdpError>(())
    /// ```
    pub fn compute<M: Mdp + ?Sized>(model: &M, option: &MarkovOption, gamma: f64, method: ModelMethod) -> Result<Self> {
        check_range("gamma", gamma, 0.0, 1.0, "must be in [0, 1]")?;
        if option.n_states() != model.n_states() {
            return Err(MdpError::Length {
                what: "option",
                expected: model.n_states(),
                found: option.n_states(),
            });
        }
        match method {
            ModelMethod::Iterative {
                tolerance,
                max_iterations,
            } => {
                check_positive("tolerance", tolerance)?;
                Ok(iterative(model, option, gamma, tolerance, max_iterations))
            }
            ModelMethod::Dense => dense(model, option, gamma),
        }
    }

    /// Number of states of the model this was computed on.
    #[inline]
    pub fn n_states(&self) -> usize {
        self.rows.len()
    }

    /// `R(s, o)`; zero outside the option's domain.
    #[inline]
    pub fn reward(&self, s: StateId) -> f64 {
        self.reward[s.index()]
    }

    /// `F(·|s, o)` as `(state, discounted probability)` in increasing state order.
    #[inline]
    pub fn transitions(&self, s: StateId) -> &[(StateId, f64)] {
        &self.rows[s.index()]
    }

    /// `R(s,o) + Σ_s' F(s'|s,o) V(s')`.
    #[inline]
    pub fn backup(&self, s: StateId, values: &[f64]) -> f64 {
        self.reward[s.index()]
            + self.rows[s.index()]
                .iter()
                .map(|&(x, f)| f * values[x.index()])
                .sum::<f64>()
    }
}

/// `β*`: the stopping probability on entering `x`, one in terminal states.
#[inline]
fn stop_prob<M: Mdp + ?Sized>(model: &M, option: &MarkovOption, x: StateId) -> f64 {
    if model.is_terminal(x) { 1.0 } else { option.beta(x) }
}

fn iterative<M: Mdp + ?Sized>(
    model: &M,
    option: &MarkovOption,
    gamma: f64,
    tolerance: f64,
    max_iterations: usize,
) -> OptionModel {
    let n = model.n_states();
    let domain: Vec<StateId> = option.domain().iter().collect();
    let mut reward = vec![0.0; n];
    let mut rows: Vec<Vec<(StateId, f64)>> = vec![Vec::new(); n];
    let mut next_reward = reward.clone();
    let mut next_rows = rows.clone();
    let mut acc = vec![0.0f64; n];
    let mut touched: Vec<StateId> = Vec::new();
    let (mut iterations, mut residual) = (0, f64::INFINITY);
    while iterations < max_iterations {
        residual = 0.0f64;
        for &s in &domain {
            let mut r = 0.0;
            option.policy().for_each_action(s, |a, pa| {
                for t in model.transitions(s, a) {
                    let w = pa * t.prob;
                    r += w * t.reward;
                    if t.done {
                        continue;
                    }
                    let x = t.next;
                    let b = stop_prob(model, option, x);
                    if b > 0.0 {
                        if acc[x.index()] == 0.0 {
                            touched.push(x);
                        }
                        acc[x.index()] += gamma * w * b;
                    }
                    if b < 1.0 {
                        let c = gamma * w * (1.0 - b);
                        r += c * reward[x.index()];
                        for &(y, f) in &rows[x.index()] {
                            if acc[y.index()] == 0.0 {
                                touched.push(y);
                            }
                            acc[y.index()] += c * f;
                        }
                    }
                }
            });
            touched.sort_unstable();
            touched.dedup();
            let row = &mut next_rows[s.index()];
            row.clear();
            for &y in &touched {
                if acc[y.index()] != 0.0 {
                    row.push((y, acc[y.index()]));
                }
                acc[y.index()] = 0.0;
            }
            touched.clear();
            residual = residual
                .max((r - reward[s.index()]).abs())
                .max(row_distance(row, &rows[s.index()]));
            next_reward[s.index()] = r;
        }
        std::mem::swap(&mut reward, &mut next_reward);
        std::mem::swap(&mut rows, &mut next_rows);
        iterations += 1;
        if residual <= tolerance {
            break;
        }
    }
    OptionModel {
        reward,
        rows,
        iterations,
        residual,
        converged: residual <= tolerance,
    }
}

/// Largest entry-wise difference of two sparse rows sorted by state.
fn row_distance(a: &[(StateId, f64)], b: &[(StateId, f64)]) -> f64 {
    let (mut i, mut j, mut d) = (0, 0, 0.0f64);
    while i < a.len() || j < b.len() {
        match (a.get(i), b.get(j)) {
            (Some(&(x, u)), Some(&(y, v))) if x == y => {
                d = d.max((u - v).abs());
                i += 1;
                j += 1;
            }
            (Some(&(x, u)), Some(&(y, _))) if x < y => {
                d = d.max(u.abs());
                i += 1;
            }
            (Some(_), Some(&(_, v))) | (None, Some(&(_, v))) => {
                d = d.max(v.abs());
                j += 1;
            }
            (Some(&(_, u)), None) => {
                d = d.max(u.abs());
                i += 1;
            }
            (None, None) => break,
        }
    }
    d
}

fn dense<M: Mdp + ?Sized>(model: &M, option: &MarkovOption, gamma: f64) -> Result<OptionModel> {
    let n = model.n_states();
    let domain: Vec<StateId> = option.domain().iter().collect();
    let d = domain.len();
    check_dense("dense option model", d)?;
    let mut pos = vec![usize::MAX; n];
    for (i, s) in domain.iter().enumerate() {
        pos[s.index()] = i;
    }
    // stopping targets: every state with β* > 0 that the domain can enter
    let mut target_pos = vec![usize::MAX; n];
    let mut targets: Vec<StateId> = Vec::new();
    for &s in &domain {
        option.policy().for_each_action(s, |a, _| {
            for t in model.transitions(s, a) {
                if !t.done && stop_prob(model, option, t.next) > 0.0 && target_pos[t.next.index()] == usize::MAX {
                    target_pos[t.next.index()] = 0;
                    targets.push(t.next);
                }
            }
        });
    }
    targets.sort_unstable();
    for (j, x) in targets.iter().enumerate() {
        target_pos[x.index()] = j;
    }
    let mut a = DMatrix::<f64>::identity(d, d);
    let mut b = DMatrix::<f64>::zeros(d, 1 + targets.len());
    for (i, &s) in domain.iter().enumerate() {
        option.policy().for_each_action(s, |act, pa| {
            for t in model.transitions(s, act) {
                let w = pa * t.prob;
                b[(i, 0)] += w * t.reward;
                // an outcome of probability 0 may lead outside the domain
                if t.done || w == 0.0 {
                    continue;
                }
                let x = t.next;
                let beta = stop_prob(model, option, x);
                if beta > 0.0 {
                    b[(i, 1 + target_pos[x.index()])] += gamma * w * beta;
                }
                if beta < 1.0 {
                    a[(i, pos[x.index()])] -= gamma * w * (1.0 - beta);
                }
            }
        });
    }
    let y = a.lu().solve(&b).ok_or(MdpError::Singular {
        what: "the option model",
    })?;
    if y.iter().any(|v| !v.is_finite()) {
        return Err(MdpError::Singular {
            what: "the option model",
        });
    }
    let mut reward = vec![0.0; n];
    let mut rows = vec![Vec::new(); n];
    for (i, &s) in domain.iter().enumerate() {
        reward[s.index()] = y[(i, 0)];
        rows[s.index()] = targets
            .iter()
            .enumerate()
            .filter(|&(j, _)| y[(i, 1 + j)] != 0.0)
            .map(|(j, &x)| (x, y[(i, 1 + j)]))
            .collect();
    }
    Ok(OptionModel {
        reward,
        rows,
        iterations: 1,
        residual: 0.0,
        converged: true,
    })
}

/// What an SMDP agent can choose in a state: a primitive action or an option.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Choice {
    /// A primitive action.
    Primitive(ActionId),
    /// An option.
    Option(OptionId),
}

/// The outcome of executing one choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The state where control returns.
    pub next: StateId,
    /// `r_{t+1} + γ r_{t+2} + … + γ^{k−1} r_{t+k}`.
    pub reward: f64,
    /// `r_{t+1} + … + r_{t+k}`, undiscounted.
    pub total_reward: f64,
    /// `γ^k`.
    pub discount: f64,
    /// Primitive steps `k`.
    pub steps: usize,
    /// Whether the episode ended.
    pub done: bool,
}

/// A semi-Markov decision process: a model together with options over it, and
/// optionally its primitive actions.
///
/// Choices are numbered primitives first (`0..A` when primitives are included), then
/// options.
#[derive(Debug, Clone)]
pub struct Smdp<'m, M: Mdp + ?Sized> {
    model: &'m M,
    options: Vec<MarkovOption>,
    primitives: bool,
}

/// The result of [`Smdp::value_iteration`].
#[derive(Debug, Clone, PartialEq)]
pub struct SmdpSolution {
    /// Optimal SMDP values.
    pub values: Vec<f64>,
    /// The greedy choice per state (`None` in terminal states).
    pub policy: Vec<Option<Choice>>,
    /// Sweeps done.
    pub iterations: usize,
    /// Sup-norm residual of the last sweep.
    pub residual: f64,
    /// Whether the residual met the tolerance.
    pub converged: bool,
}

impl<'m, M: Mdp + ?Sized> Smdp<'m, M> {
    /// An SMDP over `model` with the given options, with or without the primitive
    /// actions.
    ///
    /// # Errors
    /// [`MdpError::InOption`] for an option of a model of another size;
    /// [`MdpError::StateWithoutAction`] for a non-terminal state where nothing can be
    /// chosen.
    pub fn new(model: &'m M, options: Vec<MarkovOption>, primitives: bool) -> Result<Self> {
        for (o, opt) in OptionId::all(options.len()).zip(&options) {
            if opt.n_states() != model.n_states() {
                return Err(MdpError::InOption {
                    option: o,
                    error: Box::new(MdpError::Length {
                        what: "option",
                        expected: model.n_states(),
                        found: opt.n_states(),
                    }),
                });
            }
        }
        let smdp = Self {
            model,
            options,
            primitives,
        };
        for s in StateId::all(model.n_states()) {
            if !model.is_terminal(s) && smdp.choices(s).next().is_none() {
                return Err(MdpError::StateWithoutAction { state: s });
            }
        }
        Ok(smdp)
    }

    /// The underlying model.
    pub fn model(&self) -> &'m M {
        self.model
    }

    /// The options.
    pub fn options(&self) -> &[MarkovOption] {
        &self.options
    }

    /// Whether primitive actions can be chosen.
    pub fn has_primitives(&self) -> bool {
        self.primitives
    }

    /// Number of choice slots: `A + O` with primitives, `O` without.
    pub fn n_choices(&self) -> usize {
        self.options.len() + if self.primitives { self.model.n_actions() } else { 0 }
    }

    /// The slot of a choice.
    ///
    /// # Panics
    /// For a primitive choice when primitives are excluded.
    pub fn index_of(&self, c: Choice) -> usize {
        match c {
            Choice::Primitive(a) => {
                assert!(self.primitives, "primitive {a:?} in an SMDP without primitives");
                a.index()
            }
            Choice::Option(o) => o.index() + if self.primitives { self.model.n_actions() } else { 0 },
        }
    }

    /// The slot of a choice, `None` for a choice this SMDP does not have (an action or
    /// option out of range, or a primitive when primitives are excluded).
    pub fn try_index_of(&self, c: Choice) -> Option<usize> {
        match c {
            Choice::Primitive(a) => (self.primitives && a.index() < self.model.n_actions()).then(|| a.index()),
            Choice::Option(o) => (o.index() < self.options.len()).then(|| self.index_of(c)),
        }
    }

    /// The choice in a slot.
    pub fn choice_at(&self, i: usize) -> Choice {
        let a = if self.primitives { self.model.n_actions() } else { 0 };
        if i < a {
            Choice::Primitive(ActionId::new(i))
        } else {
            Choice::Option(OptionId::new(i - a))
        }
    }

    /// Whether `c` can be chosen in `s` (false for a state or choice out of range).
    pub fn is_available(&self, s: StateId, c: Choice) -> bool {
        if s.index() >= self.model.n_states() {
            return false;
        }
        match c {
            Choice::Primitive(a) => self.primitives && !self.model.is_terminal(s) && self.model.is_available(s, a),
            Choice::Option(o) => self.options.get(o.index()).is_some_and(|opt| opt.can_start(s)),
        }
    }

    /// The choices available in `s`, in slot order.
    pub fn choices(&self, s: StateId) -> impl Iterator<Item = Choice> + '_ {
        (0..self.n_choices())
            .map(|i| self.choice_at(i))
            .filter(move |&c| self.is_available(s, c))
    }

    /// Executes `c` from `s` until it stops, the episode ends, or `max_steps` primitive
    /// steps have been taken.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] for a state the model does not have,
    /// [`MdpError::UnavailableAction`] or [`MdpError::OptionUnavailable`] when `c` cannot
    /// be chosen in `s`, [`MdpError::InvalidParameter`] for `max_steps = 0`.
    pub fn execute(&self, s: StateId, c: Choice, gamma: f64, max_steps: usize, rng: &mut impl Rng) -> Result<Outcome> {
        let n_states = self.model.n_states();
        if s.index() >= n_states {
            return Err(MdpError::StateOutOfRange {
                state: s.index() as u64,
                n_states,
            });
        }
        if max_steps == 0 {
            return Err(MdpError::InvalidParameter {
                name: "max_steps",
                value: 0.0,
                expected: "must be at least 1",
            });
        }
        if !self.is_available(s, c) {
            return Err(match c {
                Choice::Primitive(action) => MdpError::UnavailableAction { state: s, action },
                Choice::Option(option) => MdpError::OptionUnavailable { state: s, option },
            });
        }
        let mut out = Outcome {
            next: s,
            reward: 0.0,
            total_reward: 0.0,
            discount: 1.0,
            steps: 0,
            done: false,
        };
        let mut cur = s;
        loop {
            let a = match c {
                Choice::Primitive(a) => a,
                Choice::Option(o) => self.options[o.index()]
                    .policy()
                    .sample(cur, rng)
                    .ok_or(MdpError::MissingAction { state: cur })?,
            };
            let st = step(self.model, cur, a, rng)?;
            out.reward += out.discount * st.reward;
            out.total_reward += st.reward;
            out.discount *= gamma;
            out.steps += 1;
            out.next = st.next;
            cur = st.next;
            if st.done {
                out.done = true;
                return Ok(out);
            }
            let beta = match c {
                Choice::Primitive(_) => 1.0,
                Choice::Option(o) => self.options[o.index()].beta(cur),
            };
            let stop = beta >= 1.0 || (beta > 0.0 && rng.random::<f64>() < beta);
            if stop || out.steps >= max_steps {
                return Ok(out);
            }
        }
    }

    /// The multi-time model of every option.
    ///
    /// # Errors
    /// As [`OptionModel::compute`], wrapped in [`MdpError::InOption`].
    pub fn option_models(&self, gamma: f64, method: ModelMethod) -> Result<Vec<OptionModel>> {
        OptionId::all(self.options.len())
            .zip(&self.options)
            .map(|(o, opt)| {
                OptionModel::compute(self.model, opt, gamma, method).map_err(|e| MdpError::InOption {
                    option: o,
                    error: Box::new(e),
                })
            })
            .collect()
    }

    /// SMDP value iteration: `V(s) = max_c [R(s,c) + Σ_s' F(s'|s,c) V(s')]` over the
    /// choices of `s`, primitives with `R(s,a)` and `F = γ P`, options with `models`.
    ///
    /// # Errors
    /// Invalid parameters; `models` not one per option; [`MdpError::NonFiniteIterate`]
    /// when a value becomes infinite or NaN.
    pub fn value_iteration(
        &self,
        models: &[OptionModel],
        gamma: f64,
        epsilon: f64,
        max_iterations: usize,
    ) -> Result<SmdpSolution> {
        check_range("gamma", gamma, 0.0, 1.0, "must be in [0, 1]")?;
        check_positive("epsilon", epsilon)?;
        if models.len() != self.options.len() {
            return Err(MdpError::Length {
                what: "option models",
                expected: self.options.len(),
                found: models.len(),
            });
        }
        let n = self.model.n_states();
        let value_of = |s: StateId, c: Choice, v: &[f64]| match c {
            Choice::Primitive(a) => self.model.backup(s, a, gamma, v),
            Choice::Option(o) => models[o.index()].backup(s, v),
        };
        let (mut v, mut next) = (vec![0.0; n], vec![0.0; n]);
        let (mut residual, mut iterations) = (f64::INFINITY, 0);
        // option models reach beyond one-step successors: every state is updated every sweep
        let mut sweeper = crate::solve::Sweeper::dense();
        while iterations < max_iterations {
            residual = sweeper.sweep(self.model, &v, &mut next, |s, old| {
                if self.model.is_terminal(s) {
                    return 0.0;
                }
                self.choices(s)
                    .map(|c| value_of(s, c, old))
                    .fold(f64::NEG_INFINITY, f64::max)
            });
            std::mem::swap(&mut v, &mut next);
            iterations += 1;
            if residual == f64::INFINITY {
                crate::solve::check_iterate("SMDP value iteration", iterations, &v)?;
            }
            if residual <= epsilon {
                break;
            }
        }
        let policy = StateId::all(n)
            .map(|s| {
                if self.model.is_terminal(s) {
                    return None;
                }
                let mut best: Option<(Choice, f64)> = None;
                for c in self.choices(s) {
                    let q = value_of(s, c, &v);
                    if best.is_none_or(|(_, b)| q > b) {
                        best = Some((c, q));
                    }
                }
                best.map(|(c, _)| c)
            })
            .collect();
        Ok(SmdpSolution {
            values: v,
            policy,
            iterations,
            residual,
            converged: residual <= epsilon,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::DENSE_LIMIT;
    use crate::test_models::chain;
    use crate::{FiniteMdp, ValueIteration, rng_stream};

    /// A corridor 0 - 1 - 2 - 3 (terminal) with slip: "right" moves right w.p. 0.8, stays w.p. 0.2.
    fn corridor() -> FiniteMdp {
        corridor_paying(-1.0)
    }

    /// [`corridor`] with `reward` on every move.
    fn corridor_paying(reward: f64) -> FiniteMdp {
        let mut b = FiniteMdp::builder(4, 2);
        for s in 0..3 {
            b.transition(s, 0, s + 1, 0.8, reward).transition(s, 0, s, 0.2, reward);
            b.transition(s, 1, s.saturating_sub(1), 1.0, reward);
        }
        b.terminal(3).initial_state(0);
        b.build().unwrap()
    }

    fn go_right_until(mdp: &FiniteMdp, goal: usize) -> MarkovOption {
        let actions = (0..4).map(|s| (s < 3).then_some(ActionId(0))).collect();
        let beta = (0..4).map(|s| if s == goal { 1.0 } else { 0.0 }).collect();
        let init = StateSet::from_states(4, (0..goal).map(StateId::new)).unwrap();
        MarkovOption::new(mdp, init, DeterministicPolicy::new(actions), beta).unwrap()
    }

    #[test]
    fn iterative_and_dense_models_agree() {
        let mdp = corridor();
        let o = go_right_until(&mdp, 2);
        let it = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::default()).unwrap();
        let de = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::Dense).unwrap();
        assert!(it.converged);
        for s in StateId::all(4) {
            assert!((it.reward(s) - de.reward(s)).abs() < 1e-12);
            assert_eq!(it.transitions(s).len(), de.transitions(s).len());
            for (a, b) in it.transitions(s).iter().zip(de.transitions(s)) {
                assert_eq!(a.0, b.0);
                assert!((a.1 - b.1).abs() < 1e-12);
            }
        }
        // from state 1: one geometric wait of p = 0.8: E[γ^k] = 0.8γ / (1 − 0.2γ)
        let g = 0.9;
        let f = 0.8 * g / (1.0 - 0.2 * g);
        assert_eq!(de.transitions(StateId(1)).len(), 1);
        assert!((de.transitions(StateId(1))[0].1 - f).abs() < 1e-12);
        // R = −E[1 + γ + … + γ^{k−1}] = −(1 − E[γ^k]) / (1 − γ)
        assert!((de.reward(StateId(1)) + (1.0 - f) / (1.0 - g)).abs() < 1e-12);
        // the iteration limit is kept: the slip makes every sweep change F
        let capped = ModelMethod::Iterative {
            tolerance: 1e-13,
            max_iterations: 3,
        };
        let short = OptionModel::compute(&mdp, &o, 0.9, capped).unwrap();
        assert_eq!((short.iterations, short.converged), (3, false));
        assert!(short.residual > 1e-13 && it.iterations > 3);
    }

    #[test]
    fn outcomes_of_probability_zero_do_not_widen_the_domain() {
        // 0 → 1 surely, with a listed outcome of probability 0 to state 2, where the
        // option's policy has no action; 1 is the subgoal
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 1.0, -1.0)
            .transition(0, 0, 2, 0.0, -1.0)
            .transition(2, 0, 0, 1.0, -1.0)
            .transition(1, 0, 1, 1.0, 0.0);
        let mdp = b.build().unwrap();
        let o = MarkovOption::new(
            &mdp,
            StateSet::from_states(3, [StateId(0)]).unwrap(),
            DeterministicPolicy::new(vec![Some(ActionId(0)), None, None]),
            vec![0.0, 1.0, 0.0],
        )
        .unwrap();
        assert_eq!(o.domain().iter().collect::<Vec<_>>(), vec![StateId(0)]);
        for method in [ModelMethod::default(), ModelMethod::Dense] {
            let m = OptionModel::compute(&mdp, &o, 0.9, method).unwrap();
            assert_eq!(m.transitions(StateId(0)), &[(StateId(1), 0.9)]);
            assert_eq!(m.reward(StateId(0)), -1.0);
        }
    }

    #[test]
    fn smdp_values_with_primitives_equal_mdp_values() {
        let mdp = corridor();
        let smdp = Smdp::new(&mdp, vec![go_right_until(&mdp, 2), go_right_until(&mdp, 3)], true).unwrap();
        assert!(smdp.has_primitives() && smdp.options().len() == 2 && smdp.n_choices() == 4);
        assert_eq!(smdp.options()[1], go_right_until(&mdp, 3));
        let options_only = Smdp::new(&mdp, vec![go_right_until(&mdp, 3)], false).unwrap();
        assert!(!options_only.has_primitives() && options_only.n_choices() == 1);
        let models = smdp.option_models(0.95, ModelMethod::Dense).unwrap();
        let sol = smdp.value_iteration(&models, 0.95, 1e-12, 100_000).unwrap();
        let flat = ValueIteration::new(0.95).epsilon(1e-12).solve(&mdp).unwrap();
        for (a, b) in sol.values.iter().zip(&flat.values) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    #[test]
    fn execution_matches_the_model_on_average() {
        let mdp = corridor();
        let o = go_right_until(&mdp, 3);
        let model = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::Dense).unwrap();
        let smdp = Smdp::new(&mdp, vec![o], true).unwrap();
        let mut rng = rng_stream(5, 0);
        let n = 20_000;
        let (mut r, mut disc) = (0.0, 0.0);
        for _ in 0..n {
            let out = smdp
                .execute(StateId(0), Choice::Option(OptionId(0)), 0.9, 10_000, &mut rng)
                .unwrap();
            assert!(out.done);
            r += out.reward;
            disc += out.discount;
        }
        assert!((r / n as f64 - model.reward(StateId(0))).abs() < 0.05);
        // the option ends in the terminal state: F puts mass γ^k on it
        assert!((disc / n as f64 - model.transitions(StateId(0))[0].1).abs() < 0.01);
    }

    #[test]
    fn execution_reports_each_run_and_stops_at_random_where_beta_says() {
        // 0 → 1 → 2 → 3 (terminal), −2 a step; the option stops on entering 1 with
        // probability 1/4, in 2 for sure
        let (mdp, right) = chain(4, -2.0);
        let init = StateSet::from_states(4, [StateId(0)]).unwrap();
        let o = MarkovOption::new(&mdp, init, right, vec![0.0, 0.25, 1.0, 1.0]).unwrap();
        let smdp = Smdp::new(&mdp, vec![o], true).unwrap();
        let g = 0.9;
        let mut rng = rng_stream(6, 0);
        let n = 4000;
        let mut early = 0;
        for _ in 0..n {
            let out = smdp
                .execute(StateId(0), Choice::Option(OptionId(0)), g, 100, &mut rng)
                .unwrap();
            let expected = if out.next == StateId(1) {
                early += 1;
                (1, -2.0, -2.0, g)
            } else {
                (2, -2.0 - 2.0 * g, -4.0, g * g)
            };
            assert_eq!((out.steps, out.reward, out.total_reward, out.discount), expected);
            assert!(!out.done);
        }
        // 1000 expected, binomial standard deviation about 27
        assert!((880..1120).contains(&early), "{early} of {n} stopped in 1");
        // a primitive action stops after its one step; the last step into 3 ends the episode
        let out = smdp
            .execute(StateId(2), Choice::Primitive(ActionId(0)), g, 100, &mut rng)
            .unwrap();
        assert_eq!((out.next, out.steps, out.done, out.reward), (StateId(3), 1, true, -2.0));
    }

    #[test]
    fn smdp_value_iteration_keeps_its_limit_and_picks_the_first_best_choice() {
        // in 0: action 0 pays 0, actions 1 and 2 pay 5, all end in the terminal 1
        let mut b = FiniteMdp::builder(2, 3);
        b.transition(0, 0, 1, 1.0, 0.0)
            .transition(0, 1, 1, 1.0, 5.0)
            .transition(0, 2, 1, 1.0, 5.0);
        let mdp = b.terminal(1).build().unwrap();
        let smdp = Smdp::new(&mdp, vec![], true).unwrap();
        assert!(!smdp.is_available(StateId(1), Choice::Primitive(ActionId(0))));
        assert!(!smdp.is_available(StateId(2), Choice::Primitive(ActionId(0))));
        let sol = smdp.value_iteration(&[], 0.9, 1e-12, 100).unwrap();
        assert_eq!(sol.values, vec![5.0, 0.0]);
        assert_eq!(sol.policy, vec![Some(Choice::Primitive(ActionId(1))), None]);
        // the corridor needs more than one sweep
        let corridor = corridor();
        let smdp = Smdp::new(&corridor, vec![go_right_until(&corridor, 3)], false).unwrap();
        assert!(!smdp.is_available(StateId(0), Choice::Primitive(ActionId(0))));
        let models = smdp.option_models(0.9, ModelMethod::Dense).unwrap();
        let one = smdp.value_iteration(&models, 0.9, 1e-12, 1).unwrap();
        assert_eq!((one.iterations, one.converged), (1, false));
        let all = smdp.value_iteration(&models, 0.9, 1e-12, 100).unwrap();
        assert!(all.converged && all.iterations > 1);
    }

    #[test]
    fn option_validation() {
        let mdp = corridor();
        let actions: Vec<Option<ActionId>> = vec![Some(ActionId(0)), None, None, None];
        let init = StateSet::from_states(4, [StateId(0)]).unwrap();
        // the policy has no action in state 1, which the option reaches without stopping
        let err = MarkovOption::new(
            &mdp,
            init.clone(),
            DeterministicPolicy::new(actions.clone()),
            vec![0.0; 4],
        )
        .unwrap_err();
        assert_eq!(err, MdpError::MissingAction { state: StateId(1) });
        let err =
            MarkovOption::new(&mdp, init, DeterministicPolicy::new(actions), vec![0.0, 1.5, 0.0, 0.0]).unwrap_err();
        assert_eq!(
            err,
            MdpError::Termination {
                state: StateId(1),
                beta: 1.5
            }
        );
        let err = MarkovOption::new(
            &mdp,
            StateSet::empty(4),
            DeterministicPolicy::new(vec![None; 4]),
            vec![1.0; 4],
        )
        .unwrap_err();
        assert_eq!(err, MdpError::EmptyInitiation);
        // the policy must take actions the model offers where the option is in control
        let mut b = FiniteMdp::builder(3, 2);
        b.transition(0, 0, 1, 1.0, 0.0).transition(0, 1, 0, 1.0, 0.0);
        b.transition(1, 0, 2, 1.0, 0.0).terminal(2);
        let m = b.build().unwrap();
        let init = StateSet::from_states(3, [StateId(0)]).unwrap();
        for action in [ActionId(1), ActionId(7)] {
            let policy = DeterministicPolicy::new(vec![Some(ActionId(0)), Some(action), None]);
            let err = MarkovOption::new(&m, init.clone(), policy, vec![0.0, 0.0, 1.0]).unwrap_err();
            assert_eq!(
                err,
                MdpError::UnavailableAction {
                    state: StateId(1),
                    action
                }
            );
        }
        // a primitive option starts only where its action is offered
        let stay = MarkovOption::primitive(&m, ActionId(1)).unwrap();
        assert_eq!(stay.initiation().iter().collect::<Vec<_>>(), [StateId(0)]);
    }

    #[test]
    fn rows_differ_by_their_largest_entry_difference() {
        let row = |v: &[(u32, f64)]| v.iter().map(|&(s, f)| (StateId(s), f)).collect::<Vec<_>>();
        let a = row(&[(0, 0.5), (2, 0.25), (3, 0.1)]);
        let b = row(&[(1, 0.125), (2, 0.75), (5, 0.0625)]);
        // 0 and 3 only in a, 1 and 5 only in b, 2 in both: |0.25 − 0.75| is the largest
        assert_eq!(row_distance(&a, &b), 0.5);
        assert_eq!(row_distance(&b, &a), 0.5);
        assert_eq!(row_distance(&a, &a), 0.0);
        assert_eq!(row_distance(&a, &[]), 0.5);
        assert_eq!(row_distance(&[], &b), 0.75);
        // an entry of one row alone counts in full, wherever it sits
        assert_eq!(row_distance(&row(&[(4, 0.9)]), &b), 0.9);
        assert_eq!(row_distance(&b, &row(&[(4, 0.9)])), 0.9);
        assert_eq!(row_distance(&row(&[(2, 0.75), (9, 0.3)]), &b), 0.3);
    }

    #[test]
    fn without_rewards_the_iteration_still_runs_until_f_settles() {
        // the corridor's model with every reward 0: only F changes from sweep to sweep
        let mdp = corridor_paying(0.0);
        let o = go_right_until(&mdp, 2);
        let it = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::default()).unwrap();
        let de = OptionModel::compute(&mdp, &o, 0.9, ModelMethod::Dense).unwrap();
        assert!(it.converged && it.iterations > 10, "{it:?}");
        for s in StateId::all(4) {
            assert_eq!(it.transitions(s).len(), de.transitions(s).len());
            for (a, b) in it.transitions(s).iter().zip(de.transitions(s)) {
                assert!(a.0 == b.0 && (a.1 - b.1).abs() < 1e-12, "{s:?}: {a:?} against {b:?}");
            }
        }
    }

    #[test]
    fn dense_models_refuse_domains_past_their_limit() {
        // a chain of DENSE_LIMIT + 2 states and an option that runs from 0 to its end
        let n = DENSE_LIMIT + 2;
        let (mdp, right) = chain(n, -1.0);
        let init = StateSet::from_states(n, [StateId(0)]).unwrap();
        let o = MarkovOption::new(&mdp, init, right, vec![0.0; n]).unwrap();
        assert_eq!(o.domain().len(), DENSE_LIMIT + 1);
        assert_eq!(
            OptionModel::compute(&mdp, &o, 0.9, ModelMethod::Dense).unwrap_err(),
            MdpError::TooLarge {
                what: "dense option model",
                n: DENSE_LIMIT + 1,
                limit: DENSE_LIMIT
            }
        );
    }

    #[test]
    fn primitive_options_start_where_their_action_is_offered() {
        let mdp = corridor();
        let right = MarkovOption::primitive(&mdp, ActionId(0)).unwrap();
        assert_eq!(
            right.initiation().iter().collect::<Vec<_>>(),
            [StateId(0), StateId(1), StateId(2)]
        );
        assert_eq!(right.n_states(), 4);
        assert!((0..4).all(|s| right.beta(StateId(s)) == 1.0));
        let model = OptionModel::compute(&mdp, &right, 0.9, ModelMethod::Dense).unwrap();
        assert_eq!(model.n_states(), 4);
    }
}
