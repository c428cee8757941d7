//! The navigation grid: the room cut into square cells (100 × 100 cells of 4 cm for the
//! lab), with lossless conversions between cells and dense state ids.

use crate::error::SceneError;
use crate::geometry::Point;
use hirl_mdp::StateId;
use serde::{Deserialize, Serialize};

/// A cell of the grid: column `ix` (along the scene's `x`) and row `iy` (along `y`; row 0
/// is the row at `y = 0`, drawn at the bottom of a top view).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Cell {
    /// Column, `0..nx`.
    pub ix: u16,
    /// Row, `0..ny`.
    pub iy: u16,
}

impl Cell {
    /// The cell in column `ix` and row `iy`.
    pub const fn new(ix: u16, iy: u16) -> Cell {
        Cell { ix, iy }
    }

    /// Whether `other` is one of the eight neighbours (or the cell itself).
    pub fn is_adjacent8(self, other: Cell) -> bool {
        self.ix.abs_diff(other.ix) <= 1 && self.iy.abs_diff(other.iy) <= 1
    }
}

/// A regular grid over the room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    nx: usize,
    ny: usize,
    cell: f64,
}

impl Grid {
    /// The most cells a grid may have, 2²² (2048 × 2048, 419 times the lab's 100 × 100).
    /// The 25 feature maps of a scene take about 400 bytes a cell, about 1.7 GB at this
    /// size.
    pub const MAX_CELLS: usize = 1 << 22;

    /// A grid of `nx × ny` cells of side `cell` metres, its corner at the origin.
    ///
    /// # Errors
    /// [`SceneError::SceneValue`] if a count is 0 or above 65 535, there are more than
    /// [`Grid::MAX_CELLS`] cells, or the side is not positive and finite.
    pub fn new(nx: usize, ny: usize, cell: f64) -> Result<Grid, SceneError> {
        for (field, n) in [("grid columns", nx), ("grid rows", ny)] {
            if n == 0 || n > usize::from(u16::MAX) {
                return Err(SceneError::SceneValue {
                    field: field.to_owned(),
                    value: n as f64,
                    reason: "must be between 1 and 65535",
                });
            }
        }
        if nx * ny > Self::MAX_CELLS {
            return Err(SceneError::SceneValue {
                field: format!("grid cells ({nx} × {ny})"),
                value: (nx * ny) as f64,
                reason: "must be at most 4194304 (2^22): use a larger grid.cell_size",
            });
        }
        if !(cell.is_finite() && cell > 0.0) {
            return Err(SceneError::SceneValue {
                field: "grid.cell_size".to_owned(),
                value: cell,
                reason: "must be positive",
            });
        }
        Ok(Grid { nx, ny, cell })
    }

    /// Columns.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Rows.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Side of a cell in metres.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Number of cells, `nx·ny`.
    pub fn n_cells(&self) -> usize {
        self.nx * self.ny
    }

    /// The cell containing `p`, or `None` outside the grid.
    pub fn cell_at(&self, p: Point) -> Option<Cell> {
        if !p.is_finite() || p.x < 0.0 || p.y < 0.0 {
            return None;
        }
        let ix = (p.x / self.cell).floor() as usize;
        let iy = (p.y / self.cell).floor() as usize;
        (ix < self.nx && iy < self.ny).then(|| Cell::new(ix as u16, iy as u16))
    }

    /// The cell containing `p`, or the nearest cell of the grid when `p` lies outside.
    pub fn clamped_cell_at(&self, p: Point) -> Cell {
        let ix = (p.x / self.cell).floor().clamp(0.0, (self.nx - 1) as f64) as u16;
        let iy = (p.y / self.cell).floor().clamp(0.0, (self.ny - 1) as f64) as u16;
        Cell::new(ix, iy)
    }

    /// The centre of a cell.
    pub fn center(&self, c: Cell) -> Point {
        Point::new((f64::from(c.ix) + 0.5) * self.cell, (f64::from(c.iy) + 0.5) * self.cell)
    }

    /// Whether the cell lies on the grid.
    pub fn contains(&self, c: Cell) -> bool {
        usize::from(c.ix) < self.nx && usize::from(c.iy) < self.ny
    }

    /// The dense id of a cell, `iy·nx + ix` (row-major from the row at `y = 0`).
    ///
    /// # Panics
    /// If the cell is off the grid (cells come from this grid's own methods).
    pub fn id(&self, c: Cell) -> StateId {
        assert!(self.contains(c), "cell {c:?} is off the {}×{} grid", self.nx, self.ny);
        StateId::new(usize::from(c.iy) * self.nx + usize::from(c.ix))
    }

    /// The cell of a dense id.
    ///
    /// # Errors
    /// [`SceneError::StateIdOutOfRange`] if `id ≥ nx·ny`.
    pub fn cell(&self, id: StateId) -> Result<Cell, SceneError> {
        if id.index() >= self.n_cells() {
            return Err(SceneError::StateIdOutOfRange {
                id,
                n_states: self.n_cells(),
                what: "grid cells",
            });
        }
        Ok(Cell::new((id.index() % self.nx) as u16, (id.index() / self.nx) as u16))
    }

    /// Every cell, in id order.
    pub fn cells(&self) -> impl ExactSizeIterator<Item = Cell> + '_ {
        (0..self.n_cells()).map(|i| Cell::new((i % self.nx) as u16, (i / self.nx) as u16))
    }

    /// The up to eight neighbours of a cell on the grid, in a fixed order (E, NE, N, NW, W,
    /// SW, S, SE).
    pub fn neighbors8(&self, c: Cell) -> impl Iterator<Item = Cell> + '_ {
        const STEPS: [(i32, i32); 8] = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)];
        STEPS.iter().filter_map(move |(dx, dy)| {
            let x = i32::from(c.ix) + dx;
            let y = i32::from(c.iy) + dy;
            (x >= 0 && y >= 0 && (x as usize) < self.nx && (y as usize) < self.ny)
                .then(|| Cell::new(x as u16, y as u16))
        })
    }

    /// The 8-connected cells from `a` to `b` inclusive along the straight line (a
    /// Bresenham-like walk taking diagonal steps where both coordinates change).
    pub fn line(&self, a: Cell, b: Cell) -> Vec<Cell> {
        let (mut x, mut y) = (i32::from(a.ix), i32::from(a.iy));
        let (x1, y1) = (i32::from(b.ix), i32::from(b.iy));
        let dx = (x1 - x).abs();
        let dy = -(y1 - y).abs();
        let sx = if x < x1 { 1 } else { -1 };
        let sy = if y < y1 { 1 } else { -1 };
        let mut err = dx + dy;
        let mut out = vec![a];
        while (x, y) != (x1, y1) {
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
            out.push(Cell::new(x as u16, y as u16));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_id_round_trips() {
        let g = Grid::new(100, 100, 0.04).unwrap();
        for (i, c) in g.cells().enumerate() {
            assert_eq!(g.id(c), StateId::new(i));
            assert_eq!(g.cell(StateId::new(i)).unwrap(), c);
            assert_eq!(g.cell_at(g.center(c)), Some(c));
        }
        assert!(g.cell(StateId::new(10_000)).is_err());
        assert_eq!(g.cell_at(Point::new(4.0, 1.0)), None);
        assert_eq!(g.cell_at(Point::new(-0.01, 1.0)), None);
        assert_eq!(g.cell_at(Point::new(0.05, 0.13)), Some(Cell::new(1, 3)));
        assert_eq!(g.clamped_cell_at(Point::new(5.0, -1.0)), Cell::new(99, 0));
    }

    #[test]
    fn the_number_of_cells_is_capped() {
        assert_eq!(Grid::new(2048, 2048, 0.04).unwrap().n_cells(), Grid::MAX_CELLS);
        assert_eq!(
            Grid::new(2049, 2048, 0.04).unwrap_err().to_string(),
            "scene: grid cells (2049 × 2048) = 4196352: must be at most 4194304 (2^22): use a larger grid.cell_size"
        );
    }

    #[test]
    fn neighbours_and_lines_are_8_connected() {
        let g = Grid::new(10, 5, 1.0).unwrap();
        assert_eq!(g.neighbors8(Cell::new(0, 0)).count(), 3);
        assert_eq!(g.neighbors8(Cell::new(3, 2)).count(), 8);
        assert_eq!(g.neighbors8(Cell::new(9, 4)).count(), 3);
        let l = g.line(Cell::new(0, 0), Cell::new(7, 3));
        assert_eq!(l.len(), 8);
        assert_eq!(*l.last().unwrap(), Cell::new(7, 3));
        assert!(l.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
        assert_eq!(g.line(Cell::new(2, 2), Cell::new(2, 2)), vec![Cell::new(2, 2)]);
    }
}
