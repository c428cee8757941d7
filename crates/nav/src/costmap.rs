//! [`CostMap`]: a cost per cell of an 8-connected grid with obstacles, and [`Terrain`]: a
//! scene's grid, its 25 feature maps and its obstacles.
//!
//! # The cost of a step
//!
//! A step from cell `u` to an 8-neighbour `v` costs `c(v) · ℓ`, where `ℓ` is the length of
//! the step in cells (1 straight, √2 diagonal): a walker pays for the cell it enters, per
//! unit of distance walked. Steps into, out of or across obstacles do not exist (a diagonal
//! step between two obstacles is allowed: only its end cells matter). This is the convention of
//! `../shared/peers/bench_graph.py` (`weight = cost[v] · (1 or √2)`), and the reward of the
//! MaxEnt model that learns the costs ([`crate::learn`]): `r(s, a) = −c(next(s, a)) · ℓ(a)`,
//! so that Dijkstra's path is the most likely one of that model.

use crate::error::{NavError, Result};
use hirl_scene::{Cell, FeatureMaps, Grid, Point, Raster, Scene};

/// The 8 moves `(Δix, Δiy)`, in the order of [`hirl_maxent::grid::MOVES`] read on the scene's
/// grid (`Δrow = Δiy`, `Δcol = Δix`): −y, (+x −y), +x, (+x +y), +y, (−x +y), −x, (−x −y).
pub const MOVES: [(i32, i32); 8] = [(0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1)];

/// Length in cells of each move of [`MOVES`].
pub const MOVE_LENGTH: [f64; 8] = [
    1.0,
    std::f64::consts::SQRT_2,
    1.0,
    std::f64::consts::SQRT_2,
    1.0,
    std::f64::consts::SQRT_2,
    1.0,
    std::f64::consts::SQRT_2,
];

/// The move from `a` to its 8-neighbour `b` (an index into [`MOVES`]), or `None` when `b` is
/// not a neighbour (or is `a`).
pub fn move_between(a: Cell, b: Cell) -> Option<usize> {
    let d = (i32::from(b.ix) - i32::from(a.ix), i32::from(b.iy) - i32::from(a.iy));
    MOVES.iter().position(|&m| m == d)
}

/// A non-negative cost per free cell of an `nx × ny` grid of square cells.
///
/// Cell ids are those of [`hirl_scene::Grid`]: `iy · nx + ix`.
///
/// # Example
/// ```
/// use hirl_nav::CostMap;
/// use hirl_scene::Cell;
///
/// let mut blocked = vec![false; 9];
/// blocked[4] = true; // the centre of a 3 × 3 grid
/// let map = CostMap::uniform(3, 3, 0.5, blocked)?;
/// let sp = hirl_nav::shortest_paths(&map, Cell::new(0, 1))?;
/// // around the centre: two diagonal steps of cost √2
/// assert!((sp.distance(Cell::new(2, 1)).unwrap() - 2.0 * 2f64.sqrt()).abs() < 1e-12);
/// # Ok::<(), hirl_nav::NavError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CostMap {
    nx: usize,
    ny: usize,
    cell_size: f64,
    cost: Vec<f64>,
    blocked: Vec<bool>,
}

impl CostMap {
    /// A cost map from a cost per cell and an obstacle mask, both in id order.
    ///
    /// # Errors
    /// [`NavError::InvalidParameter`] for an empty grid or a cell size that is not positive
    /// and finite; [`NavError::Length`]; [`NavError::BadCost`] for a free cell whose cost is
    /// negative, NaN or infinite (obstacle cells may hold anything);
    /// [`NavError::CostsTooLarge`] when `√2` times the sum of the free cells' costs, a bound
    /// on the cost of every path without a repeated cell, is not finite.
    pub fn new(nx: usize, ny: usize, cell_size: f64, cost: Vec<f64>, blocked: Vec<bool>) -> Result<Self> {
        let n = check_shape(nx, ny, cell_size)?;
        for (what, len) in [("cost map", cost.len()), ("obstacle mask", blocked.len())] {
            if len != n {
                return Err(NavError::Length {
                    what,
                    expected: n,
                    found: len,
                });
            }
        }
        if let Some(i) = (0..n).find(|&i| !(blocked[i] || cost[i].is_finite() && cost[i] >= 0.0)) {
            return Err(NavError::BadCost {
                cell: Cell::new((i % nx) as u16, (i / nx) as u16),
                value: cost[i],
            });
        }
        let total: f64 = (0..n).filter(|&i| !blocked[i]).map(|i| cost[i]).sum();
        if !(total * std::f64::consts::SQRT_2).is_finite() {
            return Err(NavError::CostsTooLarge { total });
        }
        Ok(Self {
            nx,
            ny,
            cell_size,
            cost,
            blocked,
        })
    }

    /// Cost 1 in every free cell: Dijkstra then gives the shortest path around the
    /// obstacles, its cost the length in cells.
    ///
    /// # Errors
    /// As [`CostMap::new`].
    pub fn uniform(nx: usize, ny: usize, cell_size: f64, blocked: Vec<bool>) -> Result<Self> {
        let n = check_shape(nx, ny, cell_size)?;
        // the mask is checked before a cost is written
        if blocked.len() != n {
            return Err(NavError::Length {
                what: "obstacle mask",
                expected: n,
                found: blocked.len(),
            });
        }
        Self::new(nx, ny, cell_size, vec![1.0; n], blocked)
    }

    /// Columns.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Rows.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Side of a cell, metres.
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.cost.len()
    }

    /// The costs, in id order (obstacles included, whatever they hold).
    pub fn costs(&self) -> &[f64] {
        &self.cost
    }

    /// The obstacle mask, in id order.
    pub fn blocked(&self) -> &[bool] {
        &self.blocked
    }

    /// Whether the cell lies on the grid.
    pub fn contains(&self, c: Cell) -> bool {
        usize::from(c.ix) < self.nx && usize::from(c.iy) < self.ny
    }

    /// The id of a cell on the grid, `iy · nx + ix`.
    ///
    /// # Errors
    /// [`NavError::CellOffGrid`].
    pub fn id(&self, c: Cell) -> Result<usize> {
        if !self.contains(c) {
            return Err(NavError::CellOffGrid {
                ix: i64::from(c.ix),
                iy: i64::from(c.iy),
                nx: self.nx,
                ny: self.ny,
            });
        }
        Ok(usize::from(c.iy) * self.nx + usize::from(c.ix))
    }

    /// The cell of an id below [`CostMap::n_cells`].
    pub fn cell(&self, id: usize) -> Cell {
        Cell::new((id % self.nx) as u16, (id / self.nx) as u16)
    }

    /// Whether a cell on the grid is an obstacle.
    ///
    /// # Panics
    /// If the cell is off the grid.
    pub fn is_blocked(&self, c: Cell) -> bool {
        self.blocked[usize::from(c.iy) * self.nx + usize::from(c.ix)]
    }

    /// The cost of a cell on the grid.
    ///
    /// # Panics
    /// If the cell is off the grid.
    pub fn cost(&self, c: Cell) -> f64 {
        self.cost[usize::from(c.iy) * self.nx + usize::from(c.ix)]
    }

    /// The centre of a cell, metres.
    pub fn center(&self, c: Cell) -> Point {
        Point::new(
            (f64::from(c.ix) + 0.5) * self.cell_size,
            (f64::from(c.iy) + 0.5) * self.cell_size,
        )
    }

    /// The cell containing a point (metres).
    ///
    /// # Errors
    /// [`NavError::PointOffGrid`].
    pub fn cell_at(&self, p: Point) -> Result<Cell> {
        let (w, d) = (self.nx as f64 * self.cell_size, self.ny as f64 * self.cell_size);
        if !(p.is_finite() && p.x >= 0.0 && p.y >= 0.0 && p.x < w && p.y < d) {
            return Err(NavError::PointOffGrid {
                x: p.x,
                y: p.y,
                width: w,
                depth: d,
            });
        }
        let ix = ((p.x / self.cell_size).floor() as usize).min(self.nx - 1);
        let iy = ((p.y / self.cell_size).floor() as usize).min(self.ny - 1);
        Ok(Cell::new(ix as u16, iy as u16))
    }

    /// The cost of a sequence of cells under the convention of the module documentation, or
    /// `None` if two consecutive cells are not 8-neighbours or a cell is an obstacle.
    pub fn path_cost(&self, cells: &[Cell]) -> Option<f64> {
        if cells.iter().any(|&c| !self.contains(c) || self.is_blocked(c)) {
            return None;
        }
        cells.windows(2).try_fold(0.0, |acc, w| {
            move_between(w[0], w[1]).map(|m| acc + self.cost(w[1]) * MOVE_LENGTH[m])
        })
    }

    /// Length in metres of the polyline through the centres of `cells`.
    pub fn path_length_m(&self, cells: &[Cell]) -> f64 {
        polyline_length(&self.polyline(cells))
    }

    /// The centres of `cells`, metres, in the scene's frame.
    pub fn polyline(&self, cells: &[Cell]) -> Vec<Point> {
        cells.iter().map(|&c| self.center(c)).collect()
    }
}

/// Length of a polyline, in its units.
pub fn polyline_length(points: &[Point]) -> f64 {
    // `+ 0.0`: the empty sum of f64 is -0.0
    points.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>() + 0.0
}

fn check_shape(nx: usize, ny: usize, cell_size: f64) -> Result<usize> {
    if nx == 0 || ny == 0 || nx > usize::from(u16::MAX) || ny > usize::from(u16::MAX) {
        return Err(NavError::InvalidParameter {
            name: "grid size",
            value: nx as f64 * ny as f64,
            expected: "needs 1 to 65535 columns and rows",
        });
    }
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(NavError::InvalidParameter {
            name: "cell_size",
            value: cell_size,
            expected: "must be positive and finite",
        });
    }
    Ok(nx * ny)
}

/// A scene on its grid, as navigation sees it: the 25 feature maps and the obstacles (every
/// cell less than half of which is free floor: walls and furniture).
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    grid: Grid,
    features: FeatureMaps,
    blocked: Vec<bool>,
}

impl Terrain {
    /// Rasterises a scene (see [`hirl_scene::Raster`] and [`hirl_scene::FeatureMaps`]).
    pub fn new(scene: &Scene) -> Terrain {
        let raster = Raster::new(scene);
        let grid = *raster.grid();
        let blocked = grid.cells().map(|c| !raster.is_free(c)).collect();
        Terrain {
            grid,
            features: FeatureMaps::from_raster(&raster),
            blocked,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The 25 feature maps, every value in `[−1, 0]`.
    pub fn features(&self) -> &FeatureMaps {
        &self.features
    }

    /// The obstacle mask, in id order.
    pub fn blocked(&self) -> &[bool] {
        &self.blocked
    }

    /// Whether a cell of the grid is an obstacle.
    ///
    /// # Panics
    /// If the cell is off the grid.
    pub fn is_blocked(&self, c: Cell) -> bool {
        self.blocked[self.grid.id(c).index()]
    }

    /// The cost map of weights `θ ≥ 0`: `c(s) = −θᵀf(s)`, every cost `≥ 0`.
    ///
    /// # Errors
    /// [`NavError::Length`] unless there is one weight per feature; [`NavError::BadWeight`]
    /// for a weight that is negative or not finite.
    pub fn cost_map(&self, weights: &[f64]) -> Result<CostMap> {
        let names = self.features.names();
        if weights.len() != names.len() {
            return Err(NavError::Length {
                what: "weights",
                expected: names.len(),
                found: weights.len(),
            });
        }
        if let Some(k) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(NavError::BadWeight {
                feature: k,
                name: names[k].clone(),
                value: weights[k],
            });
        }
        // -θᵀf, with -0.0 turned into 0.0
        let cost = self.features.linear(weights)?.into_iter().map(|r| 0.0 - r).collect();
        CostMap::new(
            self.grid.nx(),
            self.grid.ny(),
            self.grid.cell_size(),
            cost,
            self.blocked.clone(),
        )
    }

    /// Cost 1 on every free cell (the obstacles-only baseline).
    ///
    /// # Errors
    /// None for a grid built by [`Terrain::new`]; the signature is that of [`CostMap::uniform`].
    pub fn uniform_cost_map(&self) -> Result<CostMap> {
        CostMap::uniform(
            self.grid.nx(),
            self.grid.ny(),
            self.grid.cell_size(),
            self.blocked.clone(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_maps_naming_the_cell() {
        assert!(matches!(
            CostMap::new(2, 2, 1.0, vec![1.0; 3], vec![false; 4]),
            Err(NavError::Length { found: 3, .. })
        ));
        let e = CostMap::new(2, 2, 1.0, vec![1.0, 1.0, -1.0, 1.0], vec![false; 4]).unwrap_err();
        assert!(
            matches!(
                e,
                NavError::BadCost {
                    cell: Cell { ix: 0, iy: 1 },
                    ..
                }
            ),
            "{e}"
        );
        // an obstacle may hold anything
        assert!(
            CostMap::new(
                2,
                2,
                1.0,
                vec![1.0, 1.0, f64::NAN, 1.0],
                vec![false, false, true, false]
            )
            .is_ok()
        );
        // every cost finite, but a path through two of them would cost infinity
        assert!(matches!(
            CostMap::new(2, 1, 1.0, vec![1e308, 1e308], vec![false, false]).unwrap_err(),
            NavError::CostsTooLarge { total } if total == f64::INFINITY
        ));
        assert!(CostMap::new(2, 1, 1.0, vec![1e307, 1e307], vec![false, false]).is_ok());
        assert!(CostMap::uniform(0, 2, 1.0, vec![]).is_err());
        assert!(CostMap::uniform(2, 2, 0.0, vec![false; 4]).is_err());
        // a mask of the wrong length is refused before any cost is written, and a size far
        // out of range is named without overflowing
        assert!(matches!(
            CostMap::uniform(65535, 65535, 1.0, vec![]).unwrap_err(),
            NavError::Length {
                what: "obstacle mask",
                expected: 4_294_836_225,
                found: 0
            }
        ));
        assert!(matches!(
            CostMap::uniform(usize::MAX / 2 + 1, 4, 1.0, vec![]).unwrap_err(),
            NavError::InvalidParameter { name: "grid size", value, .. } if value > 1e19
        ));
    }

    #[test]
    fn cells_points_and_path_costs() {
        let map = CostMap::new(3, 2, 0.5, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], vec![false; 6]).unwrap();
        assert_eq!(map.cell_at(Point::new(1.2, 0.7)).unwrap(), Cell::new(2, 1));
        assert!(matches!(
            map.cell_at(Point::new(1.5, 0.2)),
            Err(NavError::PointOffGrid { .. })
        ));
        assert!(map.cell_at(Point::new(f64::NAN, 0.2)).is_err());
        let path = [Cell::new(0, 0), Cell::new(1, 1), Cell::new(2, 1)];
        let c = map.path_cost(&path).unwrap();
        assert!((c - (5.0 * 2f64.sqrt() + 6.0)).abs() < 1e-12);
        assert!((map.path_length_m(&path) - 0.5 * (1.0 + 2f64.sqrt())).abs() < 1e-12);
        assert_eq!(map.path_cost(&[Cell::new(0, 0), Cell::new(2, 0)]), None);
        assert_eq!(move_between(Cell::new(1, 1), Cell::new(1, 0)), Some(0));
        assert_eq!(move_between(Cell::new(1, 1), Cell::new(1, 1)), None);
    }

    #[test]
    fn cells_and_points_at_the_edges_of_the_grid() {
        let map = CostMap::uniform(17, 17, 0.1, vec![false; 289]).unwrap();
        assert!(map.contains(Cell::new(16, 16)));
        assert!(!map.contains(Cell::new(17, 0)));
        assert!(!map.contains(Cell::new(0, 17)));
        let c = map.center(Cell::new(3, 5));
        assert!((c.x - 0.35).abs() < 1e-12 && (c.y - 0.55).abs() < 1e-12, "{c:?}");
        assert_eq!(map.cell_at(Point::new(0.0, 0.0)).unwrap(), Cell::new(0, 0));
        // 1.7 is below 17 · 0.1 = 1.7000000000000002 but 1.7 / 0.1 rounds to 17: still the
        // last cell
        assert_eq!(map.cell_at(Point::new(1.7, 1.7)).unwrap(), Cell::new(16, 16));
        let edge = 17.0 * 0.1;
        for p in [
            Point::new(edge, 0.5),
            Point::new(0.5, edge),
            Point::new(-1e-12, 0.5),
            Point::new(0.5, -1e-12),
        ] {
            assert!(matches!(map.cell_at(p), Err(NavError::PointOffGrid { .. })), "{p:?}");
        }
        // a path through an obstacle, or off the grid where the id would wrap onto the next
        // row, has no cost
        let mut blocked = vec![false; 289];
        blocked[1] = true;
        let walled = CostMap::uniform(17, 17, 0.1, blocked).unwrap();
        assert_eq!(walled.path_cost(&[Cell::new(0, 0), Cell::new(1, 0)]), None);
        assert_eq!(walled.path_cost(&[Cell::new(0, 1), Cell::new(0, 2)]), Some(1.0));
        assert_eq!(map.path_cost(&[Cell::new(16, 0), Cell::new(17, 0)]), None);
        // fewer than two points: length +0
        for points in [&[][..], &[Point::new(1.0, 2.0)][..]] {
            let l = polyline_length(points);
            assert!(l == 0.0 && l.is_sign_positive(), "{l}");
        }
    }

    #[test]
    fn the_lab_terrain_blocks_furniture_and_walls_and_costs_are_non_negative() {
        let scene = Scene::lab();
        let t = Terrain::new(&scene);
        let table = t.grid().cell_at(scene.furniture()[0].footprint().center()).unwrap();
        assert!(t.is_blocked(table));
        assert!(t.is_blocked(Cell::new(0, 50)), "the wall band");
        let wp = t.grid().cell_at(scene.way_point(hirl_scene::Zone::Table)).unwrap();
        assert!(!t.is_blocked(wp));
        let map = t.cost_map(&[0.5; 25]).unwrap();
        assert!(map.costs().iter().all(|&c| c >= 0.5 - 1e-12));
        let mut w = vec![0.5; 25];
        w[3] = -1.0;
        assert!(matches!(t.cost_map(&w), Err(NavError::BadWeight { feature: 3, .. })));
        assert!(matches!(t.cost_map(&[1.0; 3]), Err(NavError::Length { .. })));
    }
}
