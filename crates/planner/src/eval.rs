//! Leave-one-out cross-validation of H1 (thesis §5.1).

use crate::error::{PlannerError, Result};
use crate::learn::{Outcome, Planner, PlannerParams, macro_actions};
use crate::model::H1Model;
use hirl_scene::H1State;
use serde::Serialize;

/// One fold: the planner learned without demonstration `held_out`, scored on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fold {
    /// Index of the held-out demonstration.
    pub held_out: usize,
    /// Its macro actions.
    pub decisions: usize,
    /// Of those, how many the planner takes in the same state.
    pub agreed: usize,
    /// Whether the planner's run from the held-out start is the held-out sequence.
    pub reproduced: bool,
    /// Whether that run reaches the goal.
    pub reaches_goal: bool,
    /// Macro actions of that run (to the goal or to the first repeated state).
    pub run_length: usize,
    /// Mean negative log-probability of the held-out macro actions under the learned
    /// policy (infinite where the policy gives one of them probability 0).
    pub nll_per_decision: f64,
    /// The same under the uniform choice among the available macro actions.
    pub uniform_nll_per_decision: f64,
    /// Mean over the held-out decisions of `1 / (available macro actions)`: the agreement
    /// a uniform choice would reach on average.
    pub uniform_agreement: f64,
    /// Updates of the fold's fit.
    pub iterations: usize,
    /// Whether the fold's fit met a stopping rule.
    pub converged: bool,
}

/// Leave-one-out over a set of demonstrations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaveOneOut {
    /// One fold per demonstration, in input order.
    pub folds: Vec<Fold>,
    /// Held-out decisions the planner takes as demonstrated, pooled over the folds.
    pub decision_agreement: f64,
    /// Folds whose held-out sequence the planner reproduces exactly.
    pub reproduced: f64,
    /// Folds whose held-out start the planner brings to the goal.
    pub reaches_goal: f64,
    /// Pooled mean negative log-probability per held-out decision.
    pub nll_per_decision: f64,
    /// The same for the uniform choice.
    pub uniform_nll_per_decision: f64,
    /// Pooled agreement of the uniform choice (expected).
    pub uniform_agreement: f64,
}

/// Leave-one-out cross-validation (thesis §5.1: "one sample from the dataset was left out,
/// IOC was performed to get reward values ... the left out sample was tested on this
/// policy and its results were compared with actual trajectory").
///
/// For each demonstration, a planner is learned from all the others
/// ([`Planner::learn`]) and run from the held-out start. The thesis reports one "success
/// rate" (83% for H1) without defining it; this reports the two readings of it: the share
/// of held-out macro actions the planner takes in the same state
/// ([`LeaveOneOut::decision_agreement`]) and the share of held-out sequences reproduced
/// exactly ([`LeaveOneOut::reproduced`]), beside the uniform choice's.
///
/// # Errors
/// Fewer than two demonstrations; a demonstration that is not a plan to the goal
/// ([`macro_actions`], checked for all before any learning); errors of learning.
///
/// # Complexity
/// `n` fits of [`Planner::learn`] on `n − 1` demonstrations each.
pub fn leave_one_out(model: &H1Model, demos: &[Vec<H1State>], params: &PlannerParams) -> Result<LeaveOneOut> {
    params.check()?;
    if demos.len() < 2 {
        return Err(PlannerError::TooFewForLeaveOneOut { found: demos.len() });
    }
    let checked: Vec<_> = demos
        .iter()
        .enumerate()
        .map(|(i, d)| macro_actions(model, d, i))
        .collect::<Result<_>>()?;
    let mut folds = Vec::with_capacity(demos.len());
    for (i, (states, actions)) in checked.iter().enumerate() {
        let train: Vec<Vec<H1State>> = demos
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, d)| d.clone())
            .collect();
        let planner = Planner::learn(model, &train, params)?;
        let agreed = states
            .iter()
            .zip(actions)
            .filter(|(s, m)| planner.action(**s) == Some(**m))
            .count();
        let run = planner.run(states[0]);
        let lp = planner.log_probabilities(states, actions);
        let n = actions.len() as f64;
        let uniform: Vec<f64> = states[..actions.len()]
            .iter()
            .map(|s| model.available(*s).len() as f64)
            .collect();
        folds.push(Fold {
            held_out: i,
            decisions: actions.len(),
            agreed,
            reproduced: run.states == *states,
            reaches_goal: run.outcome == Outcome::Reached,
            run_length: run.actions.len(),
            nll_per_decision: -lp.iter().sum::<f64>() / n,
            uniform_nll_per_decision: uniform.iter().map(|k| k.ln()).sum::<f64>() / n,
            uniform_agreement: uniform.iter().map(|k| 1.0 / k).sum::<f64>() / n,
            iterations: planner.iterations,
            converged: planner.converged,
        });
    }
    let decisions: usize = folds.iter().map(|f| f.decisions).sum();
    let pooled =
        |f: &dyn Fn(&Fold) -> f64| folds.iter().map(|x| f(x) * x.decisions as f64).sum::<f64>() / decisions as f64;
    let share = |f: &dyn Fn(&Fold) -> bool| folds.iter().filter(|x| f(x)).count() as f64 / folds.len() as f64;
    Ok(LeaveOneOut {
        decision_agreement: folds.iter().map(|f| f.agreed).sum::<usize>() as f64 / decisions as f64,
        reproduced: share(&|f| f.reproduced),
        reaches_goal: share(&|f| f.reaches_goal),
        nll_per_decision: pooled(&|f| f.nll_per_decision),
        uniform_nll_per_decision: pooled(&|f| f.uniform_nll_per_decision),
        uniform_agreement: pooled(&|f| f.uniform_agreement),
        folds,
    })
}
