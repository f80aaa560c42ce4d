"""Benchmark: the potential-energy mesh stiffness, one curve and a 100-point sweep.

Targets: building the stiffness curve of one geometry under 50 ms (then
cached) and a 100-point addendum sweep (:func:`gear_env.study.geometric.stiffness_sweep`)
under 5 s, with the generated root fillet (the default) and with the radial flank.
Prints the times beside a reference measured in the same run, the cold build of the exact
maps of one mesh period for the rectangular model (64 samples), and their ratios.
Not a test: these machines are noisy, so nothing here asserts a time.

    .venv/bin/python benchmarks/bench_mesh_stiffness.py
"""

from __future__ import annotations

import statistics
import time

import gear_env
from gear_env.dynamics.propagation import period_maps
from gear_env.model.gearbox import GearboxModel
from gear_env.stiffness.potential_energy import MESH_ROOTS, clear_cache, potential_energy_mesh
from gear_env.stiffness.registry import RectangularMeshStiffness
from gear_env.study.geometric import geometric_contact_ratios, stiffness_sweep


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    p = gear_env.GearboxParams.paper().balanced()
    model = GearboxModel(p)
    rect = RectangularMeshStiffness(p.k_min, p.k_max, 1.6456)

    def reference() -> None:
        period_maps.cache_clear()
        period_maps(model, rect, 570.0, 64, 1)

    potential_energy_mesh(p)  # imports and first-call set-up
    ref = median_time(reference, 20)
    print(f"reference: maps of one mesh period, rectangular, 64 samples: {ref * 1e3:.2f} ms")
    for mesh, root in MESH_ROOTS.items():

        def one_curve(root=root) -> None:
            clear_cache()
            potential_energy_mesh(p, root=root)

        grid = geometric_contact_ratios(p, 100, mesh)

        def sweep(grid=grid, mesh=mesh) -> None:
            clear_cache()
            stiffness_sweep(p, grid, mesh=mesh)

        curve = median_time(one_curve, 20)
        cached = median_time(lambda root=root: potential_energy_mesh(p, root=root), 200)
        full = median_time(sweep, 3)
        print(f"{mesh} ({root} root):")
        print(
            f"  one stiffness curve (cold): {curve * 1e3:.2f} ms = {curve / ref:.2f}x reference "
            f"(target < 50 ms: {'met' if curve < 0.05 else 'MISSED'})"
        )
        print(f"  the same, cached: {cached * 1e6:.1f} us")
        print(
            f"  100-point addendum sweep: {full:.3f} s = {full / ref:.0f}x reference "
            f"(target < 5 s: {'met' if full < 5.0 else 'MISSED'})"
        )


if __name__ == "__main__":
    main()
