//! # hirl-branches: the option branches (H2)
//!
//! The middle level H2 of the thesis (`001_8b95805bf4592aca.txt`, §4.3.3, §4.3.5, §4.4,
//! §5.1). H1 picks one of six macro actions (table 4.2); the branch of that macro action,
//! H21–H26, takes control, walks, grasps one object of its kind from a source and releases
//! it on a destination, and hands control back. Each branch is an option in the sense of
//! the options framework: it runs its own policy until its termination condition.
//!
//! ## States, actions, termination
//!
//! - **States**: [`hirl_scene::BranchState`] `[onTable, onBigShelf, onSmallShelf, zone,
//!   captured]` for the branch's kind — 100 states for cups (H21, H24) and plates (H22,
//!   H25), 36 for the jug and bowl (H23, H26).
//! - **Actions**: the six [`hirl_scene::BranchAction`]s, `MoveTo(zone)` for the four zones,
//!   `Grasp`, `Release`; an action is available where [`hirl_scene::BranchState::apply`]
//!   allows it (no move to the zone one is in, a grasp only from a source of the macro
//!   action with nothing in the hand, a release only onto a destination). The model of a
//!   scene, [`BranchModel::for_scene`], also keeps to what the furniture takes: in the lab
//!   no plate is released on, or grasped from, the small shelf ("the small shelf cannot
//!   accommodate a plate", §5.1), and a demonstrated path that does so is refused with
//!   [`BranchError::NotInScene`] naming the segment, position, state and action.
//! - **Termination**: the macro action is done when an object of its kind has been released
//!   on one of its destinations. Every available release is therefore a `done` transition
//!   of the [`BranchModel`]; the model has no terminal states, because the states a release
//!   leaves behind are also states a later run of the same branch starts from (see
//!   [`BranchModel`] for the argument). The terminal states are many
//!   ([`BranchModel::terminal_states`]): any placement of the other objects, with the
//!   released one on either destination.
//!
//! ## Features, learning, evaluation
//!
//! The reward `r(s, a) = θᵀφ(s, a)` is linear in one of three [`FeatureSet`]s (thesis
//! §4.3.5, figure 5.1): no features (one indicator per state), Euclidean distances from the
//! zone's way point to the three rigid objects, or path lengths from it to their way points
//! (a 4 × 4 matrix supplied by the caller, as H3 computes it), the latter two with grasp and
//! release indicators and normalised to `[0, 1]`. See [`features`].
//!
//! Demonstrated segments ([`hirl_scene::BranchSegment`]) become checked [`BranchPath`]s
//! ([`paths`]); [`learn()`] fits `θ` with MaxEnt IRL (hirl-maxent, L-BFGS) and gives a
//! [`LearnedBranch`] whose policy is the most probable action per state, ties broken by
//! action id, and which [`LearnedBranch::run`]s from any state to its release, reporting a
//! loop as [`RunEnd::Blocked`]. [`leave_one_out`] reproduces §5.1's cross validation per
//! branch and feature set: the fraction of held-out segments reproduced exactly, the
//! fraction of held-out decisions matched, and the [`Coverage`] of every state under the
//! final policy ([`eval`]). [`BranchModel::learn`], [`BranchModel::leave_one_out`] and
//! [`cross_validate_scene`] do the same in the model of a scene; the free functions use
//! [`BranchModel::new`], in which every surface takes every kind.
//!
//! ## Example
//!
//! ```
//! use hirl_branches::{BranchPath, FeatureSet, LearnParams, PathOptions, learn};
//! use hirl_scene::{BranchAction, BranchState, MacroAction, ObjectKind, Scene, Zone};
//!
//! // H25: plates from the big shelf to the table, shown from three start states
//! let h25 = MacroAction::PlateShelvesToTable;
//! let mut paths = Vec::new();
//! for (table, zone) in [(0, Zone::Table), (1, Zone::Away), (2, Zone::SmallShelf)] {
//!     let mut s = BranchState::new(ObjectKind::Plate, table, 4 - table, 0, zone, false)?;
//!     let mut states = vec![s];
//!     for a in [BranchAction::MoveTo(Zone::BigShelf), BranchAction::Grasp,
//!               BranchAction::MoveTo(Zone::Table), BranchAction::Release] {
//!         s = s.apply(h25, a).unwrap();
//!         states.push(s);
//!     }
//!     paths.push(BranchPath::new(h25, &states, PathOptions::default())?);
//! }
//! let learned = learn(h25, &FeatureSet::euclidean(&Scene::lab())?, &paths, &LearnParams::default())?;
//! let start = BranchState::new(ObjectKind::Plate, 3, 1, 0, Zone::Away, false)?;
//! let run = learned.run(&start, 20)?;
//! assert!(run.finished());
//! assert_eq!(run.states.last().unwrap().to_string(), "[4,0,0,0,0]");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## The design choice a reader may question
//!
//! The distance features belong to the state the decision is taken in (the person's zone),
//! not to where an action leads, as the thesis describes them ("from the position of
//! demonstrator, euclidean distances or trajectory lengths would be calculated for the
//! corresponding states"); the preference between destinations is learned through the
//! value of the states a move leads to. The branch does not depend on hirl-nav: path
//! lengths come in as data ([`ZoneDistances::from_way_point_lengths`]).

#![warn(missing_docs)]

mod error;
pub mod eval;
pub mod features;
pub mod learn;
mod model;
pub mod paths;

pub use error::{BranchError, Result};
pub use eval::{BranchReport, Coverage, Fold, coverage, cross_validate, cross_validate_scene, leave_one_out};
pub use features::{FeatureSet, RIGID_OBJECTS, ZoneDistances};
pub use learn::{FitSummary, LearnParams, LearnedBranch, Run, RunEnd, learn};
pub use model::{BranchModel, BranchStep};
pub use paths::{BranchPath, PathOptions};
