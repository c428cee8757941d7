//! Comparing runs of the model with the demonstrations (thesis §5.2) and leave-one-out over
//! recordings.

use crate::error::{HierarchyError, Result};
use crate::run::Episode;
use crate::train::{Hierarchy, HierarchyParams, TrainingSet};
use hirl_nav::NavModel;
use hirl_scene::{MacroAction, Scene, Sequences, Task, WalkingPath};
use serde::Serialize;

/// A run of the model from a recording's initial state beside the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The macro actions of the recording (from its H1 sequence).
    pub demonstrated: Vec<MacroAction>,
    /// The macro actions of the run.
    pub simulated: Vec<MacroAction>,
    /// Whether the two are the same sequence.
    pub same_macro_sequence: bool,
    /// Length of their longest common subsequence over the longer length: 1 for the same
    /// sequence, lower as orders or counts differ.
    pub macro_similarity: f64,
    /// Whether the run reached the task's goal.
    pub reached_goal: bool,
    /// How it ended.
    pub end: crate::EpisodeEnd,
    /// Metres the recorded person walked between zones (its walking paths).
    pub demonstrated_walk_m: f64,
    /// Metres the run walked.
    pub simulated_walk_m: f64,
    /// Branch actions (moves, grasps, releases) of the run.
    pub simulated_branch_actions: usize,
}

/// Length of a walking path in metres (8-connected cells of `cell_m`).
pub fn walk_length_m(path: &WalkingPath, cell_m: f64) -> f64 {
    path.cells
        .windows(2)
        .map(|w| {
            let (dx, dy) = (
                u64::from(w[0].ix.abs_diff(w[1].ix)),
                u64::from(w[0].iy.abs_diff(w[1].iy)),
            );
            ((dx * dx + dy * dy) as f64).sqrt()
        })
        .sum::<f64>()
        * cell_m
}

fn lcs(a: &[MacroAction], b: &[MacroAction]) -> usize {
    let mut row = vec![0usize; b.len() + 1];
    for x in a {
        let mut diag = 0;
        for (j, y) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = if x == y { diag + 1 } else { up.max(row[j]) };
            diag = up;
        }
    }
    row[b.len()]
}

impl Hierarchy {
    /// Runs the model from the initial state of `recording` and compares the run with it
    /// (thesis §5.2: "their motion dynamics and decision making sequences were compared").
    ///
    /// # Errors
    /// As [`Hierarchy::run`]; a recording whose H1 sequence is not a plan to the task's
    /// goal ([`hirl_planner::macro_actions`]).
    pub fn compare(&self, recording: &Sequences) -> Result<Comparison> {
        let h1: Vec<_> = recording.h1.iter().map(|s| s.value).collect();
        let (_, demonstrated) = hirl_planner::macro_actions(self.planner.model(), &h1, 0)?;
        let episode: Episode = self.run(recording.initial)?;
        let simulated = episode.macro_actions();
        let longest = demonstrated.len().max(simulated.len());
        let cell_m = self.nav.scene().grid().cell_size();
        Ok(Comparison {
            same_macro_sequence: demonstrated == simulated,
            macro_similarity: if longest == 0 {
                1.0
            } else {
                lcs(&demonstrated, &simulated) as f64 / longest as f64
            },
            reached_goal: episode.reached_goal(),
            end: episode.end,
            demonstrated_walk_m: recording.paths.iter().map(|p| walk_length_m(p, cell_m)).sum(),
            simulated_walk_m: episode.walked_m,
            simulated_branch_actions: episode.macros.iter().map(|m| m.steps.len()).sum(),
            demonstrated,
            simulated,
        })
    }
}

/// Leave-one-out over the recordings of a task, whole model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HierarchyLoo {
    /// Per recording, the model trained without it, run from its initial state.
    pub folds: Vec<Comparison>,
    /// Runs that reached the task's goal.
    pub reached_goal: f64,
    /// Runs whose macro sequence is the recording's.
    pub same_macro_sequence: f64,
    /// Mean macro similarity.
    pub macro_similarity: f64,
    /// Total metres walked by the runs over total metres walked in the recordings; NaN
    /// (`null` in JSON) when the recordings walk nowhere.
    pub walk_ratio: f64,
}

/// Leave-one-out over recordings of `task` (thesis §5.1 for the whole model): for each
/// recording, H1 and H2 are trained on the other recordings (and on `extra`, segments of
/// other tasks' recordings, for H2 only), and the model is run from the held-out
/// recording's initial state and compared with it ([`Hierarchy::compare`]). H3 is `nav`
/// throughout (its own leave-one-out is [`hirl_nav::leave_one_out`]).
///
/// # Errors
/// Fewer than two recordings ([`HierarchyError::TooFewRecordings`]); a recording whose H1
/// sequence is not a plan to the goal or whose segments H2 cannot read, checked before any
/// fold ([`HierarchyError::Recording`]: `recordings` numbered first, then `extra`); errors
/// of training or running a fold, naming the held-out recording.
pub fn leave_one_out(
    task: Task,
    recordings: &[Sequences],
    extra: &[Sequences],
    nav: &NavModel,
    params: &HierarchyParams,
) -> Result<HierarchyLoo> {
    if recordings.len() < 2 {
        return Err(HierarchyError::TooFewRecordings {
            found: recordings.len(),
        });
    }
    params.check()?;
    // every recording checked first, as training checks it, so that an error names the
    // recording as given (the task's recordings first, then `extra`) rather than its place
    // in a fold
    let all = TrainingSet::from_recordings(recordings).with_segments_of(extra);
    all.check_plans(&hirl_planner::H1Model::for_task(task)?)?;
    for m in MacroAction::ALL {
        all.branch_paths(&hirl_branches::BranchModel::for_scene(m, nav.scene())?, params.paths)?;
    }
    let mut folds = Vec::with_capacity(recordings.len());
    for i in 0..recordings.len() {
        let rest: Vec<Sequences> = recordings
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, r)| r.clone())
            .collect();
        let data = TrainingSet::from_recordings(&rest).with_segments_of(extra);
        let wrap = |e: HierarchyError| HierarchyError::Recording {
            recording: i,
            error: Box::new(e),
        };
        let model = Hierarchy::train(task, &data, nav.clone(), params).map_err(wrap)?;
        folds.push(model.compare(&recordings[i]).map_err(wrap)?);
    }
    Ok(pooled(folds))
}

/// The figures of leave-one-out over `folds` (at least one).
fn pooled(folds: Vec<Comparison>) -> HierarchyLoo {
    let n = folds.len() as f64;
    let demo_m: f64 = folds.iter().map(|f| f.demonstrated_walk_m).sum();
    let sim_m: f64 = folds.iter().map(|f| f.simulated_walk_m).sum();
    HierarchyLoo {
        reached_goal: folds.iter().filter(|f| f.reached_goal).count() as f64 / n,
        same_macro_sequence: folds.iter().filter(|f| f.same_macro_sequence).count() as f64 / n,
        macro_similarity: folds.iter().map(|f| f.macro_similarity).sum::<f64>() / n,
        walk_ratio: if demo_m > 0.0 { sim_m / demo_m } else { f64::NAN },
        folds,
    }
}

/// Learns H3 from the walking paths of `recordings` as the `nav` experiment does
/// (goal-conditioned MaxEnt IRL over the scene's 25 feature maps, thesis §4.2).
///
/// # Errors
/// Errors of hirl-nav (walks that cannot be repaired onto free cells, learning).
pub fn learn_nav(
    scene: &Scene,
    scene_ron: &str,
    recordings: &[Sequences],
    params: &hirl_nav::LearnParams,
) -> Result<NavModel> {
    let terrain = hirl_nav::Terrain::new(scene);
    let uniform = terrain.uniform_cost_map()?;
    let mut paths = Vec::new();
    for r in recordings {
        paths.extend(hirl_nav::paths::walking_paths(&terrain, &uniform, r)?);
    }
    let cond = hirl_nav::learn::conditioned(scene, &uniform, &paths)?;
    let mdp = hirl_nav::NavMdp::new(&terrain, hirl_nav::FeatureSet::Scene)?;
    let learned = hirl_nav::learn_paths(&mdp, &cond, params)?;
    Ok(NavModel::from_learned(
        scene_ron,
        &learned,
        recordings.len(),
        params.horizon,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EpisodeEnd;

    fn fold(reached_goal: bool, same: bool, similarity: f64, demo_m: f64, sim_m: f64) -> Comparison {
        Comparison {
            demonstrated: vec![MacroAction::CupTableToShelves],
            simulated: vec![MacroAction::CupTableToShelves],
            same_macro_sequence: same,
            macro_similarity: similarity,
            reached_goal,
            end: if reached_goal {
                EpisodeEnd::GoalReached
            } else {
                EpisodeEnd::PlannerCycles
            },
            demonstrated_walk_m: demo_m,
            simulated_walk_m: sim_m,
            simulated_branch_actions: 3,
        }
    }

    #[test]
    fn pooled_figures_are_shares_a_mean_and_a_ratio_of_sums() {
        let folds = vec![
            fold(true, true, 1.0, 4.0, 5.0),
            fold(false, false, 0.5, 6.0, 2.0),
            fold(true, false, 0.75, 0.0, 1.0),
            fold(false, false, 0.25, 2.0, 0.0),
        ];
        let loo = pooled(folds.clone());
        assert_eq!(loo.reached_goal, 0.5);
        assert_eq!(loo.same_macro_sequence, 0.25);
        assert_eq!(loo.macro_similarity, 0.625);
        // (5 + 2 + 1 + 0) / (4 + 6 + 0 + 2), not a mean of per-fold ratios
        assert_eq!(loo.walk_ratio, 8.0 / 12.0);
        assert_eq!(loo.folds, folds);
    }

    #[test]
    fn the_walk_ratio_of_recordings_that_walk_nowhere_is_nan() {
        let loo = pooled(vec![fold(true, true, 1.0, 0.0, 0.0), fold(true, true, 1.0, 0.0, 3.0)]);
        assert!(loo.walk_ratio.is_nan());
        assert_eq!(loo.reached_goal, 1.0);
        // a recording that walks a little gives a ratio again
        let loo = pooled(vec![fold(true, true, 1.0, 0.0, 3.0), fold(true, true, 1.0, 1.5, 0.0)]);
        assert_eq!(loo.walk_ratio, 2.0);
    }
}
