//! Cross validation of the branches as in thesis §5.1: leave-one-out over the segments of
//! a branch ([`leave_one_out`]), and every state of the branch run under the final policy
//! ([`coverage`]).
//!
//! For each held-out segment the reward is learned on the others, the policy is run from
//! the held-out segment's first state, and the run is compared with the segment: it is
//! *reproduced* when the run's states and actions are exactly the segment's. Each held-out
//! decision `(s_t, a_t)` is also scored on its own: whether the policy takes `a_t` in `s_t`.
//! The thesis's second test ("all the states were tested against the final obtained policy
//! ... the policy gets blocked and jumps between states") runs the policy learned on all
//! segments from every state of the branch and counts those that reach a release.
//!
//! Everything is computed in a fixed order, and learning does not depend on the order of
//! its training paths, so the same input gives the same report, and a permutation of the
//! segments gives the same folds, permuted.

use crate::error::{BranchError, Result};
use crate::features::FeatureSet;
use crate::learn::{LearnParams, LearnedBranch, RunEnd};
use crate::model::BranchModel;
use crate::paths::{BranchPath, PathOptions};
use hirl_scene::{BranchSegment, BranchState, MacroAction, Scene};
use serde::Serialize;

/// One fold of leave-one-out: a held-out segment against the policy learned on the others.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fold {
    /// Index of the held-out path in the list given.
    pub held_out: usize,
    /// Its first state.
    pub start: BranchState,
    /// Its steps (decisions).
    pub steps: usize,
    /// Held-out decisions where the policy takes the demonstrated action.
    pub matching_decisions: usize,
    /// Whether the run from the start is exactly the held-out path.
    pub reproduced: bool,
    /// Steps of the run.
    pub run_steps: usize,
    /// How the run ended.
    pub run_end: RunEnd,
    /// Whether L-BFGS converged on the training paths.
    pub converged: bool,
}

/// Every state of a branch (that its scene can hold) run under one policy.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Coverage {
    /// States of the branch that the scene can hold ([`BranchModel::admits`]; all of them
    /// for a model made by [`BranchModel::new`]).
    pub states: usize,
    /// States from which some action sequence ends the branch.
    pub can_finish: usize,
    /// States from which the policy ends the branch.
    pub finished: usize,
    /// States from which the policy loops (blocked), among them every state that cannot
    /// finish.
    pub blocked: usize,
    /// Runs stopped by the step cap.
    pub step_cap: usize,
}

/// Leave-one-out results of one branch and feature set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchReport {
    /// The branch.
    pub branch: MacroAction,
    /// Its name in the thesis, `H21`..`H26`.
    pub branch_name: &'static str,
    /// The feature set ([`FeatureSet::name`]).
    pub feature_set: &'static str,
    /// The segments (one fold each).
    pub segments: usize,
    /// The folds, in the order of the paths given.
    pub folds: Vec<Fold>,
    /// Fraction of held-out segments reproduced exactly.
    pub reproduced: f64,
    /// Fraction of held-out decisions where the policy takes the demonstrated action.
    pub decision_accuracy: f64,
    /// Every state under the policy learned on all segments.
    pub coverage: Coverage,
}

/// Runs `learned` from every state of its branch that its model's scene can hold
/// ([`BranchModel::admits`]; every state, for a model made by [`BranchModel::new`]): the
/// thesis's test of all states (§5.1).
///
/// # Errors
/// None in practice (every state is of the branch's kind).
///
/// # Complexity
/// O(S · min(S, max_steps)).
pub fn coverage(learned: &LearnedBranch, max_steps: usize) -> Result<Coverage> {
    let model = learned.model();
    let can = model.can_finish();
    let admitted: Vec<bool> = model.states().iter().map(|s| model.admits(s)).collect();
    let mut c = Coverage {
        states: admitted.iter().filter(|&&x| x).count(),
        can_finish: can.iter().zip(&admitted).filter(|&(&c, &a)| c && a).count(),
        finished: 0,
        blocked: 0,
        step_cap: 0,
    };
    for s in model.states().iter().filter(|s| model.admits(s)) {
        match learned.run(s, max_steps)?.end {
            RunEnd::Finished => c.finished += 1,
            RunEnd::Blocked { .. } => c.blocked += 1,
            RunEnd::StepCap => c.step_cap += 1,
        }
    }
    Ok(c)
}

/// Leave-one-out over the paths of `branch` (thesis §5.1), in the model of
/// [`BranchModel::new`] ([`BranchModel::leave_one_out`] runs it in the model of a scene).
///
/// # Arguments
/// - `branch`, `features`: the branch and its feature set.
/// - `paths`: at least two demonstrated paths of the branch.
/// - `params`: learning parameters; runs are capped at `params.max_run_steps`.
///
/// # Returns
/// One [`Fold`] per path in their order, the two fractions over all folds, and the
/// [`Coverage`] of the policy learned on all paths.
///
/// # Errors
/// [`BranchError::TooFewSegments`]; the errors of [`learn`](crate::learn()).
///
/// # Complexity
/// `paths.len() + 1` fits of [`learn`](crate::learn()).
///
/// # Example
/// ```
/// use hirl_branches::{BranchPath, FeatureSet, LearnParams, PathOptions, leave_one_out};
/// use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Scene, Zone};
///
/// let h26 = MacroAction::JugBowlShelvesToTable;
/// let mut paths = Vec::new();
/// // the jug on the big shelf, the bowl on the small one: always the big shelf first
/// for zone in [Zone::Table, Zone::Away, Zone::SmallShelf] {
///     let mut s = BranchState::new(ObjectKind::JugBowl, 0, 1, 1, zone, false)?;
///     let mut states = vec![s];
///     for a in [BranchAction::MoveTo(Zone::BigShelf), BranchAction::Grasp,
///               BranchAction::MoveTo(Zone::Table), BranchAction::Release] {
///         s = s.apply(h26, a).unwrap();
///         states.push(s);
///     }
///     paths.push(BranchPath::new(h26, &states, PathOptions::default())?);
/// }
/// let features = FeatureSet::euclidean(&Scene::lab())?;
/// let report = leave_one_out(h26, &features, &paths, &LearnParams::default())?;
/// assert_eq!(report.folds.len(), 3);
/// // learned from the runs that start at the table and away, the policy walks to the big
/// // shelf; but no run shown starts at the small shelf, and from there it grasps the bowl
/// assert!(report.folds[0].reproduced && report.folds[1].reproduced);
/// assert!(!report.folds[2].reproduced);
/// assert_eq!(report.folds[2].matching_decisions, 3);
/// assert!((report.reproduced - 2.0 / 3.0).abs() < 1e-12);
/// assert!((report.decision_accuracy - 11.0 / 12.0).abs() < 1e-12);
/// // every state that can finish does under the policy learned on all three
/// assert_eq!(report.coverage.states, 36);
/// assert_eq!(report.coverage.finished, report.coverage.can_finish);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn leave_one_out(
    branch: MacroAction,
    features: &FeatureSet,
    paths: &[BranchPath],
    params: &LearnParams,
) -> Result<BranchReport> {
    BranchModel::new(branch)?.leave_one_out(features, paths, params)
}

impl BranchModel {
    /// [`leave_one_out()`] over this model: every fold learns with
    /// [`BranchModel::learn`], and the coverage counts the states the model's scene can
    /// hold.
    ///
    /// # Errors
    /// As [`leave_one_out()`]; the errors of [`BranchModel::check_path`] for a path,
    /// numbered by its index in `paths`, that is not one of the model's (checked before
    /// any fold is learned).
    ///
    /// # Complexity
    /// `paths.len() + 1` fits of [`BranchModel::learn`].
    pub fn leave_one_out(
        &self,
        features: &FeatureSet,
        paths: &[BranchPath],
        params: &LearnParams,
    ) -> Result<BranchReport> {
        params.check()?;
        let branch = self.branch();
        if paths.len() < 2 {
            return Err(BranchError::TooFewSegments {
                branch,
                found: paths.len(),
            });
        }
        for (segment, p) in paths.iter().enumerate() {
            self.check_path(p, segment)?;
        }
        let mut folds = Vec::with_capacity(paths.len());
        for (i, held) in paths.iter().enumerate() {
            let train: Vec<BranchPath> = paths
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, p)| p.clone())
                .collect();
            let learned = self.learn(features, &train, params)?;
            let matching = held
                .states()
                .iter()
                .zip(held.actions())
                .map(|(s, a)| learned.action(s).map(|b| b == *a))
                .collect::<Result<Vec<bool>>>()?
                .into_iter()
                .filter(|&m| m)
                .count();
            let run = learned.run(&held.start(), params.max_run_steps)?;
            folds.push(Fold {
                held_out: i,
                start: held.start(),
                steps: held.steps(),
                matching_decisions: matching,
                // from the same start, the same actions pass the same states, and the
                // held-out path's last action is its release: the run's states and end are
                // the path's too
                reproduced: run.actions == held.actions(),
                run_steps: run.actions.len(),
                run_end: run.end,
                converged: learned.converged(),
            });
        }
        let all = self.learn(features, paths, params)?;
        let decisions: usize = folds.iter().map(|f| f.steps).sum();
        let matching: usize = folds.iter().map(|f| f.matching_decisions).sum();
        Ok(BranchReport {
            branch,
            branch_name: branch.branch_name(),
            feature_set: features.name(),
            segments: paths.len(),
            reproduced: folds.iter().filter(|f| f.reproduced).count() as f64 / folds.len() as f64,
            decision_accuracy: matching as f64 / decisions.max(1) as f64,
            coverage: coverage(&all, params.max_run_steps)?,
            folds,
        })
    }
}

/// Leave-one-out of every branch with at least two segments among `segments` (extracted
/// from any number of recordings), for each feature set: reports in the order of
/// [`MacroAction::ALL`], then of `feature_sets`.
///
/// # Errors
/// The errors of [`BranchPath::from_segments`] (a segment that is not a path of its branch)
/// and of [`leave_one_out`].
pub fn cross_validate(
    segments: &[BranchSegment],
    feature_sets: &[FeatureSet],
    options: PathOptions,
    params: &LearnParams,
) -> Result<Vec<BranchReport>> {
    cross_validate_models(BranchModel::new, segments, feature_sets, options, params)
}

/// [`cross_validate`] in the models of `scene` ([`BranchModel::for_scene`]): every segment
/// must take only the grasps and releases the scene allows.
///
/// # Errors
/// As [`cross_validate`]; the errors of [`BranchModel::check_path`], the segments numbered
/// by their index in `segments`.
pub fn cross_validate_scene(
    scene: &Scene,
    segments: &[BranchSegment],
    feature_sets: &[FeatureSet],
    options: PathOptions,
    params: &LearnParams,
) -> Result<Vec<BranchReport>> {
    cross_validate_models(
        |b| BranchModel::for_scene(b, scene),
        segments,
        feature_sets,
        options,
        params,
    )
}

fn cross_validate_models(
    model_of: impl Fn(MacroAction) -> Result<BranchModel>,
    segments: &[BranchSegment],
    feature_sets: &[FeatureSet],
    options: PathOptions,
    params: &LearnParams,
) -> Result<Vec<BranchReport>> {
    let mut out = Vec::new();
    for branch in MacroAction::ALL {
        let model = model_of(branch)?;
        let paths = model.paths(segments, options)?;
        if paths.len() < 2 {
            continue;
        }
        for features in feature_sets {
            out.push(model.leave_one_out(features, &paths, params)?);
        }
    }
    Ok(out)
}
