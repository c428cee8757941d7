//! # hirl-nav: navigation (H3)
//!
//! The navigation level H3 of the thesis (`001_8b95805bf4592aca.txt`, §4.2 and §4.3.4): the
//! weights of the 25 feature maps learned from demonstrated walking paths with
//! goal-conditioned MaxEnt IRL on the 100×100 grid, the cost map they give, Dijkstra between
//! cells and between the four way points, and the way-point path-length matrix that H2 uses
//! as features.

#![warn(missing_docs)]

pub mod costmap;
pub mod dijkstra;
mod error;
pub mod eval;
pub mod learn;
mod model;
pub mod paths;
pub mod plan;

pub use costmap::{CostMap, Terrain};
pub use dijkstra::{GridGraph, ShortestPaths, cheapest_path, shortest_paths, shortest_paths_to};
pub use error::{NavError, Result};
pub use eval::{LooReport, leave_one_out, modified_hausdorff};
pub use learn::{FeatureSet, LearnParams, Learned, NavMdp, learn_paths};
pub use model::{MODEL_FORMAT, MODEL_VERSION, NavModel, Training};
pub use paths::NavPath;
pub use plan::{Plan, WayPointMatrix};
