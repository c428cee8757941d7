//! Dijkstra over a [`CostMap`]: [`shortest_paths`], a kernel on the implicit grid, and
//! [`GridGraph`], the same graph as a petgraph `DiGraph` searched by petgraph's own
//! algorithms. Both give the same distances (tested); the kernel is the one the planner
//! uses, since it needs neither a graph nor a hash map (`cargo xtask compare-peers dijkstra`
//! times both against scipy).

use crate::costmap::{CostMap, MOVE_LENGTH, MOVES};
use crate::error::{NavError, Result};
use hirl_scene::Cell;
use petgraph::graph::{DiGraph, NodeIndex};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

const NONE: u32 = u32::MAX;

/// Distances and predecessors from one source cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ShortestPaths {
    nx: usize,
    source: usize,
    dist: Vec<f64>,
    pred: Vec<u32>,
}

impl ShortestPaths {
    /// The source cell.
    pub fn source(&self) -> Cell {
        Cell::new((self.source % self.nx) as u16, (self.source / self.nx) as u16)
    }

    /// Distances in id order; `f64::INFINITY` where unreachable (obstacles included).
    pub fn distances(&self) -> &[f64] {
        &self.dist
    }

    /// The distance to a cell, or `None` when it is unreachable or off the grid.
    pub fn distance(&self, c: Cell) -> Option<f64> {
        let i = self.index(c)?;
        self.dist[i].is_finite().then_some(self.dist[i])
    }

    fn index(&self, c: Cell) -> Option<usize> {
        let i = usize::from(c.iy) * self.nx + usize::from(c.ix);
        (usize::from(c.ix) < self.nx && i < self.dist.len()).then_some(i)
    }

    /// A cheapest path from the source to `target`, both included, or `None` when `target`
    /// is unreachable or off the grid.
    pub fn path_to(&self, target: Cell) -> Option<Vec<Cell>> {
        let t = self.index(target)?;
        if !self.dist[t].is_finite() {
            return None;
        }
        let mut ids = vec![t];
        let mut x = t;
        while x != self.source {
            x = self.pred[x] as usize;
            ids.push(x);
        }
        ids.reverse();
        Some(
            ids.into_iter()
                .map(|i| Cell::new((i % self.nx) as u16, (i / self.nx) as u16))
                .collect(),
        )
    }
}

/// Single-source Dijkstra on the implicit 8-connected grid of `map`, to every cell.
///
/// The weight of a step `u → v` is `c(v) · ℓ` (see [`crate::costmap`]). Ties are broken by
/// cell id, so that the same map always gives the same paths.
///
/// # Arguments
/// - `map`: the costs and obstacles.
/// - `source`: a free cell.
///
/// # Returns
/// Distances (cost units × cells) and predecessors.
///
/// # Errors
/// [`NavError::CellOffGrid`]; [`NavError::Blocked`] for a source on an obstacle.
///
/// # Complexity
/// O(E log V) for V free cells and E ≤ 8V steps, with a binary heap and lazy deletion; no
/// allocation besides the result and the heap.
///
/// # Example
/// ```
/// use hirl_nav::{CostMap, shortest_paths};
/// use hirl_scene::Cell;
///
/// // a 4 × 1 corridor whose third cell costs 10
/// let map = CostMap::new(4, 1, 1.0, vec![1.0, 1.0, 10.0, 1.0], vec![false; 4])?;
/// let sp = shortest_paths(&map, Cell::new(0, 0))?;
/// assert!((sp.distance(Cell::new(3, 0)).unwrap() - 12.0).abs() < 1e-12);
/// assert_eq!(sp.path_to(Cell::new(2, 0)).unwrap().len(), 3);
/// # Ok::<(), hirl_nav::NavError>(())
/// ```
///
/// Reference: E. W. Dijkstra, *A note on two problems in connexion with graphs*, Numerische
/// Mathematik 1 (1959), cited by the thesis for H3 (§4.3.4).
pub fn shortest_paths(map: &CostMap, source: Cell) -> Result<ShortestPaths> {
    run(map, source, None)
}

/// As [`shortest_paths`], stopping as soon as `target` is settled (distances of cells not
/// yet settled are upper bounds or infinite).
///
/// # Errors
/// As [`shortest_paths`], for both cells: [`NavError::Blocked`] for a target on an
/// obstacle too.
pub fn shortest_paths_to(map: &CostMap, source: Cell, target: Cell) -> Result<ShortestPaths> {
    let t = map.id(target)?;
    if map.blocked()[t] {
        return Err(NavError::Blocked { cell: target });
    }
    run(map, source, Some(t))
}

/// A cheapest path between two cells, with its cost.
///
/// # Errors
/// As [`shortest_paths`]; [`NavError::Blocked`] for a target on an obstacle;
/// [`NavError::Unreachable`].
pub fn cheapest_path(map: &CostMap, from: Cell, to: Cell) -> Result<(f64, Vec<Cell>)> {
    let sp = shortest_paths_to(map, from, to)?;
    match (sp.distance(to), sp.path_to(to)) {
        (Some(d), Some(p)) => Ok((d, p)),
        _ => Err(NavError::Unreachable { from, to }),
    }
}

/// The cells of the `nx × ny` grid next to cell `u`, with the index of the move (into
/// [`MOVES`]) that reaches each.
#[inline]
fn neighbours(u: usize, nx: usize, ny: usize) -> impl Iterator<Item = (usize, usize)> {
    let (x, y) = ((u % nx) as i32, (u / nx) as i32);
    MOVES.iter().enumerate().filter_map(move |(m, &(dx, dy))| {
        let (vx, vy) = (x + dx, y + dy);
        let inside = vx >= 0 && vy >= 0 && (vx as usize) < nx && (vy as usize) < ny;
        inside.then(|| (m, vy as usize * nx + vx as usize))
    })
}

fn run(map: &CostMap, source: Cell, target: Option<usize>) -> Result<ShortestPaths> {
    let s = map.id(source)?;
    let blocked = map.blocked();
    if blocked[s] {
        return Err(NavError::Blocked { cell: source });
    }
    let (nx, ny) = (map.nx(), map.ny());
    let cost = map.costs();
    let n = map.n_cells();
    let mut dist = vec![f64::INFINITY; n];
    let mut pred = vec![NONE; n];
    let mut done = vec![false; n];
    // costs are >= 0 and finite, so the bits of a distance order like the distance
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::with_capacity(n / 4 + 16);
    dist[s] = 0.0;
    pred[s] = s as u32;
    heap.push(Reverse((0f64.to_bits(), s as u32)));
    while let Some(Reverse((bits, u))) = heap.pop() {
        let u = u as usize;
        if done[u] {
            continue;
        }
        done[u] = true;
        if Some(u) == target {
            break;
        }
        let du = f64::from_bits(bits);
        for (m, v) in neighbours(u, nx, ny) {
            if blocked[v] || done[v] {
                continue;
            }
            let dv = du + cost[v] * MOVE_LENGTH[m];
            if dv < dist[v] {
                dist[v] = dv;
                pred[v] = u as u32;
                heap.push(Reverse((dv.to_bits(), v as u32)));
            }
        }
    }
    Ok(ShortestPaths {
        nx,
        source: s,
        dist,
        pred,
    })
}

/// The graph of a [`CostMap`] as a petgraph `DiGraph`: one node per cell (node index = cell
/// id, obstacles included as isolated nodes), one edge per step between free 8-neighbours,
/// weighted as in [`shortest_paths`].
#[derive(Debug, Clone)]
pub struct GridGraph {
    nx: usize,
    graph: DiGraph<(), f64, u32>,
}

impl GridGraph {
    /// Builds the graph.
    ///
    /// # Complexity
    /// O(cells).
    pub fn new(map: &CostMap) -> GridGraph {
        let (nx, ny) = (map.nx(), map.ny());
        let blocked = map.blocked();
        let mut graph = DiGraph::with_capacity(map.n_cells(), 8 * map.n_cells());
        for _ in 0..map.n_cells() {
            graph.add_node(());
        }
        for u in 0..map.n_cells() {
            if blocked[u] {
                continue;
            }
            for (m, v) in neighbours(u, nx, ny) {
                if !blocked[v] {
                    graph.add_edge(NodeIndex::new(u), NodeIndex::new(v), map.costs()[v] * MOVE_LENGTH[m]);
                }
            }
        }
        GridGraph { nx, graph }
    }

    /// Number of edges (steps between free cells).
    pub fn edge_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// The petgraph graph.
    pub fn graph(&self) -> &DiGraph<(), f64, u32> {
        &self.graph
    }

    fn node(&self, c: Cell) -> Result<NodeIndex> {
        let i = usize::from(c.iy) * self.nx + usize::from(c.ix);
        if usize::from(c.ix) >= self.nx || i >= self.graph.node_count() {
            return Err(NavError::CellOffGrid {
                ix: i64::from(c.ix),
                iy: i64::from(c.iy),
                nx: self.nx,
                ny: self.graph.node_count() / self.nx,
            });
        }
        Ok(NodeIndex::new(i))
    }

    /// Distances from `source` to every cell by `petgraph::algo::dijkstra`, in id order
    /// (`f64::INFINITY` where unreachable).
    ///
    /// # Errors
    /// [`NavError::CellOffGrid`].
    pub fn distances(&self, source: Cell) -> Result<Vec<f64>> {
        let s = self.node(source)?;
        let found = petgraph::algo::dijkstra(&self.graph, s, None, |e| *e.weight());
        let mut dist = vec![f64::INFINITY; self.graph.node_count()];
        for (node, d) in found {
            dist[node.index()] = d;
        }
        Ok(dist)
    }

    /// A cheapest path between two cells by `petgraph::algo::astar` with a zero heuristic
    /// (which is Dijkstra stopped at the goal), with its cost.
    ///
    /// # Errors
    /// [`NavError::CellOffGrid`]; [`NavError::Unreachable`].
    pub fn path(&self, from: Cell, to: Cell) -> Result<(f64, Vec<Cell>)> {
        let (s, t) = (self.node(from)?, self.node(to)?);
        let (d, nodes) = petgraph::algo::astar(&self.graph, s, |n| n == t, |e| *e.weight(), |_| 0.0)
            .ok_or(NavError::Unreachable { from, to })?;
        let cells = nodes
            .into_iter()
            .map(|n| Cell::new((n.index() % self.nx) as u16, (n.index() / self.nx) as u16))
            .collect();
        Ok((d, cells))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> CostMap {
        // 5 × 4, a wall in column 2 with a gap at row 3
        let mut blocked = vec![false; 20];
        for y in 0..3 {
            blocked[y * 5 + 2] = true;
        }
        let cost: Vec<f64> = (0..20).map(|i| 1.0 + (i % 3) as f64).collect();
        CostMap::new(5, 4, 0.1, cost, blocked).unwrap()
    }

    #[test]
    fn kernel_and_petgraph_agree_and_paths_go_through_the_gap() {
        let m = map();
        let g = GridGraph::new(&m);
        let src = Cell::new(0, 0);
        let sp = shortest_paths(&m, src).unwrap();
        let pd = g.distances(src).unwrap();
        for (a, b) in sp.distances().iter().zip(&pd) {
            assert!((a == b) || (a - b).abs() < 1e-12, "{a} vs {b}");
        }
        let to = Cell::new(4, 0);
        let p = sp.path_to(to).unwrap();
        assert!(p.iter().any(|c| c.iy == 3 && c.ix == 2), "{p:?}");
        assert!((m.path_cost(&p).unwrap() - sp.distance(to).unwrap()).abs() < 1e-12);
        let (d, q) = g.path(src, to).unwrap();
        assert!((d - sp.distance(to).unwrap()).abs() < 1e-12);
        assert!((m.path_cost(&q).unwrap() - d).abs() < 1e-12);
        let (d2, _) = cheapest_path(&m, src, to).unwrap();
        assert_eq!(d2, sp.distance(to).unwrap());
        assert_eq!(sp.distance(Cell::new(2, 0)), None, "an obstacle");
        assert_eq!(sp.source(), src);
        let free: Vec<Cell> = (0..20).map(|i| m.cell(i)).filter(|&c| !m.is_blocked(c)).collect();
        let pairs = free
            .iter()
            .flat_map(|&a| free.iter().map(move |&b| (a, b)))
            .filter(|&(a, b)| a != b && a.is_adjacent8(b))
            .count();
        assert_eq!(g.edge_count(), pairs);
    }

    #[test]
    fn cells_off_the_grid_have_no_distance_or_path() {
        let m = map();
        let src = Cell::new(3, 2);
        let sp = shortest_paths(&m, src).unwrap();
        assert_eq!(sp.source(), src);
        // the last column and row are on the grid; one past is not, even where the id would
        // fall on the next row or past the end
        assert!(sp.distance(Cell::new(4, 1)).is_some());
        assert!(sp.distance(Cell::new(1, 3)).is_some());
        for off in [Cell::new(5, 1), Cell::new(0, 4), Cell::new(5, 3)] {
            assert_eq!(sp.distance(off), None, "{off:?}");
            assert_eq!(sp.path_to(off), None, "{off:?}");
        }
        // the petgraph graph: a node per cell, and the same refusals
        let g = GridGraph::new(&m);
        assert_eq!(g.graph().node_count(), 20);
        assert_eq!(g.graph().edge_count(), g.edge_count());
        assert!(g.edge_count() > 0);
        for (off, ix, iy) in [(Cell::new(5, 1), 5, 1), (Cell::new(0, 4), 0, 4)] {
            assert!(
                matches!(
                    g.distances(off),
                    Err(NavError::CellOffGrid { ix: x, iy: y, nx: 5, ny: 4 }) if x == ix && y == iy
                ),
                "{off:?}"
            );
        }
        assert!(g.distances(Cell::new(4, 3)).is_ok());
    }

    #[test]
    fn errors_name_the_cells() {
        let m = map();
        assert!(matches!(
            shortest_paths(&m, Cell::new(2, 1)),
            Err(NavError::Blocked { .. })
        ));
        assert!(matches!(
            shortest_paths(&m, Cell::new(5, 0)),
            Err(NavError::CellOffGrid { ix: 5, .. })
        ));
        assert!(matches!(
            cheapest_path(&m, Cell::new(0, 0), Cell::new(2, 0)),
            Err(NavError::Blocked { .. })
        ));
        assert!(matches!(
            shortest_paths_to(&m, Cell::new(0, 0), Cell::new(2, 1)),
            Err(NavError::Blocked { cell }) if cell == Cell::new(2, 1)
        ));
        let mut blocked = vec![false; 6];
        blocked[1] = true;
        blocked[4] = true;
        let cut = CostMap::uniform(3, 2, 1.0, blocked).unwrap();
        assert!(matches!(
            cheapest_path(&cut, Cell::new(0, 0), Cell::new(2, 0)),
            Err(NavError::Unreachable { .. })
        ));
        assert!(GridGraph::new(&cut).path(Cell::new(0, 0), Cell::new(2, 0)).is_err());
    }
}
