//! Dijkstra on random small grids: the grid kernel and petgraph equal a simple reference
//! (Bellman–Ford relaxation over every step), paths are connected 8-neighbour sequences of
//! free cells whose cost is the distance, and distances obey the triangle inequality; on
//! maps with many ties the kernel's paths are exactly those of the textbook array version
//! (settle the unsettled cell of least distance and id, relax in the order of `MOVES`).

use hirl_nav::costmap::{MOVE_LENGTH, MOVES};
use hirl_nav::{CostMap, GridGraph, shortest_paths, shortest_paths_to};
use proptest::prelude::*;

/// The steps out of cell `u` to free cells, in the order of `MOVES`: (cell, weight).
fn steps(map: &CostMap, u: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
    let (nx, ny) = (map.nx() as i32, map.ny() as i32);
    let (x, y) = ((u % map.nx()) as i32, (u / map.nx()) as i32);
    MOVES.iter().enumerate().filter_map(move |(m, (dx, dy))| {
        let (vx, vy) = (x + dx, y + dy);
        let v = (vy * nx + vx) as usize;
        (vx >= 0 && vy >= 0 && vx < nx && vy < ny && !map.blocked()[v]).then(|| (v, map.costs()[v] * MOVE_LENGTH[m]))
    })
}

/// Distances by relaxing every step until nothing changes.
fn reference(map: &CostMap, source: usize) -> Vec<f64> {
    let mut d = vec![f64::INFINITY; map.n_cells()];
    d[source] = 0.0;
    loop {
        let mut changed = false;
        for u in 0..map.n_cells() {
            if map.blocked()[u] || !d[u].is_finite() {
                continue;
            }
            for (v, w) in steps(map, u) {
                let dv = d[u] + w;
                if dv < d[v] - 1e-12 {
                    d[v] = dv;
                    changed = true;
                }
            }
        }
        if !changed {
            return d;
        }
    }
}

/// Dijkstra as in the textbook, O(V²): distances and the path to every cell, ties between
/// cells settled by id and between predecessors by the first to improve the distance.
fn textbook(map: &CostMap, source: usize) -> (Vec<f64>, Vec<Option<Vec<usize>>>) {
    let n = map.n_cells();
    let mut d = vec![f64::INFINITY; n];
    let mut pred = vec![usize::MAX; n];
    let mut settled = vec![false; n];
    d[source] = 0.0;
    while let Some(u) = (0..n)
        .filter(|&u| !settled[u] && d[u].is_finite())
        .min_by(|&a, &b| d[a].total_cmp(&d[b]).then(a.cmp(&b)))
    {
        settled[u] = true;
        for (v, w) in steps(map, u) {
            let dv = d[u] + w;
            if !settled[v] && dv < d[v] {
                d[v] = dv;
                pred[v] = u;
            }
        }
    }
    let paths = (0..n)
        .map(|v| {
            d[v].is_finite().then(|| {
                let mut path = vec![v];
                while *path.last().unwrap() != source {
                    path.push(pred[*path.last().unwrap()]);
                }
                path.reverse();
                path
            })
        })
        .collect();
    (d, paths)
}

/// Maps whose costs are 0, 1 or 2, so that many paths tie.
fn arb_tied_map() -> impl Strategy<Value = (CostMap, usize)> {
    (1usize..10, 1usize..10).prop_flat_map(|(nx, ny)| {
        let n = nx * ny;
        (
            prop::collection::vec(0u8..3, n),
            prop::collection::vec(prop::bool::weighted(0.2), n),
            0..n,
        )
            .prop_map(move |(cost, mut blocked, s)| {
                blocked[s] = false;
                let cost = cost.into_iter().map(f64::from).collect();
                (CostMap::new(nx, ny, 0.1, cost, blocked).unwrap(), s)
            })
    })
}

fn arb_map() -> impl Strategy<Value = (CostMap, usize)> {
    (1usize..9, 1usize..9).prop_flat_map(|(nx, ny)| {
        let n = nx * ny;
        (
            prop::collection::vec(0.0f64..5.0, n),
            prop::collection::vec(prop::bool::weighted(0.25), n),
            0..n,
        )
            .prop_map(move |(cost, mut blocked, s)| {
                blocked[s] = false;
                (CostMap::new(nx, ny, 0.1, cost, blocked).unwrap(), s)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn dijkstra_equals_the_reference_and_paths_are_connected((map, s) in arb_map()) {
        let src = map.cell(s);
        let sp = shortest_paths(&map, src).unwrap();
        let want = reference(&map, s);
        let pg = GridGraph::new(&map).distances(src).unwrap();
        for v in 0..map.n_cells() {
            let got = sp.distances()[v];
            prop_assert_eq!(got.is_finite(), want[v].is_finite(), "cell {}", v);
            prop_assert_eq!(pg[v].is_finite(), want[v].is_finite(), "petgraph, cell {}", v);
            if got.is_finite() {
                prop_assert!((got - want[v]).abs() <= 1e-9, "cell {}: {} vs {}", v, got, want[v]);
                prop_assert!((pg[v] - want[v]).abs() <= 1e-9, "petgraph cell {}: {} vs {}", v, pg[v], want[v]);
                let path = sp.path_to(map.cell(v)).unwrap();
                prop_assert_eq!(path[0], src);
                prop_assert_eq!(*path.last().unwrap(), map.cell(v));
                prop_assert!(path.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
                prop_assert!(path.iter().all(|&c| !map.is_blocked(c)));
                prop_assert!((map.path_cost(&path).unwrap() - got).abs() <= 1e-9);
            }
        }
        // triangle inequality along every step
        for u in 0..map.n_cells() {
            let du = sp.distances()[u];
            if !du.is_finite() {
                continue;
            }
            for (v, w) in steps(&map, u) {
                prop_assert!(sp.distances()[v] <= du + w + 1e-9);
            }
        }
    }

    #[test]
    fn ties_are_broken_as_in_the_textbook_version((map, s) in arb_tied_map(), t in any::<prop::sample::Index>()) {
        let (d, paths) = textbook(&map, s);
        let sp = shortest_paths(&map, map.cell(s)).unwrap();
        for v in 0..map.n_cells() {
            prop_assert_eq!(sp.distances()[v].to_bits(), d[v].to_bits(), "cell {}", v);
            let want = paths[v].as_ref().map(|p| p.iter().map(|&i| map.cell(i)).collect::<Vec<_>>());
            prop_assert_eq!(sp.path_to(map.cell(v)), want, "cell {}", v);
        }
        // stopped at a target, the target's path is the same
        let to = t.index(map.n_cells());
        if !map.blocked()[to] {
            let early = shortest_paths_to(&map, map.cell(s), map.cell(to)).unwrap();
            prop_assert_eq!(early.path_to(map.cell(to)), sp.path_to(map.cell(to)));
        }
    }

    #[test]
    fn petgraph_paths_cost_the_kernel_distance((map, s) in arb_map(), t in any::<prop::sample::Index>()) {
        let src = map.cell(s);
        let to = map.cell(t.index(map.n_cells()));
        let sp = shortest_paths(&map, src).unwrap();
        match (sp.distance(to), GridGraph::new(&map).path(src, to)) {
            (Some(d), Ok((pd, cells))) => {
                prop_assert!((d - pd).abs() <= 1e-9);
                prop_assert!((map.path_cost(&cells).unwrap() - d).abs() <= 1e-9);
            }
            (None, Err(_)) => {}
            (a, b) => prop_assert!(false, "kernel {:?}, petgraph {:?}", a, b.map(|x| x.0)),
        }
    }
}
