//! The errors of hirl-demonstrator.

use hirl_scene::{Location, Object, SceneError, Task};

/// Everything that can go wrong when demonstrating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// An error of the scene.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A parameter outside its range.
    #[error("parameter {name} = {value}: {reason}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// No free, reachable place for an object on a surface.
    #[error("no free place within reach for {object} on the {location}")]
    NoSlot {
        /// The object.
        object: Object,
        /// The surface.
        location: Location,
    },
    /// The scene's surfaces cannot hold what the task asks.
    #[error("task {task}: the {location} does not accept the {object}")]
    Infeasible {
        /// The task.
        task: Task,
        /// The object.
        object: Object,
        /// Where the task wants it.
        location: Location,
    },
    /// No way around the furniture.
    #[error("no route from ({:.2}, {:.2}) to ({:.2}, {:.2}) around the furniture", from.0, from.1, to.0, to.1)]
    NoRoute {
        /// Start.
        from: (f64, f64),
        /// Goal.
        to: (f64, f64),
    },
    /// The initial state puts an object where the scene does not allow it.
    #[error("the initial state puts the {object} on the {location}, which does not accept it")]
    BadInitial {
        /// The object.
        object: Object,
        /// The surface.
        location: Location,
    },
    /// The task did not finish within the move limit (a broken invariant of the habits).
    #[error("task {task} not done after {moves} moves")]
    Unfinished {
        /// The task.
        task: Task,
        /// Moves made.
        moves: usize,
    },
}
