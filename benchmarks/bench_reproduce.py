"""Benchmark: `spurgear reproduce` as a whole, and the paper's 18 runs of 1 s.

Targets: the whole command under 30 s on 2 cores; the 18 paper runs
(9 contact ratios x 2 mesh frequencies, 1 s each, literal Table 1) under 1 s in total.
As a yardstick measured in the same run, the time of 1000 matrix exponentials of the
model's 14 x 14 augmented matrix (scipy.linalg.expm) is printed, and each time as a
multiple of it, so runs on different machines compare. Not a test: nothing asserts a
time.

    .venv/bin/python benchmarks/bench_reproduce.py
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.linalg import expm

from gear_env import GearboxModel, GearboxParams, simulate
from gear_env.dynamics.propagation import period_maps
from gear_env.study.paper import CONTACT_RATIOS, MESH_FREQUENCIES
from gear_env.study.report import reproduce


def yardstick() -> float:
    model = GearboxModel(GearboxParams.paper())
    aug = np.zeros((14, 14))
    aug[:12, :12] = model.state_matrix(8e8) / (570 * 64)
    t0 = time.perf_counter()
    for _ in range(1000):
        expm(aug)
    return time.perf_counter() - t0


def main() -> None:
    ref = yardstick()
    print(f"yardstick: 1000 expm(14 x 14) in {ref:.3f} s")

    period_maps.cache_clear()
    p = GearboxParams.paper()
    t0 = time.perf_counter()
    for f in MESH_FREQUENCIES:
        for eps in CONTACT_RATIOS:
            simulate(p, contact_ratio=eps, mesh_frequency=f, duration=1.0).metrics()
    runs = time.perf_counter() - t0
    print(
        f"18 seed runs of 1 s (cold caches, with metrics): {runs:.3f} s, "
        f"{runs / ref:.1f} yardsticks"
    )
    print(f"target < 1 s: {'met' if runs < 1.0 else 'MISSED'}")

    tmp = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        reproduce(tmp / "paper", jobs=os.cpu_count(), quiet=True)
        whole = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp)
    print(
        f"spurgear reproduce, {os.cpu_count()} processes: {whole:.1f} s, "
        f"{whole / ref:.0f} yardsticks"
    )
    print(f"target < 30 s on 2 cores: {'met' if whole < 30.0 else 'MISSED'}")


if __name__ == "__main__":
    main()
