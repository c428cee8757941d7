//! Dijkstra on random small grids: the grid kernel and petgraph equal a simple reference
//! (Bellman–Ford relaxation over every step), paths are connected 8-neighbour sequences of
//! free cells whose cost is the distance, and distances obey the triangle inequality.

use hirl_nav::costmap::{MOVE_LENGTH, MOVES};
use hirl_nav::{CostMap, GridGraph, shortest_paths};
use hirl_scene::Cell;
use proptest::prelude::*;

/// Distances by relaxing every step until nothing changes.
fn reference(map: &CostMap, source: usize) -> Vec<f64> {
    let (nx, ny) = (map.nx(), map.ny());
    let mut d = vec![f64::INFINITY; map.n_cells()];
    d[source] = 0.0;
    loop {
        let mut changed = false;
        for u in 0..map.n_cells() {
            if map.blocked()[u] || !d[u].is_finite() {
                continue;
            }
            let (x, y) = ((u % nx) as i32, (u / nx) as i32);
            for (m, (dx, dy)) in MOVES.iter().enumerate() {
                let (vx, vy) = (x + dx, y + dy);
                if vx < 0 || vy < 0 || vx as usize >= nx || vy as usize >= ny {
                    continue;
                }
                let v = vy as usize * nx + vx as usize;
                if map.blocked()[v] {
                    continue;
                }
                let dv = d[u] + map.costs()[v] * MOVE_LENGTH[m];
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
            let cu = map.cell(u);
            for (m, (dx, dy)) in MOVES.iter().enumerate() {
                let (x, y) = (i32::from(cu.ix) + dx, i32::from(cu.iy) + dy);
                if x < 0 || y < 0 || x as usize >= map.nx() || y as usize >= map.ny() {
                    continue;
                }
                let c = Cell::new(x as u16, y as u16);
                if !map.is_blocked(c) {
                    let w = map.cost(c) * MOVE_LENGTH[m];
                    prop_assert!(sp.distance(c).unwrap() <= du + w + 1e-9);
                }
            }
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
