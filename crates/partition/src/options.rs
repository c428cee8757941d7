//! Options to subgoals, learned off-line, with their multi-time models.
//!
//! For a subgoal `g` the option is built as in section IV of the subgoal paper:
//!
//! - initiation set `I`: the non-terminal states other than `g` from which `g` can be
//!   reached, i.e. that have a path of positive-probability transitions to `g` that
//!   does not end the episode before entering `g` (a backward search from `g`);
//! - termination: `β(g) = 1`, and `β(x) = 1` on every state outside `I` (the option
//!   gives up once its subgoal has become unreachable); `β = 0` elsewhere in `I`;
//! - policy: learned off-line by value iteration (hirl-mdp's [`ValueIteration`]) on the
//!   sub-task "reach `g`": the base model's transitions, with every transition into `g`
//!   ending the sub-task. With [`OptionReward::ReachProbability`] (the default) the
//!   sub-task pays 1 on entering `g` and nothing else, so the policy maximises
//!   `E[γ^k]` for reaching `g` after `k` steps — the mass `F(g|s,o)` that equation 8
//!   compares — and does not depend on the task's rewards, so options transfer across
//!   tasks. With [`OptionReward::BaseRewards`] the sub-task keeps the base model's
//!   rewards and adds a bonus on entering `g`. The greedy policy takes the first
//!   maximising action.
//!
//! The models `F(·|s,o)` and `R(s,o)` (equations 1–2) are computed with hirl-mdp's
//! [`OptionModel`]. For a new task on the same states, [`OptionSet::for_model`] keeps the
//! policies and recomputes the models, so that only the rewards change when the
//! dynamics do not.

use crate::dynamics::{ChoiceModel, Dynamics};
use crate::error::{PartitionError, Result, check_positive, check_range};
use crate::graph::Backward;
use hirl_mdp::{
    ActionId, DeterministicPolicy, MarkovOption, Mdp, ModelMethod, OptionId, OptionModel, Policy, StateId, StateSet,
    Transition, ValueIteration,
};

/// The reward of the sub-task an option's policy is learned on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OptionReward {
    /// 1 on entering the subgoal, 0 otherwise: the policy maximises `E[γ^k]` of reaching
    /// the subgoal and is independent of the task's rewards.
    ReachProbability,
    /// The base model's rewards, plus `reach_bonus` on entering the subgoal.
    BaseRewards {
        /// Added to the reward of every transition into the subgoal.
        reach_bonus: f64,
    },
}

/// Parameters of [`OptionSet::to_subgoals`].
#[derive(Debug, Clone, PartialEq)]
pub struct SubgoalOptions {
    /// Discount of the sub-tasks and of the option models, in `(0, 1)`.
    pub gamma: f64,
    /// The sub-task reward.
    pub reward: OptionReward,
    /// Value-iteration tolerance of the sub-tasks (> 0).
    pub epsilon: f64,
    /// Value-iteration sweep limit of the sub-tasks (≥ 1).
    pub max_iterations: usize,
    /// How the option models are computed.
    pub model_method: ModelMethod,
}

impl SubgoalOptions {
    /// Reach-probability sub-tasks with discount `gamma`, value-iteration tolerance
    /// 1e-12, at most 100 000 sweeps, iterative option models.
    pub fn new(gamma: f64) -> Self {
        Self {
            gamma,
            reward: OptionReward::ReachProbability,
            epsilon: 1e-12,
            max_iterations: 100_000,
            model_method: ModelMethod::default(),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`PartitionError::InvalidParameter`] naming the parameter.
    pub fn check(&self) -> Result<()> {
        check_gamma(self.gamma)?;
        check_positive("epsilon", self.epsilon)?;
        if self.max_iterations == 0 {
            return Err(PartitionError::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                expected: "must be >= 1",
            });
        }
        if let OptionReward::BaseRewards { reach_bonus } = self.reward
            && !reach_bonus.is_finite()
        {
            return Err(PartitionError::InvalidParameter {
                name: "reach_bonus",
                value: reach_bonus,
                expected: "must be finite",
            });
        }
        Ok(())
    }
}

fn check_gamma(gamma: f64) -> Result<()> {
    check_range(
        "gamma",
        gamma,
        f64::MIN_POSITIVE,
        1.0 - f64::EPSILON,
        "must be in (0, 1)",
    )
}

/// The sub-task "reach `goal`" over a base model.
struct ReachTask<'m, M: ?Sized> {
    base: &'m M,
    goal: StateId,
    reward: OptionReward,
}

impl<M: Mdp + ?Sized> Mdp for ReachTask<'_, M> {
    fn n_states(&self) -> usize {
        self.base.n_states()
    }
    fn n_actions(&self) -> usize {
        self.base.n_actions()
    }
    fn is_terminal(&self, s: StateId) -> bool {
        self.base.is_terminal(s)
    }
    fn is_available(&self, s: StateId, a: ActionId) -> bool {
        self.base.is_available(s, a)
    }
    fn transitions(&self, s: StateId, a: ActionId) -> impl Iterator<Item = Transition> + '_ {
        let (goal, reward) = (self.goal, self.reward);
        self.base.transitions(s, a).map(move |t| {
            let reached = t.next == goal;
            let r = match (reward, reached) {
                (OptionReward::ReachProbability, true) => 1.0,
                (OptionReward::ReachProbability, false) => 0.0,
                (OptionReward::BaseRewards { reach_bonus }, true) => t.reward + reach_bonus,
                (OptionReward::BaseRewards { .. }, false) => t.reward,
            };
            Transition {
                reward: r,
                done: t.done || reached,
                ..t
            }
        })
    }
    fn initial_distribution(&self) -> Vec<(StateId, f64)> {
        self.base.initial_distribution()
    }
}

/// A set of options over one model with their multi-time models, each with the set of
/// states it is meant to end in (its subgoals).
#[derive(Debug, Clone, PartialEq)]
pub struct OptionSet {
    gamma: f64,
    method: ModelMethod,
    options: Vec<MarkovOption>,
    models: Vec<OptionModel>,
    targets: Vec<StateSet>,
    subgoals: Vec<Option<StateId>>,
    converged: bool,
}

impl OptionSet {
    /// No options yet, with discount `gamma` in `(0, 1)`.
    ///
    /// # Errors
    /// Invalid `gamma`.
    pub fn empty(gamma: f64, method: ModelMethod) -> Result<Self> {
        check_gamma(gamma)?;
        Ok(Self {
            gamma,
            method,
            options: Vec::new(),
            models: Vec::new(),
            targets: Vec::new(),
            subgoals: Vec::new(),
            converged: true,
        })
    }

    /// One option per subgoal (in increasing state order), built and learned as the
    /// module documentation says.
    ///
    /// # Errors
    /// Invalid parameters; [`PartitionError::StateCount`] when `subgoals` is over another
    /// number of states; [`PartitionError::TerminalSubgoal`];
    /// [`PartitionError::UnreachableSubgoal`] for a subgoal no state can reach.
    ///
    /// # Complexity
    /// One value iteration and one option model per subgoal.
    ///
    /// # Example
    /// ```
    /// use hirl_mdp::{FiniteMdp, StateId, StateSet};
    /// use hirl_partition::{OptionSet, SubgoalOptions};
    ///
    /// // a corridor 0 - 1 - 2 with moves right (0) and left (1); subgoal 2
    /// let mut b = FiniteMdp::builder(3, 2);
    /// for s in 0..3usize {
    ///     b.transition(s, 0, (s + 1).min(2), 1.0, -1.0).transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
    /// }
    /// let mdp = b.build()?;
    /// let goals = StateSet::from_states(3, [StateId(2)])?;
    /// let set = OptionSet::to_subgoals(&mdp, &goals, &SubgoalOptions::new(0.9))?;
    /// assert_eq!(set.len(), 1);
    /// // from 0 the option takes two steps: F(2|0,o) = γ²
    /// assert!((set.models()[0].transitions(StateId(0))[0].1 - 0.81).abs() < 1e-9);
    /// # Ok::<(), hirl_partition::PartitionError>(())
    /// ```
    pub fn to_subgoals<M: Mdp + ?Sized>(mdp: &M, subgoals: &StateSet, params: &SubgoalOptions) -> Result<Self> {
        params.check()?;
        if subgoals.n_states() != mdp.n_states() {
            return Err(PartitionError::StateCount {
                what: "subgoal set",
                expected: mdp.n_states(),
                found: subgoals.n_states(),
            });
        }
        let mut set = Self::empty(params.gamma, params.model_method)?;
        let backward = Backward::new(mdp);
        for g in subgoals.iter() {
            set.push_subgoal_with(mdp, g, params, &backward)?;
        }
        Ok(set)
    }

    /// Adds the option to one more subgoal; returns its id.
    ///
    /// # Errors
    /// As [`OptionSet::to_subgoals`].
    pub fn push_subgoal<M: Mdp + ?Sized>(&mut self, mdp: &M, g: StateId, params: &SubgoalOptions) -> Result<OptionId> {
        params.check()?;
        let backward = Backward::new(mdp);
        self.push_subgoal_with(mdp, g, params, &backward)
    }

    fn push_subgoal_with<M: Mdp + ?Sized>(
        &mut self,
        mdp: &M,
        g: StateId,
        params: &SubgoalOptions,
        backward: &Backward,
    ) -> Result<OptionId> {
        let n = mdp.n_states();
        if g.index() >= n {
            return Err(PartitionError::Mdp(hirl_mdp::MdpError::StateOutOfRange {
                state: u64::from(g.0),
                n_states: n,
            }));
        }
        if mdp.is_terminal(g) {
            return Err(PartitionError::TerminalSubgoal { state: g });
        }
        let initiation = backward.reaching(&StateSet::from_states(n, [g])?);
        if initiation.is_empty() {
            return Err(PartitionError::UnreachableSubgoal { state: g });
        }
        let task = ReachTask {
            base: mdp,
            goal: g,
            reward: params.reward,
        };
        let sol = ValueIteration::new(params.gamma)
            .epsilon(params.epsilon)
            .max_iterations(params.max_iterations)
            .solve(&task)?;
        let policy = DeterministicPolicy::new(sol.policy.actions().to_vec());
        let termination: Vec<f64> = StateId::all(n)
            .map(|x| if initiation.contains(x) { 0.0 } else { 1.0 })
            .collect();
        let option = MarkovOption::new(mdp, initiation, policy, termination)?;
        let target = StateSet::from_states(n, [g])?;
        self.converged &= sol.converged;
        self.push(mdp, option, target, Some(g))
    }

    /// Adds a given option; its targets are the non-terminal states where `β = 1`.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for an option of another model; the errors of
    /// [`OptionModel::compute`].
    pub fn push_option<M: Mdp + ?Sized>(&mut self, mdp: &M, option: MarkovOption) -> Result<OptionId> {
        let n = mdp.n_states();
        if option.n_states() != n {
            return Err(PartitionError::StateCount {
                what: "option",
                expected: n,
                found: option.n_states(),
            });
        }
        let target = StateSet::from_mask(
            StateId::all(n)
                .map(|x| !mdp.is_terminal(x) && option.beta(x) >= 1.0)
                .collect(),
        );
        self.push(mdp, option, target, None)
    }

    fn push<M: Mdp + ?Sized>(
        &mut self,
        mdp: &M,
        option: MarkovOption,
        target: StateSet,
        subgoal: Option<StateId>,
    ) -> Result<OptionId> {
        let model = OptionModel::compute(mdp, &option, self.gamma, self.method)?;
        self.converged &= model.converged;
        self.options.push(option);
        self.models.push(model);
        self.targets.push(target);
        self.subgoals.push(subgoal);
        Ok(OptionId::new(self.options.len() - 1))
    }

    /// The same options on another model over the same states (a new task): the
    /// policies, initiation sets and terminations are kept and checked against `mdp`,
    /// and the models are recomputed. States that are terminal in `mdp` (a new goal, for
    /// example) leave the initiation sets and the targets: nothing starts or stops there
    /// but the episode. States from which the kept policy can never stop in `mdp` (its
    /// subgoal has become unreachable: a pick-up it relied on fails elsewhere, say) leave
    /// the initiation set too, and the option stops on entering them (`β = 1`), as
    /// [`OptionSet::to_subgoals`] makes options give up where their subgoal is out of
    /// reach; otherwise the option would run forever from there.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`]; an option invalid on `mdp` (its policy takes an
    /// unavailable action there, or its initiation set holds only terminal states of
    /// `mdp` or only states from which it cannot stop), wrapped in
    /// [`PartitionError::InOption`].
    pub fn for_model<M: Mdp + ?Sized>(&self, mdp: &M) -> Result<Self> {
        let mut set = Self::empty(self.gamma, self.method)?;
        let n = mdp.n_states();
        for (i, o) in self.options.iter().enumerate() {
            if o.n_states() != n {
                return Err(PartitionError::StateCount {
                    what: "option",
                    expected: n,
                    found: o.n_states(),
                });
            }
            let live = |set: &StateSet| {
                StateSet::from_mask(
                    StateId::all(n)
                        .map(|x| set.contains(x) && !mdp.is_terminal(x))
                        .collect(),
                )
            };
            let termination: Vec<f64> = StateId::all(n).map(|x| o.beta(x)).collect();
            let wrap = |e: PartitionError| PartitionError::InOption {
                option: OptionId::new(i),
                error: Box::new(e),
            };
            let mut again = MarkovOption::new(mdp, live(o.initiation()), o.policy().clone(), termination.clone())
                .map_err(|e| wrap(e.into()))?;
            // where the kept policy can no longer stop in `mdp` (its subgoal has become
            // unreachable), the option would run forever: it does not start there, and
            // it gives up on entering such a state
            let stops = can_stop(mdp, &again);
            if again.initiation().iter().any(|s| !stops.contains(s)) {
                let initiation = StateSet::from_mask(
                    StateId::all(n)
                        .map(|x| again.can_start(x) && stops.contains(x))
                        .collect(),
                );
                let termination = StateId::all(n)
                    .map(|x| {
                        if again.domain().contains(x) && !stops.contains(x) {
                            1.0
                        } else {
                            termination[x.index()]
                        }
                    })
                    .collect();
                again =
                    MarkovOption::new(mdp, initiation, o.policy().clone(), termination).map_err(|e| wrap(e.into()))?;
            }
            set.push(mdp, again, live(&self.targets[i]), self.subgoals[i])
                .map_err(wrap)?;
        }
        Ok(set)
    }

    /// The options, by id.
    pub fn options(&self) -> &[MarkovOption] {
        &self.options
    }

    /// Their multi-time models, by id.
    pub fn models(&self) -> &[OptionModel] {
        &self.models
    }

    /// Their targets (subgoal sets), by id.
    pub fn targets(&self) -> &[StateSet] {
        &self.targets
    }

    /// The subgoal option `o` was built for (`None` for a given option).
    pub fn subgoal(&self, o: OptionId) -> Option<StateId> {
        self.subgoals.get(o.index()).copied().flatten()
    }

    /// Number of options.
    pub fn len(&self) -> usize {
        self.options.len()
    }

    /// Whether there are no options.
    pub fn is_empty(&self) -> bool {
        self.options.is_empty()
    }

    /// The discount of the models.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Whether every sub-task value iteration and every option model met its tolerance.
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// The dynamics for partitioning: the primitive actions first (when `primitives`),
    /// as choices `0..A`, then the options in id order. [`OptionSet::choice_of`] gives an
    /// option's index.
    ///
    /// # Errors
    /// [`PartitionError::StateCount`] for a model of another size.
    pub fn dynamics<M: Mdp + ?Sized>(&self, mdp: &M, primitives: bool) -> Result<Dynamics> {
        let mut d = if primitives {
            Dynamics::with_primitives(mdp, self.gamma)?
        } else {
            let terminal = StateSet::from_mask(StateId::all(mdp.n_states()).map(|s| mdp.is_terminal(s)).collect());
            Dynamics::new(self.gamma, terminal, Vec::new())?
        };
        for (i, (o, m)) in self.options.iter().zip(&self.models).enumerate() {
            d.push(ChoiceModel::from_option(
                mdp,
                OptionId::new(i),
                o,
                m,
                self.targets[i].clone(),
            )?)?;
        }
        Ok(d)
    }

    /// The index of option `o` in [`OptionSet::dynamics`] built with or without the
    /// primitives of a model with `n_actions` actions.
    pub fn choice_of(o: OptionId, primitives: bool, n_actions: usize) -> usize {
        o.index() + if primitives { n_actions } else { 0 }
    }
}

/// The states of `option`'s domain from which, following its policy in `mdp`, it stops
/// with positive probability: some path of the policy's transitions ends the episode,
/// enters a terminal state or enters a state with `β > 0`.
fn can_stop<M: Mdp + ?Sized>(mdp: &M, option: &MarkovOption) -> StateSet {
    let n = mdp.n_states();
    let mut set = StateSet::empty(n);
    let mut stack: Vec<StateId> = Vec::new();
    // (next, state) edges that continue the option
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for s in option.domain().iter() {
        let mut stops = false;
        option.policy().for_each_action(s, |a, p| {
            if p <= 0.0 {
                return;
            }
            for t in mdp.transitions(s, a) {
                if t.prob <= 0.0 {
                    continue;
                }
                if t.done || mdp.is_terminal(t.next) || option.beta(t.next) > 0.0 {
                    stops = true;
                } else if t.next != s {
                    edges.push((t.next.0, s.0));
                }
            }
        });
        if stops && set.insert(s) {
            stack.push(s);
        }
    }
    edges.sort_unstable();
    while let Some(x) = stack.pop() {
        let lo = edges.partition_point(|e| e.0 < x.0);
        for &(_, p) in edges[lo..].iter().take_while(|e| e.0 == x.0) {
            if set.insert(StateId(p)) {
                stack.push(StateId(p));
            }
        }
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;
    use hirl_mdp::FiniteMdp;

    /// 0 - 1 - 2 - 3 corridor, 4 is a dead end reachable from 0 that cannot come back.
    fn corridor() -> FiniteMdp {
        let mut b = FiniteMdp::builder(5, 3);
        for s in 0..4usize {
            b.transition(s, 0, (s + 1).min(3), 1.0, -1.0);
            b.transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
        }
        b.transition(0, 2, 4, 1.0, 0.0).transition(4, 0, 4, 1.0, 0.0);
        b.build().unwrap()
    }

    #[test]
    fn subgoal_option_has_reaching_states_as_initiation_and_stops_outside() {
        let m = corridor();
        let g = StateSet::from_states(5, [StateId(2)]).unwrap();
        let set = OptionSet::to_subgoals(&m, &g, &SubgoalOptions::new(0.9)).unwrap();
        let o = &set.options()[0];
        let init: Vec<StateId> = o.initiation().iter().collect();
        assert_eq!(init, vec![StateId(0), StateId(1), StateId(3)]);
        assert_eq!(o.beta(StateId(2)), 1.0);
        assert_eq!(o.beta(StateId(4)), 1.0);
        assert_eq!(o.beta(StateId(1)), 0.0);
        // the learned policy walks towards the subgoal
        let mut rng = hirl_mdp::rng_stream(0, 0);
        assert_eq!(o.policy().sample(StateId(0), &mut rng), Some(ActionId(0)));
        assert_eq!(o.policy().sample(StateId(3), &mut rng), Some(ActionId(1)));
        let f = set.models()[0].transitions(StateId(0));
        assert_eq!(f.len(), 1);
        assert!((f[0].1 - 0.81).abs() < 1e-12);
        assert!((set.models()[0].reward(StateId(0)) - (-1.0 - 0.9)).abs() < 1e-12);
        assert_eq!(set.subgoal(OptionId(0)), Some(StateId(2)));
        assert!(set.converged());
    }

    #[test]
    fn bad_subgoals_are_errors() {
        let mut b = FiniteMdp::builder(3, 1);
        b.transition(0, 0, 1, 1.0, 0.0)
            .transition(1, 0, 1, 1.0, 0.0)
            .terminal(2);
        let m = b.build().unwrap();
        let p = SubgoalOptions::new(0.9);
        assert_eq!(
            OptionSet::to_subgoals(&m, &StateSet::from_states(3, [StateId(2)]).unwrap(), &p),
            Err(PartitionError::TerminalSubgoal { state: StateId(2) })
        );
        assert_eq!(
            OptionSet::to_subgoals(&m, &StateSet::from_states(3, [StateId(0)]).unwrap(), &p),
            Err(PartitionError::UnreachableSubgoal { state: StateId(0) })
        );
        assert!(matches!(
            OptionSet::to_subgoals(&m, &StateSet::empty(3), &SubgoalOptions::new(1.0)),
            Err(PartitionError::InvalidParameter { name: "gamma", .. })
        ));
    }

    #[test]
    fn carried_option_that_can_no_longer_reach_its_subgoal_does_not_run_forever() {
        // learned on the corridor 0 - 1 - 2 - 3 (subgoal 3); in the new task the move
        // right from 1 stays in 1, so the kept policy can never leave 0 or 1 towards 3
        let m = corridor();
        let g = StateSet::from_states(5, [StateId(3)]).unwrap();
        let set = OptionSet::to_subgoals(&m, &g, &SubgoalOptions::new(0.9)).unwrap();
        let mut b = FiniteMdp::builder(5, 3);
        for s in 0..4usize {
            let right = if s == 1 { 1 } else { (s + 1).min(3) };
            b.transition(s, 0, right, 1.0, -1.0);
            b.transition(s, 1, s.saturating_sub(1), 1.0, -1.0);
        }
        b.transition(0, 2, 4, 1.0, 0.0).transition(4, 0, 4, 1.0, 0.0);
        let blocked = b.build().unwrap();
        let moved = set.for_model(&blocked).unwrap();
        let o = &moved.options()[0];
        let init: Vec<StateId> = o.initiation().iter().collect();
        assert_eq!(init, vec![StateId(2)]);
        assert_eq!(o.beta(StateId(1)), 1.0);
        // from every state it can start, it stops with probability one
        let model = &moved.models()[0];
        for s in o.initiation().iter() {
            let mass: f64 = model.transitions(s).iter().map(|e| e.1).sum();
            assert!(mass > 0.0, "option runs forever from {s:?}");
        }
        // and it still ends where it used to when nothing changed
        let same = set.for_model(&m).unwrap();
        assert_eq!(same.options()[0].initiation(), set.options()[0].initiation());
        assert_eq!(same.models()[0], set.models()[0]);
    }

    #[test]
    fn options_carry_over_to_a_task_with_other_rewards() {
        let m = corridor();
        let g = StateSet::from_states(5, [StateId(3)]).unwrap();
        let set = OptionSet::to_subgoals(&m, &g, &SubgoalOptions::new(0.9)).unwrap();
        let mut b = FiniteMdp::builder(5, 3);
        for s in 0..4usize {
            b.transition(s, 0, (s + 1).min(3), 1.0, -2.0);
            b.transition(s, 1, s.saturating_sub(1), 1.0, -2.0);
        }
        b.transition(0, 2, 4, 1.0, 0.0).transition(4, 0, 4, 1.0, 0.0);
        let other = b.build().unwrap();
        let moved = set.for_model(&other).unwrap();
        assert_eq!(
            moved.models()[0].transitions(StateId(0)),
            set.models()[0].transitions(StateId(0))
        );
        assert!((moved.models()[0].reward(StateId(2)) - 2.0 * set.models()[0].reward(StateId(2))).abs() < 1e-12);
    }
}
