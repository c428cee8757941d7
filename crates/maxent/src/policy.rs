//! [`SoftPolicy`]: the time-dependent soft-optimal policy of a reward, and sampling
//! demonstrations from it.

use crate::demo::Demonstration;
use crate::dynamics::Dynamics;
use crate::error::{MaxEntError, Result, check_tables};
use crate::features::{FeatureKind, Features};
use crate::kernel::log::{self, LogRewards};
use crate::params::{FinalState, MaxEntParams};
use crate::problem::log_rewards;
use hirl_mdp::{Mdp, StateId, StochasticPolicy, step};
use rand::Rng;

/// The soft-optimal (maximum causal entropy) policy of a linear reward over a finite
/// horizon: `π_k(a|s) = exp(Q_k(s,a) − V_k(s))` with `k` steps to go, computed in log
/// space whatever the dynamics.
///
/// Terminal states have an empty row. In a goal-conditioned policy the goal ends the
/// episode; its row holds the uniform distribution over its actions (it is never used).
///
/// # Example
/// ```
/// use hirl_maxent::{Features, MaxEntParams, SoftPolicy};
/// use hirl_mdp::{ActionId, DeterministicMdp, StateId, rng_stream};
///
/// // 0 <-> 1, each action moves to the other cell or stays; state 1 is cheaper
/// let next = [0, 1, 0, 1].map(StateId).to_vec();
/// let mdp = DeterministicMdp::new(2, next, vec![0.0; 4], vec![false; 2])?;
/// let phi = Features::state(2, 1, vec![-2.0, -1.0])?;
/// let pi = SoftPolicy::new(&mdp, &phi, &[1.0], &MaxEntParams::new(10), None)?;
/// // one step to go: both actions earn r(0); with more to go, moving to 1 is preferred
/// assert!((pi.steps_to_go(1).prob(StateId(0), ActionId(1)) - 0.5).abs() < 1e-12);
/// assert!(pi.steps_to_go(10).prob(StateId(0), ActionId(1)) > 0.7);
/// let demo = pi.sample(&mdp, StateId(0), &mut rng_stream(1, 0))?;
/// assert_eq!(demo.transitions(), 10);
/// # Ok::<(), hirl_maxent::MaxEntError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SoftPolicy {
    goal: Option<StateId>,
    /// `policies[k − 1]` has `k` steps to go.
    policies: Vec<StochasticPolicy>,
    /// `values[k]` = `V_k`.
    values: Vec<Vec<f64>>,
}

impl SoftPolicy {
    /// The soft-optimal policy of weights `theta` for `params.horizon` steps, conditioned
    /// on `goal` when given.
    ///
    /// # Errors
    /// Invalid parameters; features that do not fit the model; weights of the wrong length
    /// or not finite; a goal out of range; [`MaxEntError::TooLarge`] for a horizon whose
    /// tables cannot be allocated.
    ///
    /// # Complexity
    /// O(T · outcomes) time, O(T · S · A) memory.
    pub fn new<M: Mdp + ?Sized>(
        model: &M,
        features: &Features,
        theta: &[f64],
        params: &MaxEntParams,
        goal: Option<StateId>,
    ) -> Result<Self> {
        params.check()?;
        let (n, n_actions) = (model.n_states(), model.n_actions());
        if features.n_states() != n
            || (features.kind() == FeatureKind::StateAction && features.n_actions() != Some(n_actions))
        {
            return Err(MaxEntError::FeatureShape {
                features_states: features.n_states(),
                features_actions: features.n_actions().unwrap_or(n_actions),
                model_states: n,
                model_actions: n_actions,
            });
        }
        if let Some(g) = goal.filter(|g| g.index() >= n) {
            return Err(MaxEntError::GoalOutOfRange {
                demo: 0,
                goal: u64::from(g.0),
                n_states: n,
            });
        }
        features.check_weights(theta)?;
        // a policy table and two value rows per step
        let per_step = (n.saturating_mul(n_actions).saturating_add(2 * n)).saturating_mul(size_of::<f64>());
        check_tables(params.horizon, n, per_step)?;
        let d = Dynamics::compile(model);
        let final_state = if features.kind() == FeatureKind::State {
            params.final_state
        } else {
            FinalState::Excluded
        };
        let rw = log_rewards(&d, features.kind(), &features.dot_rows(theta), final_state);
        let g = goal.map(StateId::index);
        let tol = params.stationarity_tolerance;
        let back = log::backward(&d, &rw, params.discount, g, params.horizon, tol, Vec::new());
        let values: Vec<Vec<f64>> = (0..=params.horizon).map(|k| back.at(k).to_vec()).collect();
        let mut policies = Vec::with_capacity(params.horizon);
        for k in 1..=params.horizon {
            policies.push(policy_table(
                model,
                &d,
                &rw,
                params.discount,
                &values[k - 1],
                &values[k],
                g,
            )?);
        }
        Ok(Self { goal, policies, values })
    }

    /// The horizon `T`.
    pub fn horizon(&self) -> usize {
        self.policies.len()
    }

    /// The goal it is conditioned on.
    pub fn goal(&self) -> Option<StateId> {
        self.goal
    }

    /// The policy with `k` steps to go, `1 ≤ k ≤ T`.
    ///
    /// # Panics
    /// If `k` is 0 or above the horizon.
    pub fn steps_to_go(&self, k: usize) -> &StochasticPolicy {
        assert!(
            k >= 1 && k <= self.policies.len(),
            "steps to go {k} outside 1..={}",
            self.policies.len()
        );
        &self.policies[k - 1]
    }

    /// The policy at step `t` of a horizon-`T` episode: `steps_to_go(T − t)`.
    ///
    /// # Panics
    /// If `t ≥ T`.
    pub fn at(&self, t: usize) -> &StochasticPolicy {
        self.steps_to_go(self.policies.len() - t)
    }

    /// `V_k`, `0 ≤ k ≤ T`.
    ///
    /// # Panics
    /// If `k` is above the horizon.
    pub fn values(&self, k: usize) -> &[f64] {
        &self.values[k]
    }

    /// A path from `start` following the policy for up to `T` steps; it stops early in a
    /// terminal state, at the goal, or after a `done` outcome. The result carries its
    /// actions, and the goal when the policy has one.
    ///
    /// # Errors
    /// A start out of range or where the episode has ended.
    pub fn sample<M: Mdp + ?Sized>(&self, model: &M, start: StateId, rng: &mut impl Rng) -> Result<Demonstration> {
        let n = model.n_states();
        if start.index() >= n {
            return Err(MaxEntError::DemoStateOutOfRange {
                demo: 0,
                position: 0,
                state: u64::from(start.0),
                n_states: n,
            });
        }
        if model.is_terminal(start) || Some(start) == self.goal {
            return Err(MaxEntError::DemoStartsAtEnd { demo: 0, state: start });
        }
        let horizon = self.policies.len();
        let (mut states, mut actions) = (vec![start], Vec::new());
        let mut s = start;
        for t in 0..horizon {
            if model.is_terminal(s) || Some(s) == self.goal {
                break;
            }
            let a = hirl_mdp::Policy::sample(self.at(t), s, rng)
                .ok_or(MaxEntError::Mdp(hirl_mdp::MdpError::MissingAction { state: s }))?;
            let outcome = step(model, s, a, rng)?;
            states.push(outcome.next);
            actions.push(a);
            s = outcome.next;
            if outcome.done {
                break;
            }
        }
        let demo = Demonstration::with_actions(states, actions)?;
        Ok(match self.goal {
            Some(g) => demo.with_goal(g),
            None => demo,
        })
    }
}

/// `π_k` as a checked table from `V_{k−1}` and `V_k`.
fn policy_table<M: Mdp + ?Sized>(
    model: &M,
    d: &Dynamics,
    rw: &LogRewards,
    gamma: f64,
    prev: &[f64],
    cur: &[f64],
    goal: Option<usize>,
) -> Result<StochasticPolicy> {
    let n_actions = d.n_actions;
    let mut probs = vec![0.0; d.n_states * n_actions];
    for s in 0..d.n_states {
        let row = &mut probs[s * n_actions..(s + 1) * n_actions];
        let slots = d.slots(s);
        if Some(s) == goal && !slots.is_empty() {
            let u = 1.0 / slots.len() as f64;
            for k in slots {
                row[d.act_id[k] as usize] = u;
            }
            continue;
        }
        let mut total = 0.0;
        for k in slots.clone() {
            let p = (log::q_value(d, rw, gamma, prev, k) - cur[s]).exp();
            row[d.act_id[k] as usize] = p;
            total += p;
        }
        // exp(Q − V) sums to one up to rounding (V is the log-sum of the same Q, so the
        // largest term is at least 1 / |slots|); make it exact for the table check
        for k in slots {
            row[d.act_id[k] as usize] /= total;
        }
    }
    Ok(StochasticPolicy::for_model(model, probs)?)
}
