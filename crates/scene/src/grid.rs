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
    fn sizes_are_checked_and_kept() {
        let g = Grid::new(65_535, 2, 0.5).unwrap();
        assert_eq!((g.nx(), g.ny(), g.cell_size(), g.n_cells()), (65_535, 2, 0.5, 131_070));
        assert_eq!(Grid::new(1, 1, 1e-9).unwrap().n_cells(), 1);
        for (nx, ny, field) in [
            (0, 5, "grid columns"),
            (5, 0, "grid rows"),
            (65_536, 1, "grid columns"),
            (1, 65_536, "grid rows"),
        ] {
            let e = Grid::new(nx, ny, 0.04).unwrap_err().to_string();
            assert!(
                e.contains(field) && e.contains("between 1 and 65535"),
                "{nx} × {ny}: {e}"
            );
        }
        for cell in [0.0, -0.04, f64::NAN, f64::INFINITY] {
            let e = Grid::new(10, 10, cell).unwrap_err().to_string();
            assert!(
                e.contains("grid.cell_size") && e.contains("must be positive"),
                "{cell}: {e}"
            );
        }
    }

    #[test]
    fn points_fall_in_the_cell_they_lie_in_and_off_grid_cells_are_refused() {
        let g = Grid::new(10, 5, 0.5).unwrap();
        assert_eq!(g.cell_at(Point::new(0.0, 0.0)), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_at(Point::new(4.999, 2.499)), Some(Cell::new(9, 4)));
        assert_eq!(
            g.cell_at(Point::new(1.0, 0.5)),
            Some(Cell::new(2, 1)),
            "a cell owns its lower edges"
        );
        for p in [
            Point::new(5.0, 1.0),
            Point::new(1.0, 2.5),
            Point::new(1.0, -1e-12),
            Point::new(f64::NAN, 1.0),
            Point::new(1.0, f64::INFINITY),
        ] {
            assert_eq!(g.cell_at(p), None, "{p:?}");
        }
        assert_eq!(g.clamped_cell_at(Point::new(-3.0, 7.0)), Cell::new(0, 4));
        assert_eq!(g.clamped_cell_at(Point::new(9.0, -0.1)), Cell::new(9, 0));
        assert_eq!(g.clamped_cell_at(Point::new(2.2, 1.3)), Cell::new(4, 2));
        assert_eq!(g.center(Cell::new(3, 1)), Point::new(1.75, 0.75));
        assert!(g.contains(Cell::new(9, 4)));
        assert!(!g.contains(Cell::new(10, 0)) && !g.contains(Cell::new(0, 5)));
        assert_eq!(g.id(Cell::new(9, 4)), StateId::new(49));
        assert_eq!(g.id(Cell::new(3, 1)), StateId::new(13));
        let e = g.cell(StateId::new(50)).unwrap_err().to_string();
        assert!(e.contains("50") && e.contains("grid cells"), "{e}");
        assert_eq!(g.cell(StateId::new(49)).unwrap(), Cell::new(9, 4));
        assert_eq!(g.cells().len(), 50);
        assert!(
            std::panic::catch_unwind(|| g.id(Cell::new(10, 0))).is_err(),
            "a cell off the grid"
        );
    }

    #[test]
    fn adjacency_is_the_eight_neighbours_and_the_cell_itself() {
        let c = Cell::new(5, 5);
        for (x, y) in [(5, 5), (6, 5), (4, 4), (6, 6), (5, 4), (4, 6)] {
            assert!(c.is_adjacent8(Cell::new(x, y)) && Cell::new(x, y).is_adjacent8(c));
        }
        for (x, y) in [(7, 5), (5, 3), (3, 3), (6, 7)] {
            assert!(!c.is_adjacent8(Cell::new(x, y)) && !Cell::new(x, y).is_adjacent8(c));
        }
        let g = Grid::new(10, 5, 1.0).unwrap();
        let around = |ix, iy| -> Vec<(u16, u16)> { g.neighbors8(Cell::new(ix, iy)).map(|c| (c.ix, c.iy)).collect() };
        assert_eq!(
            around(3, 2),
            [(4, 2), (4, 3), (3, 3), (2, 3), (2, 2), (2, 1), (3, 1), (4, 1)]
        );
        assert_eq!(around(9, 4), [(8, 4), (8, 3), (9, 3)]);
        assert_eq!(around(0, 0), [(1, 0), (1, 1), (0, 1)]);
        let row = Grid::new(3, 1, 1.0).unwrap();
        assert_eq!(
            row.neighbors8(Cell::new(1, 0)).collect::<Vec<_>>(),
            [Cell::new(2, 0), Cell::new(0, 0)]
        );
    }

    #[test]
    fn lines_stay_within_half_a_cell_of_the_straight_line_in_every_direction() {
        let g = Grid::new(20, 20, 1.0).unwrap();
        let a = Cell::new(10, 10);
        for (x, y) in [
            (17, 13),
            (13, 17),
            (3, 13),
            (7, 17),
            (3, 7),
            (7, 3),
            (17, 7),
            (13, 3),
            (17, 10),
            (10, 3),
            (14, 14),
        ] {
            let b = Cell::new(x, y);
            let l = g.line(a, b);
            let (dx, dy) = (f64::from(x) - 10.0, f64::from(y) - 10.0);
            assert_eq!((l[0], *l.last().unwrap()), (a, b));
            assert_eq!(l.len() as f64, dx.abs().max(dy.abs()) + 1.0, "to {b:?}: {l:?}");
            for c in &l {
                let (cx, cy) = (f64::from(c.ix) - 10.0, f64::from(c.iy) - 10.0);
                // along the longer axis every coordinate is taken once, the other within 0.5
                let off = if dx.abs() >= dy.abs() {
                    cy - dy * cx / dx
                } else {
                    cx - dx * cy / dy
                };
                assert!(off.abs() <= 0.5 + 1e-12, "to {b:?}: {c:?} is {off} off");
            }
            assert!(l.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
            let mut back = g.line(b, a);
            back.reverse();
            assert_eq!(back.len(), l.len());
        }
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
