"""Benchmark: exact propagation against scipy's BDF at matched accuracy, in one run.

A 1 s simulation at 570 Hz, 64 samples per mesh period, CR 1.6456, balanced Table 1.
BDF's tolerance is the loosest of a ladder whose error against the exact solution is
below 1e-6 of the signal's peak-to-peak on y1, DTE and mesh force (the accuracy the
test suite demands), chosen on the first 0.02 s and then checked on the full second.

Prints the times and their ratio; targets: exact >= 5000x faster than BDF and
under 20 ms. Not a test: these machines are noisy, so nothing here asserts a time.

    .venv/bin/python benchmarks/bench_simulate.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import gear_env
from gear_env.dynamics.propagation import period_maps

SIGNALS = ("y1", "dte", "mesh_force")


def error(a: gear_env.Simulation, b: gear_env.Simulation) -> float:
    return max(np.abs(a.signal(n) - b.signal(n)).max() / np.ptp(a.signal(n)) for n in SIGNALS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="0.1 s instead of 1 s for BDF")
    args = parser.parse_args()
    p = gear_env.GearboxParams.paper().balanced()
    kw = dict(contact_ratio=1.6456, mesh_frequency=570.0, samples_per_mesh=64)

    t0 = time.perf_counter()
    gear_env.simulate(p, duration=1.0, contact_ratio=1.7, mesh_frequency=600.0)
    first = time.perf_counter() - t0  # includes the process's one-time start-up
    colds = []
    for _ in range(10):
        period_maps.cache_clear()
        t0 = time.perf_counter()
        gear_env.simulate(p, duration=1.0, **kw)
        colds.append(time.perf_counter() - t0)
    cold = statistics.median(colds)
    warm = []
    for _ in range(20):
        t0 = time.perf_counter()
        exact = gear_env.simulate(p, duration=1.0, **kw)
        warm.append(time.perf_counter() - t0)
    warm_t = statistics.median(warm)

    short = gear_env.simulate(p, duration=0.02, **kw)
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        err = error(short, gear_env.simulate(p, duration=0.02, method="bdf", rtol=rtol, **kw))
        print(f"BDF rtol={rtol:.0e}: error {err:.2e} of peak-to-peak over 0.02 s")
        if err < 1e-6:
            break
    duration = 0.1 if args.quick else 1.0
    t0 = time.perf_counter()
    bdf = gear_env.simulate(p, duration=duration, method="bdf", rtol=rtol, **kw)
    bdf_t = (time.perf_counter() - t0) / duration
    n = bdf.t.size
    err = max(
        np.abs(exact.signal(s)[:n] - bdf.signal(s)).max() / np.ptp(exact.signal(s)[:n])
        for s in SIGNALS
    )
    ratio = bdf_t / warm_t
    print(
        f"exact, 1 s: cold {cold * 1e3:.2f} ms (maps built), warm {warm_t * 1e3:.2f} ms "
        f"(maps cached); first call of the process {first * 1e3:.1f} ms"
    )
    print(f"BDF rtol={rtol:.0e}: {bdf_t:.2f} s per simulated second, error {err:.2e}")
    print(f"ratio BDF / exact (warm): {ratio:.0f}x, (cold): {bdf_t / cold:.0f}x")
    print(f"target >= 5000x: {'met' if ratio >= 5000 else 'MISSED'}")
    print(f"target exact < 20 ms: {'met' if max(cold, warm_t) < 0.020 else 'MISSED'}")


if __name__ == "__main__":
    main()
