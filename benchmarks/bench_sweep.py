"""Benchmark: `spurgear sweep` points per second on this machine, local against Ray.

The same steady-state sweep (contact ratio x mesh frequency x load, ``--points`` points,
the paper's model) runs on each executor into a fresh directory: in this process
(``local``, the reference), on a pool of processes, and on an in-process Ray instance
with every core, at several batch sizes. Printed: points/s of each and its ratio to
``local`` measured in the same run (these machines are noisy: compare ratios, not
seconds), Ray's start-up time (paid once per command), and whether every executor
wrote the same table. ``--figure PATH`` draws the rates. Not a test: nothing asserts a
time.

    .venv/bin/python benchmarks/bench_sweep.py [--points 4000] [--figure FILE.png]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from gear_env.study.executors import LocalExecutor, ProcessExecutor, RayExecutor
from gear_env.study.sweep_design import SweepSpec, parse_axis
from gear_env.study.sweep_run import read_sweep, run_sweep


def spec(points: int, batch: int) -> SweepSpec:
    """About ``points`` grid points over (contact ratio, mesh frequency, load)."""
    n_load = 10
    n_f = 20
    n_eps = max(1, points // (n_load * n_f))
    return SweepSpec(
        axes=(
            parse_axis(f"contact_ratio=1.6:2.1:{n_eps}"),
            parse_axis(f"mesh_frequency=300:1200:{n_f}"),
            parse_axis(f"load_torque=15:45:{n_load}"),
        ),
        batch_size=batch,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=4000)
    ap.add_argument("--figure", type=Path)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    rows = []
    tables = []
    try:
        runs = [("local", 256, LocalExecutor), ("processes", 256, lambda: ProcessExecutor(cores))]
        for name, batch, make in runs:
            s = spec(args.points, batch)
            with make() as ex:
                r = run_sweep(s, tmp / f"{name}-{batch}", ex, quiet=True)
            rows.append((name, batch, r.rate))
            tables.append(read_sweep(r.path))
        t0 = time.perf_counter()
        with RayExecutor(cores) as ex:
            startup = time.perf_counter() - t0
            for batch in (16, 64, 256):
                s = spec(args.points, batch)
                r = run_sweep(s, tmp / f"ray-{batch}", ex, quiet=True)
                rows.append(("ray", batch, r.rate))
                tables.append(read_sweep(r.path))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n = spec(args.points, 1).size
    ref = rows[0][2]
    print(f"spurgear sweep, {n} steady-state points, {cores} cores")
    print(f"{'executor':<10} {'batch':>6} {'points/s':>10} {'x local':>8}")
    for name, batch, rate in rows:
        print(f"{name:<10} {batch:>6} {rate:>10.0f} {rate / ref:>8.2f}")
    print(f"Ray start-up (once per command): {startup:.1f} s")
    same = all(t.equals(tables[0]) for t in tables[1:])
    print(f"every executor wrote the same table: {same}")
    if args.figure is not None:
        from gear_env.support.plotting import pyplot, save_figure

        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.0, 3.4))
        labels = [f"{name}\nbatch {batch}" for name, batch, _ in rows]
        ax.bar(labels, [rate for *_, rate in rows], color="tab:blue")
        ax.axhline(ref * cores, color="grey", ls="--", lw=0.8, label=f"{cores} x local")
        ax.set_ylabel("points / s")
        ax.set_title(f"spurgear sweep, {n} steady-state points on {cores} cores", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        save_figure(fig, args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
