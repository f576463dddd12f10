"""How long exact DTW takes on long paths (the metric behind NDTW and SDTW): prints JSON.

    .venv/bin/python benchmarks/metrics_speed.py

A 400-point path against an 800-point reference (a 100 m path against a 200 m one at 0.25 m spacing), the
median of 20 calls after a warm-up. A benchmark, not a test: a wall-clock limit is flaky under load.
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np

from signnav.metrics import dtw


def main() -> None:
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(0, 0.25, size=(400, 2)), axis=0)
    reference = np.cumsum(rng.normal(0, 0.25, size=(800, 2)), axis=0)
    dtw(path, reference)
    times = []
    for _ in range(20):
        begin = time.perf_counter()
        dtw(path, reference)
        times.append(time.perf_counter() - begin)
    print(json.dumps({"dtw_400x800_ms_median": round(1000 * statistics.median(times), 3)}))


if __name__ == "__main__":
    main()
