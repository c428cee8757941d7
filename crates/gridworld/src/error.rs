//! The error type of `hirl-gridworld`.

use crate::layout::Cell;
use hirl_mdp::MdpError;

/// Everything that can be wrong with a grid domain document or a task.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// The RON document could not be parsed.
    #[error("RON line {line}, column {column}: {message}")]
    Parse {
        /// One-based line of the error (0 when unknown).
        line: usize,
        /// One-based column of the error (0 when unknown).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// The domain has no floor.
    #[error("the domain has no floors")]
    NoFloors,
    /// A floor has no rows, or only empty ones.
    #[error("floor {floor} is empty")]
    EmptyFloor {
        /// The floor.
        floor: usize,
    },
    /// A row of a floor map is not as long as the first row.
    #[error("floor {floor}, row {row}: {found} cells, but the first row has {expected}")]
    RaggedRow {
        /// The floor.
        floor: usize,
        /// The row.
        row: usize,
        /// Cells of the first row.
        expected: usize,
        /// Cells of this row.
        found: usize,
    },
    /// A map holds a character outside the legend.
    #[error("{cell}: unknown map character {ch:?} (legend: . # S G O X D ^ v)")]
    UnknownChar {
        /// Where.
        cell: Cell,
        /// The character.
        ch: char,
    },
    /// A floor or map is larger than the ids allow.
    #[error("floor {floor}: {rows} × {cols} cells is more than the 65 535 rows or columns a floor may have")]
    TooLarge {
        /// The floor.
        floor: usize,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A mark the task needs is absent from the maps.
    #[error("the maps have no {mark:?} cell, which a {task} task needs")]
    MissingMark {
        /// The mark (`S`, `G`, `O` or `X`).
        mark: char,
        /// The kind of task.
        task: &'static str,
    },
    /// A mark that must be unique appears twice.
    #[error("mark {mark:?} appears twice: at {first} and at {second}")]
    DuplicateMark {
        /// The mark.
        mark: char,
        /// Where it appears first.
        first: Cell,
        /// Where it appears again.
        second: Cell,
    },
    /// A mark that the kind of task does not use.
    #[error("{cell}: mark {mark:?} has no meaning in a {task} task")]
    UnexpectedMark {
        /// The mark.
        mark: char,
        /// Where.
        cell: Cell,
        /// The kind of task.
        task: &'static str,
    },
    /// A stairway is malformed.
    #[error("stairway {stairway}: {problem}")]
    Stairway {
        /// Index of the stairway in the `stairways` list.
        stairway: usize,
        /// What is wrong.
        problem: StairwayProblem,
    },
    /// A stair mark (`^` or `v`) that no stairway uses.
    #[error("{cell}: mark {mark:?} is not an end of any stairway")]
    UnusedStairMark {
        /// The mark.
        mark: char,
        /// Where.
        cell: Cell,
    },
    /// A cell named by a task or a stairway is not a free cell of the maps.
    #[error("the {what} cell {cell} is not a free cell of the maps")]
    NotFree {
        /// Which cell (`start`, `goal`, `object`, `drop`).
        what: &'static str,
        /// The cell.
        cell: Cell,
    },
    /// Two cells of a task that must differ are the same.
    #[error("the {first} and {second} cells are both {cell}")]
    SameCell {
        /// The first role.
        first: &'static str,
        /// The second role.
        second: &'static str,
        /// The cell.
        cell: Cell,
    },
    /// A new task of a different kind than the domain's (the action set would change).
    #[error("the domain is a {expected} world; a {found} task needs another action set")]
    TaskKind {
        /// The domain's kind of task.
        expected: &'static str,
        /// The kind given.
        found: &'static str,
    },
    /// A numeric parameter (reward, slip probability) is out of range.
    #[error("parameter {name} = {value} is invalid: {expected}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        expected: &'static str,
    },
    /// An error of the core crate.
    #[error(transparent)]
    Mdp(#[from] MdpError),
}

/// What is wrong with a stairway.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StairwayProblem {
    /// Its length is zero.
    #[error("length must be at least 1")]
    ZeroLength,
    /// Its foot is not on a lower floor than its head.
    #[error("it leads from floor {from} to floor {to}; a stairway goes up")]
    NotUp {
        /// Floor of the foot.
        from: u16,
        /// Floor of the head.
        to: u16,
    },
    /// An end is not a free cell.
    #[error("its end {cell} is not a free cell")]
    EndNotFree {
        /// The end.
        cell: Cell,
    },
    /// An end is not marked with the stair mark (`^` at the foot, `v` at the head).
    #[error("its end {cell} must be marked {mark:?} on the map")]
    EndNotMarked {
        /// The end.
        cell: Cell,
        /// The mark expected.
        mark: char,
    },
    /// An end is also an end of an earlier stairway.
    #[error("its end {cell} is also an end of stairway {other}")]
    SharedEnd {
        /// The end.
        cell: Cell,
        /// The other stairway.
        other: usize,
    },
}

/// Result type of `hirl-gridworld`.
pub type Result<T, E = GridError> = std::result::Result<T, E>;
