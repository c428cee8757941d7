"""scipy's csgraph.dijkstra on the cost grid of `cargo xtask compare-peers dijkstra`.

Usage: python compare_dijkstra.py PEERS_DIR OUT_DIR [--repeats R]

Reads PEERS_DIR/data/costgrid100.json (obstacles, cost[s], the source cell `goal`, and the
distances `dijkstra_from_goal` written by ../shared/peers/bench_graph.py), builds the directed
graph exactly as bench_graph.grid_edges does (an edge u -> v to each free 8-neighbour v of a
free u, weight cost[v] * (1 or sqrt 2)), times scipy.sparse.csgraph.dijkstra from the source
(median of R runs; only the call is timed, as in bench_graph.py) and writes
OUT_DIR/dijkstra_peer.json with the median seconds, the edge count and the distances
(null where unreachable).
"""
import argparse
import json
import math
import pathlib
import statistics
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("peers")
    ap.add_argument("out")
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args()
    peers, out = pathlib.Path(args.peers), pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grid = json.loads((peers / "data" / "costgrid100.json").read_text())
    n = grid["N"]
    obst = np.array([[ch == "#" for ch in row] for row in grid["obstacles"]])
    free = ~obst.ravel()
    cost = np.array(grid["cost"])
    s = np.arange(n * n)
    r, c = np.divmod(s, n)
    us, vs, ws = [], [], []
    for dr, dc in grid["moves_drow_dcol"]:
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < n) & (cc >= 0) & (cc < n)
        t = np.where(ok, rr * n + cc, s)
        keep = ok & free & free[t]
        us.append(s[keep])
        vs.append(t[keep])
        ws.append(cost[t[keep]] * math.hypot(dr, dc))
    u, v, w = np.concatenate(us), np.concatenate(vs), np.concatenate(ws)
    W = sp.csr_matrix((w, (u, v)), shape=(n * n, n * n))
    src = grid["goal"]
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        d = dijkstra(W, directed=True, indices=src)
        times.append(time.perf_counter() - t0)
    ref = np.array([np.inf if x is None else x for x in grid["dijkstra_from_goal"]])
    fin = np.isfinite(d)
    assert (fin == np.isfinite(ref)).all()
    doc = dict(
        case=f"costgrid{n}",
        reference_s=statistics.median(times),
        edges=int(len(w)),
        source=int(src),
        reachable=int(fin.sum()),
        max_abs_diff_to_file=float(np.abs(d[fin] - ref[fin]).max()),
        distances=[float(x) if np.isfinite(x) else None for x in d],
    )
    print(f"  scipy csgraph.dijkstra costgrid{n}: {doc['reference_s'] * 1e3:.3f} ms, {doc['edges']} edges", flush=True)
    (out / "dijkstra_peer.json").write_text(json.dumps(doc) + "\n")


if __name__ == "__main__":
    main()
