#!/usr/bin/env python3
"""Throughput of crirl.KnnRewardModel (client/python/crirl/reward_model.py):
1e6 queries on a 1e4-point model with 1-D states and actions (support on
a = -0.6 s + noise), queries near the support (jittered support pairs) and
uniform over the box, penalty off and on; the kd-tree built as the model
builds it (sliding midpoint, 16-point leaves) and with scipy's defaults.
Reports queries per CPU second (time.process_time: one core, whatever the
machine's load) and per wall second. Usage:
    PYTHONPATH=build/client/python OMP_NUM_THREADS=1 python3 bench/python_reward_model_bench.py
"""
import time

import numpy as np
from scipy.spatial import cKDTree

from crirl import KnnOptions, KnnRewardModel


def best_of(fn, repeats=3):
    cpu, wall = 1e9, 1e9
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fn()
        cpu, wall = min(cpu, time.process_time() - c), min(wall, time.perf_counter() - w)
    return cpu, wall


def main():
    rng = np.random.default_rng(0)
    n, m = 10_000, 1_000_000
    s = rng.uniform(-2, 2, (n, 1))
    a = -0.6 * s + 0.1 * rng.normal(size=(n, 1))
    v = -(s ** 2 + a ** 2).ravel()
    qi = rng.integers(0, n, m)
    queries = {"near": (s[qi] + 0.05 * rng.normal(size=(m, 1)), a[qi] + 0.05 * rng.normal(size=(m, 1))),
               "uniform": (rng.uniform(-2, 2, (m, 1)), rng.uniform(-2, 2, (m, 1)))}
    print("penalty  queries  tree            queries/CPU s  queries/wall s")
    for penalize in (False, True):
        model = KnnRewardModel(s, a, v, KnnOptions(penalize=penalize))
        for name, (qs, qa) in queries.items():
            cpu, wall = best_of(lambda: model(qs, qa))
            print(f"{'on ' if penalize else 'off'}      {name:8s} model's         {m / cpu:12.3g}  {m / wall:12.3g}")
            if not penalize:
                default = cKDTree(model._points)
                q = model._scale(qs, qa, 0.25, 0.25)
                cpu, wall = best_of(lambda: default.query(q, k=2, workers=1))
                print(f"off      {name:8s} scipy default   {m / cpu:12.3g}  {m / wall:12.3g}  (search only)")
                cpu, wall = best_of(lambda: model._tree.query(q, k=2, workers=1))
                print(f"off      {name:8s} model's         {m / cpu:12.3g}  {m / wall:12.3g}  (search only)")


if __name__ == "__main__":
    main()
