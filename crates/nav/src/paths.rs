//! Walking paths as navigation demonstrations: [`NavPath`], cleaned onto free cells, and
//! conditioned on the way point of their destination zone.

use crate::costmap::{CostMap, Terrain};
use crate::dijkstra::cheapest_path;
use crate::error::Result;
use hirl_scene::{Cell, Scene, Sequences, Zone};
use std::collections::VecDeque;

/// One demonstrated walk between two zones, as a sequence of free, 8-connected cells
/// without consecutive repeats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NavPath {
    /// Zone at the start.
    pub from: Zone,
    /// Zone at the end.
    pub to: Zone,
    /// The cells, at least one.
    pub cells: Vec<Cell>,
}

impl NavPath {
    /// Steps (one fewer than cells).
    pub fn steps(&self) -> usize {
        self.cells.len().saturating_sub(1)
    }

    /// First cell.
    pub fn start(&self) -> Cell {
        self.cells[0]
    }

    /// Last cell.
    pub fn end(&self) -> Cell {
        self.cells[self.cells.len() - 1]
    }
}

/// The walking paths of a recording's [`Sequences`], cleaned by [`repair`]; paths that do not
/// leave their first cell are dropped.
///
/// # Errors
/// None in practice: the grid of `terrain` is that of the scene the sequences were extracted
/// on, whose cells lie on it. Cells off the grid would give [`crate::NavError::CellOffGrid`].
pub fn walking_paths(terrain: &Terrain, uniform: &CostMap, sequences: &Sequences) -> Result<Vec<NavPath>> {
    let mut out = Vec::new();
    for w in &sequences.paths {
        let cells = repair(terrain, uniform, &w.cells)?;
        if cells.len() >= 2 {
            out.push(NavPath {
                from: w.from,
                to: w.to,
                cells,
            });
        }
    }
    Ok(out)
}

/// The cleaned walking paths of one recording (Motive CSV or C3D bytes), read and extracted
/// with hirl-scene's default parameters.
///
/// # Errors
/// The errors of [`hirl_scene::Recording::parse`] and [`hirl_scene::extract()`]; as
/// [`walking_paths`].
pub fn recording_paths(scene: &Scene, terrain: &Terrain, uniform: &CostMap, bytes: &[u8]) -> Result<Vec<NavPath>> {
    let rec = hirl_scene::Recording::parse(scene, bytes, &hirl_scene::ReadParams::default())?;
    let seq = hirl_scene::extract(scene, &rec, &hirl_scene::ExtractParams::default())?;
    walking_paths(terrain, uniform, &seq)
}

/// A sequence of cells made walkable: every obstacle cell replaced by the nearest free cell
/// (breadth-first, 8-connected), gaps between consecutive cells closed by a shortest path
/// over free cells (`uniform` must be the obstacles-only cost map of the same grid),
/// consecutive repeats merged.
///
/// Recorded hips come within a few centimetres of furniture, so that a cell of a walk may be
/// more than half covered by it; these are the only changes made.
///
/// # Errors
/// [`crate::NavError::CellOffGrid`]; [`crate::NavError::Unreachable`] when two cells lie in
/// parts of the floor that do not connect.
pub fn repair(terrain: &Terrain, uniform: &CostMap, cells: &[Cell]) -> Result<Vec<Cell>> {
    let mut out: Vec<Cell> = Vec::with_capacity(cells.len());
    for &c in cells {
        uniform.id(c)?;
        let c = if terrain.is_blocked(c) {
            nearest_free(uniform, c)
        } else {
            c
        };
        match out.last() {
            Some(&last) if last == c => {}
            Some(&last) if !last.is_adjacent8(c) => {
                let (_, link) = cheapest_path(uniform, last, c)?;
                out.extend_from_slice(&link[1..]);
            }
            _ => out.push(c),
        }
    }
    Ok(out)
}

/// The free cell nearest to `c` in 8-connected steps (ties: the first found in the order of
/// [`crate::costmap::MOVES`]); `c` itself when free or when no cell is free.
fn nearest_free(map: &CostMap, c: Cell) -> Cell {
    let n = map.n_cells();
    let mut seen = vec![false; n];
    let Ok(start) = map.id(c) else { return c };
    seen[start] = true;
    let mut queue = VecDeque::from([c]);
    while let Some(x) = queue.pop_front() {
        if !map.is_blocked(x) {
            return x;
        }
        for (dx, dy) in crate::costmap::MOVES {
            // a coordinate below 0 fails the conversion
            let (Ok(vx), Ok(vy)) = (
                usize::try_from(i32::from(x.ix) + dx),
                usize::try_from(i32::from(x.iy) + dy),
            ) else {
                continue;
            };
            if vx >= map.nx() || vy >= map.ny() {
                continue;
            }
            // below 65 536: the grid's sides are
            let v = Cell::new(vx as u16, vy as u16);
            let i = vy * map.nx() + vx;
            if !seen[i] {
                seen[i] = true;
                queue.push_back(v);
            }
        }
    }
    c
}

/// The cell of the way point of `zone`.
///
/// # Errors
/// [`crate::NavError::PointOffGrid`] for a way point off the grid.
pub fn way_point_cell(scene: &Scene, map: &CostMap, zone: Zone) -> Result<Cell> {
    map.cell_at(scene.way_point(zone))
}

/// The path conditioned on the way point `goal` of its destination: cut at its first cell
/// nearest to `goal` (Euclidean, between cell centres) and joined from there to `goal` by a
/// shortest path over free cells. H3 plans between the way points (thesis §4.3.4); learning
/// on paths that end there lets all paths to one zone share one goal.
///
/// # Errors
/// [`crate::NavError::NoPaths`] for a path without cells; [`crate::NavError::CellOffGrid`]
/// for a cell of the path off the map; [`crate::NavError::Blocked`] or
/// [`crate::NavError::Unreachable`] when `goal` is not a free cell reachable from the path.
pub fn toward(uniform: &CostMap, cells: &[Cell], goal: Cell) -> Result<Vec<Cell>> {
    if cells.is_empty() {
        return Err(crate::NavError::NoPaths {
            what: "a path without cells cannot be conditioned on a way point".to_owned(),
        });
    }
    for &c in cells {
        uniform.id(c)?;
    }
    let g = uniform.center(goal);
    let d = |c: Cell| uniform.center(c).distance(g);
    let mut k = 0;
    for (i, &c) in cells.iter().enumerate() {
        if d(c) < d(cells[k]) {
            k = i;
        }
    }
    let mut out = cells[..=k].to_vec();
    let (_, link) = cheapest_path(uniform, cells[k], goal)?;
    out.extend_from_slice(&link[1..]);
    Ok(out)
}

/// The straight line between two points of the scene as cells (8-connected, see
/// [`hirl_scene::Grid::line`]), obstacles ignored: the straight-line baseline.
pub fn straight_line(map: &CostMap, from: Cell, to: Cell) -> Vec<Cell> {
    let g = hirl_scene::Grid::new(map.nx(), map.ny(), map.cell_size());
    match g {
        Ok(g) => g.line(from, to),
        Err(_) => vec![from, to],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repair_moves_off_obstacles_and_closes_gaps() {
        let scene = Scene::lab();
        let t = Terrain::new(&scene);
        let u = t.uniform_cost_map().unwrap();
        let table = t.grid().cell_at(scene.furniture()[0].footprint().center()).unwrap();
        // a walk that jumps through the table
        let left = Cell::new(table.ix - 20, table.iy);
        let right = Cell::new(table.ix + 20, table.iy);
        let cells = [left, Cell::new(left.ix + 1, left.iy), table, right];
        let r = repair(&t, &u, &cells).unwrap();
        assert_eq!(r[0], left);
        assert_eq!(*r.last().unwrap(), right);
        assert!(r.iter().all(|&c| !t.is_blocked(c)));
        assert!(r.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
        let wp = way_point_cell(&scene, &u, Zone::Table).unwrap();
        let to = toward(&u, &r, wp).unwrap();
        assert_eq!(*to.last().unwrap(), wp);
        assert!(to.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
        // a path without cells, or with a cell off the map, is an error, not a panic
        assert_eq!(
            toward(&u, &[], wp).unwrap_err().to_string(),
            "no walking paths: a path without cells cannot be conditioned on a way point"
        );
        let off = Cell::new(u.nx() as u16 + 5, 0);
        assert_eq!(
            toward(&u, &[left, off], wp).unwrap_err().to_string(),
            format!("cell ({}, 0) is off the {}×{} grid", u.nx() + 5, u.nx(), u.ny())
        );
        let line = straight_line(&u, left, right);
        assert_eq!(line.len(), 41);
        assert!(
            line.iter().any(|&c| t.is_blocked(c)),
            "the straight line crosses the table"
        );
    }

    #[test]
    fn repeats_are_merged_and_steps_counted() {
        let scene = Scene::lab();
        let t = Terrain::new(&scene);
        let u = t.uniform_cost_map().unwrap();
        let table = t.grid().cell_at(scene.furniture()[0].footprint().center()).unwrap();
        let a = Cell::new(table.ix - 20, table.iy);
        let b = Cell::new(a.ix + 1, a.iy);
        let r = repair(&t, &u, &[a, a, b, b, b]).unwrap();
        assert_eq!(r, vec![a, b]);
        // a cell of the table's edge is moved onto a free cell; right after that cell, it is
        // a repeat
        let edge = (0..20)
            .map(|k| Cell::new(a.ix + k, a.iy))
            .find(|&c| t.is_blocked(c))
            .unwrap();
        let free = nearest_free(&u, edge);
        assert!(!t.is_blocked(free) && free.is_adjacent8(edge));
        assert_eq!(repair(&t, &u, &[free, edge]).unwrap(), vec![free]);
        let path = |cells: Vec<Cell>| NavPath {
            from: Zone::Table,
            to: Zone::BigShelf,
            cells,
        };
        assert_eq!(path(vec![a]).steps(), 0);
        assert_eq!(path(vec![a, b, a]).steps(), 2);
        assert_eq!((path(vec![a, b, a]).start(), path(vec![a, b]).end()), (a, b));
    }

    #[test]
    fn the_nearest_free_cell_is_found_breadth_first_in_move_order() {
        // 6 × 5, the cells listed blocked
        let map = |blocked_cells: &[(u16, u16)]| {
            let mut blocked = vec![false; 30];
            for &(x, y) in blocked_cells {
                blocked[usize::from(y) * 6 + usize::from(x)] = true;
            }
            CostMap::uniform(6, 5, 1.0, blocked).unwrap()
        };
        let c = Cell::new;
        // free: itself
        assert_eq!(nearest_free(&map(&[]), c(2, 2)), c(2, 2));
        // all eight neighbours free: the first move, north (y − 1), then north-east
        assert_eq!(nearest_free(&map(&[(3, 2)]), c(3, 2)), c(3, 1));
        assert_eq!(nearest_free(&map(&[(3, 2), (3, 1)]), c(3, 2)), c(4, 1));
        // in the corners, the moves off the grid are skipped
        assert_eq!(nearest_free(&map(&[(0, 0), (1, 0), (0, 1)]), c(0, 0)), c(1, 1));
        assert_eq!(nearest_free(&map(&[(5, 4), (4, 4), (5, 3)]), c(5, 4)), c(4, 3));
        assert_eq!(nearest_free(&map(&[(5, 0), (4, 0), (5, 1), (4, 1)]), c(5, 0)), c(5, 2));
        assert_eq!(nearest_free(&map(&[(0, 4), (0, 3), (1, 4), (1, 3)]), c(0, 4)), c(0, 2));
        // inside a 3 × 3 block: two steps, the north neighbour's north first
        let block: Vec<(u16, u16)> = (2..5).flat_map(|x| (1..4).map(move |y| (x, y))).collect();
        assert_eq!(nearest_free(&map(&block), c(3, 2)), c(3, 0));
        // with the top row blocked too, the free cells two steps away are reached first
        // through the north-east neighbour, and the first of them in move order is east
        let mut deeper = block.clone();
        deeper.extend((0..6).map(|x| (x, 0)));
        assert_eq!(nearest_free(&map(&deeper), c(3, 2)), c(5, 1));
        // nothing free: the cell itself
        let all: Vec<(u16, u16)> = (0..6).flat_map(|x| (0..5).map(move |y| (x, y))).collect();
        assert_eq!(nearest_free(&map(&all), c(3, 2)), c(3, 2));
    }

    #[test]
    fn a_path_is_cut_at_its_first_cell_nearest_the_way_point() {
        let u = CostMap::uniform(10, 3, 1.0, vec![false; 30]).unwrap();
        let c = Cell::new;
        let goal = c(9, 1);
        let out = toward(&u, &[c(0, 1), c(5, 1), c(6, 1), c(5, 2)], goal).unwrap();
        assert_eq!(out, vec![c(0, 1), c(5, 1), c(6, 1), c(7, 1), c(8, 1), c(9, 1)]);
        // at a tie, the first of the nearest cells
        let out = toward(&u, &[c(0, 1), c(6, 1), c(5, 1), c(6, 1)], goal).unwrap();
        assert_eq!(out, vec![c(0, 1), c(6, 1), c(7, 1), c(8, 1), c(9, 1)]);
        // a path through the goal is cut there
        let out = toward(&u, &[c(8, 0), c(9, 1), c(8, 1)], goal).unwrap();
        assert_eq!(out, vec![c(8, 0), c(9, 1)]);
    }
}
