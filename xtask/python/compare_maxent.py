"""The numpy reference of ../shared/peers/bench_maxent.py on the problems of
`cargo xtask compare-peers maxent`.

Usage: python compare_maxent.py PEERS_DIR OUT_DIR [--sizes 32 64 100] [--iters 5] [--lr 0.02]

For each N, builds bench_maxent.make_problem(N, seed 0) (N x N 8-connected grid, K = 25,
T = 200, 20 demonstrations), times `iters` plain gradient steps of its SparseMaxEnt (numpy +
scipy.sparse) from w = 0 exactly as bench_maxent.learn does (only grad() is timed), and writes

- OUT_DIR/maxent_problem_N.json: the problem in the layout of
  ../shared/peers/data/maxent_grid32.json (bench_maxent.export_problem), so that hirl runs
  on exactly the same input;
- OUT_DIR/maxent_peer.json: per N the median seconds per iteration, the gradient at w = 0
  and the weights after the steps.
"""
import argparse
import json
import pathlib
import statistics
import sys

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("peers")
    ap.add_argument("out")
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 100])
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--lr", type=float, default=0.02)
    args = ap.parse_args()
    sys.path.insert(0, str(pathlib.Path(args.peers).resolve()))
    import bench_maxent as bm

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = []
    for n in args.sizes:
        prob = bm.make_problem(n, 0)
        solver = bm.SparseMaxEnt(prob)
        k = prob["phi"].shape[1]
        w, times, g0 = bm.learn(solver, k, args.iters, args.lr)
        ref = dict(init_w="zeros", lr=args.lr, iters=len(times), grad_at_w0=g0.tolist(), w_final=w.tolist())
        path = out / f"maxent_problem_{n}.json"
        bm.export_problem(prob, path, ref)
        median = statistics.median(times)
        print(f"  numpy N={n:3d} iters={len(times)} median {median:.4f} s/iter", flush=True)
        cases.append(dict(case=f"grid {n}x{n}", n=n, problem=path.name, reference_s=median,
                          reference_iterations=len(times), lr=args.lr, grad_at_w0=g0.tolist(),
                          w_final=w.tolist(), times=times))
    (out / "maxent_peer.json").write_text(json.dumps(dict(cases=cases)) + "\n")


if __name__ == "__main__":
    main()
