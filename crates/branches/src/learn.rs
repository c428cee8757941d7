//! Learning a branch's reward with MaxEnt IRL, its policy, and running it: [`learn`],
//! [`LearnedBranch`], [`Run`].
//!
//! The reward is `r(s, a) = θᵀφ(s, a)` over one of the [`FeatureSet`]s, learned from the
//! branch's demonstrated paths by hirl-maxent (maximum causal entropy, finite horizon, no
//! discount, `done` releases; L-BFGS from `θ = 0`). The policy of the learned model is its
//! most probable action in every state: the soft-optimal policy with the whole horizon to
//! go, which is where a branch that has just been handed control stands, its ties (within
//! 1e-9 in probability) broken by the lowest action id. The same policy is used at every
//! step of a run, so a run that comes back to a state it has visited would go round for
//! ever: it stops there and is reported [`RunEnd::Blocked`].

use crate::error::{BranchError, Result};
use crate::features::FeatureSet;
use crate::model::BranchModel;
use crate::paths::BranchPath;
use hirl_maxent::{Demonstration, Lbfgs, MaxEntParams, MaxEntProblem, SoftPolicy, Stopping};
use hirl_mdp::{ActionId, StateId};
use hirl_scene::{BranchAction, BranchState, MacroAction};
use serde::Serialize;

/// Probabilities within this of the best count as a tie.
const TIE: f64 = 1e-9;

/// Parameters of learning and running a branch. Checked by [`LearnParams::check`] before
/// any work.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnParams {
    /// Horizon of the MaxEnt model (raised to the longest demonstration when shorter).
    /// The policy is the one with the whole horizon to go, used at every step of a run; it
    /// is the stationary policy of the learned reward only when the horizon is well above
    /// the length of the branch's runs (the default, 30, is four to five times the length
    /// of a demonstrated segment), so keep it so.
    pub horizon: usize,
    /// L-BFGS updates at most.
    pub max_iterations: usize,
    /// L-BFGS stops when the gradient norm is at most this.
    pub gradient_tolerance: f64,
    /// Steps of a run at most (a run without repeats can take at most one step per state,
    /// so this only matters below the number of states).
    pub max_run_steps: usize,
}

impl Default for LearnParams {
    /// Horizon 30, 200 updates, gradient norm 1e-6, 200 run steps.
    fn default() -> Self {
        LearnParams {
            horizon: 30,
            max_iterations: 200,
            gradient_tolerance: 1e-6,
            max_run_steps: 200,
        }
    }
}

impl LearnParams {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`BranchError::InvalidParameter`] naming the parameter.
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: f64, expected| BranchError::InvalidParameter { name, value, expected };
        if self.horizon == 0 {
            return Err(bad("horizon", 0.0, "must be at least 1"));
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", 0.0, "must be at least 1"));
        }
        if !(self.gradient_tolerance.is_finite() && self.gradient_tolerance >= 0.0) {
            return Err(bad(
                "gradient_tolerance",
                self.gradient_tolerance,
                "must be finite and >= 0",
            ));
        }
        if self.max_run_steps == 0 {
            return Err(bad("max_run_steps", 0.0, "must be at least 1"));
        }
        Ok(())
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum RunEnd {
    /// A release onto a destination ended the branch.
    Finished,
    /// The policy led back to a state it had visited: it would loop for ever. The run's
    /// last state is the repeated one, first visited at step `loop_start`.
    Blocked {
        /// Index in the run's states of the first visit of the repeated state.
        loop_start: usize,
    },
    /// The step cap was reached.
    StepCap,
}

/// A run of a learned branch from a start state.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Run {
    /// The states visited, the start first.
    pub states: Vec<BranchState>,
    /// The actions taken (one fewer than states).
    pub actions: Vec<BranchAction>,
    /// How it ended.
    pub end: RunEnd,
}

impl Run {
    /// Whether the branch ended with a release.
    pub fn finished(&self) -> bool {
        self.end == RunEnd::Finished
    }
}

/// How the weights of a [`LearnedBranch`] were fitted, as [`BranchModel::restore`] takes it
/// back from a saved model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSummary {
    /// Whether L-BFGS met its stopping rule.
    pub converged: bool,
    /// Its updates.
    pub iterations: usize,
    /// Mean log-likelihood of the training paths at the weights (none for weights given
    /// rather than fitted).
    pub log_likelihood: Option<f64>,
}

/// A learned branch: its weights and the deterministic policy they give.
#[derive(Debug, Clone)]
pub struct LearnedBranch {
    model: BranchModel,
    feature_set: &'static str,
    theta: Vec<f64>,
    converged: bool,
    iterations: usize,
    log_likelihood: Option<f64>,
    horizon: usize,
    policy: Vec<BranchAction>,
}

impl LearnedBranch {
    /// The branch of weights `theta` over `features`, with the policy of the soft-optimal
    /// model of horizon `params.horizon` (for a known reward, or weights from elsewhere).
    ///
    /// # Errors
    /// Invalid parameters; weights of the wrong length or not finite
    /// ([`BranchError::MaxEnt`]).
    ///
    /// # Complexity
    /// O(T · S · A · K) for the reward and the backward pass.
    pub fn from_weights(
        branch: MacroAction,
        features: &FeatureSet,
        theta: &[f64],
        params: &LearnParams,
    ) -> Result<LearnedBranch> {
        params.check()?;
        let model = BranchModel::new(branch)?;
        let phi = features.features(&model)?;
        Self::with_policy(model, features, &phi, theta.to_vec(), params.horizon, None)
    }

    fn with_policy(
        model: BranchModel,
        features: &FeatureSet,
        phi: &hirl_maxent::Features,
        theta: Vec<f64>,
        horizon: usize,
        fit: Option<FitSummary>,
    ) -> Result<LearnedBranch> {
        let soft = SoftPolicy::new(model.mdp(), phi, &theta, &MaxEntParams::new(horizon), None)?;
        let first = soft.steps_to_go(horizon);
        let policy = model
            .states()
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let actions = model.actions(s);
                let prob = |a: BranchAction| first.prob(StateId::new(i), ActionId::new(a.index()));
                // the first action (in id order) within TIE of the largest probability
                let top = actions.iter().map(|&a| prob(a)).fold(f64::NEG_INFINITY, f64::max);
                match actions.iter().copied().find(|&a| prob(a) >= top - TIE) {
                    Some(a) => a,
                    None => unreachable!("every branch state can move to another zone"),
                }
            })
            .collect();
        let (converged, iterations, log_likelihood) = match fit {
            Some(f) => (f.converged, f.iterations, f.log_likelihood),
            None => (false, 0, None),
        };
        Ok(LearnedBranch {
            model,
            feature_set: features.name(),
            theta,
            converged,
            iterations,
            log_likelihood,
            horizon,
            policy,
        })
    }

    /// The branch.
    pub fn branch(&self) -> MacroAction {
        self.model.branch()
    }

    /// Its model.
    pub fn model(&self) -> &BranchModel {
        &self.model
    }

    /// The name of the feature set ([`FeatureSet::name`]).
    pub fn feature_set(&self) -> &'static str {
        self.feature_set
    }

    /// The weights `θ`.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Whether L-BFGS met its stopping rule (false for [`LearnedBranch::from_weights`]).
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// L-BFGS updates taken.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Mean causal log-likelihood of the training paths at `θ` (`None` for
    /// [`LearnedBranch::from_weights`]).
    pub fn log_likelihood(&self) -> Option<f64> {
        self.log_likelihood
    }

    /// The horizon of the model the policy comes from.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The policy's action in every state, by state id.
    pub fn policy(&self) -> &[BranchAction] {
        &self.policy
    }

    /// The policy's action in `state`.
    ///
    /// # Errors
    /// [`BranchError::WrongKind`] for a state of another kind.
    pub fn action(&self, state: &BranchState) -> Result<BranchAction> {
        Ok(self.policy[self.model.id(state)?.index()])
    }

    /// Runs the policy from `start` until a release ends the branch, a state comes back
    /// ([`RunEnd::Blocked`]) or `max_steps` steps were taken ([`RunEnd::StepCap`]).
    ///
    /// # Errors
    /// [`BranchError::WrongKind`] for a start of another kind.
    ///
    /// # Complexity
    /// O(min(S, max_steps)).
    pub fn run(&self, start: &BranchState, max_steps: usize) -> Result<Run> {
        let mut first_visit = vec![usize::MAX; self.model.n_states()];
        let mut s = *start;
        first_visit[self.model.id(&s)?.index()] = 0;
        let (mut states, mut actions) = (vec![s], Vec::new());
        loop {
            if actions.len() >= max_steps {
                return Ok(Run {
                    states,
                    actions,
                    end: RunEnd::StepCap,
                });
            }
            let a = self.policy[s.to_id().index()];
            let step = match self.model.step(&s, a) {
                Some(step) => step,
                None => unreachable!("the policy picks available actions"),
            };
            s = step.next;
            states.push(s);
            actions.push(a);
            if step.done {
                return Ok(Run {
                    states,
                    actions,
                    end: RunEnd::Finished,
                });
            }
            let seen = &mut first_visit[s.to_id().index()];
            if *seen != usize::MAX {
                return Ok(Run {
                    states,
                    actions,
                    end: RunEnd::Blocked { loop_start: *seen },
                });
            }
            *seen = states.len() - 1;
        }
    }
}

/// Learns the reward of `branch` over `features` from demonstrated `paths`, in the model of
/// [`BranchModel::new`] (every surface takes every kind; [`BranchModel::learn`] learns in
/// the model of a scene).
///
/// # Arguments
/// - `branch`: the macro action; every path must be one of its.
/// - `features`: the feature set.
/// - `paths`: at least one demonstrated path. Their order does not matter: they are put in
///   the order of their contents before learning, so any permutation gives the same bits.
/// - `params`: horizon, optimiser budget.
///
/// # Returns
/// The weights, the L-BFGS outcome and the greedy policy (see the [module
/// documentation](self)).
///
/// # Errors
/// Invalid parameters; [`BranchError::NoSegments`]; [`BranchError::WrongBranch`] for a
/// path of another branch; errors of hirl-maxent.
///
/// # Complexity
/// O(iterations · T · S · A · K), S ≤ 100, A = 6, K = 5 or S.
///
/// # Example
/// ```
/// use hirl_branches::{BranchPath, FeatureSet, LearnParams, PathOptions, learn};
/// use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Scene, Zone};
///
/// let h21 = MacroAction::CupTableToShelves;
/// // three runs that each take a cup from the table to the small shelf
/// let mut paths = Vec::new();
/// for zone in [Zone::BigShelf, Zone::SmallShelf, Zone::Away] {
///     let mut s = BranchState::new(ObjectKind::Cup, 3, 0, 1, zone, false)?;
///     let mut states = vec![s];
///     for a in [BranchAction::MoveTo(Zone::Table), BranchAction::Grasp,
///               BranchAction::MoveTo(Zone::SmallShelf), BranchAction::Release] {
///         s = s.apply(h21, a).unwrap();
///         states.push(s);
///     }
///     paths.push(BranchPath::new(h21, &states, PathOptions::default())?);
/// }
/// let features = FeatureSet::euclidean(&Scene::lab())?;
/// let learned = learn(h21, &features, &paths, &LearnParams::default())?;
/// // from the big shelf with a cup on the table, it walks the way it was shown
/// let start = BranchState::new(ObjectKind::Cup, 2, 1, 1, Zone::BigShelf, false)?;
/// let run = learned.run(&start, 20)?;
/// assert!(run.finished());
/// assert_eq!(run.actions, paths[0].actions());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn learn(
    branch: MacroAction,
    features: &FeatureSet,
    paths: &[BranchPath],
    params: &LearnParams,
) -> Result<LearnedBranch> {
    BranchModel::new(branch)?.learn(features, paths, params)
}

impl BranchModel {
    /// [`learn()`] over this model: the model of a scene ([`BranchModel::for_scene`])
    /// learns a policy that takes only the grasps and releases the scene allows, from paths
    /// that take only those.
    ///
    /// # Errors
    /// As [`learn()`]; the errors of [`BranchModel::check_path`] for a path, numbered by its
    /// index in `paths`, that is not one of the model's.
    ///
    /// # Complexity
    /// As [`learn()`].
    ///
    /// # Example
    /// ```
    /// use hirl_branches::{BranchError, BranchModel, BranchPath, FeatureSet, LearnParams, PathOptions};
    /// use hirl_scene::{BranchAction, BranchState, Location, MacroAction, ObjectKind, Scene, Zone};
    ///
    /// // H22: a plate from the table to the small shelf, which the lab's small shelf refuses
    /// let h22 = MacroAction::PlateTableToShelves;
    /// let mut s = BranchState::new(ObjectKind::Plate, 1, 3, 0, Zone::BigShelf, false)?;
    /// let mut states = vec![s];
    /// for a in [BranchAction::MoveTo(Zone::Table), BranchAction::Grasp,
    ///           BranchAction::MoveTo(Zone::SmallShelf), BranchAction::Release] {
    ///     s = s.apply(h22, a).unwrap();
    ///     states.push(s);
    /// }
    /// let path = BranchPath::new(h22, &states, PathOptions::default())?;
    /// let lab = BranchModel::for_scene(h22, &Scene::lab())?;
    /// let e = lab.learn(&FeatureSet::Indicators, &[path], &LearnParams::default()).unwrap_err();
    /// assert!(matches!(
    ///     e,
    ///     BranchError::NotInScene { segment: 0, position: 3, action: BranchAction::Release,
    ///                               surface: Location::SmallShelf, .. }
    /// ));
    /// assert_eq!(
    ///     e.to_string(),
    ///     "H22: segment 0, position 3: release in [0,3,0,2,1] is not allowed in the scene: \
    ///      the small_shelf does not take plates"
    /// );
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn learn(&self, features: &FeatureSet, paths: &[BranchPath], params: &LearnParams) -> Result<LearnedBranch> {
        params.check()?;
        let branch = self.branch();
        if paths.is_empty() {
            return Err(BranchError::NoSegments { branch });
        }
        for (segment, p) in paths.iter().enumerate() {
            self.check_path(p, segment)?;
        }
        let model = self.clone();
        let mut ordered: Vec<&BranchPath> = paths.iter().collect();
        ordered.sort_by_cached_key(|p| p.sort_key());
        let demos = ordered
            .iter()
            .map(|p| p.demonstration(&model))
            .collect::<Result<Vec<Demonstration>>>()?;
        let horizon = params.horizon.max(ordered.iter().map(|p| p.steps()).max().unwrap_or(0));
        let phi = features.features(&model)?;
        let maxent = MaxEntParams::new(horizon);
        let problem = MaxEntProblem::new(model.mdp(), &phi, &demos, &maxent)?;
        let optimiser = Lbfgs {
            stopping: Stopping {
                max_iterations: params.max_iterations,
                gradient_tolerance: params.gradient_tolerance,
                ..Stopping::default()
            },
            ..Lbfgs::default()
        };
        let fit = optimiser.fit(&problem, &vec![0.0; phi.n_features()])?;
        let summary = FitSummary {
            converged: fit.converged,
            iterations: fit.iterations,
            log_likelihood: Some(fit.evaluation.log_likelihood),
        };
        LearnedBranch::with_policy(model, features, &phi, fit.theta, horizon, Some(summary))
    }

    /// A branch of this model with weights `theta` over `features` and the policy of
    /// horizon `horizon`, as [`BranchModel::learn`] made it (`fit` says how): for reading a
    /// saved model back.
    ///
    /// # Errors
    /// A horizon of 0; weights of the wrong length or not finite ([`BranchError::MaxEnt`]).
    pub fn restore(
        &self,
        features: &FeatureSet,
        theta: &[f64],
        horizon: usize,
        fit: FitSummary,
    ) -> Result<LearnedBranch> {
        if horizon == 0 {
            return Err(BranchError::InvalidParameter {
                name: "horizon",
                value: 0.0,
                expected: "must be at least 1",
            });
        }
        let phi = features.features(self)?;
        LearnedBranch::with_policy(self.clone(), features, &phi, theta.to_vec(), horizon, Some(fit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::PathOptions;
    use hirl_scene::{ObjectKind, Zone};

    /// H24 with the four cups on `shelf` and the person at the table: walk there, grasp,
    /// walk back, release.
    fn h24_path_from(shelf: Zone) -> BranchPath {
        let m = MacroAction::CupShelvesToTable;
        let (big, small) = if shelf == Zone::BigShelf { (4, 0) } else { (0, 4) };
        let mut s = BranchState::new(ObjectKind::Cup, 0, big, small, Zone::Table, false).unwrap();
        let mut states = vec![s];
        for a in [
            BranchAction::MoveTo(shelf),
            BranchAction::Grasp,
            BranchAction::MoveTo(Zone::Table),
            BranchAction::Release,
        ] {
            s = s.apply(m, a).unwrap();
            states.push(s);
        }
        BranchPath::new(m, &states, PathOptions::default()).unwrap()
    }

    fn h24_path() -> BranchPath {
        h24_path_from(Zone::BigShelf)
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let m = MacroAction::CupShelvesToTable;
        let p = LearnParams::default();
        let e = learn(m, &FeatureSet::Indicators, &[], &p).unwrap_err();
        assert!(matches!(e, BranchError::NoSegments { branch } if branch == m), "{e}");
        let e = learn(
            MacroAction::CupTableToShelves,
            &FeatureSet::Indicators,
            &[h24_path()],
            &p,
        )
        .unwrap_err();
        assert!(matches!(e, BranchError::WrongBranch { segment: 0, .. }), "{e}");
        for bad in [
            LearnParams {
                horizon: 0,
                ..p.clone()
            },
            LearnParams {
                max_iterations: 0,
                ..p.clone()
            },
            LearnParams {
                gradient_tolerance: f64::NAN,
                ..p.clone()
            },
            LearnParams {
                gradient_tolerance: f64::INFINITY,
                ..p.clone()
            },
            LearnParams {
                gradient_tolerance: -1e-9,
                ..p.clone()
            },
            LearnParams {
                max_run_steps: 0,
                ..p.clone()
            },
        ] {
            assert!(matches!(bad.check(), Err(BranchError::InvalidParameter { .. })));
        }
        let e = LearnedBranch::from_weights(m, &FeatureSet::Indicators, &[1.0; 3], &p).unwrap_err();
        assert!(matches!(e, BranchError::MaxEnt(_)), "{e}");
        let learned = learn(m, &FeatureSet::Indicators, &[h24_path()], &p).unwrap();
        let plate = BranchState::new(ObjectKind::Plate, 4, 0, 0, Zone::Table, false).unwrap();
        assert!(matches!(learned.run(&plate, 10), Err(BranchError::WrongKind { .. })));
        assert!(matches!(learned.action(&plate), Err(BranchError::WrongKind { .. })));
    }

    #[test]
    fn a_fit_reports_what_the_optimiser_did() {
        let m = MacroAction::CupShelvesToTable;
        let set = FeatureSet::euclidean(&hirl_scene::Scene::lab()).unwrap();
        let paths = [h24_path(), h24_path_from(Zone::SmallShelf)];
        let p = LearnParams::default();
        let learned = learn(m, &set, &paths, &p).unwrap();
        assert_eq!(learned.feature_set(), set.name());
        assert!(learned.converged());
        assert!(
            (2..p.max_iterations).contains(&learned.iterations()),
            "{}",
            learned.iterations()
        );
        // the mean over the paths of Σ_t log π_{T−t}(a_t | s_t) under the learned weights
        let model = learned.model();
        let phi = set.features(model).unwrap();
        let t = learned.horizon();
        let soft = SoftPolicy::new(model.mdp(), &phi, learned.theta(), &MaxEntParams::new(t), None).unwrap();
        let mean: f64 = paths
            .iter()
            .map(|path| {
                path.states()
                    .iter()
                    .zip(path.actions())
                    .enumerate()
                    .map(|(k, (s, a))| {
                        let id = model.id(s).unwrap();
                        soft.steps_to_go(t - k).prob(id, ActionId::new(a.index())).ln()
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
            / 2.0;
        let ll = learned.log_likelihood().unwrap();
        assert!(ll < 0.0 && (ll - mean).abs() < 1e-9, "{ll} against {mean}");
        // the policy, state by state, is what `action` says
        assert_eq!(learned.policy().len(), model.n_states());
        for (i, s) in model.states().iter().enumerate() {
            assert_eq!(learned.policy()[i], learned.action(s).unwrap());
        }
        // the optimiser's budget and tolerance are the ones given
        let one = learn(
            m,
            &set,
            &paths,
            &LearnParams {
                max_iterations: 1,
                ..p.clone()
            },
        )
        .unwrap();
        assert_eq!((one.iterations(), one.converged()), (1, false));
        let loose = LearnParams {
            gradient_tolerance: 1e12,
            ..p.clone()
        };
        let at_zero = learn(m, &set, &paths, &loose).unwrap();
        assert_eq!((at_zero.iterations(), at_zero.converged()), (0, true));
        assert!(at_zero.theta().iter().all(|&w| w == 0.0));
        // weights given rather than fitted
        let given = LearnedBranch::from_weights(m, &set, learned.theta(), &p).unwrap();
        assert_eq!(
            (given.converged(), given.iterations(), given.log_likelihood()),
            (false, 0, None)
        );
        assert_eq!(given.policy(), learned.policy());
    }

    #[test]
    fn a_restored_branch_is_the_learned_one() {
        let m = MacroAction::CupShelvesToTable;
        let set = FeatureSet::euclidean(&hirl_scene::Scene::lab()).unwrap();
        let learned = learn(
            m,
            &set,
            &[h24_path(), h24_path_from(Zone::SmallShelf)],
            &LearnParams::default(),
        )
        .unwrap();
        let fit = FitSummary {
            converged: learned.converged(),
            iterations: learned.iterations(),
            log_likelihood: learned.log_likelihood(),
        };
        let model = learned.model();
        let back = model.restore(&set, learned.theta(), learned.horizon(), fit).unwrap();
        assert_eq!(back.theta(), learned.theta());
        assert_eq!(back.policy(), learned.policy());
        assert_eq!(back.horizon(), learned.horizon());
        assert_eq!(back.feature_set(), learned.feature_set());
        assert_eq!(
            (back.converged(), back.iterations(), back.log_likelihood()),
            (fit.converged, fit.iterations, fit.log_likelihood)
        );
        let e = model.restore(&set, learned.theta(), 0, fit).unwrap_err();
        assert!(
            matches!(e, BranchError::InvalidParameter { name: "horizon", .. }),
            "{e}"
        );
        let e = model.restore(&set, &[0.0; 2], 30, fit).unwrap_err();
        assert!(matches!(e, BranchError::MaxEnt(_)), "{e}");
    }

    #[test]
    fn a_horizon_shorter_than_a_path_is_raised_to_it() {
        let p = LearnParams {
            horizon: 2,
            ..LearnParams::default()
        };
        let learned = learn(
            MacroAction::CupShelvesToTable,
            &FeatureSet::Indicators,
            &[h24_path()],
            &p,
        )
        .unwrap();
        assert_eq!(learned.horizon(), 4);
        assert!(learned.log_likelihood().is_some_and(f64::is_finite));
    }

    #[test]
    fn runs_report_loops_and_the_step_cap() {
        // weights that make every step pay and a release cost: the policy never releases
        let m = MacroAction::CupShelvesToTable;
        let set = FeatureSet::euclidean(&hirl_scene::Scene::lab()).unwrap();
        let learned =
            LearnedBranch::from_weights(m, &set, &[1.0, 1.0, 1.0, -50.0, -50.0], &LearnParams::default()).unwrap();
        let start = h24_path().start();
        let run = learned.run(&start, 100).unwrap();
        let RunEnd::Blocked { loop_start } = run.end else {
            panic!("{run:?}")
        };
        assert_eq!(run.states[loop_start], *run.states.last().unwrap());
        assert!(run.actions.iter().all(|a| matches!(a, BranchAction::MoveTo(_))));
        let capped = learned.run(&start, 1).unwrap();
        assert_eq!((capped.end, capped.actions.len()), (RunEnd::StepCap, 1));
    }
}
