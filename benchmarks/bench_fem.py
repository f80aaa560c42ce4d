"""Benchmark: the finite-element reference of the mesh stiffness, one roll angle.

Target: the FE of one contact position (both gears meshed whole and solved in plane
stress and plane strain, the default element sizes) under 60 s on 2 cores; the
potential-energy curves (mesh="potential_energy" and the model at the operating load,
mesh="potential_energy_wb", which the FE checks) under 5 ms each. Prints the times beside a
reference measured in the same run (a dense 2000 x 2000 LU solve with numpy) and their
ratios; the position is the middle of the seed pair's path, one pair and two pairs.
Not a test: these machines are noisy, so nothing here asserts a time.

    .venv/bin/python benchmarks/bench_fem.py
"""

from __future__ import annotations

import statistics
import timeit

import numpy as np

import gear_env
from gear_env.stiffness import loaded_mesh
from gear_env.stiffness.fem.reference import fe_pair
from gear_env.stiffness.potential_energy import clear_cache, potential_energy_mesh


def median_time(fn, repeat: int) -> float:
    """Median wall time of ``repeat`` calls, s (the standard library's timeit)."""
    return statistics.median(timeit.repeat(fn, number=1, repeat=repeat))


def main() -> None:
    p = gear_env.GearboxParams.paper()
    rng = np.random.default_rng(0)
    a = rng.standard_normal((2000, 2000)) + 2000 * np.eye(2000)
    b = rng.standard_normal(2000)
    ref = median_time(lambda: np.linalg.solve(a, b), 5)
    print(f"reference: dense LU solve, n = 2000: {ref * 1e3:.1f} ms")

    def curve() -> None:
        clear_cache()
        potential_energy_mesh(p)

    curve()
    t_curve = median_time(curve, 20)
    print(
        f"potential-energy curve: {t_curve * 1e3:.2f} ms (target 5 ms), {t_curve / ref:.2f} x ref"
    )

    def loaded() -> None:
        loaded_mesh.clear_cache()
        loaded_mesh.loaded_potential_energy_mesh(p)

    loaded()
    t_loaded = median_time(loaded, 20)
    print(
        f"curve at the operating load (potential_energy_wb): {t_loaded * 1e3:.2f} ms "
        f"(target 5 ms), {t_loaded / ref:.2f} x ref, {t_loaded / t_curve:.2f} x the curve above"
    )
    fe_pair(p, 0.8, "single")  # imports, gmsh start-up
    for pairs, position in (("single", 0.82), ("mesh", 0.3)):
        t = median_time(lambda pairs=pairs, position=position: fe_pair(p, position, pairs), 3)
        print(f"FE at position {position} ({pairs}): {t:.1f} s (target 60 s), {t / ref:.0f} x ref")


if __name__ == "__main__":
    main()
