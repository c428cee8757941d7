//! [`NavError`]: everything that can go wrong in hirl-nav.

use hirl_maxent::MaxEntError;
use hirl_mdp::MdpError;
use hirl_scene::{Cell, SceneError};

/// Everything that can go wrong in hirl-nav. Variants carry the cells, counts and numbers at
/// fault; callers add file names.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NavError {
    /// An error of the core.
    #[error(transparent)]
    Mdp(#[from] MdpError),
    /// An error of the MaxEnt learner.
    #[error(transparent)]
    MaxEnt(#[from] MaxEntError),
    /// An error of the scene.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A parameter out of its range.
    #[error("parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// An array of the wrong length.
    #[error("{what}: expected {expected} entries, found {found}")]
    Length {
        /// What the array holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A cell cost that is negative, NaN or infinite on a free cell.
    #[error("cost of cell ({}, {}) is {value}: costs of free cells must be finite and >= 0", .cell.ix, .cell.iy)]
    BadCost {
        /// The cell.
        cell: Cell,
        /// Its cost.
        value: f64,
    },
    /// Costs so large that the cost of a path could overflow to infinity.
    #[error(
        "the costs of the free cells sum to {total} (times √2 for a diagonal move): the cost of a path could overflow; scale the costs or weights down"
    )]
    CostsTooLarge {
        /// The sum of the free cells' costs.
        total: f64,
    },
    /// A learned weight below zero (the reward would be positive somewhere).
    #[error("weight {feature} ({name}) is {value}: weights must be finite and >= 0 so that every cost is >= 0")]
    BadWeight {
        /// Index of the feature.
        feature: usize,
        /// Its name.
        name: String,
        /// The weight.
        value: f64,
    },
    /// A cell off the grid.
    #[error("cell ({ix}, {iy}) is off the {nx}×{ny} grid")]
    CellOffGrid {
        /// Column.
        ix: i64,
        /// Row.
        iy: i64,
        /// Columns of the grid.
        nx: usize,
        /// Rows of the grid.
        ny: usize,
    },
    /// A point outside the grid.
    #[error("point ({x}, {y}) m lies outside the {width} m × {depth} m grid")]
    PointOffGrid {
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
        /// Width of the grid, metres.
        width: f64,
        /// Depth of the grid, metres.
        depth: f64,
    },
    /// A path end on an obstacle.
    #[error("cell ({}, {}) is an obstacle: no path starts or ends there", .cell.ix, .cell.iy)]
    Blocked {
        /// The cell.
        cell: Cell,
    },
    /// No path between two cells.
    #[error("cell ({}, {}) cannot be reached from cell ({}, {})", .to.ix, .to.iy, .from.ix, .from.iy)]
    Unreachable {
        /// Start.
        from: Cell,
        /// Goal.
        to: Cell,
    },
    /// No walking path to learn from or to evaluate.
    #[error("no walking paths: {what}")]
    NoPaths {
        /// Where none were found.
        what: String,
    },
    /// A walking path longer than the horizon.
    #[error("walking path {path} has {steps} steps, more than the horizon {horizon}")]
    PathTooLong {
        /// Index of the path.
        path: usize,
        /// Its steps.
        steps: usize,
        /// The horizon.
        horizon: usize,
    },
    /// Leave-one-out needs at least two groups.
    #[error("leave-one-out needs at least 2 recordings with walking paths, found {found}")]
    TooFewRecordings {
        /// Recordings with paths.
        found: usize,
    },
    /// A model file of another format version.
    #[error("model format version {found} is not supported (this build reads version {expected})")]
    ModelVersion {
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A model file that is not of this format.
    #[error("not a hirl-nav model: format is {found:?}, expected {expected:?}")]
    ModelFormat {
        /// The format name in the file.
        found: String,
        /// The expected name.
        expected: &'static str,
    },
    /// A model file that does not parse.
    #[error("line {line}, column {column}: {message}")]
    ModelSyntax {
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The model's features do not match its scene's.
    #[error(
        "the model names {found} features that differ from the scene's {expected}: feature {index} is {} in the model and {} in the scene",
        quoted(model_name.as_deref()),
        quoted(scene_name.as_deref())
    )]
    FeatureMismatch {
        /// Features of the scene.
        expected: usize,
        /// Features of the model.
        found: usize,
        /// First index where the names differ.
        index: usize,
        /// The model's name there (`None` past the end of its list).
        model_name: Option<String>,
        /// The scene's name there (`None` past the end of its list).
        scene_name: Option<String>,
    },
    /// The model cannot be written.
    #[error("cannot encode the model: {message}")]
    Encode {
        /// What failed.
        message: String,
    },
}

/// Result of hirl-nav.
pub type Result<T, E = NavError> = std::result::Result<T, E>;

/// A feature name in quotes, or "missing" past the end of a list.
fn quoted(name: Option<&str>) -> String {
    name.map_or_else(|| "missing".to_owned(), |n| format!("{n:?}"))
}
