//! The checks of theorems 2 and 3 of the subgoal paper.
//!
//! Theorem 2 (Kim & Dean), as reconstructed in `docs/partition.md`: for a partition `P`
//! with its abstract SMDP `M_P`,
//!
//! ```text
//! ‖V* − V*_P‖∞ ≤ 2 (1 + γ/(1−γ)) ε_P = 2 ε_P / (1 − γ),   ε_P = min_{V_P} ‖V* − V_P‖∞
//! ```
//!
//! where `V_P` ranges over the value functions constant on blocks, so that `ε_P` is half
//! the largest spread of `V*` inside one block. The proof there needs one condition the
//! statement leaves implicit: every block offers a choice that is optimal in all of its
//! states. [`theorem2`] reports the bound, the loss and how many blocks lack such a
//! choice.
//!
//! Theorem 3: a goal `G` is achievable in the reduced SMDP when, for every state with a
//! path to `G`, there is a path such that `F(G|s,π_P(s)) > δ`. [`theorem3`] computes the
//! largest discounted probability of reaching `G` that the given choices allow (for a
//! policy, one choice per state) and checks it against δ.

use crate::abstraction::AbstractSmdp;
use crate::dynamics::Dynamics;
use crate::error::{PartitionError, Result, check_non_negative, check_range, choice_number};
use crate::graph::Backward;
use hirl_mdp::{BlockId, Choice, MarkovOption, Mdp, MdpError, Partition, Policy, StateId, StateSet};
use serde::Serialize;

/// `ε_P = min_{V_P} ‖V − V_P‖∞` over block-constant `V_P`: half the largest spread of
/// `values` inside one block of `partition`.
///
/// # Panics
/// If `values` has fewer entries than states.
pub fn epsilon_p(partition: &Partition, values: &[f64]) -> f64 {
    partition
        .blocks()
        .iter()
        .map(|b| {
            let (lo, hi) = b.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(values[s.index()]), hi.max(values[s.index()]))
            });
            (hi - lo) / 2.0
        })
        .fold(0.0, f64::max)
}

/// The bound of theorem 2: `2 (1 + γ/(1−γ)) ε_P`, which is `2 ε_P / (1 − γ)`.
pub fn theorem2_bound(epsilon_p: f64, gamma: f64) -> f64 {
    2.0 * (1.0 + gamma / (1.0 - gamma)) * epsilon_p
}

/// What [`theorem2`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Theorem2 {
    /// `ε_P` of the partition for `V*`.
    pub epsilon_p: f64,
    /// `2 ε_P / (1 − γ)`.
    pub bound: f64,
    /// `max_s |V*(s) − V*_P(block(s))|` over non-terminal states.
    pub loss: f64,
    /// Whether `loss ≤ bound` (up to the value-iteration tolerance).
    pub within_bound: bool,
    /// Blocks none of whose choices is optimal in all their states (the condition under
    /// which the bound is proved).
    pub blocks_without_common_optimum: usize,
    /// Whether value iteration on the blocks converged.
    pub converged: bool,
}

/// Theorem 2 for an abstract SMDP: `ε_P` and the bound for `v_star`, the loss of the
/// abstract optimum `V*_P` (solved to `tolerance`) and the common-optimum condition.
///
/// `dynamics` must be the one `smdp` was built from and `v_star` the optimal values of
/// the original model (for example from hirl-mdp's value iteration).
///
/// # Errors
/// [`PartitionError::StateCount`] for `v_star` or an abstract SMDP over another number of
/// states; [`PartitionError::UnknownChoice`] for a choice of `smdp` that `dynamics` does
/// not have (a sign that `smdp` was built from other dynamics); invalid tolerance.
pub fn theorem2(dynamics: &Dynamics, smdp: &AbstractSmdp, v_star: &[f64], tolerance: f64) -> Result<Theorem2> {
    let n = dynamics.n_states();
    for (what, found) in [
        ("optimal values", v_star.len()),
        ("the abstract SMDP's partition", smdp.partition().n_states()),
    ] {
        if found != n {
            return Err(PartitionError::StateCount {
                what,
                expected: n,
                found,
            });
        }
    }
    let n_choices = dynamics.n_choices();
    for b in (0..smdp.n_blocks()).map(BlockId::new) {
        if let Some(c) = smdp.choices(b).iter().find(|c| c.choice >= n_choices) {
            return Err(PartitionError::UnknownChoice {
                choice: c.choice,
                n_choices,
            });
        }
    }
    let gamma = dynamics.gamma();
    let sol = smdp.value_iteration(tolerance, 1_000_000)?;
    let lifted = smdp.lift(&sol.values);
    let loss = StateId::all(n)
        .filter(|&s| !dynamics.terminal().contains(s))
        .map(|s| (v_star[s.index()] - lifted[s.index()]).abs())
        .fold(0.0, f64::max);
    let eps = epsilon_p(smdp.partition(), v_star);
    let bound = theorem2_bound(eps, gamma);
    let scale = v_star.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-6 * scale;
    let mut without = 0;
    for b in (0..smdp.n_blocks()).map(BlockId::new) {
        if smdp.is_terminal(b) {
            continue;
        }
        let states = smdp.states(b);
        let common = smdp.choices(b).iter().any(|c| {
            let m = dynamics.choice(c.choice);
            states.iter().all(|&s| m.backup(s, v_star) >= v_star[s.index()] - tol)
        });
        if !common {
            without += 1;
        }
    }
    // the tolerance of the abstract solution, amplified by the contraction
    let slack = tolerance * gamma / (1.0 - gamma) + tol;
    Ok(Theorem2 {
        epsilon_p: eps,
        bound,
        loss,
        within_bound: loss <= bound + slack,
        blocks_without_common_optimum: without,
        converged: sol.converged,
    })
}

/// What [`theorem3`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Theorem3 {
    /// The δ of the condition.
    pub delta: f64,
    /// Number of goal states.
    pub goal_states: usize,
    /// Non-goal states with a path to the goal in the original model.
    pub states_with_path: usize,
    /// Those from which the policy reaches the goal with discounted probability `> δ`.
    pub satisfied: usize,
    /// The smallest discounted probability of reaching the goal over the states with a
    /// path (1 when there are none).
    pub min_reach: f64,
    /// Whether every state with a path satisfies the condition.
    pub holds: bool,
    /// Whether the computation of the reach probabilities converged.
    pub converged: bool,
}

/// Theorem 3's condition: for every state with a path to `goal` in the original model,
/// whether `F(G|s, π_P(s)) > δ` for some way of choosing among `choices[s]` (the choices
/// the reduced model offers in `s`; one choice per state checks a given policy).
///
/// `F(G|s, π)` is the discounted probability `E[γ^k]` of entering `goal` after `k`
/// primitive steps when every decision runs its choice — a primitive action or an option
/// of `options` — until the choice stops and then decides again. It is computed as the
/// least fixed point of the reach equations, maximised over the choices of each state, by
/// Gauss–Seidel sweeps from zero (monotone, so the sweeps converge from below).
///
/// # Errors
/// [`PartitionError::StateCount`] for `choices`, `goal` or an option of the wrong size; invalid
/// `gamma` or `delta`; [`PartitionError::UnavailableChoice`] for a choice that cannot
/// start in its state or names an option that does not exist.
///
/// # Complexity
/// O(transitions × sweeps) over the states and the domains of the options offered.
///
/// # Example
/// ```
/// use hirl_mdp::{ActionId, Choice, FiniteMdp, StateId, StateSet};
/// use hirl_partition::theorem3;
///
/// // 0 → 1 → 2 (the goal) by action 0; action 1 stays put
/// let mut b = FiniteMdp::builder(3, 2);
/// b.transition(0, 0, 1, 1.0, 0.0).transition(1, 0, 2, 1.0, 0.0);
/// b.transition(0, 1, 0, 1.0, 0.0).transition(1, 1, 1, 1.0, 0.0).terminal(2);
/// let mdp = b.build()?;
/// let goal = StateSet::from_states(3, [StateId(2)])?;
/// let go = Choice::Primitive(ActionId(0));
/// let stay = Choice::Primitive(ActionId(1));
/// let ok = theorem3(&mdp, &[], &[vec![go, stay], vec![stay, go], vec![]], &goal, 0.9, 0.5)?;
/// assert!(ok.holds && (ok.min_reach - 0.81).abs() < 1e-9);
/// // offering only "stay" in state 1 makes the goal unreachable from 0 and 1
/// let bad = theorem3(&mdp, &[], &[vec![go], vec![stay], vec![]], &goal, 0.9, 0.5)?;
/// assert!(!bad.holds && bad.satisfied == 0);
/// # Ok::<(), hirl_partition::PartitionError>(())
/// ```
pub fn theorem3<M: Mdp + ?Sized>(
    mdp: &M,
    options: &[MarkovOption],
    choices: &[Vec<Choice>],
    goal: &StateSet,
    gamma: f64,
    delta: f64,
) -> Result<Theorem3> {
    check_range("gamma", gamma, f64::MIN_POSITIVE, 1.0, "must be in (0, 1]")?;
    check_non_negative("delta", delta)?;
    let n = mdp.n_states();
    if n == 0 {
        return Err(MdpError::NoStates.into());
    }
    for (what, found) in [("choices", choices.len()), ("goal", goal.n_states())]
        .into_iter()
        .chain(options.iter().map(|o| ("option", o.n_states())))
    {
        if found != n {
            return Err(PartitionError::StateCount {
                what,
                expected: n,
                found,
            });
        }
    }
    let mut used = vec![false; options.len()];
    for (s, cs) in StateId::all(n).zip(choices) {
        for &c in cs {
            let ok = match c {
                Choice::Primitive(a) => a.index() < mdp.n_actions() && mdp.is_available(s, a),
                Choice::Option(o) => options.get(o.index()).is_some_and(|opt| opt.can_start(s)),
            };
            if !ok {
                return Err(PartitionError::UnavailableChoice {
                    state: s,
                    choice: choice_number(c),
                });
            }
            if let Choice::Option(o) = c {
                used[o.index()] = true;
            }
        }
    }
    let terminal = |s: StateId| mdp.is_terminal(s);
    // what entering x is worth: 1 in the goal, 0 where the episode ends, else `then(x)`
    let enter = |x: StateId, done: bool, then: &dyn Fn(StateId) -> f64| {
        if goal.contains(x) {
            1.0
        } else if done || terminal(x) {
            0.0
        } else {
            then(x)
        }
    };
    // h[s]: value at a decision in s; run[o][s]: value while option o runs in s
    let mut h: Vec<f64> = StateId::all(n)
        .map(|s| if goal.contains(s) { 1.0 } else { 0.0 })
        .collect();
    let mut run: Vec<Vec<f64>> = used
        .iter()
        .map(|&u| if u { vec![0.0; n] } else { Vec::new() })
        .collect();
    let domains: Vec<Vec<StateId>> = options
        .iter()
        .zip(&used)
        .map(|(o, &u)| if u { o.domain().iter().collect() } else { Vec::new() })
        .collect();
    let (mut converged, mut sweeps) = (false, 0);
    while sweeps < 1_000_000 {
        let mut change = 0.0f64;
        for (oi, dom) in domains.iter().enumerate() {
            let opt = &options[oi];
            for &s in dom {
                if goal.contains(s) || terminal(s) {
                    continue;
                }
                let mut v = 0.0;
                opt.policy().for_each_action(s, |a, pa| {
                    for t in mdp.transitions(s, a) {
                        let cont = enter(t.next, t.done, &|x| {
                            let b = opt.beta(x);
                            b * h[x.index()] + (1.0 - b) * run[oi][x.index()]
                        });
                        v += pa * t.prob * gamma * cont;
                    }
                });
                change = change.max((v - run[oi][s.index()]).abs());
                run[oi][s.index()] = v;
            }
        }
        for s in StateId::all(n) {
            if goal.contains(s) || terminal(s) {
                continue;
            }
            let mut best = 0.0f64;
            for &c in &choices[s.index()] {
                let v = match c {
                    Choice::Option(o) => run[o.index()][s.index()],
                    Choice::Primitive(a) => mdp
                        .transitions(s, a)
                        .map(|t| t.prob * gamma * enter(t.next, t.done, &|x| h[x.index()]))
                        .sum(),
                };
                best = best.max(v);
            }
            change = change.max((best - h[s.index()]).abs());
            h[s.index()] = best;
        }
        sweeps += 1;
        if change <= 1e-12 {
            converged = true;
            break;
        }
    }
    let with_path = Backward::new(mdp).reaching(goal);
    let mut satisfied = 0;
    let mut min_reach = 1.0f64;
    for s in with_path.iter() {
        let v = h[s.index()];
        min_reach = min_reach.min(v);
        if v > delta {
            satisfied += 1;
        }
    }
    Ok(Theorem3 {
        delta,
        goal_states: goal.len(),
        states_with_path: with_path.len(),
        satisfied,
        min_reach,
        holds: satisfied == with_path.len(),
        converged,
    })
}
