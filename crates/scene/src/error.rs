//! The errors of hirl-scene. Variants carry the frame, body, line, state or number at fault;
//! the caller adds the file's name.

use crate::vocab::{Object, ObjectKind, Zone};
use hirl_mdp::{MdpError, StateId};

/// Everything that can go wrong in hirl-scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// An error of the core.
    #[error(transparent)]
    Mdp(#[from] MdpError),

    /// Two objects held at once.
    #[error("{}{first} and {second} are both held: at most one object is held at a time", frame_prefix(*.frame))]
    TwoHeld {
        /// Frame of a recording, if the state comes from one.
        frame: Option<usize>,
        /// The object held first.
        first: Object,
        /// The other.
        second: Object,
    },
    /// A world state that is not one.
    #[error("world state {text}: {reason}")]
    BadWorldState {
        /// The offending input.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// Text that does not parse as a state.
    #[error("{what} {text:?}: {reason}")]
    ParseState {
        /// Which kind of state.
        what: &'static str,
        /// The text.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// An H1 state that is not one.
    #[error("H1 state {text}: {reason}")]
    BadH1State {
        /// The offending input.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// A branch state that is not one.
    #[error("{} branch state {text}: {reason}", kind.name())]
    BadBranchState {
        /// The branch's kind.
        kind: ObjectKind,
        /// The offending input.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// A state id beyond the space.
    #[error("state id {id} is out of range: there are {n_states} {what}")]
    StateIdOutOfRange {
        /// The id.
        id: StateId,
        /// Size of the space.
        n_states: usize,
        /// Which space.
        what: &'static str,
    },
    /// An action id beyond the action set.
    #[error("action id {id} is out of range: there are {n_actions} {what}")]
    ActionIdOutOfRange {
        /// The id.
        id: usize,
        /// Number of actions.
        n_actions: usize,
        /// Which actions.
        what: &'static str,
    },
    /// An object name that names none of the ten.
    #[error("unknown object {name:?} (expected cup_blue, ..., plate_green, jug or bowl)")]
    UnknownObject {
        /// The name.
        name: String,
    },
    /// A task number outside 1..=16.
    #[error("unknown task {number}: tasks are numbered 1 to 16 (thesis table 4.1)")]
    UnknownTask {
        /// The number given (−1 when it was not a number).
        number: i64,
    },
    /// A bad number in a scene file.
    #[error("scene: {field} = {value}: {reason}")]
    SceneValue {
        /// Path of the field.
        field: String,
        /// Its value.
        value: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// Something a scene must have is missing.
    #[error("scene: missing {what}")]
    SceneMissing {
        /// What.
        what: String,
    },
    /// Something a scene must have once appears twice.
    #[error("scene: duplicated {what}")]
    SceneDuplicate {
        /// What.
        what: String,
    },
    /// Two zone circles closer than their radii plus twice the hysteresis.
    #[error(
        "scene: zones {a:?} and {b:?} overlap: their centres are {distance:.3} m apart, they need more than {needed:.3} m"
    )]
    ZonesOverlap {
        /// One zone.
        a: Zone,
        /// The other.
        b: Zone,
        /// Distance of the centres.
        distance: f64,
        /// The radii plus twice the hysteresis.
        needed: f64,
    },
    /// A way point outside its zone.
    #[error("scene: the way point of zone {zone:?} at ({x}, {y}) lies outside its zone or the walls")]
    WayPointOutsideZone {
        /// The zone.
        zone: Zone,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// A way point on a piece of furniture.
    #[error("scene: the way point of zone {zone:?} lies on {furniture}")]
    WayPointBlocked {
        /// The zone.
        zone: Zone,
        /// The furniture.
        furniture: String,
    },
    /// A RON syntax or structure error.
    #[error("line {line}, column {column}: {message}")]
    Ron {
        /// One-based line.
        line: usize,
        /// One-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A weight vector of the wrong length.
    #[error("{found} weights for {expected} features")]
    WeightCount {
        /// Number of features.
        expected: usize,
        /// Number of weights given.
        found: usize,
    },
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

    /// The header of a recording is malformed.
    #[error("line {line}: {reason}")]
    Header {
        /// One-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A required header key is absent.
    #[error("line 1: the header has no {key:?}")]
    MissingKey {
        /// The key.
        key: &'static str,
    },
    /// A cell that is not a number.
    #[error("line {line}, frame {frame}, column {column} ({body}): {text:?} is not a number")]
    BadNumber {
        /// One-based line.
        line: usize,
        /// Frame index (zero-based row of data).
        frame: usize,
        /// One-based column.
        column: usize,
        /// The body of the column.
        body: String,
        /// The cell.
        text: String,
    },
    /// A data row shorter than the header.
    #[error("line {line}, frame {frame}: truncated: {found} fields where the header has {expected}")]
    Truncated {
        /// One-based line.
        line: usize,
        /// Frame index.
        frame: usize,
        /// Columns in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A data row longer than the header.
    #[error("line {line}, frame {frame}: {found} fields where the header has {expected}")]
    ExtraFields {
        /// One-based line.
        line: usize,
        /// Frame index.
        frame: usize,
        /// Columns in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// Fewer frames than the header announces.
    #[error("truncated: the header announces {declared} frames, the file holds {found}")]
    MissingFrames {
        /// Frames announced.
        declared: usize,
        /// Frames read.
        found: usize,
    },
    /// A NaN or infinite value.
    #[error("line {line}, frame {frame}, column {column} ({body}): value {text:?} is not finite")]
    NonFinite {
        /// One-based line (0 for binary files).
        line: usize,
        /// Frame index.
        frame: usize,
        /// One-based column.
        column: usize,
        /// The body.
        body: String,
        /// The cell.
        text: String,
    },
    /// Time not increasing.
    #[error("line {line}, frame {frame}: time goes backwards ({time} s after {previous} s)")]
    TimeBackwards {
        /// One-based line.
        line: usize,
        /// Frame index.
        frame: usize,
        /// Its time.
        time: f64,
        /// The time of the frame before.
        previous: f64,
    },
    /// A rigid body the scene does not know.
    #[error("unknown rigid body {name:?}: the scene knows {known}")]
    UnknownBody {
        /// Its name.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A rigid body twice.
    #[error("duplicated rigid body {name:?} (columns {first} and {second})")]
    DuplicateBody {
        /// Its name.
        name: String,
        /// One-based column of the first occurrence.
        first: usize,
        /// One-based column of the second.
        second: usize,
    },
    /// A body the scene needs is not in the recording.
    #[error("the recording has no rigid body {name:?} ({what})")]
    MissingBody {
        /// Its name.
        name: String,
        /// What it tracks.
        what: String,
    },
    /// A body without a single valid sample.
    #[error("body {body}: no valid sample in the whole recording")]
    NoData {
        /// Its name.
        body: String,
    },
    /// A body that jumps and does not come back.
    #[error("frame {frame}, body {body}: teleports {distance:.3} m in {seconds:.4} s and stays there")]
    Teleport {
        /// Frame of the jump.
        frame: usize,
        /// The body.
        body: String,
        /// Length of the jump, metres.
        distance: f64,
        /// Time since the last valid sample, seconds.
        seconds: f64,
    },
    /// An object moved while the person was not near it.
    #[error("frame {frame}, body {body}: moves while the person is {distance:.2} m away")]
    MovedWithoutPerson {
        /// Frame.
        frame: usize,
        /// The object's body.
        body: String,
        /// Horizontal distance to the person, metres.
        distance: f64,
    },
    /// An object at rest on no surface.
    #[error("frame {frame}, body {body}: rests at ({x:.3}, {y:.3}, {z:.3}) m, on no surface and not held")]
    OffSurface {
        /// Frame.
        frame: usize,
        /// The object's body.
        body: String,
        /// Scene x.
        x: f64,
        /// Scene y.
        y: f64,
        /// Height.
        z: f64,
    },
    /// A recording without frames.
    #[error("the recording has no frames")]
    NoFrames,
    /// A malformed C3D file.
    #[error("C3D, byte {offset}: {reason}")]
    C3d {
        /// Byte offset of the problem.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
    /// Neither a Motive CSV export nor a C3D file.
    #[error("not a recording: {reason}")]
    UnknownFormat {
        /// Why.
        reason: String,
    },
}

fn frame_prefix(frame: Option<usize>) -> String {
    frame.map(|f| format!("frame {f}: ")).unwrap_or_default()
}
