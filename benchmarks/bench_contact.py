"""Benchmark: a separating run with backlash, exact propagator against scipy's Radau.

The case of tests/test_contact.py: the balanced gearbox at a light load (5 N m), eps 1.6,
a long tip relief of 0.3 um, 50 um of backlash, at 3700 Hz (near the mesh mode), where
the teeth leave contact once every mesh period. Printed: the exact propagator's time for
1 s (7400 contact switches), the Radau reference's time for ``--periods`` mesh periods
scaled to 1 s (both scale with the simulated time: the same work per mesh period), and
the ratio. Target: at least 100x. Not a test: nothing asserts a time.

    .venv/bin/python benchmarks/bench_contact.py [--periods 20]
"""

from __future__ import annotations

import argparse
import math
import time

from gear_env import GearboxParams, simulate
from gear_env.stiffness.transmission_error import TipRelief

F = 3700.0


def case(duration: float, method: str):
    p = GearboxParams.paper().balanced().at_load(5.0)
    pb = math.pi * p.module * math.cos(math.radians(p.pressure_angle_deg))
    te = TipRelief.for_params(p, 0.3e-6, 0.8 * pb, 1.6)
    t0 = time.perf_counter()
    sim = simulate(
        p,
        contact_ratio=1.6,
        mesh_frequency=F,
        duration=duration,
        initial_state="periodic",
        transmission_error=te,
        backlash=50e-6,
        method=method,
    )
    return time.perf_counter() - t0, sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=20)
    args = ap.parse_args()
    case(10 / F, "exact")  # warm the caches of the piece maps
    t_exact, sim = case(1.0, "exact")
    t_ref, ref = case(args.periods / F, "radau")
    per_second = t_ref * F / args.periods
    print(
        f"exact, 1 s: {t_exact:.2f} s, {sim.event_times.size} contact switches, "
        f"{sim.contact_summary()['impacts_per_mesh']:.3f} impacts per mesh period"
    )
    print(
        f"radau, {args.periods} mesh periods: {t_ref:.2f} s ({ref.event_times.size} "
        f"switches), {per_second:.0f} s per simulated second"
    )
    print(f"ratio radau / exact: {per_second / t_exact:.0f}x (target >= 100x)")


if __name__ == "__main__":
    main()
