//! # hirl-demonstrator: a synthetic person setting the table
//!
//! A seeded, human-like demonstrator that performs the 16 tasks of thesis table 4.1 from a
//! given or random initial [`WorldState`] and writes what a motion-capture system would
//! record, in the OptiTrack Motive CSV layout, at 120 Hz.
//!
//! Every demonstration draws its own person: body size and clearance, walking speed, gait,
//! which kinds and colours it likes to carry first, how much walking it minds, which shelf
//! it puts things on, how often it hesitates or detours, where it holds what it carries.
//! It then acts the task out: it picks the next object by these noisy preferences, walks a
//! smooth path around the furniture at walking speed (its own motion model: a route through
//! the corners of the furniture kept at a personal clearance, rounded corners, acceleration,
//! slowing in curves, the sway and bob of a walking hip — no grid, no cost map), stops,
//! turns to the surface, pauses, lifts the object, carries it, places it, and pauses again.
//! The recording adds marker noise (1 mm), jitter (isolated jumps of a body) and dropouts.
//!
//! It also keeps its own log of what it did — zone changes, grasps, releases and the world
//! states — against which the reading code of hirl-scene is tested (the round trip).
//!
//! ```
//! use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, initial_near_goal, rng};
//! use hirl_scene::{ExtractParams, ReadParams, Recording, Scene, Task, extract};
//!
//! let scene = Scene::lab();
//! // a state one carry away from a table set for one
//! let initial = initial_near_goal(&scene, Task::TableForOne, 1, &mut rng(7, 9));
//! let demo = demonstrate(&scene, Task::TableForOne, initial, 7)?;
//! let csv = demo.motive_csv(&scene, &RecordingStyle::plain(&scene, "take"), &NoiseParams::default())?;
//! let recording = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default())?;
//! let seq = extract(&scene, &recording, &ExtractParams::default())?;
//! let kinds = |e: &[hirl_scene::Event]| e.iter().map(|e| e.kind).collect::<Vec<_>>();
//! assert_eq!(kinds(&seq.events), kinds(&demo.events));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The one design choice a reader may question: the demonstrator depends on hirl-scene, so
//! it shares the scene's geometry and the definition of a zone (circles with hysteresis)
//! with the reader. That is the vocabulary, not the reading code: its log of grasps and
//! releases is what it did, and its zone log applies the zone rule to its true, noise-free
//! hip path, while the reader sees only the noisy recording. It depends on no learner.

#![warn(missing_docs)]

mod act;
mod error;
mod habits;
mod layout;
mod record;
mod walk;

pub use act::Motion;
pub use error::DemoError;
pub use habits::{initial_near_goal, max_moves, random_initial};
pub use record::{LengthUnit, NoiseParams, PersonTrack, RecordingStyle, write_motive_csv};

use hirl_scene::{Event, EventKind, Location, Scene, Span, Task, WorldState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The frame rate of the demonstrator's recordings, as the thesis's OptiTrack setup.
pub const RATE_HZ: f64 = 120.0;

/// Stream `stream` of the generator of `seed`: stream 0 acts, stream 1 adds the recording's
/// noise; callers may use others (stream 9 for initial states, say).
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// One demonstration: what the demonstrator did and how it moved.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// The task.
    pub task: Task,
    /// The state it started from.
    pub initial: WorldState,
    /// The seed of everything it did.
    pub seed: u64,
    /// Its true motion.
    pub motion: Motion,
    /// Its own log: zone changes (of its true hip path), grasps and releases, in frame
    /// order.
    pub events: Vec<Event>,
    /// Its own world-state sequence.
    pub world_states: Vec<Span<WorldState>>,
}

impl Demonstration {
    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        self.motion.n_frames()
    }

    /// The recording as a Motive CSV export, with the noise drawn from stream 1 of the
    /// demonstration's seed (so the same demonstration always gives the same bytes).
    ///
    /// # Errors
    /// [`DemoError::Parameter`] for bad noise parameters or style.
    pub fn motive_csv(&self, scene: &Scene, style: &RecordingStyle, noise: &NoiseParams) -> Result<String, DemoError> {
        write_motive_csv(scene, &self.motion, style, noise, &mut rng(self.seed, 1))
    }
}

/// Performs `task` from `initial` in `scene`, everything drawn from `seed`.
///
/// # Errors
/// [`DemoError::BadInitial`] if the initial state puts an object on a surface that does not
/// accept it, [`DemoError::Infeasible`] if the task wants one there, [`DemoError::NoSlot`]
/// if a surface is too full to reach a free place on it.
pub fn demonstrate(scene: &Scene, task: Task, initial: WorldState, seed: u64) -> Result<Demonstration, DemoError> {
    let sim = act::Sim::new(scene, initial, RATE_HZ, rng(seed, 0))?;
    let (motion, actions) = sim.run(task)?;
    let mut events = act::zone_log(scene, &motion);
    events.extend(actions);
    // in one frame: a release before leaving, entering before a grasp
    let rank = |e: &Event| match e.kind {
        EventKind::Release { .. } => 0,
        EventKind::Zone { .. } => 1,
        EventKind::Grasp { .. } => 2,
    };
    events.sort_by_key(|e| (e.frame, rank(e)));
    let world_states = own_states(initial, &events, motion.n_frames());
    Ok(Demonstration {
        task,
        initial,
        seed,
        motion,
        events,
        world_states,
    })
}

fn own_states(initial: WorldState, events: &[Event], frames: usize) -> Vec<Span<WorldState>> {
    let mut spans = vec![Span {
        value: initial,
        start: 0,
        end: frames.saturating_sub(1),
    }];
    let mut locations = *initial.locations();
    let mut zone = initial.zone();
    for e in events {
        match e.kind {
            EventKind::Zone { to, .. } => zone = to,
            EventKind::Grasp { object, .. } => locations[object.index()] = Location::Person,
            EventKind::Release { object, to } => locations[object.index()] = to,
        }
        let Ok(state) = WorldState::new(locations, zone) else {
            unreachable!("the demonstrator holds one object at a time")
        };
        if let Some(last) = spans.last_mut() {
            last.end = e.frame.saturating_sub(1).max(last.start);
        }
        spans.push(Span {
            value: state,
            start: e.frame,
            end: frames.saturating_sub(1),
        });
    }
    spans
}
