#!/usr/bin/env python3
"""declash.neighbours against scipy's cKDTree.query_pairs on random points.

Default: 1,000,000 uniform random points at 0.1 points/Å³ (a cube of 215.4 Å), radius 2 Å,
2 threads (OMP_NUM_THREADS / threads=2; cKDTree.query_pairs is single-threaded), median of 3
runs each, after checking that both return the identical pair set. Prints a Markdown table.

    PYTHONPATH=build/python /usr/bin/python3 bench/neighbours_vs_scipy.py [--points N] [--runs R]
"""
import argparse
import platform
import statistics
import time

import numpy as np
import scipy
from scipy.spatial import cKDTree

import declash


def timed(function, runs):
    seconds, result = [], None
    for _ in range(runs):
        start = time.perf_counter()
        result = function()
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds), seconds, result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--density", type=float, default=0.1, help="points per Å³")
    parser.add_argument("--radius", type=float, default=2.0, help="Å")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=12)
    args = parser.parse_args()

    edge = (args.points / args.density) ** (1.0 / 3.0)
    points = np.random.default_rng(args.seed).uniform(0.0, edge, size=(args.points, 3))

    def with_scipy():
        return cKDTree(points).query_pairs(args.radius, output_type="ndarray")

    def with_declash():
        return declash.neighbours(points, args.radius, threads=args.threads)

    t_scipy, all_scipy, ref = timed(with_scipy, args.runs)
    t_declash, all_declash, ours = timed(with_declash, args.runs)
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]  # scipy's order is unspecified
    identical = ref.shape == ours.shape and bool(np.array_equal(ref, ours))
    print(f"| {args.points:,} points, {args.density} /Å³, r = {args.radius} Å | pairs | median s (runs) |")
    print("|---|---|---|")
    print(f"| scipy {scipy.__version__} cKDTree + query_pairs (1 thread) | {len(ref):,} | "
          f"{t_scipy:.3f} ({', '.join(f'{s:.3f}' for s in all_scipy)}) |")
    print(f"| declash.neighbours ({args.threads} threads) | {len(ours):,} | "
          f"{t_declash:.3f} ({', '.join(f'{s:.3f}' for s in all_declash)}) |")
    print(f"\nspeed-up {t_scipy / t_declash:.1f}x; identical pair set: {identical}; "
          f"python {platform.python_version()}, numpy {np.__version__}")
    if not identical:
        raise SystemExit("the pair sets differ")


if __name__ == "__main__":
    main()
