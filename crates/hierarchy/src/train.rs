//! Training every level of the hierarchy from recordings: [`TrainingSet`], [`Hierarchy`].

use crate::error::{HierarchyError, Result};
use hirl_branches::{BranchModel, BranchPath, FeatureSet, LearnParams as BranchParams, LearnedBranch, PathOptions};
use hirl_nav::{NavModel, WayPointMatrix};
use hirl_planner::{H1Model, Planner, PlannerParams};
use hirl_scene::{BranchSegment, H1State, MacroAction, Scene, Sequences, Task};
use serde::Serialize;

/// Which features H2 learns its rewards over (thesis §4.3.5, figure 5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BranchFeatures {
    /// One indicator per state: a reward table, no features.
    None,
    /// Euclidean distances from the zone's way point to the three rigid objects, with
    /// grasp and release indicators.
    Euclidean,
    /// Lengths of H3's paths from the zone's way point to the rigid objects' way points, on
    /// the hierarchy's own cost map, with grasp and release indicators (the default: the
    /// thesis finds it "in most cases, equal or better").
    #[default]
    PathLength,
}

/// Settings of training and running, checked by [`HierarchyParams::check`].
#[derive(Debug, Clone, PartialEq)]
pub struct HierarchyParams {
    /// H1's settings.
    pub planner: PlannerParams,
    /// H2's settings (its `max_run_steps` caps every branch run).
    pub branches: BranchParams,
    /// H2's features.
    pub features: BranchFeatures,
    /// How demonstrated branch segments are read.
    pub paths: PathOptions,
    /// Macro actions of a run at most.
    pub max_macro_actions: usize,
}

impl Default for HierarchyParams {
    /// The levels' defaults, path-length features, at most 40 macro actions per run (a
    /// task of table 4.1 needs at most 10 at H1).
    fn default() -> Self {
        HierarchyParams {
            planner: PlannerParams::default(),
            branches: BranchParams::default(),
            features: BranchFeatures::default(),
            paths: PathOptions::default(),
            max_macro_actions: 40,
        }
    }
}

impl HierarchyParams {
    /// Checks every level's settings.
    ///
    /// # Errors
    /// The levels' errors; [`HierarchyError::InvalidParameter`] for `max_macro_actions` 0.
    pub fn check(&self) -> Result<()> {
        self.planner.check()?;
        self.branches.check()?;
        if self.max_macro_actions == 0 {
            return Err(HierarchyError::InvalidParameter {
                name: "max_macro_actions",
                value: 0.0,
                expected: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// What the levels learn from: the H1 sequences of the task's recordings and the branch
/// segments of any recordings (H2 serves every task, thesis §6: "the middle level can be
/// shared among the tasks").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainingSet {
    /// One H1 sequence per recording of the task.
    pub h1: Vec<Vec<H1State>>,
    /// The branch segments of each recording: the task's recordings first, in the order of
    /// `h1`, then those of [`TrainingSet::with_segments_of`]. Errors name a recording by
    /// its index here.
    pub segments: Vec<Vec<BranchSegment>>,
}

impl TrainingSet {
    /// The H1 sequences and segments of recordings of one task.
    pub fn from_recordings(recordings: &[Sequences]) -> TrainingSet {
        TrainingSet {
            h1: recordings
                .iter()
                .map(|r| r.h1.iter().map(|s| s.value).collect())
                .collect(),
            segments: recordings.iter().map(|r| r.segments.clone()).collect(),
        }
    }

    /// Adds the segments of recordings of other tasks, for H2 only.
    pub fn with_segments_of(mut self, recordings: &[Sequences]) -> TrainingSet {
        self.segments.extend(recordings.iter().map(|r| r.segments.clone()));
        self
    }

    /// Checks that every H1 sequence is a plan to `model`'s goal, naming the recording at
    /// fault.
    pub(crate) fn check_plans(&self, model: &H1Model) -> Result<()> {
        for (recording, h1) in self.h1.iter().enumerate() {
            hirl_planner::macro_actions(model, h1, recording).map_err(|e| HierarchyError::Recording {
                recording,
                error: Box::new(e.into()),
            })?;
        }
        Ok(())
    }

    /// The paths of `model`'s branch in the segments of every recording, in recording order,
    /// naming the recording whose segment the model cannot read.
    pub(crate) fn branch_paths(&self, model: &BranchModel, options: PathOptions) -> Result<Vec<BranchPath>> {
        let mut paths = Vec::new();
        for (recording, segments) in self.segments.iter().enumerate() {
            paths.extend(model.paths(segments, options).map_err(|e| HierarchyError::Recording {
                recording,
                error: Box::new(e.into()),
            })?);
        }
        Ok(paths)
    }
}

/// The whole model: H1 for one task, the H2 branches that have demonstrations, and H3.
#[derive(Debug, Clone)]
pub struct Hierarchy {
    pub(crate) task: Task,
    pub(crate) planner: Planner,
    pub(crate) branches: Vec<Option<LearnedBranch>>,
    pub(crate) nav: NavModel,
    pub(crate) way_points: WayPointMatrix,
    pub(crate) params: HierarchyParams,
}

impl Hierarchy {
    /// Trains H1 and H2 from `data` and takes H3 as given (learn it with
    /// [`crate::learn_nav`], or read a model file with [`NavModel::from_ron`]).
    ///
    /// # Arguments
    /// - `task`: the task whose goal H1 plans to ([`H1Model::for_task`]).
    /// - `data`: H1 sequences (each a plan to the task's goal) and branch segments.
    /// - `nav`: H3; its way-point path lengths are H2's path-length features.
    /// - `params`: the settings.
    ///
    /// Each branch is the scene-aware model of H3's scene ([`BranchModel::for_scene`]: it
    /// grasps and releases only on surfaces that take its kind). A branch without a
    /// demonstrated segment is left out: a run that needs it ends with
    /// [`crate::EpisodeEnd::NoBranch`].
    ///
    /// # Errors
    /// Invalid settings; [`HierarchyError::NoRecordings`]; a recording's H1 sequence that
    /// is not a plan to the goal, or segments that H2 cannot read
    /// ([`HierarchyError::Recording`] naming the recording, by its index in `data`); errors
    /// of learning.
    pub fn train(task: Task, data: &TrainingSet, nav: NavModel, params: &HierarchyParams) -> Result<Hierarchy> {
        params.check()?;
        if data.h1.is_empty() {
            return Err(HierarchyError::NoRecordings);
        }
        let model = H1Model::for_task(task)?;
        data.check_plans(&model)?;
        let planner = Planner::learn(&model, &data.h1, &params.planner)?;
        let way_points = nav.way_point_matrix()?;
        let features = branch_features(nav.scene(), &way_points, params.features)?;
        let mut branches = Vec::with_capacity(MacroAction::ALL.len());
        for m in MacroAction::ALL {
            // the branch keeps to the surfaces of H3's scene that take its kind
            let model = BranchModel::for_scene(m, nav.scene())?;
            let paths = data.branch_paths(&model, params.paths)?;
            branches.push(if paths.is_empty() {
                None
            } else {
                Some(model.learn(&features, &paths, &params.branches)?)
            });
        }
        Ok(Hierarchy {
            task,
            planner,
            branches,
            nav,
            way_points,
            params: params.clone(),
        })
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// H1.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The H2 branch of `m`, if it was trained.
    pub fn branch(&self, m: MacroAction) -> Option<&LearnedBranch> {
        self.branches[m.index()].as_ref()
    }

    /// H3.
    pub fn nav(&self) -> &NavModel {
        &self.nav
    }

    /// H3's path lengths between the way points.
    pub fn way_points(&self) -> &WayPointMatrix {
        &self.way_points
    }

    /// The settings it was trained with.
    pub fn params(&self) -> &HierarchyParams {
        &self.params
    }
}

/// H2's feature set for `kind`, the path lengths from `way_points`.
pub(crate) fn branch_features(scene: &Scene, way_points: &WayPointMatrix, kind: BranchFeatures) -> Result<FeatureSet> {
    Ok(match kind {
        BranchFeatures::None => FeatureSet::Indicators,
        BranchFeatures::Euclidean => FeatureSet::euclidean(scene)?,
        BranchFeatures::PathLength => FeatureSet::path_length(&way_points.length_m)?,
    })
}
