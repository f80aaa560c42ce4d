"""The ``spurgear`` command line: one entry point, a subcommand per job.

This module holds the physics and study commands (``simulate``, ``stiffness``,
``reproduce``) and the helpers every command shares. The layers above add their own
through the ``spurgear.commands`` entry-point group (``baselines.cli``: ``modal``,
``evaluate``; ``agents.cli``: ``train``), so that this package never imports them: a
layer that is not installed (no ``control`` or ``torch``) leaves its commands out, and
says which extra brings them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gear_env.support.validation import InputError

__all__ = [
    "add_executor_options",
    "add_fault_options",
    "add_params_options",
    "check_out",
    "check_time",
    "count",
    "fault_from_args",
    "main",
    "number",
    "params_from_args",
]

#: Entry-point group of the layers' subcommands: ``add_commands(subparsers)``.
COMMAND_GROUP = "spurgear.commands"
#: Extras that bring each optional dependency (for the message of a missing one).
EXTRAS = {
    "control": "control",
    "torch": "agents",
    "stable_baselines3": "agents",
    "yaml": "agents",
    "tensorboard": "agents",
    "rich": "agents",
    "ray": "distributed",
    "optuna": "distributed",
    "gmsh": "fem",
    "skfem": "fem",
}


def number(low: float | None = None, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite float (>= low, or > low if ``low_open``)."""

    def parse(text: str) -> float:
        from gear_env.support.validation import real_number

        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        try:
            return real_number("the value", value, low=low, low_open=low_open)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(
                str(exc).replace("the value must be", "must be")
            ) from None

    return parse


def count(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (``1e5`` is accepted when it is whole)."""

    def parse(text: str) -> int:
        try:
            value = float(text) if any(c in text for c in ".eE") else int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if isinstance(value, float) and not (value.is_integer() and abs(value) < 2**63):
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}")
        if int(value) < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {text}")
        return int(value)

    return parse


def params_from_args(args: argparse.Namespace):
    from gear_env.model.params import GearboxParams

    if args.params is not None:
        return GearboxParams.load(args.params)
    p = GearboxParams.paper()
    return p.balanced() if args.preset == "balanced" else p


def check_time(command: str, seconds: float, what: str, hint: str = "") -> None:
    """Refuse a request estimated beyond the time budget; say the estimate of a long one.

    ``seconds`` is a lower bound of the wall time (:mod:`gear_env.support.budget`).
    """
    from gear_env.support.budget import check_time as check
    from gear_env.support.budget import describe_seconds

    check(seconds, what, hint)
    if seconds > 60.0:
        print(f"spurgear {command}: {what}: at least {describe_seconds(seconds)}", file=sys.stderr)


def check_out(args: argparse.Namespace, command: str) -> None:
    """Refuse an unusable ``--out`` before any work (checked again when writing)."""
    if args.out is not None:
        from gear_env.support.atomic import prepare_output

        prepare_output(args.out, command, replace=args.force)


def add_params_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--preset",
        choices=("paper", "balanced"),
        default="balanced",
        help="Table 1 literal (M2 = 48.8 N m, the train decelerates) or balanced "
        "(M2 = M1 Rb2/Rb1); default balanced",
    )
    parser.add_argument(
        "--params", type=Path, help="TOML file of GearboxParams, used as is (overrides --preset)"
    )


def add_executor_options(parser: argparse.ArgumentParser, default: str | None) -> None:
    """``--executor`` and ``--address`` (see :mod:`gear_env.study.executors`)."""
    from gear_env.study.executors import EXECUTORS

    said = default or "ray if installed, else local"
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=default,
        help=f"where the tasks run: local (this process), processes (a pool of --jobs), "
        f"ray (an in-process Ray instance, or the cluster of --address); default {said}",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster to run on (ray://HOST:10001 or HOST:6379); default RAY_ADDRESS, "
        "else a new in-process instance",
    )


def add_fault_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--crack-depth", type=number(0.0), help="root crack of pinion tooth 0, mm")
    parser.add_argument(
        "--crack-angle", type=number(), default=45.0, help="crack to centre line, deg (45)"
    )
    parser.add_argument(
        "--spall-length", type=number(0.0), help="spall on pinion tooth 0: profile, mm"
    )
    parser.add_argument("--spall-width", type=number(0.0), help="spall across the face, mm")
    parser.add_argument(
        "--spall-centre", type=number(0.0, True), help="spall centre radius, mm (pitch)"
    )


def _cmd_simulate(args: argparse.Namespace) -> int:
    from gear_env.dynamics.simulation import simulate

    check_out(args, "simulate")
    p = params_from_args(args)
    sim = simulate(
        p,
        contact_ratio=args.contact_ratio,
        mesh_frequency=args.mesh_frequency,
        duration=args.duration,
        samples_per_mesh=args.samples_per_mesh,
        mesh=args.mesh,
        n_harmonics=args.n_harmonics,
        fault=fault_from_args(args, args.mesh),
        method=args.method,
    )
    metrics = sim.metrics()
    width = max(map(len, metrics))
    for key, value in metrics.items():
        print(f"{key:<{width}}  {value:.6g}")
    if args.out is not None:
        out = sim.save(args.out, overwrite=args.force, plot=True)
        print(f"wrote {out}")
    return 0


def fault_from_args(args: argparse.Namespace, mesh: str):
    """The pinion tooth fault of the options, or None (mm and degrees in)."""
    from gear_env.stiffness.faults import RootCrack, Spall
    from gear_env.stiffness.registry import mesh_names

    crack = args.crack_depth is not None
    spall = args.spall_length is not None or args.spall_width is not None
    if crack and spall:
        raise InputError("give a crack (--crack-depth) or a spall (--spall-*), not both")
    if mesh not in mesh_names(fault=True) and (crack or spall):
        raise InputError("tooth faults need --mesh potential_energy")
    if crack:
        return RootCrack(args.crack_depth * 1e-3, args.crack_angle)
    if spall:
        if args.spall_length is None or args.spall_width is None:
            raise InputError("a spall needs both --spall-length and --spall-width")
        centre = None if args.spall_centre is None else args.spall_centre * 1e-3
        return Spall(args.spall_length * 1e-3, args.spall_width * 1e-3, centre)
    return None


def _cmd_stiffness(args: argparse.Namespace) -> int:
    from gear_env.stiffness.iso6336 import iso_6336_stiffness
    from gear_env.stiffness.potential_energy import potential_energy_mesh
    from gear_env.study.geometric import curve_tables, geometry_for_contact_ratio
    from gear_env.study.report_io import write_csv
    from gear_env.support.plotting import pyplot

    check_out(args, "stiffness")
    p = params_from_args(args)
    mesh_name = "potential_energy" if args.root == "generated" else "potential_energy_radial"
    if args.contact_ratio is not None:
        p = geometry_for_contact_ratio(p, args.contact_ratio, mesh=mesh_name)
    fault = fault_from_args(args, mesh_name)
    if args.fe:
        if fault is not None:
            raise InputError("--fe models healthy teeth: drop the fault options")
        if args.root != "generated":
            raise InputError("--fe meshes the generated tooth form: drop --root radial")
        import gmsh  # noqa: F401  (the [fem] extra, before any work)
        import skfem  # noqa: F401

        _check_fe_memory(args, p)
    mesh = potential_energy_mesh(p, fault, root=args.root)
    mesh_rows, pair_rows = curve_tables(p, fault, root=args.root)
    pair_k = [r["k_pair"] for r in pair_rows]
    iso = iso_6336_stiffness(p)
    lines = {
        "contact_ratio": mesh.contact_ratio,
        "addendum_coefficients": (p.pinion_addendum_coefficient, p.gear_addendum_coefficient),
        "dedendum_coefficient": p.dedendum_coefficient,
        "period_mesh_periods": mesh.period,
        "k_min_N_per_m": mesh.k_min,
        "k_max_N_per_m": mesh.k_max,
        "k_mean_N_per_m": mesh.mean,
        "single_pair_min_max_N_per_m": (min(pair_k), max(pair_k)),
        "harmonics_1_5_N_per_m": tuple(mesh.harmonic_amplitudes(5)),
        "iso_6336_c_single_c_gamma": (iso.single, iso.mesh),
        "ratio_to_iso_single_mean": (max(pair_k) / iso.single, mesh.mean / iso.mesh),
        "iso_line_load_N_per_mm": iso.line_load,
        "iso_at_load_c_single_c_gamma": (iso.single_at_load, iso.mesh_at_load),
    }
    if args.root == "generated":
        from gear_env.stiffness.loaded_mesh import loaded_potential_energy_mesh

        loaded = loaded_potential_energy_mesh(p, fault)
        lines["wb_k_min_max_mean_N_per_m"] = (loaded.k_min, loaded.k_max, loaded.mean)
    for key, value in lines.items():
        text = " ".join(f"{v:.6g}" for v in value) if isinstance(value, tuple) else f"{value:.6g}"
        print(f"{key:<30}{text}")
    fe = _fe_study(args, p) if args.fe else None
    if args.out is not None:
        from gear_env.support.atomic import atomic_directory

        plt = pyplot()
        with atomic_directory(args.out, replace=args.force, command="stiffness") as out:
            write_csv(out / "mesh_stiffness.csv", mesh_rows)
            write_csv(out / "single_pair.csv", pair_rows)
            p.save(out / "params.toml")
            fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
            ax1.plot([r["phase"] for r in mesh_rows], [r["k"] / 1e8 for r in mesh_rows])
            ax1.set_xlabel("phase [mesh periods]")
            ax1.set_ylabel("k [1e8 N/m]")
            ax1.set_title(f"mesh stiffness from the geometry, eps = {mesh.contact_ratio:.4f}")
            ax2.plot([r["position"] for r in pair_rows], [k / 1e8 for k in pair_k])
            ax2.set_xlabel("contact position [base pitches from the start of contact]")
            ax2.set_ylabel("single pair k [1e8 N/m]")
            fig.savefig(out / "stiffness.png", dpi=110)
            plt.close(fig)
            if fe is not None:
                from gear_env.stiffness.fem.figures import fe_figure

                write_csv(out / "fe_single_pair.csv", fe["single"])
                write_csv(out / "fe_mesh.csv", fe["mean"].rows)
                write_csv(out / "fe_convergence.csv", fe["convergence_rows"])
                fe_figure(fe["single"], fe["mean"], out / "fe_stiffness.png")
        print(f"wrote {args.out}")
    return 0


def _check_fe_memory(args: argparse.Namespace, p) -> None:
    """Refuse an FE study that cannot fit, before any work: the largest body at the
    convergence check's finer sizes beside one at the default sizes, and ``--jobs``
    positions at once."""
    from dataclasses import replace

    from gear_env.stiffness.fem.reference import FESettings, fe_bytes, gear_bodies
    from gear_env.support.memory import check_memory

    settings = replace(FESettings(), refine=args.fe_refine)
    finer = replace(settings, refine=2.0 * args.fe_refine)
    largest = max(gear_bodies(p), key=lambda b: fe_bytes(b, settings))
    check_memory(
        fe_bytes(largest, finer) + (min(args.jobs, 2) - 1) * fe_bytes(largest, settings),
        f"spurgear stiffness --fe --fe-refine {args.fe_refine:g} --jobs {args.jobs}",
        "a smaller --fe-refine or fewer --jobs",
    )
    check_memory(
        args.jobs * fe_bytes(largest, settings),
        f"{args.jobs} FE positions at once",
        "fewer --jobs",
    )


def _fe_study(args: argparse.Namespace, p) -> dict:
    """``spurgear stiffness --fe``: the FE reference beside the potential-energy model."""
    from dataclasses import replace

    from gear_env.stiffness.fem.comparison import convergence, mesh_mean, single_pair_table
    from gear_env.stiffness.fem.reference import FESettings, mesh_force
    from gear_env.stiffness.fem.report import convergence_rows, fe_lines

    settings = replace(FESettings(), refine=args.fe_refine)
    print(
        f"\nFE reference (gmsh + scikit-fem, P2, bores clamped, Hertzian strip of "
        f"{mesh_force(p):.1f} N), element sizes / {args.fe_refine:g}:"
    )
    single = single_pair_table(p, settings=settings, jobs=args.jobs)
    mean = mesh_mean(p, settings=settings, jobs=args.jobs)
    study = convergence(
        p, refines=(args.fe_refine, 2.0 * args.fe_refine), settings=settings, jobs=args.jobs
    )
    for line in fe_lines(single, mean, study):
        print(line)
    return {"single": single, "mean": mean, "convergence_rows": convergence_rows(study)}


def _cmd_fe_validation(args: argparse.Namespace) -> int:
    """``spurgear fe-validation``: the FE reference on the validation geometries."""
    from dataclasses import replace

    from gear_env.study.stiffness_validation import (
        BODY_SIZE,
        GEOMETRIES,
        geometry_params,
        run_fe_validation,
    )

    names = list(GEOMETRIES) if args.geometries is None else args.geometries.split(",")
    params = [geometry_params(n) for n in names]
    import gmsh  # noqa: F401  (the [fem] extra, before any work)
    import skfem  # noqa: F401

    from gear_env.stiffness.fem.reference import FESettings, fe_bytes, gear_bodies
    from gear_env.support.memory import check_memory

    finer = replace(FESettings(), body_size=BODY_SIZE, refine=2.0 * args.fe_refine)
    largest = max(fe_bytes(b, finer) for p in params for b in gear_bodies(p))
    check_memory(
        args.jobs * largest,
        f"spurgear fe-validation --fe-refine {args.fe_refine:g} --jobs {args.jobs}",
        "a smaller --fe-refine or fewer --jobs",
    )
    out = run_fe_validation(args.out, names, args.fe_refine, args.jobs, args.force)
    print(f"wrote {out}")
    return 0


def _cmd_fe_rim(args: argparse.Namespace) -> int:
    """``spurgear fe-rim``: the FE calibration of the thin-rim foundation factor."""
    from dataclasses import replace

    from gear_env.study.rim_calibration import (
        BORE_RATIOS,
        CALIBRATION_TEETH,
        HELD_OUT_TEETH,
        run_rim_calibration,
    )

    teeth = CALIBRATION_TEETH if args.teeth is None else _teeth_list("--teeth", args.teeth)
    held = HELD_OUT_TEETH if args.held_out is None else _teeth_list("--held-out", args.held_out)
    ratios = BORE_RATIOS if args.bore_ratios is None else _number_list(args.bore_ratios)
    import gmsh  # noqa: F401  (the [fem] extra, before any work)
    import skfem  # noqa: F401

    from gear_env.model.params import GearboxParams
    from gear_env.stiffness.fem.reference import FESettings, fe_bytes, gear_bodies
    from gear_env.stiffness.potential_energy import tooth_profiles
    from gear_env.support.memory import check_memory

    coarse = replace(FESettings(), body_size=1.0, refine=args.fe_refine)
    finer = replace(coarse, refine=2.0 * args.fe_refine)
    largest = 0.0
    for z in (*teeth, *held):
        p = GearboxParams.paper().replace(pinion_teeth=z)
        root = tooth_profiles(p)[0].root_radius
        for ratio, s in ((max(ratios), coarse), (min(ratios), finer)):
            body = gear_bodies(p.replace(pinion_bore_radius=root / ratio))[0]
            largest = max(largest, fe_bytes(body, s, 1))
    check_memory(
        args.jobs * largest,
        f"spurgear fe-rim --fe-refine {args.fe_refine:g} --jobs {args.jobs}",
        "a smaller --fe-refine or fewer --jobs",
    )
    out = run_rim_calibration(
        args.out, teeth, held, ratios, refine=args.fe_refine, jobs=args.jobs, force=args.force
    )
    print(f"wrote {out}")
    return 0


def _number_list(text: str) -> tuple[float, ...]:
    """Comma-separated r_f / r_bore of ``--bore-ratios``."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--bore-ratios takes comma-separated numbers, got {text!r}") from None


def _teeth_list(flag: str, text: str) -> tuple[int, ...]:
    """Comma-separated tooth counts of ``flag``."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{flag} takes comma-separated tooth counts, got {text!r}") from None
    if any(v < 12 for v in values):
        raise InputError(f"{flag}: tooth counts below 12 are not generated, got {text!r}")
    return values


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from gear_env.study.report import reproduce

    t0 = time.perf_counter()
    out = reproduce(
        args.out,
        duration=args.duration,
        jobs=args.jobs,
        quiet=args.quiet,
        force=args.force,
        executor=args.executor,
        address=args.address,
    )
    if not args.quiet:
        print(f"wrote {out / 'report.md'} in {time.perf_counter() - t0:.1f} s")
    return 0


def _cmd_speed_sweep(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from gear_env.stiffness.transmission_error import TipRelief
    from gear_env.study.frequency_response import plot_speed_sweep, speed_sweep
    from gear_env.study.report_io import write_csv
    from gear_env.support.atomic import atomic_directory, prepare_output

    prepare_output(args.out, "speed-sweep", replace=args.force)
    p = params_from_args(args)
    if args.load is not None:
        p = p.at_load(args.load)
    for name in ("mesh_damping_factor", "bearing_damping", "coupling_damping"):
        if getattr(args, name) is not None:
            p = p.replace(**{name: getattr(args, name)})
    if not 0 < args.low < args.high:
        raise InputError(f"--low {args.low} must be below --high {args.high}")
    # Measured: 2.3 ms a point and mesh period (both sweeps, both directions).
    check_time(
        "speed-sweep",
        2e-3 * args.points * (args.settle + args.measure),
        f"--points {args.points} x {args.settle + args.measure} mesh periods",
        "fewer --points, or shorter --settle/--measure",
    )
    freqs = np.linspace(args.low, args.high, args.points)
    te = None
    if args.tip_relief > 0:
        pb = math.pi * p.module * math.cos(math.radians(p.pressure_angle_deg))
        te = TipRelief.for_params(
            p, args.tip_relief * 1e-6, args.relief_length * pb, args.contact_ratio
        )
    common = dict(settle=args.settle, measure=args.measure)
    rows = speed_sweep(p, freqs, args.contact_ratio, args.backlash * 1e-6, te, **common)
    linear = [
        r
        for r in speed_sweep(p, freqs, args.contact_ratio, 0.0, te, **common)
        if r["direction"] == "up"
    ]
    title = (
        f"eps {args.contact_ratio:g}, load {p.load_torque:g} N m, backlash {args.backlash:g} um, "
        f"tip relief {args.tip_relief:g} um over {args.relief_length:g} p_b, "
        f"mu {p.mesh_damping_factor:.3g} s"
        + ("" if args.bearing_damping is None else f",\nc_y {p.bearing_damping:g} N s/m")
        + ("" if args.coupling_damping is None else f", c_c {p.coupling_damping:g} N m s/rad")
    )
    with atomic_directory(args.out, replace=args.force, command="speed-sweep") as tmp:
        write_csv(tmp / "speed_sweep.csv", rows)
        write_csv(tmp / "linear.csv", linear)
        plot_speed_sweep(rows, linear, tmp / "speed_sweep.png", title)
        p.save(tmp / "params.toml")
    jumps = [
        (u["mesh_frequency"], u["y1_rms"], d["y1_rms"])
        for u in rows
        if u["direction"] == "up"
        for d in rows
        if d["direction"] == "down" and d["mesh_frequency"] == u["mesh_frequency"]
    ]
    worst = max(jumps, key=lambda j: abs(j[1] - j[2]))
    print(
        f"largest up/down difference: {worst[0]:.0f} Hz, y1 RMS {worst[1] * 1e9:.2f} nm up, "
        f"{worst[2] * 1e9:.2f} nm down"
    )
    print(f"wrote {args.out}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import os

    from gear_env.study.executors import make_executor, ray_available
    from gear_env.study.sweep_design import CATEGORICAL, DESIGNS, MODES, SweepSpec, parse_axis
    from gear_env.study.sweep_figures import check_heatmap, plot_heatmap
    from gear_env.study.sweep_run import (
        SPEC_FILE,
        check_target,
        load_spec,
        read_sweep,
        run_sweep,
    )

    options = {
        "design": args.design,
        "points": args.points,
        "seed": args.seed,
        "mode": args.mode,
        "duration": args.duration,
        "preset": args.preset,
        "mesh": args.mesh,
        "samples_per_mesh": args.samples_per_mesh,
        "batch_size": args.batch_size,
    }
    given = {k: v for k, v in options.items() if v is not None}
    if args.spec is not None:
        if args.axis or given:
            raise InputError("--spec gives the whole sweep: do not add --axis or design options")
        spec = load_spec(args.spec)
    elif args.axis:
        spec = SweepSpec(axes=tuple(parse_axis(a) for a in args.axis), **given)
    elif (args.out / SPEC_FILE).is_file():
        if given:
            raise InputError(f"resuming {args.out}: its {SPEC_FILE} gives the sweep; no options")
        spec = load_spec(args.out / SPEC_FILE)
    else:
        raise InputError(
            f"give the sweep with --axis NAME=LOW:HIGH:NUM (or --spec FILE.toml); "
            f"designs {', '.join(DESIGNS)}, modes {', '.join(MODES)}"
        )
    maps = args.heatmap or []
    numeric = [n for n in spec.names if n not in CATEGORICAL]
    if not maps and len(numeric) >= 2:
        maps = [f"{numeric[0]},{numeric[1]}"]
    figures = []
    for text in maps:
        parts = [t.strip() for t in text.split(",")]
        if len(parts) not in (2, 3):
            raise InputError(f"--heatmap is X,Y or X,Y,METRIC, got {text!r}")
        figures.append((*parts, "y1_rms")[:3])
        check_heatmap(spec, *figures[-1], reduce=args.reduce)  # before the sweep runs
    check_target(spec, args.out, force=args.force)  # and before Ray starts
    executor = args.executor
    if executor is None and (args.address or os.environ.get("RAY_ADDRESS")):
        executor = "ray"
    if executor is None:
        executor = "ray" if ray_available() else "local"
        if executor == "local" and not args.quiet:
            print(
                "spurgear sweep: Ray is not installed, running here "
                "(pip install 'gear_env[distributed]' for the ray executor)",
                file=sys.stderr,
            )
    say = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    with make_executor(executor, args.jobs, args.address) as pool:
        say(f"{spec.size} points in {spec.n_batches} tasks of {spec.batch} on {pool.describe()}")
        try:
            result = run_sweep(spec, args.out, pool, force=args.force, quiet=args.quiet, log=say)
        except KeyboardInterrupt:
            print(
                f"spurgear sweep: the batches written are kept in {args.out}; "
                "rerun the same command to resume",
                file=sys.stderr,
            )
            raise
    if result.computed:
        say(f"{result.computed} points in {result.seconds:.1f} s: {result.rate:.0f} points/s")
    # Only the columns the figures draw (a large sweep's every metric would not fit).
    needed = {name for figure in figures for name in figure}
    table = read_sweep(args.out, columns=needed) if figures else None
    for x, y, metric in figures:
        path = args.out / f"heatmap_{metric}_{x}_{y}.png"
        plot_heatmap(spec, table, x, y, metric, path, reduce=args.reduce)
        say(f"wrote {path}")
    print(f"wrote {args.out / 'sweep.parquet'}")
    return 0


def _add_fe_run_options(parser: argparse.ArgumentParser) -> None:
    """``--fe-refine`` and ``--jobs`` of the commands that run the FE reference."""
    parser.add_argument(
        "--fe-refine",
        type=number(low=0.0, low_open=True),
        default=1.0,
        help="divide the FE's element sizes by this (default 1; the check runs it and 2x)",
    )
    parser.add_argument(
        "--jobs", type=count(1), default=1, help="FE positions solved at once, one process each"
    )


def _build_parser() -> argparse.ArgumentParser:
    from gear_env.stiffness.registry import mesh_names

    parser = argparse.ArgumentParser(
        prog="spurgear", description="Spur gearbox dynamics with time-varying mesh stiffness."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="one run: metrics, and with --out signals and plots")
    add_params_options(sim)
    sim.add_argument("--contact-ratio", type=number(), help="default: from the geometry")
    sim.add_argument(
        "--mesh-frequency", type=number(0.0, True), help="Hz; default the params' (570)"
    )
    sim.add_argument("--duration", type=number(0.0, True), default=1.0, help="s (default 1)")
    sim.add_argument("--samples-per-mesh", type=count(2), default=64)
    sim.add_argument(
        "--mesh",
        choices=mesh_names(),
        default="rectangular",
        help="eq. 17, eq. 18, or the stiffness from the tooth geometry (its own eps)",
    )
    sim.add_argument("--n-harmonics", type=count(1), default=20, help="Fourier model only")
    add_fault_options(sim)
    sim.add_argument("--method", choices=("exact", "bdf", "radau", "lsoda"), default="exact")
    sim.add_argument("--out", type=Path, help="directory to write (refused if it exists)")
    sim.add_argument(
        "--force",
        "--overwrite",
        action="store_true",
        help="replace --out if it is a completed simulate run (--overwrite: the old name)",
    )
    sim.set_defaults(func=_cmd_simulate)

    stf = sub.add_parser(
        "stiffness", help="mesh stiffness from the tooth geometry: figures and tables"
    )
    add_params_options(stf)
    stf.add_argument(
        "--contact-ratio",
        type=number(),
        help="set equal addenda for this eps (dedendum h_a + 0.25); default the params'",
    )
    add_fault_options(stf)
    stf.add_argument(
        "--root",
        choices=("generated", "radial"),
        default="generated",
        help="tooth root: the rack-generated fillet (default) or the radial flank (release 0.1)",
    )
    stf.add_argument(
        "--fe",
        action="store_true",
        help="also the finite-element reference (needs gear_env[fem]): nine single-pair "
        "positions, the period's mean, a convergence check (docs/model.md)",
    )
    _add_fe_run_options(stf)
    stf.add_argument("--out", type=Path, help="write CSV tables, params and a figure here")
    stf.add_argument(
        "--force", "--overwrite", action="store_true", help="replace a completed run in --out"
    )
    stf.set_defaults(func=_cmd_stiffness)

    fev = sub.add_parser(
        "fe-validation",
        help="the FE reference on eight geometries beside the mesh-stiffness models "
        "(needs gear_env[fem]; docs/model.md)",
    )
    fev.add_argument("--out", type=Path, required=True, help="directory to write")
    fev.add_argument("--geometries", help="comma-separated names (default all; see docs/model.md)")
    _add_fe_run_options(fev)
    fev.add_argument(
        "--force", "--overwrite", action="store_true", help="replace a completed run in --out"
    )
    fev.set_defaults(func=_cmd_fe_validation)

    fer = sub.add_parser(
        "fe-rim",
        help="the FE calibration of the thin-rim factor on Sainsot's foundation term "
        "(needs gear_env[fem]; docs/model.md)",
    )
    fer.add_argument("--out", type=Path, required=True, help="directory to write")
    fer.add_argument("--teeth", help="comma-separated tooth counts to fit (default the six)")
    fer.add_argument("--held-out", help="comma-separated tooth counts to measure (default 50)")
    fer.add_argument(
        "--bore-ratios",
        help="comma-separated r_f / r_bore, 2 first (default 2 down to 1.1, eleven)",
    )
    _add_fe_run_options(fer)
    fer.add_argument(
        "--force", "--overwrite", action="store_true", help="replace a completed run in --out"
    )
    fer.set_defaults(func=_cmd_fe_rim)

    rep = sub.add_parser(
        "reproduce", help="the paper's contact-ratio study: figures, tables and report.md"
    )
    rep.add_argument("--out", type=Path, default=Path("runs/paper"), help="default runs/paper")
    rep.add_argument(
        "--duration",
        type=number(0.0, True),
        default=1.0,
        help="s per run of the paper's protocol (default 1)",
    )
    rep.add_argument("--jobs", type=count(1), default=None, help="processes (default: all cores)")
    add_executor_options(rep, default="processes")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument(
        "--force", action="store_true", help="replace --out if it exists (else refused)"
    )
    rep.set_defaults(func=_cmd_reproduce)
    _add_sweep_parser(sub)
    _add_speed_sweep_parser(sub)
    _add_layer_commands(sub)

    return parser


def _add_sweep_parser(sub: Any) -> None:
    from gear_env.stiffness.registry import mesh_names
    from gear_env.study.paper_runs import PRESETS
    from gear_env.study.sweep_design import DESIGNS, MODES
    from gear_env.study.sweep_figures import REDUCTIONS

    sw = sub.add_parser(
        "sweep",
        help="design-space sweep: every point's metrics in Parquet, resumable, local or on Ray",
        description="Evaluate the model over a grid or a random design of its parameters and "
        "contexts. Results go to OUT/sweep.parquet (parts while it runs); rerun the same "
        "command to resume. See docs/scale-out.md.",
    )
    sw.add_argument("--out", type=Path, required=True, help="the sweep directory")
    sw.add_argument(
        "--axis",
        action="append",
        metavar="NAME=SPEC",
        help="a swept quantity: NAME=LOW:HIGH:NUM (grid), NAME=LOW:HIGH (random), "
        "NAME=A,B,... (values); repeat per axis. Names: contact_ratio, mesh_frequency, "
        "load_torque, fault_kind, fault_size, mesh, or a GearboxParams field",
    )
    sw.add_argument("--spec", type=Path, help="the sweep as a TOML file (docs/scale-out.md)")
    sw.add_argument("--design", choices=DESIGNS, help="grid (default) or random")
    sw.add_argument("--points", type=count(1), help="points of a random design")
    sw.add_argument("--seed", type=count(0), help="seed of a random design (0)")
    sw.add_argument("--mode", choices=MODES, help="steady (periodic orbit, default) or transient")
    sw.add_argument("--duration", type=number(0.0, True), help="s per transient run (1)")
    sw.add_argument("--preset", choices=PRESETS, help="gearbox (default balanced)")
    sw.add_argument(
        "--mesh",
        choices=mesh_names(),
        help="stiffness model when mesh is not an axis (default rectangular)",
    )
    sw.add_argument("--samples-per-mesh", type=count(2), help="default 64")
    sw.add_argument("--batch-size", type=count(1), help="points per task (steady 256)")
    sw.add_argument("--jobs", type=count(1), help="workers on this machine (default: all cores)")
    add_executor_options(sw, default=None)
    sw.add_argument(
        "--heatmap",
        action="append",
        metavar="X,Y[,METRIC]",
        help="draw METRIC (default y1_rms) over two axes; repeatable (default: the first two)",
    )
    sw.add_argument("--reduce", choices=REDUCTIONS, default="max", help="over the other axes")
    sw.add_argument("--force", action="store_true", help="replace a sweep of another spec")
    sw.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    sw.set_defaults(func=_cmd_sweep)


def _add_speed_sweep_parser(sub: Any) -> None:
    ss = sub.add_parser(
        "speed-sweep",
        help="frequency response with backlash, swept up and down with the state carried over",
    )
    add_params_options(ss)
    ss.add_argument("--out", type=Path, required=True)
    ss.add_argument("--force", action="store_true", help="replace an earlier speed-sweep run")
    ss.add_argument("--contact-ratio", type=number(1.0), default=1.6)
    ss.add_argument("--load", type=number(0.0, True), help="load torque M2, N m (balanced)")
    ss.add_argument("--backlash", type=number(0.0), default=50.0, help="total, um (50)")
    ss.add_argument("--tip-relief", type=number(0.0), default=1.0, help="amplitude, um (1)")
    ss.add_argument(
        "--relief-length", type=number(0.0, True), default=0.8, help="base pitches (0.8)"
    )
    ss.add_argument("--mesh-damping-factor", type=number(0.0), help="mu of c = mu k, s")
    ss.add_argument(
        "--bearing-damping", type=number(0.0), help="c_y of both bearings, N s/m (Table 1's)"
    )
    ss.add_argument(
        "--coupling-damping", type=number(0.0), help="both couplings', N m s/rad (Table 1's)"
    )
    ss.add_argument("--low", type=number(0.0, True), default=2000.0, help="Hz")
    ss.add_argument("--high", type=number(0.0, True), default=5000.0, help="Hz")
    ss.add_argument("--points", type=count(2), default=61)
    ss.add_argument("--settle", type=count(1), default=150, help="mesh periods per point")
    ss.add_argument("--measure", type=count(1), default=50, help="mesh periods measured")
    ss.set_defaults(func=_cmd_speed_sweep)


def _add_layer_commands(sub: Any) -> None:
    """Load the subcommands of the installed layers (entry points, in layer order)."""
    from importlib.metadata import entry_points

    found = sorted(entry_points(group=COMMAND_GROUP), key=lambda e: (e.name, e.value))
    for ep in found:
        ep.load()(sub)


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every cleanup runs (exit status 143)."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def _user_error(exc: BaseException) -> str | None:
    """The one-line message of an error a user caused, or None for a programming error."""
    import tomllib

    if isinstance(exc, OSError) and not isinstance(exc, ValueError):
        if exc.filename is None:
            return None
        name = exc.filename if exc.filename2 is None else f"{exc.filename} -> {exc.filename2}"
        return f"{name}: {exc.strerror or exc}"
    if isinstance(exc, tomllib.TOMLDecodeError | UnicodeDecodeError):
        return f"not a valid TOML file: {exc}"
    if isinstance(exc, InputError):
        return str(exc)
    return None  # any other ValueError is a bug: its traceback is kept


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``spurgear``; returns the exit status.

    A mistake of the user's (bad value, file, key or path) ends in one line
    ``spurgear CMD: error: ...`` and status 2; Ctrl-C in ``spurgear CMD: interrupted`` and
    status 130, SIGTERM in status 143, after the cleanups (temporaries removed, worker
    processes stopped). Programming errors keep their traceback.
    """
    import signal
    import threading

    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error argparse has printed
        return exc.code if isinstance(exc.code, int) else 2
    func: Callable[[argparse.Namespace], int] = args.func
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    try:
        return func(args)
    except KeyboardInterrupt:
        print(f"spurgear {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"spurgear {args.command}: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except ModuleNotFoundError as exc:
        root = (exc.name or "").split(".")[0]
        if root not in EXTRAS:
            raise
        print(
            f"spurgear {args.command}: error: needs {root}: pip install "
            f"'gear_env[{EXTRAS[root]}]'",
            file=sys.stderr,
        )
        return 2
    except (ValueError, OSError) as exc:
        message = _user_error(exc)
        if message is None:
            raise
        print(f"spurgear {args.command}: error: {message}", file=sys.stderr)
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
