//! Learning the H1 reward from demonstrated macro sequences, and the planner it gives.

use crate::error::{PlannerError, Result};
use crate::model::H1Model;
use hirl_maxent::{Demonstration, Lbfgs, MaxEntParams, MaxEntProblem, SoftPolicy, Stopping};
use hirl_mdp::StochasticPolicy;
use hirl_scene::{H1State, MacroAction};

/// Settings of H1 learning, checked by [`PlannerParams::check`] before any work.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerParams {
    /// Horizon `T` of the MaxEnt recursion: macro actions per demonstration at most
    /// (shorter ones are padded at their goal state, which is absorbing). The planner acts
    /// on the policy with `T` steps to go.
    pub horizon: usize,
    /// L-BFGS updates at most.
    pub max_iterations: usize,
    /// Stop when the gradient's norm is at most this.
    pub gradient_tolerance: f64,
    /// Stop when the objective changes by at most this, relative.
    pub ll_tolerance: f64,
    /// Weight `λ` of the Gaussian prior on the state rewards ([`MaxEntParams::l2`]): the
    /// fit maximises the mean log-likelihood per demonstration minus `(λ/2)‖θ‖²`. Without
    /// it (`0`) the weights of states the demonstrations avoid fall without bound.
    pub l2: f64,
}

impl Default for PlannerParams {
    /// Horizon 30 (the longest H1 plan between two of the 75 states takes 10 macro
    /// actions), at most 200 updates, gradient tolerance 1e-6, relative change of the
    /// objective 1e-9, prior weight `λ` 0.1.
    fn default() -> Self {
        PlannerParams {
            horizon: 30,
            max_iterations: 200,
            gradient_tolerance: 1e-6,
            ll_tolerance: 1e-9,
            l2: 0.1,
        }
    }
}

impl PlannerParams {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`PlannerError::InvalidParameter`] for a horizon or iteration count of 0, or a
    /// tolerance that is negative or not finite.
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: f64, expected| PlannerError::InvalidParameter { name, value, expected };
        if self.horizon == 0 || self.horizon > u32::MAX as usize {
            return Err(bad("horizon", self.horizon as f64, "must be in 1..=2^32-1"));
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", 0.0, "must be at least 1"));
        }
        for (name, v) in [
            ("gradient_tolerance", self.gradient_tolerance),
            ("ll_tolerance", self.ll_tolerance),
            ("l2", self.l2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, "must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// The macro actions of a demonstrated H1 sequence, checked against the model.
///
/// Consecutive equal states are merged first (an object carried from one shelf to the
/// other leaves the H1 state unchanged: there is no decision at H1).
///
/// # Errors
/// [`PlannerError::EmptyDemonstration`], [`PlannerError::StartsAtGoal`],
/// [`PlannerError::NotOneMove`] (positions after merging), [`PlannerError::GoalBeforeEnd`],
/// [`PlannerError::DoesNotReachGoal`]; `demo` is the index reported.
pub fn macro_actions(model: &H1Model, states: &[H1State], demo: usize) -> Result<(Vec<H1State>, Vec<MacroAction>)> {
    let mut merged = states.to_vec();
    merged.dedup();
    let (&first, &last) = match (merged.first(), merged.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => return Err(PlannerError::EmptyDemonstration { demo }),
    };
    if model.is_goal(first) {
        return Err(PlannerError::StartsAtGoal { demo, state: first });
    }
    let mut actions = Vec::with_capacity(merged.len() - 1);
    for (position, w) in merged.windows(2).enumerate() {
        let (from, to) = (w[0], w[1]);
        if position > 0 && model.is_goal(from) {
            return Err(PlannerError::GoalBeforeEnd {
                demo,
                position,
                state: from,
            });
        }
        let m = MacroAction::ALL
            .into_iter()
            .find(|m| from.apply(*m) == Some(to))
            .ok_or(PlannerError::NotOneMove {
                demo,
                position,
                from,
                to,
            })?;
        actions.push(m);
    }
    if !model.is_goal(last) {
        return Err(PlannerError::DoesNotReachGoal { demo, last });
    }
    Ok((merged, actions))
}

/// How a run of the planner ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// It reached a goal state.
    Reached,
    /// It came back to a state it had visited: the greedy policy cycles there for ever
    /// (thesis §5.1: "the policy gets blocked and jumps between states").
    Cycles,
}

/// A run of the planner from one state.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Run {
    /// The states visited, the start first; on a cycle, the repeated state last.
    pub states: Vec<H1State>,
    /// The macro action taken in each state but the last.
    pub actions: Vec<MacroAction>,
    /// How it ended.
    pub outcome: Outcome,
}

/// The figures of a planner's fit (see the fields of [`Planner`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerFit {
    /// Log-likelihood per decision of the training demonstrations.
    pub log_likelihood_per_decision: f64,
    /// L-BFGS updates taken.
    pub iterations: usize,
    /// Whether a stopping rule was met.
    pub converged: bool,
    /// Number of training demonstrations.
    pub n_demonstrations: usize,
}

/// A learned H1 planner: the MaxEnt weights of the state rewards and the soft-optimal
/// policy with [`PlannerParams::horizon`] steps to go.
#[derive(Debug, Clone)]
pub struct Planner {
    model: H1Model,
    theta: Vec<f64>,
    policy: StochasticPolicy,
    /// Log-likelihood per decision of the training demonstrations at the weights (the
    /// data term, without the prior).
    pub log_likelihood_per_decision: f64,
    /// L-BFGS updates taken.
    pub iterations: usize,
    /// Whether a stopping rule was met before [`PlannerParams::max_iterations`].
    pub converged: bool,
    /// Number of training demonstrations.
    pub n_demonstrations: usize,
}

impl Planner {
    /// Learns the state rewards of `model` from demonstrated H1 sequences by MaxEnt IRL
    /// (maximum causal entropy, horizon [`PlannerParams::horizon`], no discount, a Gaussian
    /// prior of weight [`PlannerParams::l2`], L-BFGS from all weights 0), thesis §4.2.2
    /// applied to H1.
    ///
    /// Each demonstration runs from a non-goal state to a goal state by macro actions
    /// ([`macro_actions`]).
    ///
    /// # Arguments
    /// - `model`: the H1 model of the task.
    /// - `demos`: H1 state sequences (e.g. [`hirl_scene::Sequences::h1`] of each recording).
    /// - `params`: the settings.
    ///
    /// # Returns
    /// The planner. Non-convergence is data ([`Planner::converged`] `false`): weights of
    /// states no demonstration passes near fall without bound, so the iteration cap is
    /// usually what stops.
    ///
    /// # Errors
    /// Invalid settings; no demonstrations; a demonstration that is not a plan to the goal
    /// ([`macro_actions`]); one longer than the horizon; errors of the learner.
    ///
    /// # Complexity
    /// Per update, one backward and one forward pass over 75 states × 6 actions × T steps
    /// (fewer once stationary).
    ///
    /// # Example
    /// ```
    /// use hirl_planner::{H1Model, Planner, PlannerParams};
    /// use hirl_scene::{H1State, MacroAction, Task};
    ///
    /// let model = H1Model::for_task(Task::TableForOne)?;
    /// let s = |t: &str| t.parse::<H1State>().unwrap();
    /// // bring the jug first, then a plate, then a cup
    /// let demos = vec![
    ///     vec![s("0,4,0,4,0,2"), s("0,4,0,4,1,1"), s("0,4,1,3,1,1"), s("1,3,1,3,1,1")],
    ///     vec![s("1,3,0,4,0,2"), s("1,3,0,4,1,1"), s("1,3,1,3,1,1")],
    /// ];
    /// let planner = Planner::learn(&model, &demos, &PlannerParams::default())?;
    /// assert_eq!(planner.action(s("0,4,0,4,0,2")), Some(MacroAction::JugBowlShelvesToTable));
    /// let run = planner.run(s("0,4,0,4,0,2"));
    /// assert_eq!(run.states, demos[0]);
    /// # Ok::<(), hirl_planner::PlannerError>(())
    /// ```
    pub fn learn(model: &H1Model, demos: &[Vec<H1State>], params: &PlannerParams) -> Result<Planner> {
        params.check()?;
        if demos.is_empty() {
            return Err(PlannerError::NoDemonstrations);
        }
        let mut converted = Vec::with_capacity(demos.len());
        for (i, d) in demos.iter().enumerate() {
            let (states, actions) = macro_actions(model, d, i)?;
            if actions.len() > params.horizon {
                return Err(PlannerError::LongerThanHorizon {
                    demo: i,
                    decisions: actions.len(),
                    horizon: params.horizon,
                });
            }
            converted.push(Demonstration::with_actions(
                states.iter().map(|s| s.to_id()).collect(),
                actions.iter().map(|m| m.action_id()).collect(),
            )?);
        }
        let mp = MaxEntParams::new(params.horizon).l2(params.l2);
        let problem = MaxEntProblem::new(model.mdp(), model.features(), &converted, &mp)?;
        let lbfgs = Lbfgs {
            stopping: Stopping {
                max_iterations: params.max_iterations,
                gradient_tolerance: params.gradient_tolerance,
                ll_tolerance: params.ll_tolerance,
            },
            ..Lbfgs::default()
        };
        let fit = lbfgs.fit(&problem, &vec![0.0; model.features().n_features()])?;
        let decisions: usize = converted.iter().map(Demonstration::transitions).sum();
        let soft = SoftPolicy::new(model.mdp(), model.features(), &fit.theta, &mp, None)?;
        Ok(Planner {
            model: model.clone(),
            policy: soft.steps_to_go(params.horizon).clone(),
            log_likelihood_per_decision: fit.evaluation.log_likelihood * converted.len() as f64 / decisions as f64,
            theta: fit.theta,
            iterations: fit.iterations,
            converged: fit.converged,
            n_demonstrations: demos.len(),
        })
    }

    /// A planner of `model` with weights `theta`, as [`Planner::learn`] made it (the fit's
    /// figures as recorded): for reading a saved model back. The policy is recomputed from
    /// the weights with `params.horizon` steps to go.
    ///
    /// # Errors
    /// Invalid settings; weights of the wrong length or not finite.
    pub fn from_weights(model: &H1Model, theta: Vec<f64>, params: &PlannerParams, fit: PlannerFit) -> Result<Planner> {
        params.check()?;
        let mp = MaxEntParams::new(params.horizon).l2(params.l2);
        let soft = SoftPolicy::new(model.mdp(), model.features(), &theta, &mp, None)?;
        Ok(Planner {
            model: model.clone(),
            policy: soft.steps_to_go(params.horizon).clone(),
            theta,
            log_likelihood_per_decision: fit.log_likelihood_per_decision,
            iterations: fit.iterations,
            converged: fit.converged,
            n_demonstrations: fit.n_demonstrations,
        })
    }

    /// The figures of its fit, as [`Planner::from_weights`] takes them back.
    pub fn fit(&self) -> PlannerFit {
        PlannerFit {
            log_likelihood_per_decision: self.log_likelihood_per_decision,
            iterations: self.iterations,
            converged: self.converged,
            n_demonstrations: self.n_demonstrations,
        }
    }

    /// The model it plans on.
    pub fn model(&self) -> &H1Model {
        &self.model
    }

    /// The learned weights: the step cost, then one per non-goal state in
    /// [`H1Model::feature_states`] order.
    pub fn weights(&self) -> &[f64] {
        &self.theta
    }

    /// The learned reward of `s` (0 at a goal state, which has no decision).
    pub fn reward(&self, s: H1State) -> f64 {
        self.model
            .features()
            .state_row(s.to_id())
            .iter()
            .zip(&self.theta)
            .map(|(f, w)| f * w)
            .sum()
    }

    /// The probability the learned (soft) policy gives macro action `m` in `s`.
    pub fn probability(&self, s: H1State, m: MacroAction) -> f64 {
        if self.model.is_goal(s) {
            return 0.0;
        }
        self.policy.prob(s.to_id(), m.action_id())
    }

    /// The macro action the planner takes in `s`: the most probable under the learned
    /// policy, the first in table 4.2 order among equals; `None` at a goal state.
    pub fn action(&self, s: H1State) -> Option<MacroAction> {
        let mut best: Option<(MacroAction, f64)> = None;
        for m in self.model.available(s) {
            let p = self.probability(s, m);
            if best.is_none_or(|(_, q)| p > q) {
                best = Some((m, p));
            }
        }
        best.map(|(m, _)| m)
    }

    /// Runs the planner from `start` until it reaches a goal state or revisits a state
    /// (the policy is deterministic and the moves are, so a revisit repeats for ever).
    /// At most 75 macro actions.
    pub fn run(&self, start: H1State) -> Run {
        let mut seen = [false; H1State::N_STATES];
        let mut states = vec![start];
        let mut actions = Vec::new();
        let mut s = start;
        seen[s.to_id().index()] = true;
        loop {
            let Some(m) = self.action(s) else {
                return Run {
                    states,
                    actions,
                    outcome: Outcome::Reached,
                };
            };
            // an available action always applies
            let next = s.apply(m).unwrap_or(s);
            actions.push(m);
            states.push(next);
            if seen[next.to_id().index()] {
                return Run {
                    states,
                    actions,
                    outcome: Outcome::Cycles,
                };
            }
            seen[next.to_id().index()] = true;
            s = next;
        }
    }

    /// The states from which the planner reaches a goal, and those from which it cycles,
    /// over every non-goal state (thesis §5.1: "all the states were tested against the
    /// final obtained policy").
    pub fn reachability(&self) -> (Vec<H1State>, Vec<H1State>) {
        H1State::all()
            .filter(|s| !self.model.is_goal(*s))
            .partition(|s| self.run(*s).outcome == Outcome::Reached)
    }

    /// The log-probability of each of the demonstrated macro actions under the learned
    /// policy (for scoring held-out demonstrations).
    pub(crate) fn log_probabilities(&self, states: &[H1State], actions: &[MacroAction]) -> Vec<f64> {
        states
            .iter()
            .zip(actions)
            .map(|(s, m)| self.probability(*s, *m).ln())
            .collect()
    }
}
