//! `cargo xtask compare-peers dijkstra`: single-source Dijkstra on the 100×100 cost grid
//! against scipy's `csgraph.dijkstra`.
//!
//! The problem is `../shared/peers/data/costgrid100.json`: an 8-connected grid whose step
//! `u → v` between free cells costs `cost[v] · (1 or √2)` (its `note` field), which is
//! exactly the convention of `hirl_nav::CostMap`. scipy runs in `xtask/python/compare_dijkstra.py`
//! in the same run; hirl runs its grid kernel (`hirl_nav::shortest_paths`) and petgraph's
//! `dijkstra` on a `DiGraph` of the same grid. The distances must agree with scipy's and with
//! the file's to 1e-9.

use super::{Case, Comparison, out_dir, print_table};
use crate::peers::{PeerRun, run_peer};
use crate::util::{median_time, write_json};
use anyhow::{Context, Result, bail};
use hirl_nav::{CostMap, GridGraph, shortest_paths};
use hirl_scene::Cell;
use serde::Deserialize;
use std::ffi::OsStr;
use std::path::PathBuf;

/// Arguments of `compare-peers dijkstra`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Timed repetitions (median reported).
    #[arg(long, default_value_t = 50)]
    repeats: usize,
    /// Output directory (default target/experiments/compare-peers).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Deserialize)]
struct GridFile {
    #[serde(rename = "N")]
    n: usize,
    moves_drow_dcol: Vec<(i32, i32)>,
    goal: usize,
    obstacles: Vec<String>,
    cost: Vec<f64>,
    dijkstra_from_goal: Vec<Option<f64>>,
}

#[derive(Deserialize)]
struct PeerFile {
    case: String,
    reference_s: f64,
    edges: usize,
    distances: Vec<Option<f64>>,
}

/// Largest difference of two distance vectors (`None` = unreachable); infinite if they
/// disagree on reachability.
fn max_diff(a: &[f64], b: &[Option<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x.is_finite(), y) {
            (true, Some(y)) => (x - y).abs(),
            (false, None) => 0.0,
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max)
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let out = out_dir(args.out.as_ref());
    let repeats = args.repeats.to_string();
    let PeerRun {
        peers, measured: peer, ..
    } = run_peer::<PeerFile>("dijkstra", &out, &[OsStr::new("--repeats"), OsStr::new(&repeats)])?;
    let grid_path = peers.join("data").join("costgrid100.json");
    let grid: GridFile =
        serde_json::from_str(&std::fs::read_to_string(&grid_path)?).with_context(|| grid_path.display().to_string())?;

    // the file's moves must be ours read as (Δiy, Δix)
    let ours: Vec<(i32, i32)> = hirl_nav::costmap::MOVES.iter().map(|&(dx, dy)| (dy, dx)).collect();
    if grid.moves_drow_dcol != ours {
        bail!(
            "costgrid100.json: moves {:?} differ from hirl's {:?}",
            grid.moves_drow_dcol,
            ours
        );
    }
    let n = grid.n;
    let blocked: Vec<bool> = grid
        .obstacles
        .iter()
        .flat_map(|row| row.chars().map(|c| c == '#'))
        .collect();
    let map = CostMap::new(n, n, 1.0, grid.cost.clone(), blocked)?;
    let source = map.cell(grid.goal);
    let graph = GridGraph::new(&map);
    if graph.edge_count() != peer.edges {
        bail!(
            "edge counts differ: hirl {} vs scipy {}",
            graph.edge_count(),
            peer.edges
        );
    }

    let (t_kernel, sp) = median_time(args.repeats, || shortest_paths(&map, source));
    let sp = sp?;
    let (t_petgraph, pd) = median_time(args.repeats.div_ceil(5).max(3), || graph.distances(source));
    let pd = pd?;
    let (t_build, _) = median_time(args.repeats.div_ceil(5).max(3), || GridGraph::new(&map));

    let mut cases = Vec::new();
    for (name, t, dist, extra_s) in [
        ("grid kernel", t_kernel, sp.distances().to_vec(), None),
        ("petgraph dijkstra", t_petgraph, pd, Some(t_build)),
    ] {
        let vs_scipy = max_diff(&dist, &peer.distances);
        let vs_file = max_diff(&dist, &grid.dijkstra_from_goal);
        if !(vs_scipy <= 1e-9 && vs_file <= 1e-9) {
            bail!("{name}: distances differ from scipy's by {vs_scipy:e} and from the file's by {vs_file:e}");
        }
        let mut extra = serde_json::Map::new();
        extra.insert("implementation".into(), name.into());
        extra.insert("edges".into(), peer.edges.into());
        extra.insert("max_abs_diff_to_file".into(), vs_file.into());
        extra.insert("reachable".into(), dist.iter().filter(|d| d.is_finite()).count().into());
        if let Some(b) = extra_s {
            extra.insert("graph_build_s".into(), b.into());
        }
        cases.push(Case {
            case: format!("{} ({name})", peer.case),
            ours_s: t,
            reference_s: peer.reference_s,
            ratio: peer.reference_s / t,
            max_abs_diff: vs_scipy,
            extra,
        });
    }
    // one path, to check that the predecessors make a path of the reported cost
    let far = (0..map.n_cells())
        .filter(|&i| sp.distances()[i].is_finite())
        .max_by(|&a, &b| sp.distances()[a].total_cmp(&sp.distances()[b]))
        .unwrap_or(grid.goal);
    let cells: Vec<Cell> = sp.path_to(map.cell(far)).unwrap_or_default();
    let cost = map.path_cost(&cells).unwrap_or(f64::NAN);
    if (cost - sp.distances()[far]).abs() > 1e-9 {
        bail!(
            "the path to the farthest cell costs {cost}, its distance is {}",
            sp.distances()[far]
        );
    }
    print_table(
        "single-source Dijkstra, 100×100 8-connected cost grid (reference: scipy.sparse.csgraph.dijkstra)",
        &cases,
    );
    println!(
        "\npetgraph graph build (not in its time): {:.6} s; distances agree with scipy's and the file's to ≤ 1e-9",
        t_build
    );
    let path = out.join("dijkstra.json");
    write_json(&path, &Comparison { cases })?;
    println!("wrote {}", path.display());
    Ok(())
}
