//! # hirl-nav: navigation (H3)
//!
//! The navigation level H3 of the thesis (`001_8b95805bf4592aca.txt`, §4.2 and §4.3.4):
//!
//! - [`Terrain`]: a scene's 100 × 100 grid, its 25 feature maps (all in `[−1, 0]`) and its
//!   obstacles; [`CostMap`]: a cost per free cell, `c = −θᵀf ≥ 0` for weights `θ ≥ 0`;
//! - learning `θ` from demonstrated walking paths ([`paths`], [`learn`]): goal-conditioned
//!   MaxEnt IRL (Ziebart et al. 2008, Kitani et al. 2012) on the computed 8-connected grid
//!   of hirl-maxent, by exponentiated gradient, so that every weight stays `> 0`;
//! - Dijkstra between any two cells ([`shortest_paths`], and petgraph's own on a
//!   [`GridGraph`]), paths as cells and as metric polylines ([`plan`]), and the
//!   [`WayPointMatrix`] of path lengths between the four way points that H2 uses as
//!   features (thesis §4.3.5);
//! - the versioned model file ([`NavModel`]) and leave-one-out evaluation over recordings
//!   ([`eval`]): negative log-likelihood per step and modified Hausdorff distance, beside
//!   the straight line and the shortest path with uniform cost.
//!
//! ```
//! use hirl_nav::{Terrain, WayPointMatrix};
//! use hirl_scene::{Scene, Zone};
//!
//! let scene = Scene::lab();
//! let terrain = Terrain::new(&scene);
//! let map = terrain.cost_map(&[0.5; 25])?; // every weight 0.5: costs in [0.5, 12.5]
//! assert!(map.costs().iter().zip(map.blocked()).all(|(&c, &b)| b || c >= 0.5));
//! let m = WayPointMatrix::new(&scene, &map)?;
//! // from the big shelf's way point round the table to the small shelf's: about 3 m
//! let l = m.length(Zone::BigShelf, Zone::SmallShelf);
//! assert!(l > 2.9 && l < 3.3, "{l}");
//! # Ok::<(), hirl_nav::NavError>(())
//! ```
//!
//! ## The design choice a reader may question
//!
//! The MaxEnt model's reward is put on the *step*, `r(s, a) = ℓ(a) · θᵀf(s')` (ℓ = 1 or √2
//! cells, `s'` the cell entered), not on the state as in the thesis's description. With a
//! state reward a diagonal step would cost as much as a straight one and the most likely path
//! of the learned model would not be the one Dijkstra finds over `c(v) · ℓ`; with the step
//! reward the two coincide exactly, and the cost convention is the one of the reference grid
//! (`../shared/peers/data/costgrid100.json`). Every demonstration is conditioned on the way
//! point of its destination zone rather than on the cell where the walk happened to stop:
//! H3 plans between way points (§4.3.4), and it lets all walks to one zone share one
//! backward pass (3 passes instead of about 50 per update on the lab's data).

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
