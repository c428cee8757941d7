//! The saved model: a trained [`Hierarchy`] as a versioned RON file.
//!
//! ```text
//! // hirl-hierarchy model: ...
//! (
//!     format: "hirl-hierarchy",
//!     version: 1,
//!     task: 1,
//!     settings: (h1_features: step_and_states, h1_horizon: 30, h1_l2: 0.1, ...),
//!     h1: (features: ["step", "r[0,4,0,4,0,2]", ...], weights: [...], fit: (...)),
//!     h2: [(branch: CupTableToShelves, horizon: 30, features: [...], weights: [...], fit: (...)), ...],
//!     h3: (format: "hirl-nav-model", version: 1, features: [...], weights: [...], training: (...), scene: (...)),
//! )
//! ```
//!
//! Reading it rebuilds every level from its weights — H1's policy, each branch's policy over
//! the scene-aware model of H3's scene, H3's cost map — and checks that the feature names
//! are those the levels would use now, so a file written by another build of the feature
//! definitions is refused rather than misread.

use crate::error::{HierarchyError, Result};
use crate::train::{BranchFeatures, Hierarchy, HierarchyParams, branch_features};
use hirl_branches::{BranchModel, FitSummary, LearnParams as BranchParams, PathOptions};
use hirl_nav::NavModel;
use hirl_planner::{H1Features, H1Model, Planner, PlannerFit, PlannerParams};
use hirl_scene::{MacroAction, Task};
use serde::{Deserialize, Serialize};

/// The `format` field of a saved hierarchy.
pub const HIERARCHY_FORMAT: &str = "hirl-hierarchy";
/// The version this build reads and writes.
pub const HIERARCHY_VERSION: u32 = 1;

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Settings {
    h1_features: H1Features,
    h1_horizon: usize,
    h1_l2: f64,
    h1_max_iterations: usize,
    h1_gradient_tolerance: f64,
    h1_ll_tolerance: f64,
    h2_features: BranchFeatures,
    h2_horizon: usize,
    h2_max_iterations: usize,
    h2_gradient_tolerance: f64,
    h2_max_run_steps: usize,
    skip_away_transits: bool,
    bridge_gaps: bool,
    max_macro_actions: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlannerSpec {
    features: Vec<String>,
    weights: Vec<f64>,
    fit: PlannerFit,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BranchSpec {
    branch: MacroAction,
    horizon: usize,
    features: Vec<String>,
    weights: Vec<f64>,
    fit: FitSummary,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    format: String,
    version: u32,
    task: u8,
    settings: Settings,
    h1: PlannerSpec,
    h2: Vec<BranchSpec>,
    h3: NavModel,
}

fn mismatch(what: String) -> HierarchyError {
    HierarchyError::ModelMismatch { what }
}

fn check_names(level: &str, found: &[String], expected: &[String]) -> Result<()> {
    if found.len() != expected.len() {
        return Err(mismatch(format!(
            "{level}: {} feature names, this build's model has {}",
            found.len(),
            expected.len()
        )));
    }
    if let Some((i, (a, b))) = found.iter().zip(expected).enumerate().find(|(_, (a, b))| a != b) {
        return Err(mismatch(format!(
            "{level}: feature {i} is {a:?}, this build's model has {b:?}"
        )));
    }
    Ok(())
}

impl Hierarchy {
    /// The saved model's text: a comment line, then the RON document: format, version,
    /// task, the settings, H1's feature names, weights and fit, each trained branch's
    /// horizon, feature names, weights and fit, and H3's model (its scene included); the
    /// layout is in `docs/formats.md`. Reading it back with [`Hierarchy::from_ron`] gives
    /// a model whose runs are the same.
    ///
    /// # Errors
    /// [`HierarchyError::Encode`] if the RON writer fails.
    pub fn to_ron(&self) -> Result<String> {
        let p = &self.params;
        let features = branch_features(self.nav.scene(), &self.way_points, p.features)?;
        let spec = Spec {
            format: HIERARCHY_FORMAT.to_owned(),
            version: HIERARCHY_VERSION,
            task: self.task.number(),
            settings: Settings {
                h1_features: self.planner.model().feature_kind(),
                h1_horizon: p.planner.horizon,
                h1_l2: p.planner.l2,
                h1_max_iterations: p.planner.max_iterations,
                h1_gradient_tolerance: p.planner.gradient_tolerance,
                h1_ll_tolerance: p.planner.ll_tolerance,
                h2_features: p.features,
                h2_horizon: p.branches.horizon,
                h2_max_iterations: p.branches.max_iterations,
                h2_gradient_tolerance: p.branches.gradient_tolerance,
                h2_max_run_steps: p.branches.max_run_steps,
                skip_away_transits: p.paths.skip_away_transits,
                bridge_gaps: p.paths.bridge_gaps,
                max_macro_actions: p.max_macro_actions,
            },
            h1: PlannerSpec {
                features: self.planner.model().features().names().to_vec(),
                weights: self.planner.weights().to_vec(),
                fit: self.planner.fit(),
            },
            h2: self
                .branches
                .iter()
                .flatten()
                .map(|b| BranchSpec {
                    branch: b.branch(),
                    horizon: b.horizon(),
                    features: features.feature_names(b.model()),
                    weights: b.theta().to_vec(),
                    fit: FitSummary {
                        converged: b.converged(),
                        iterations: b.iterations(),
                        log_likelihood: b.log_likelihood(),
                    },
                })
                .collect(),
            h3: self.nav.clone(),
        };
        let config = ron::ser::PrettyConfig::new().depth_limit(3);
        let body =
            ron::ser::to_string_pretty(&spec, config).map_err(|e| HierarchyError::Encode { message: e.to_string() })?;
        Ok(format!(
            "// hirl-hierarchy model: H1, H2 and H3 weights of the table-setting hierarchy for task {}\n{body}\n",
            self.task.number()
        ))
    }

    /// Reads a saved model's text.
    ///
    /// # Errors
    /// [`HierarchyError::ModelSyntax`] naming line and column; [`HierarchyError::ModelFormat`],
    /// [`HierarchyError::ModelVersion`]; [`HierarchyError::ModelMismatch`] for feature names
    /// other than this build's, a branch listed twice, or weights that do not fit; the levels'
    /// errors for invalid settings or weights.
    pub fn from_ron(text: &str) -> Result<Hierarchy> {
        let syntax = |e: ron::error::SpannedError| HierarchyError::ModelSyntax {
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        };
        let header: Header = ron::from_str(text).map_err(syntax)?;
        if header.format != HIERARCHY_FORMAT {
            return Err(HierarchyError::ModelFormat {
                found: header.format,
                expected: HIERARCHY_FORMAT,
            });
        }
        if header.version != HIERARCHY_VERSION {
            return Err(HierarchyError::ModelVersion {
                found: header.version,
                expected: HIERARCHY_VERSION,
            });
        }
        let spec: Spec = ron::from_str(text).map_err(syntax)?;
        let task = Task::from_number(spec.task)?;
        let s = &spec.settings;
        let params = HierarchyParams {
            planner: PlannerParams {
                horizon: s.h1_horizon,
                max_iterations: s.h1_max_iterations,
                gradient_tolerance: s.h1_gradient_tolerance,
                ll_tolerance: s.h1_ll_tolerance,
                l2: s.h1_l2,
            },
            branches: BranchParams {
                horizon: s.h2_horizon,
                max_iterations: s.h2_max_iterations,
                gradient_tolerance: s.h2_gradient_tolerance,
                max_run_steps: s.h2_max_run_steps,
            },
            features: s.h2_features,
            paths: PathOptions {
                skip_away_transits: s.skip_away_transits,
                bridge_gaps: s.bridge_gaps,
            },
            max_macro_actions: s.max_macro_actions,
        };
        params.check()?;
        let model = H1Model::with_features(&task.goal().h1_states(), s.h1_features)?;
        check_names("h1", &spec.h1.features, model.features().names())?;
        if spec.h1.weights.len() != spec.h1.features.len() {
            return Err(mismatch(format!(
                "h1: {} weights for {} features",
                spec.h1.weights.len(),
                spec.h1.features.len()
            )));
        }
        let planner = Planner::from_weights(&model, spec.h1.weights, &params.planner, spec.h1.fit)?;
        let nav = spec.h3;
        let way_points = nav.way_point_matrix()?;
        let features = branch_features(nav.scene(), &way_points, params.features)?;
        let mut branches = vec![None; MacroAction::ALL.len()];
        for b in spec.h2 {
            let slot = &mut branches[b.branch.index()];
            if slot.is_some() {
                return Err(mismatch(format!("h2: branch {} listed twice", b.branch)));
            }
            let model = BranchModel::for_scene(b.branch, nav.scene())?;
            let level = format!("h2 {}", b.branch);
            check_names(&level, &b.features, &features.feature_names(&model))?;
            if b.weights.len() != b.features.len() {
                return Err(mismatch(format!(
                    "{level}: {} weights for {} features",
                    b.weights.len(),
                    b.features.len()
                )));
            }
            let restored = model
                .restore(&features, &b.weights, b.horizon, b.fit)
                .map_err(|error| HierarchyError::SavedBranch {
                    branch: b.branch,
                    error,
                })?;
            *slot = Some(restored);
        }
        Ok(Hierarchy {
            task,
            planner,
            branches,
            nav,
            way_points,
            params,
        })
    }
}
