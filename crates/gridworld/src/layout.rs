//! The static part of a domain: floors of free and blocked cells, stairways between floors,
//! doorways, and the table of neighbours every model reads its moves from.

use crate::error::{GridError, Result, StairwayProblem};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;

/// A cell of a floor map: floor, row (0 at the top of the map) and column (0 at the left).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Cell {
    /// The floor, 0 for the first map of the document.
    pub floor: u16,
    /// The row, 0 for the first line of the floor's map.
    pub row: u16,
    /// The column, 0 for the first character of a line.
    pub col: u16,
}

impl Cell {
    /// The cell at `floor`, `row`, `col`.
    pub const fn new(floor: u16, row: u16, col: u16) -> Self {
        Self { floor, row, col }
    }

    /// `[row, col]`, the form reports use on single-floor worlds.
    pub fn row_col(self) -> [u16; 2] {
        [self.row, self.col]
    }
}

impl fmt::Debug for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Cell({}, {}, {})", self.floor, self.row, self.col)
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "floor {} row {} col {}", self.floor, self.row, self.col)
    }
}

/// A compass direction of a move, in the order of the action set:
/// N, E, S, W, NE, NW, SE, SW.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Dir {
    /// Up the map (row − 1).
    N,
    /// Right (col + 1).
    E,
    /// Down the map (row + 1).
    S,
    /// Left (col − 1).
    W,
    /// Row − 1, col + 1.
    NE,
    /// Row − 1, col − 1.
    NW,
    /// Row + 1, col + 1.
    SE,
    /// Row + 1, col − 1.
    SW,
}

impl Dir {
    /// All eight, in action order.
    pub const ALL: [Dir; 8] = [Dir::N, Dir::E, Dir::S, Dir::W, Dir::NE, Dir::NW, Dir::SE, Dir::SW];

    /// `(d_row, d_col)`.
    pub const fn offset(self) -> (i32, i32) {
        match self {
            Dir::N => (-1, 0),
            Dir::E => (0, 1),
            Dir::S => (1, 0),
            Dir::W => (0, -1),
            Dir::NE => (-1, 1),
            Dir::NW => (-1, -1),
            Dir::SE => (1, 1),
            Dir::SW => (1, -1),
        }
    }

    /// Whether the move is diagonal.
    pub const fn is_diagonal(self) -> bool {
        matches!(self, Dir::NE | Dir::NW | Dir::SE | Dir::SW)
    }

    /// The two directions at right angles (the "sides" of a slip), counter-clockwise first.
    pub const fn sides(self) -> [Dir; 2] {
        match self {
            Dir::N => [Dir::W, Dir::E],
            Dir::E => [Dir::N, Dir::S],
            Dir::S => [Dir::E, Dir::W],
            Dir::W => [Dir::S, Dir::N],
            Dir::NE => [Dir::NW, Dir::SE],
            Dir::NW => [Dir::SW, Dir::NE],
            Dir::SE => [Dir::NE, Dir::SW],
            Dir::SW => [Dir::SE, Dir::NW],
        }
    }

    /// Short name (`"N"`, `"NE"`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            Dir::N => "N",
            Dir::E => "E",
            Dir::S => "S",
            Dir::W => "W",
            Dir::NE => "NE",
            Dir::NW => "NW",
            Dir::SE => "SE",
            Dir::SW => "SW",
        }
    }

    /// Index in [`Dir::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Where the agent can be: a free cell of a floor, or a step inside a stairway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Place {
    /// A free cell.
    Cell(Cell),
    /// Step `step` (1 ≤ step < length) of stairway `stairway`: `step` GoUp moves above its
    /// foot.
    Stair {
        /// Index of the stairway in the domain's list.
        stairway: u16,
        /// Steps above the foot.
        step: u16,
    },
}

impl Place {
    /// The cell, when the place is one.
    pub fn cell(self) -> Option<Cell> {
        match self {
            Place::Cell(c) => Some(c),
            Place::Stair { .. } => None,
        }
    }
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Cell(c) => write!(f, "{c}"),
            Place::Stair { stairway, step } => write!(f, "stairway {stairway} step {step}"),
        }
    }
}

/// A stairway: `length` GoUp moves lead from `foot` to `head` (one floor up or more), and
/// as many GoDown moves back. The `length − 1` places in between are [`Place::Stair`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Stairway {
    /// The lower end, marked `^` on its map.
    pub foot: Cell,
    /// The upper end, marked `v` on its map.
    pub head: Cell,
    /// Number of GoUp moves from foot to head (≥ 1).
    pub length: u16,
}

/// A cell that the maps mark as special, for reports and experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Landmark {
    /// `D`: a doorway (or hallway) between rooms.
    Doorway,
    /// `^`: the foot of the given stairway.
    StairFoot(u16),
    /// `v`: the head of the given stairway.
    StairHead(u16),
}

/// Marks read from the maps, before a task gives them meaning.
#[derive(Debug, Clone, Default)]
pub(crate) struct Marks {
    pub(crate) start: Vec<Cell>,
    pub(crate) goal: Vec<Cell>,
    pub(crate) object: Vec<Cell>,
    pub(crate) drop: Vec<Cell>,
}

/// A "no such place" entry of the neighbour tables.
pub(crate) const NONE: u32 = u32::MAX;

#[derive(Debug, Clone)]
struct Floor {
    rows: usize,
    cols: usize,
    /// Place index of each cell, [`NONE`] for blocked cells; `row * cols + col`.
    index: Vec<u32>,
}

/// Floors, stairways and doorways, with the places numbered densely: every free cell in
/// (floor, row, col) order, then every stairway step in (stairway, step) order.
///
/// A layout is the part of a domain that no task changes; tasks, costs and slips live in
/// [`GridWorld`](crate::GridWorld).
#[derive(Debug, Clone)]
pub struct Layout {
    floors: Vec<Floor>,
    places: Vec<Place>,
    stairways: Vec<Stairway>,
    landmarks: Vec<(Cell, Landmark)>,
    /// Neighbour place of each place per [`Dir`], [`NONE`] where blocked (or on a stair).
    neighbours: Vec<[u32; 8]>,
    /// Place one GoUp / GoDown move away, [`NONE`] where there is no stair.
    up: Vec<u32>,
    down: Vec<u32>,
}

impl Layout {
    /// Reads the maps and stairways; returns the layout and the task marks found.
    pub(crate) fn parse(floors: &[Vec<String>], stairways: &[Stairway]) -> Result<(Self, Marks)> {
        if floors.is_empty() {
            return Err(GridError::NoFloors);
        }
        let mut grids = Vec::with_capacity(floors.len());
        let mut places = Vec::new();
        let mut marks = Marks::default();
        let mut landmarks = Vec::new();
        let mut stair_marks: Vec<(Cell, char)> = Vec::new();
        for (f, rows) in floors.iter().enumerate() {
            let cols = rows.first().map_or(0, |r| r.chars().count());
            if rows.iter().all(String::is_empty) {
                return Err(GridError::EmptyFloor { floor: f });
            }
            if rows.len() > usize::from(u16::MAX) || cols > usize::from(u16::MAX) || f > usize::from(u16::MAX) {
                return Err(GridError::TooLarge {
                    floor: f,
                    rows: rows.len(),
                    cols,
                });
            }
            let mut index = vec![NONE; rows.len() * cols];
            for (r, line) in rows.iter().enumerate() {
                let found = line.chars().count();
                if found != cols {
                    return Err(GridError::RaggedRow {
                        floor: f,
                        row: r,
                        expected: cols,
                        found,
                    });
                }
                for (c, ch) in line.chars().enumerate() {
                    // the casts cannot truncate: sizes were checked against u16 above
                    let cell = Cell::new(f as u16, r as u16, c as u16);
                    let free = match ch {
                        '#' => false,
                        '.' => true,
                        'S' => {
                            marks.start.push(cell);
                            true
                        }
                        'G' => {
                            marks.goal.push(cell);
                            true
                        }
                        'O' => {
                            marks.object.push(cell);
                            true
                        }
                        'X' => {
                            marks.drop.push(cell);
                            true
                        }
                        'D' => {
                            landmarks.push((cell, Landmark::Doorway));
                            true
                        }
                        '^' | 'v' => {
                            stair_marks.push((cell, ch));
                            true
                        }
                        _ => return Err(GridError::UnknownChar { cell, ch }),
                    };
                    if free {
                        index[r * cols + c] = u32::try_from(places.len()).map_err(|_| GridError::TooLarge {
                            floor: f,
                            rows: rows.len(),
                            cols,
                        })?;
                        places.push(Place::Cell(cell));
                    }
                }
            }
            grids.push(Floor {
                rows: rows.len(),
                cols,
                index,
            });
        }
        let mut layout = Self {
            floors: grids,
            places,
            stairways: Vec::new(),
            landmarks,
            neighbours: Vec::new(),
            up: Vec::new(),
            down: Vec::new(),
        };
        layout.add_stairways(stairways, &stair_marks)?;
        layout.landmarks.sort();
        layout.build_tables();
        Ok((layout, marks))
    }

    fn add_stairways(&mut self, stairways: &[Stairway], stair_marks: &[(Cell, char)]) -> Result<()> {
        if stairways.len() > usize::from(u16::MAX) {
            return Err(GridError::InvalidParameter {
                name: "stairways",
                value: stairways.len() as f64,
                expected: "at most 65 535 stairways",
            });
        }
        // a map holds one character per cell, so each cell has at most one mark
        let marks: HashMap<Cell, char> = stair_marks.iter().copied().collect();
        // the stairway each end cell belongs to
        let mut ends: HashMap<Cell, usize> = HashMap::with_capacity(2 * stairways.len());
        for (k, st) in stairways.iter().enumerate() {
            let fail = |problem| GridError::Stairway { stairway: k, problem };
            if st.length == 0 {
                return Err(fail(StairwayProblem::ZeroLength));
            }
            if st.foot.floor >= st.head.floor {
                return Err(fail(StairwayProblem::NotUp {
                    from: st.foot.floor,
                    to: st.head.floor,
                }));
            }
            for (end, mark) in [(st.foot, '^'), (st.head, 'v')] {
                if self.place_index_of_cell(end).is_none() {
                    return Err(fail(StairwayProblem::EndNotFree { cell: end }));
                }
                if marks.get(&end) != Some(&mark) {
                    return Err(fail(StairwayProblem::EndNotMarked { cell: end, mark }));
                }
                if let Some(&other) = ends.get(&end) {
                    return Err(fail(StairwayProblem::SharedEnd { cell: end, other }));
                }
                ends.insert(end, k);
            }
            // below 65 536 by the check above
            let id = k as u16;
            self.landmarks.push((st.foot, Landmark::StairFoot(id)));
            self.landmarks.push((st.head, Landmark::StairHead(id)));
            for step in 1..st.length {
                self.places.push(Place::Stair { stairway: id, step });
            }
            self.stairways.push(*st);
        }
        if u32::try_from(self.places.len()).is_err() {
            return Err(GridError::InvalidParameter {
                name: "places",
                value: self.places.len() as f64,
                expected: "fewer than 4 294 967 295 free cells and stair steps",
            });
        }
        // in map order, so that the first unused mark is the one named
        for &(cell, mark) in stair_marks {
            if !ends.contains_key(&cell) {
                return Err(GridError::UnusedStairMark { mark, cell });
            }
        }
        Ok(())
    }

    fn build_tables(&mut self) {
        let n = self.places.len();
        self.neighbours = vec![[NONE; 8]; n];
        self.up = vec![NONE; n];
        self.down = vec![NONE; n];
        for (p, place) in self.places.iter().enumerate() {
            if let Place::Cell(cell) = *place {
                for d in Dir::ALL {
                    let (dr, dc) = d.offset();
                    let (r, c) = (i32::from(cell.row) + dr, i32::from(cell.col) + dc);
                    if r < 0 || c < 0 {
                        continue;
                    }
                    let next = Cell::new(cell.floor, r as u16, c as u16);
                    if let Some(q) = self.place_index_of_cell(next) {
                        self.neighbours[p][d.index()] = q as u32;
                    }
                }
            }
        }
        // stairway chains: foot → step 1 → … → step length−1 → head
        let mut stair_base =
            self.places.len() - self.stairways.iter().map(|s| usize::from(s.length) - 1).sum::<usize>();
        for st in &self.stairways {
            let mut chain = Vec::with_capacity(usize::from(st.length) + 1);
            chain.push(self.place_index_of_cell(st.foot).unwrap_or(usize::MAX));
            for step in 1..usize::from(st.length) {
                chain.push(stair_base + step - 1);
            }
            chain.push(self.place_index_of_cell(st.head).unwrap_or(usize::MAX));
            stair_base += usize::from(st.length) - 1;
            for w in chain.windows(2) {
                // both ends were checked free in add_stairways
                self.up[w[0]] = w[1] as u32;
                self.down[w[1]] = w[0] as u32;
            }
        }
    }

    /// Number of floors.
    pub fn n_floors(&self) -> usize {
        self.floors.len()
    }

    /// `(rows, cols)` of a floor, `None` for a floor that does not exist.
    pub fn floor_size(&self, floor: usize) -> Option<(usize, usize)> {
        self.floors.get(floor).map(|f| (f.rows, f.cols))
    }

    /// Number of places (free cells and stair steps).
    pub fn n_places(&self) -> usize {
        self.places.len()
    }

    /// Every place, in index order.
    pub fn places(&self) -> &[Place] {
        &self.places
    }

    /// The place of dense index `index`.
    pub fn place(&self, index: usize) -> Option<Place> {
        self.places.get(index).copied()
    }

    /// The dense index of `place`, `None` for a blocked or absent cell or stair step.
    pub fn place_index(&self, place: Place) -> Option<usize> {
        match place {
            Place::Cell(cell) => self.place_index_of_cell(cell),
            Place::Stair { stairway, step } => {
                let st = self.stairways.get(usize::from(stairway))?;
                if step == 0 || step >= st.length {
                    return None;
                }
                let before: usize = self.stairways[..usize::from(stairway)]
                    .iter()
                    .map(|s| usize::from(s.length) - 1)
                    .sum();
                let total: usize = self.stairways.iter().map(|s| usize::from(s.length) - 1).sum();
                Some(self.places.len() - total + before + usize::from(step) - 1)
            }
        }
    }

    fn place_index_of_cell(&self, cell: Cell) -> Option<usize> {
        let f = self.floors.get(usize::from(cell.floor))?;
        let (r, c) = (usize::from(cell.row), usize::from(cell.col));
        if r >= f.rows || c >= f.cols {
            return None;
        }
        let i = f.index[r * f.cols + c];
        (i != NONE).then_some(i as usize)
    }

    /// Whether `cell` is a free cell of the maps.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.place_index_of_cell(cell).is_some()
    }

    /// The stairways, in document order.
    pub fn stairways(&self) -> &[Stairway] {
        &self.stairways
    }

    /// The marked cells (doorways, stairway ends), sorted by cell.
    pub fn landmarks(&self) -> &[(Cell, Landmark)] {
        &self.landmarks
    }

    /// The cells marked `D`, sorted.
    pub fn doorways(&self) -> Vec<Cell> {
        self.landmarks
            .iter()
            .filter(|(_, l)| *l == Landmark::Doorway)
            .map(|(c, _)| *c)
            .collect()
    }

    /// The neighbour of place `p` in direction `d`, `None` where a wall, the map's edge or
    /// a stairway's sides block the move.
    pub fn neighbour(&self, p: usize, d: Dir) -> Option<usize> {
        let q = self.neighbours.get(p)?[d.index()];
        (q != NONE).then_some(q as usize)
    }

    /// The place one GoUp move above `p`, if `p` is a stairway foot or step.
    pub fn up(&self, p: usize) -> Option<usize> {
        let q = *self.up.get(p)?;
        (q != NONE).then_some(q as usize)
    }

    /// The place one GoDown move below `p`, if `p` is a stairway head or step.
    pub fn down(&self, p: usize) -> Option<usize> {
        let q = *self.down.get(p)?;
        (q != NONE).then_some(q as usize)
    }

    /// A floor as rows of cells, each mapped by `f` (blocked cells are `None`): the shape
    /// heat maps want.
    pub fn floor_map<T>(&self, floor: usize, mut f: impl FnMut(Cell) -> Option<T>) -> Vec<Vec<Option<T>>> {
        let Some(grid) = self.floors.get(floor) else {
            return Vec::new();
        };
        (0..grid.rows)
            .map(|r| {
                (0..grid.cols)
                    .map(|c| {
                        let cell = Cell::new(floor as u16, r as u16, c as u16);
                        if grid.index[r * grid.cols + c] == NONE {
                            None
                        } else {
                            f(cell)
                        }
                    })
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn places_are_numbered_cells_first_then_stair_steps() {
        let floors = vec![rows(&["^.", "#."]), rows(&["v#", ".."])];
        let st = [Stairway {
            foot: Cell::new(0, 0, 0),
            head: Cell::new(1, 0, 0),
            length: 3,
        }];
        let (l, _) = Layout::parse(&floors, &st).unwrap();
        // 3 free cells on floor 0, 3 on floor 1, 2 stair steps
        assert_eq!(l.n_places(), 8);
        assert_eq!(l.place(0), Some(Place::Cell(Cell::new(0, 0, 0))));
        assert_eq!(l.place(3), Some(Place::Cell(Cell::new(1, 0, 0))));
        assert_eq!(l.place(6), Some(Place::Stair { stairway: 0, step: 1 }));
        for (i, &p) in l.places().iter().enumerate() {
            assert_eq!(l.place_index(p), Some(i));
        }
        assert_eq!(l.place_index(Place::Cell(Cell::new(0, 1, 0))), None);
        assert_eq!(l.place_index(Place::Stair { stairway: 0, step: 3 }), None);
        // the chain foot → 6 → 7 → head and back
        assert_eq!(l.up(0), Some(6));
        assert_eq!(l.up(6), Some(7));
        assert_eq!(l.up(7), Some(3));
        assert_eq!(l.down(3), Some(7));
        assert_eq!(l.down(6), Some(0));
        assert_eq!(l.up(3), None);
        assert_eq!(l.neighbour(0, Dir::E), Some(1));
        assert_eq!(l.neighbour(0, Dir::S), None);
        assert_eq!(l.neighbour(0, Dir::SE), Some(2));
        assert_eq!(l.neighbour(6, Dir::N), None);
    }

    #[test]
    fn malformed_maps_name_the_cell() {
        assert_eq!(Layout::parse(&[], &[]).unwrap_err(), GridError::NoFloors);
        assert_eq!(
            Layout::parse(&[rows(&["..", "."])], &[]).unwrap_err(),
            GridError::RaggedRow {
                floor: 0,
                row: 1,
                expected: 2,
                found: 1
            }
        );
        // an empty first row before full ones is a ragged row, not an empty floor
        assert_eq!(
            Layout::parse(&[rows(&["", ".."])], &[]).unwrap_err(),
            GridError::RaggedRow {
                floor: 0,
                row: 1,
                expected: 0,
                found: 2
            }
        );
        assert_eq!(
            Layout::parse(&[rows(&[".."]), rows(&["", ""])], &[]).unwrap_err(),
            GridError::EmptyFloor { floor: 1 }
        );
        assert_eq!(
            Layout::parse(&[rows(&[".."]), vec![]], &[]).unwrap_err(),
            GridError::EmptyFloor { floor: 1 }
        );
        assert_eq!(
            Layout::parse(&[rows(&[".."]), rows(&[".?"])], &[]).unwrap_err(),
            GridError::UnknownChar {
                cell: Cell::new(1, 0, 1),
                ch: '?'
            }
        );
        assert_eq!(
            Layout::parse(&[rows(&["^."])], &[]).unwrap_err(),
            GridError::UnusedStairMark {
                mark: '^',
                cell: Cell::new(0, 0, 0)
            }
        );
        let st = |foot, head, length| Stairway { foot, head, length };
        let two = vec![rows(&["^."]), rows(&["v."])];
        assert!(matches!(
            Layout::parse(&two, &[st(Cell::new(0, 0, 1), Cell::new(1, 0, 0), 2)]).unwrap_err(),
            GridError::Stairway {
                stairway: 0,
                problem: StairwayProblem::EndNotMarked { mark: '^', .. }
            }
        ));
        assert!(matches!(
            Layout::parse(&two, &[st(Cell::new(1, 0, 0), Cell::new(0, 0, 0), 2)]).unwrap_err(),
            GridError::Stairway {
                problem: StairwayProblem::NotUp { from: 1, to: 0 },
                ..
            }
        ));
        assert!(matches!(
            Layout::parse(&two, &[st(Cell::new(0, 0, 0), Cell::new(1, 0, 0), 0)]).unwrap_err(),
            GridError::Stairway {
                problem: StairwayProblem::ZeroLength,
                ..
            }
        ));
        assert!(matches!(
            Layout::parse(&two, &[st(Cell::new(0, 0, 0), Cell::new(1, 5, 0), 1)]).unwrap_err(),
            GridError::Stairway {
                problem: StairwayProblem::EndNotFree { .. },
                ..
            }
        ));
    }
}
