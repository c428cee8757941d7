//! # hirl-scene: the table-setting world
//!
//! The world of the thesis (`001_8b95805bf4592aca.txt`, §4.1–4.3) as data and types, for
//! every level of the hierarchy to build on:
//!
//! - the vocabulary ([`Location`], [`Zone`], [`Object`], [`ObjectKind`]) and the states of
//!   every level with lossless, checked id conversions: the 11-value [`WorldState`]
//!   (1 023 516 states), the [`H1State`] (75), the [`BranchState`] (100 for cups and plates,
//!   36 for the jug and bowl), the six [`MacroAction`]s and the [`BranchAction`]s; see
//!   [`vocab`] for how the counts come about;
//! - the 16 [`Task`]s of table 4.1 and their [`Goal`]s at each level where they can be
//!   expressed;
//! - the [`Scene`] (room, furniture, objects, zones with hysteresis, way points, where the
//!   capture frame sits), read from RON (`fixtures/scenes/lab.ron` is [`Scene::lab`]);
//! - the 100 × 100 [`Grid`] of 4 cm [`Cell`]s and the 25 [`FeatureMaps`] of §4.2.1 as a
//!   dense `cells × 25` matrix, every value in `[−1, 0]` (see [`features`] for the sign
//!   convention);
//! - recordings: OptiTrack Motive CSV exports and C3D files ([`RawRecording`]), cleaned in
//!   the scene's frame ([`Recording`]), and turned into the sequences of every level
//!   ([`extract()`] → [`Sequences`]): events, the world-state sequence, the H1 sequence, the
//!   H2 branch segments and the H3 walking paths.
//!
//! ```
//! use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, extract};
//!
//! let scene = Scene::lab();
//! let csv = std::fs::read("../../fixtures/recordings/task1_short.csv").unwrap();
//! let recording = Recording::parse(&scene, &csv, &ReadParams::default())?;
//! let seq = extract(&scene, &recording, &ExtractParams::default())?;
//! assert_eq!(seq.rate_hz, 30.0); // exported at 30 Hz to keep the fixture small
//! assert!(!seq.events.is_empty());
//! let last = seq.h1.last().unwrap().value;
//! assert_eq!(last, hirl_scene::H1State::TASK1_GOAL);
//! # Ok::<(), hirl_scene::SceneError>(())
//! ```
//!
//! The one design choice a reader may question: an object's location is decided from the
//! geometry alone — it is at rest where it stays still on a surface's footprint at one of the
//! surface's levels, and held from the moment it leaves that rest position until it rests
//! again — rather than from hand markers or a grasp classifier. Motion-capture exports of
//! the thesis's kind carry rigid bodies for the objects and the person but no contact
//! information, and the rule needs nothing else; it also lets the synthetic demonstrator's
//! recordings pass through exactly the code real ones do.
//!
//! This crate parses bytes and text it is handed; reading files is left to its callers.

#![warn(missing_docs)]

mod error;
pub mod extract;
pub mod features;
pub mod geometry;
pub mod grid;
pub mod recording;
mod scene;
pub mod task;
pub mod vocab;

pub use error::SceneError;
pub use extract::{
    BranchSegment, Event, EventKind, ExtractParams, Sequences, Span, WalkingPath, extract, h1_sequence,
    world_states_from_events,
};
pub use features::{Attribute, FeatureMaps, Raster};
pub use geometry::{Point, Point3};
pub use grid::{Cell, Grid};
pub use recording::{RawRecording, ReadParams, Recording, Warning};
pub use scene::{
    Capture, CaptureSpec, Furniture, FurnitureKind, FurnitureSpec, GridSpec, MovableObject, ObjectSpec, PersonSpec,
    RoomSpec, Scene, SceneSpec, UpAxis, WayPointSpec, ZoneSpec, ZoneTracker,
};
pub use task::{Goal, Task};
pub use vocab::{
    BranchAction, BranchState, Color, H1State, Location, MacroAction, Object, ObjectKind, WorldState, Zone,
};
