//! [`NavModel`]: learned weights with their scene, saved and loaded as versioned RON.
//!
//! The file (see `docs/formats.md`) holds the format name, the format version, the feature
//! names and weights, a summary of the training, and the scene itself, so that a model
//! plans on its own: loading it rasterises the scene again and rebuilds the cost map.

use crate::costmap::{CostMap, Terrain};
use crate::error::{NavError, Result};
use crate::learn::Learned;
use crate::plan::{Plan, WayPointMatrix, plan};
use hirl_scene::{Point, Scene, SceneSpec};
use serde::{Deserialize, Serialize};

/// The `format` field of a model file.
pub const MODEL_FORMAT: &str = "hirl-nav-model";
/// The format version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;

/// How a model was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Training {
    /// Recordings read.
    pub recordings: usize,
    /// Walking paths learned from.
    pub paths: usize,
    /// Steps of those paths.
    pub steps: usize,
    /// Horizon of the MaxEnt recursion.
    pub horizon: usize,
    /// Mean log-likelihood per step of the training paths.
    pub log_likelihood_per_step: f64,
    /// Updates of the optimiser.
    pub iterations: usize,
    /// Whether the optimiser met a stopping rule.
    pub converged: bool,
}

/// The first two fields, read before anything else so that a file of another version gets
/// a clear error.
#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

/// A model file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelSpec {
    format: String,
    version: u32,
    features: Vec<String>,
    weights: Vec<f64>,
    training: Training,
    scene: SceneSpec,
}

/// The format and version of a model file, as this build reads them.
fn check_header(format: &str, version: u32) -> Result<()> {
    if format != MODEL_FORMAT {
        return Err(NavError::ModelFormat {
            found: format.to_owned(),
            expected: MODEL_FORMAT,
        });
    }
    if version != MODEL_VERSION {
        return Err(NavError::ModelVersion {
            found: version,
            expected: MODEL_VERSION,
        });
    }
    Ok(())
}

/// Learned weights, the scene they were learned on, and its cost map.
///
/// It serializes as the document of its model file (format, version, features, weights,
/// training, scene), so that other files can hold it (a saved hierarchy does);
/// deserializing checks it as [`NavModel::from_ron`] does.
///
/// # Example
/// ```
/// use hirl_nav::{NavModel, Training};
/// use hirl_scene::{FeatureMaps, Point, Scene};
///
/// let names = FeatureMaps::new(&Scene::lab()).names().to_vec();
/// let training = Training { recordings: 0, paths: 0, steps: 0, horizon: 1,
///     log_likelihood_per_step: 0.0, iterations: 0, converged: false };
/// let model = NavModel::new(Scene::lab_ron(), names, vec![0.2; 25], training)?;
/// let text = model.to_ron()?;
/// let back = NavModel::from_ron(&text)?;
/// assert_eq!(back.weights(), model.weights());
/// let p = back.plan(Point::new(0.9, 0.9), Point::new(3.2, 0.9))?;
/// assert!(p.length_m > 2.2 && p.length_m < 2.5);
/// # Ok::<(), hirl_nav::NavError>(())
/// ```
#[derive(Debug, Clone)]
pub struct NavModel {
    spec: ModelSpec,
    scene: Scene,
    terrain: Terrain,
    cost_map: CostMap,
}

impl NavModel {
    /// A model of weights `weights` (named `names`, which must be the scene's feature names
    /// in order) over the scene of `scene_ron` (a scene file's text).
    ///
    /// # Errors
    /// Errors of the scene file; [`NavError::FeatureMismatch`]; [`NavError::BadWeight`].
    pub fn new(scene_ron: &str, names: Vec<String>, weights: Vec<f64>, training: Training) -> Result<NavModel> {
        let scene = Scene::from_ron(scene_ron)?;
        let spec: SceneSpec = ron::from_str(scene_ron).map_err(|e| NavError::ModelSyntax {
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        Self::build(
            ModelSpec {
                format: MODEL_FORMAT.to_owned(),
                version: MODEL_VERSION,
                features: names,
                weights,
                training,
                scene: spec,
            },
            scene,
        )
    }

    /// A model that was not learned: every one of the scene's 25 feature weights is
    /// `weight` (`0.5` is where learning starts, [`crate::LearnParams::initial_weight`]),
    /// and its [`Training`] records no data (all counts 0, `converged` false). For runs of
    /// the levels above H3 that need some cost map, and for tests.
    ///
    /// # Errors
    /// As [`NavModel::new`]: errors of the scene file, a weight that is negative or not
    /// finite.
    ///
    /// # Example
    /// ```
    /// use hirl_nav::NavModel;
    /// use hirl_scene::{Scene, Zone};
    ///
    /// let model = NavModel::with_constant_weights(Scene::lab_ron(), 0.5)?;
    /// assert_eq!(model.weights(), &[0.5; 25]);
    /// assert_eq!(model.training().paths, 0);
    /// let m = model.way_point_matrix()?;
    /// assert!((m.length(Zone::Table, Zone::BigShelf) - 0.8).abs() < 0.05);
    /// # Ok::<(), hirl_nav::NavError>(())
    /// ```
    pub fn with_constant_weights(scene_ron: &str, weight: f64) -> Result<NavModel> {
        let scene = Scene::from_ron(scene_ron)?;
        let names = Terrain::new(&scene).features().names().to_vec();
        let n = names.len();
        let training = Training {
            recordings: 0,
            paths: 0,
            steps: 0,
            horizon: 0,
            log_likelihood_per_step: 0.0,
            iterations: 0,
            converged: false,
        };
        NavModel::new(scene_ron, names, vec![weight; n], training)
    }

    /// A model of learned weights over the scene of `scene_ron`.
    ///
    /// # Errors
    /// As [`NavModel::new`].
    pub fn from_learned(scene_ron: &str, learned: &Learned, recordings: usize, horizon: usize) -> Result<NavModel> {
        let training = Training {
            recordings,
            paths: learned.paths,
            steps: learned.steps,
            horizon,
            log_likelihood_per_step: learned.log_likelihood_per_step,
            iterations: learned.iterations,
            converged: learned.converged,
        };
        Self::new(scene_ron, learned.names.clone(), learned.weights.clone(), training)
    }

    fn build(spec: ModelSpec, scene: Scene) -> Result<NavModel> {
        let terrain = Terrain::new(&scene);
        let expected = terrain.features().names();
        if spec.features.len() != expected.len() || spec.features.iter().zip(expected).any(|(a, b)| a != b) {
            let index = spec
                .features
                .iter()
                .zip(expected)
                .position(|(a, b)| a != b)
                .unwrap_or(spec.features.len().min(expected.len()));
            return Err(NavError::FeatureMismatch {
                expected: expected.len(),
                found: spec.features.len(),
                index,
                model_name: spec.features.get(index).cloned(),
                scene_name: expected.get(index).cloned(),
            });
        }
        let cost_map = terrain.cost_map(&spec.weights)?;
        Ok(NavModel {
            spec,
            scene,
            terrain,
            cost_map,
        })
    }

    /// Reads a model file's text.
    ///
    /// # Errors
    /// [`NavError::ModelSyntax`] with line and column for text that is not a model file;
    /// [`NavError::ModelFormat`] for another format; [`NavError::ModelVersion`] for another
    /// version; the errors of [`NavModel::new`] for a scene or weights that do not check.
    pub fn from_ron(text: &str) -> Result<NavModel> {
        let syntax = |e: ron::error::SpannedError| NavError::ModelSyntax {
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        };
        // the header first, so that a file of another format or version gets that error
        // rather than one about the fields it has
        let header: Header = ron::from_str(text).map_err(syntax)?;
        check_header(&header.format, header.version)?;
        let spec: ModelSpec = ron::from_str(text).map_err(syntax)?;
        Self::from_spec(spec)
    }

    fn from_spec(spec: ModelSpec) -> Result<NavModel> {
        check_header(&spec.format, spec.version)?;
        let scene = Scene::try_from(spec.scene.clone())?;
        Self::build(spec, scene)
    }

    /// The model file's text: a comment line, then the RON document.
    ///
    /// # Errors
    /// [`NavError::Encode`] if serialisation fails (it does not for a checked model).
    pub fn to_ron(&self) -> Result<String> {
        let config = ron::ser::PrettyConfig::new().depth_limit(3);
        let body =
            ron::ser::to_string_pretty(&self.spec, config).map_err(|e| NavError::Encode { message: e.to_string() })?;
        Ok(format!(
            "// hirl-nav model: MaxEnt IRL weights of the scene's feature maps (cost = -weights · features)\n{body}\n"
        ))
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The terrain (grid, features, obstacles).
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The cost map `−θᵀf`.
    pub fn cost_map(&self) -> &CostMap {
        &self.cost_map
    }

    /// The feature names.
    pub fn names(&self) -> &[String] {
        &self.spec.features
    }

    /// The weights.
    pub fn weights(&self) -> &[f64] {
        &self.spec.weights
    }

    /// The training summary.
    pub fn training(&self) -> &Training {
        &self.spec.training
    }

    /// The cheapest path between two points (metres, scene frame) on the cost map.
    ///
    /// # Errors
    /// As [`crate::plan::plan`].
    pub fn plan(&self, from: Point, to: Point) -> Result<Plan> {
        plan(&self.cost_map, from, to)
    }

    /// The path lengths between the four way points on the cost map.
    ///
    /// # Errors
    /// As [`WayPointMatrix::new`].
    pub fn way_point_matrix(&self) -> Result<WayPointMatrix> {
        WayPointMatrix::new(&self.scene, &self.cost_map)
    }
}

impl Serialize for NavModel {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        self.spec.serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for NavModel {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let spec = ModelSpec::deserialize(deserializer)?;
        NavModel::from_spec(spec).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> NavModel {
        let names = hirl_scene::FeatureMaps::new(&Scene::lab()).names().to_vec();
        let training = Training {
            recordings: 2,
            paths: 3,
            steps: 40,
            horizon: 200,
            log_likelihood_per_step: -1.25,
            iterations: 7,
            converged: true,
        };
        let w = (0..25).map(|k| 0.1 + 0.01 * k as f64).collect();
        NavModel::new(Scene::lab_ron(), names, w, training).unwrap()
    }

    #[test]
    fn a_model_round_trips_and_bad_files_are_refused_clearly() {
        let m = model();
        let text = m.to_ron().unwrap();
        let back = NavModel::from_ron(&text).unwrap();
        assert_eq!(back.weights(), m.weights());
        assert_eq!(back.training(), m.training());
        assert_eq!(back.cost_map(), m.cost_map());
        assert_eq!(back.to_ron().unwrap(), text);

        let v2 = text.replace("version: 1,", "version: 2,");
        let e = NavModel::from_ron(&v2).unwrap_err();
        assert!(matches!(e, NavError::ModelVersion { found: 2, expected: 1 }), "{e}");
        let other = text.replace("\"hirl-nav-model\"", "\"something\"");
        assert!(matches!(NavModel::from_ron(&other), Err(NavError::ModelFormat { .. })));
        let e = NavModel::from_ron(&text[..text.len() / 2]).unwrap_err();
        assert!(matches!(e, NavError::ModelSyntax { line, .. } if line > 1), "{e}");
        assert!(matches!(
            NavModel::from_ron("[1, 2]"),
            Err(NavError::ModelSyntax { .. })
        ));
        let neg = text.replacen("weights: [\n        0.1,", "weights: [\n        -0.1,", 1);
        assert_ne!(neg, text);
        assert!(matches!(
            NavModel::from_ron(&neg),
            Err(NavError::BadWeight { feature: 0, .. })
        ));
        let renamed = text.replacen("\"table.presence\"", "\"tabel\"", 1);
        let e = NavModel::from_ron(&renamed).unwrap_err();
        assert!(matches!(e, NavError::FeatureMismatch { index: 0, .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "the model names 25 features that differ from the scene's 25: feature 0 is \"tabel\" in the model and \"table.presence\" in the scene"
        );
    }
}
