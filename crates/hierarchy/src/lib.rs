//! # hirl-hierarchy: the whole table-setting model
//!
//! The integration of the three levels of the thesis (`001_8b95805bf4592aca.txt`, §4.3–4.4,
//! §5): H1 (hirl-planner) picks a macro action, the H2 branch of that macro action
//! (hirl-branches) takes control and runs to its release, each of its moves asks H3
//! (hirl-nav) for a path between two zones' way points, and control returns up. This crate
//! is the only place where control passes between the levels; the levels know nothing of
//! each other (H2's path-length features come in as H3's way-point matrix, passed here).
//!
//! - [`TrainingSet`], [`Hierarchy::train`]: every level from recordings
//!   ([`hirl_scene::Sequences`]); [`learn_nav`] for H3.
//! - [`Hierarchy::run`]: a run from an 11-value initial world state to the task's goal, as
//!   an [`Episode`] of macro actions, branch actions, world states and planned walks.
//! - [`Hierarchy::compare`], [`leave_one_out`]: a run beside the recording it starts from
//!   (§5.2), and the whole model's leave-one-out over recordings.
//! - [`Hierarchy::to_ron`], [`Hierarchy::from_ron`]: the trained model saved as a
//!   versioned RON file (format [`HIERARCHY_FORMAT`], version [`HIERARCHY_VERSION`]) that
//!   holds every level's weights and H3's scene.
//!
//! ```
//! use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
//! use hirl_hierarchy::{Hierarchy, HierarchyParams, TrainingSet};
//! use hirl_nav::NavModel;
//! use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, Task, extract};
//!
//! let scene = Scene::lab();
//! // four synthetic recordings of task 1, written and read back as files would be
//! let mut recordings = Vec::new();
//! for seed in 0..4u64 {
//!     let initial = random_initial(&scene, Task::TableForOne, &mut rng(seed, 9));
//!     let demo = demonstrate(&scene, Task::TableForOne, initial, seed)?;
//!     let csv = demo.motive_csv(&scene, &RecordingStyle::plain(&scene, "take"), &NoiseParams::default())?;
//!     let recording = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default())?;
//!     recordings.push(extract(&scene, &recording, &ExtractParams::default())?);
//! }
//! // H3 with every feature weight 0.5 (`learn_nav` learns it from the recordings' walks)
//! let nav = NavModel::with_constant_weights(Scene::lab_ron(), 0.5)?;
//! let data = TrainingSet::from_recordings(&recordings);
//! let model = Hierarchy::train(Task::TableForOne, &data, nav, &HierarchyParams::default())?;
//! let episode = model.run("2,2,2,2,1,1,1,1,1,1,2".parse()?)?;
//! assert!(episode.reached_goal(), "{:?}", episode.end);
//! // a cup, a plate and the jug or the bowl brought to the table
//! assert_eq!(episode.macros.len(), 3);
//! assert!(episode.walked_m > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## The design choice a reader may question
//!
//! The branch state counts objects without their colours, so a grasp must choose which
//! object of the kind to take: the first in world-state order on the surface of the
//! person's zone. The thesis does not say which object its simulation takes (its levels
//! below the world state count objects by kind too); a fixed rule keeps runs reproducible.
//! Tasks that name colours (8–13) are therefore not planned by this model.

#![warn(missing_docs)]

mod error;
mod eval;
mod file;
mod run;
mod train;

pub use error::{HierarchyError, Result};
pub use eval::{Comparison, HierarchyLoo, learn_nav, leave_one_out, walk_length_m};
pub use file::{HIERARCHY_FORMAT, HIERARCHY_VERSION};
pub use run::{BranchStep, Episode, EpisodeEnd, MacroStep, Walk};
pub use train::{BranchFeatures, Hierarchy, HierarchyParams, TrainingSet};
