//! Planning on a cost map: a [`Plan`] between two points of the scene, and the
//! [`WayPointMatrix`] of path lengths between the four way points that H2 uses as features
//! (thesis §4.3.5).

use crate::costmap::{CostMap, polyline_length};
use crate::dijkstra::{cheapest_path, shortest_paths};
use crate::error::{NavError, Result};
use hirl_scene::{Cell, Point, Scene, Zone};
use serde::Serialize;

/// A planned path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// The cells `[ix, iy]` from the start cell to the goal cell, 8-connected.
    pub cells: Vec<Cell>,
    /// The centres of those cells, metres, in the scene's frame (x right, y up, origin at
    /// the room's bottom-left corner).
    pub polyline: Vec<Point>,
    /// Length of the polyline, metres.
    pub length_m: f64,
    /// Cost of the path on the map (cost units × cells).
    pub cost: f64,
}

/// The cheapest path between the cells containing two points (metres, scene frame).
///
/// # Errors
/// [`NavError::PointOffGrid`]; [`NavError::Blocked`] for a point on an obstacle;
/// [`NavError::Unreachable`].
///
/// # Example
/// ```
/// use hirl_nav::{CostMap, plan::plan};
/// use hirl_scene::Point;
///
/// let map = CostMap::uniform(10, 10, 0.1, vec![false; 100])?;
/// let p = plan(&map, Point::new(0.05, 0.05), Point::new(0.95, 0.05))?;
/// assert_eq!(p.cells.len(), 10);
/// assert!((p.length_m - 0.9).abs() < 1e-12);
/// # Ok::<(), hirl_nav::NavError>(())
/// ```
pub fn plan(map: &CostMap, from: Point, to: Point) -> Result<Plan> {
    let (a, b) = (map.cell_at(from)?, map.cell_at(to)?);
    plan_cells(map, a, b)
}

/// The cheapest path between two cells, as a [`Plan`].
///
/// # Errors
/// As [`cheapest_path`].
pub fn plan_cells(map: &CostMap, from: Cell, to: Cell) -> Result<Plan> {
    let (cost, cells) = cheapest_path(map, from, to)?;
    let polyline = map.polyline(&cells);
    Ok(Plan {
        length_m: polyline_length(&polyline),
        polyline,
        cells,
        cost,
    })
}

/// Path lengths and costs between the way points of the four zones, by Dijkstra on a cost
/// map: entry `[i][j]` is the path from the way point of `Zone::ALL[i]` to that of
/// `Zone::ALL[j]` (0 on the diagonal).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WayPointMatrix {
    /// The zones, in row and column order.
    pub zones: Vec<Zone>,
    /// The way-point cells.
    pub cells: Vec<Cell>,
    /// Length in metres of each planned path.
    pub length_m: Vec<Vec<f64>>,
    /// Cost of each planned path.
    pub cost: Vec<Vec<f64>>,
}

impl WayPointMatrix {
    /// Computes the matrix: one single-source Dijkstra per way point.
    ///
    /// # Errors
    /// [`NavError::PointOffGrid`] or [`NavError::Blocked`] for a way point off the grid or
    /// on an obstacle; [`NavError::Unreachable`].
    pub fn new(scene: &Scene, map: &CostMap) -> Result<WayPointMatrix> {
        let zones = Zone::ALL.to_vec();
        let cells = zones
            .iter()
            .map(|&z| map.cell_at(scene.way_point(z)))
            .collect::<Result<Vec<_>>>()?;
        if let Some(&cell) = cells.iter().find(|&&c| map.is_blocked(c)) {
            return Err(NavError::Blocked { cell });
        }
        let n = zones.len();
        let (mut length_m, mut cost) = (vec![vec![0.0; n]; n], vec![vec![0.0; n]; n]);
        for i in 0..n {
            let sp = shortest_paths(map, cells[i])?;
            for j in 0..n {
                let path = sp.path_to(cells[j]).ok_or(NavError::Unreachable {
                    from: cells[i],
                    to: cells[j],
                })?;
                length_m[i][j] = map.path_length_m(&path);
                cost[i][j] = sp.distance(cells[j]).unwrap_or(f64::INFINITY);
            }
        }
        Ok(WayPointMatrix {
            zones,
            cells,
            length_m,
            cost,
        })
    }

    /// The length in metres from the way point of `a` to that of `b`.
    pub fn length(&self, a: Zone, b: Zone) -> f64 {
        self.length_m[a.index()][b.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Terrain;

    #[test]
    fn the_lab_way_point_matrix_on_uniform_cost() {
        let scene = Scene::lab();
        let map = Terrain::new(&scene).uniform_cost_map().unwrap();
        let m = WayPointMatrix::new(&scene, &map).unwrap();
        for i in 0..4 {
            assert_eq!(m.length_m[i][i], 0.0);
            for j in 0..4 {
                let straight = scene.way_point(m.zones[i]).distance(scene.way_point(m.zones[j]));
                // at least the straight line between the cell centres (a cell apart at most)
                assert!(m.length_m[i][j] + 0.06 >= straight, "{i} {j}");
                // uniform cost: the cost is the length in cells
                assert!((m.cost[i][j] * 0.04 - m.length_m[i][j]).abs() < 1e-9);
                assert!((m.length_m[i][j] - m.length_m[j][i]).abs() < 1e-9);
            }
        }
        assert!(m.length(Zone::BigShelf, Zone::SmallShelf) > 2.0);
        let off = plan(&map, Point::new(-1.0, 1.0), Point::new(1.0, 1.0));
        assert!(matches!(off, Err(NavError::PointOffGrid { .. })));
        let table = scene.furniture()[0].footprint().center();
        assert!(matches!(
            plan(&map, Point::new(1.0, 1.0), table),
            Err(NavError::Blocked { .. })
        ));
        // a way point on an obstacle, whichever zone it is, is named as blocked
        for zone in Zone::ALL {
            let cell = map.cell_at(scene.way_point(zone)).unwrap();
            let mut blocked = map.blocked().to_vec();
            blocked[map.id(cell).unwrap()] = true;
            let walled = CostMap::uniform(map.nx(), map.ny(), map.cell_size(), blocked).unwrap();
            let e = WayPointMatrix::new(&scene, &walled).unwrap_err();
            assert!(matches!(e, NavError::Blocked { cell: c } if c == cell), "{zone}: {e:?}");
        }
    }
}
