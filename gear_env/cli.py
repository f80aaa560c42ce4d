"""The ``spurgear`` command line: one entry point, a subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["main"]


def _number(low: float | None = None, low_open: bool = False) -> Callable[[str], float]:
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


def _count(low: int) -> Callable[[str], int]:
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


def _params(args: argparse.Namespace):
    from gear_env.model.params import GearboxParams

    if args.params is not None:
        return GearboxParams.load(args.params)
    p = GearboxParams.paper()
    return p.balanced() if args.preset == "balanced" else p


def _check_out(args: argparse.Namespace, command: str) -> None:
    """Refuse an unusable ``--out`` before any work (checked again when writing)."""
    if args.out is not None:
        from gear_env.support.atomic import prepare_output

        prepare_output(args.out, command, replace=args.overwrite)


def _add_params_options(parser: argparse.ArgumentParser) -> None:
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


def _add_fault_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--crack-depth", type=_number(0.0), help="root crack of pinion tooth 0, mm"
    )
    parser.add_argument(
        "--crack-angle", type=_number(), default=45.0, help="crack to centre line, deg (45)"
    )
    parser.add_argument(
        "--spall-length", type=_number(0.0), help="spall on pinion tooth 0: profile, mm"
    )
    parser.add_argument("--spall-width", type=_number(0.0), help="spall across the face, mm")
    parser.add_argument(
        "--spall-centre", type=_number(0.0, True), help="spall centre radius, mm (pitch)"
    )


def _cmd_simulate(args: argparse.Namespace) -> int:
    from gear_env.dynamics.simulation import simulate

    _check_out(args, "simulate")
    p = _params(args)
    sim = simulate(
        p,
        contact_ratio=args.contact_ratio,
        mesh_frequency=args.mesh_frequency,
        duration=args.duration,
        samples_per_mesh=args.samples_per_mesh,
        mesh=args.mesh,
        n_harmonics=args.n_harmonics,
        fault=_fault(args, args.mesh),
        method=args.method,
    )
    metrics = sim.metrics()
    width = max(map(len, metrics))
    for key, value in metrics.items():
        print(f"{key:<{width}}  {value:.6g}")
    if args.out is not None:
        out = sim.save(args.out, overwrite=args.overwrite, plot=True)
        print(f"wrote {out}")
    return 0


def _fault(args: argparse.Namespace, mesh: str):
    """The pinion tooth fault of the options, or None (mm and degrees in)."""
    from gear_env.stiffness.faults import RootCrack, Spall

    crack = args.crack_depth is not None
    spall = args.spall_length is not None or args.spall_width is not None
    if crack and spall:
        raise ValueError("give a crack (--crack-depth) or a spall (--spall-*), not both")
    if mesh != "potential_energy" and (crack or spall):
        raise ValueError("tooth faults need --mesh potential_energy")
    if crack:
        return RootCrack(args.crack_depth * 1e-3, args.crack_angle)
    if spall:
        if args.spall_length is None or args.spall_width is None:
            raise ValueError("a spall needs both --spall-length and --spall-width")
        centre = None if args.spall_centre is None else args.spall_centre * 1e-3
        return Spall(args.spall_length * 1e-3, args.spall_width * 1e-3, centre)
    return None


def _cmd_stiffness(args: argparse.Namespace) -> int:
    from gear_env.stiffness.potential_energy import potential_energy_mesh
    from gear_env.study.geometric import curve_tables, geometry_for_contact_ratio
    from gear_env.study.report_io import pyplot, write_csv

    _check_out(args, "stiffness")
    p = _params(args)
    if args.contact_ratio is not None:
        p = geometry_for_contact_ratio(p, args.contact_ratio)
    fault = _fault(args, "potential_energy")
    mesh = potential_energy_mesh(p, fault)
    mesh_rows, pair_rows = curve_tables(p, fault)
    pair_k = [r["k_pair"] for r in pair_rows]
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
    }
    for key, value in lines.items():
        text = " ".join(f"{v:.6g}" for v in value) if isinstance(value, tuple) else f"{value:.6g}"
        print(f"{key:<30}{text}")
    if args.out is not None:
        from gear_env.support.atomic import atomic_directory

        plt = pyplot()
        with atomic_directory(args.out, replace=args.overwrite, command="stiffness") as out:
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
        print(f"wrote {args.out}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    from gear_env.study.report import reproduce

    t0 = time.perf_counter()
    out = reproduce(
        args.out, duration=args.duration, jobs=args.jobs, quiet=args.quiet, force=args.force
    )
    if not args.quiet:
        print(f"wrote {out / 'report.md'} in {time.perf_counter() - t0:.1f} s")
    return 0


def _cmd_modal(args: argparse.Namespace) -> int:
    import csv

    import numpy as np

    from baselines.figures import campbell_figure, frequency_response_figure, stability_figure
    from baselines.linear import modal_analysis

    _check_out(args, "modal")
    p = _params(args)
    m = modal_analysis(p, args.contact_ratio)
    rows = m.table()
    print(f"{'f_n [Hz]':>12} {'f_d [Hz]':>12} {'zeta':>8}  {'kind':<12} dominant DOF")
    for r in rows:
        print(
            f"{r['natural_frequency_hz']:12.5g} {r['damped_frequency_hz']:12.5g} "
            f"{r['damping_ratio']:8.4f}  {r['kind']:<12} {r['dominant_dof']}"
        )
    if args.out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from gear_env.support.atomic import atomic_directory

        with atomic_directory(args.out, replace=args.overwrite, command="modal") as out:
            with (out / "modal.csv").open("w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
                w.writeheader()
                w.writerows(rows)
            fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
            m.plot_shapes(ax)
            ax.set_title(f"Mode shapes, averaged model, eps = {args.contact_ratio:g}")
            fig.savefig(out / "mode_shapes.png", dpi=110)
            plt.close(fig)
            frequency_response_figure(p, args.contact_ratio, out / "frequency_response.png")
            campbell_figure(p, out / "campbell.png")
            grid = stability_figure(
                p,
                out / "floquet_stability.png",
                np.linspace(1.6456, 2.1256, 25),
                np.linspace(200.0, 2000.0, 19),
            )
        out = args.out
        print(f"largest elastic Floquet multiplier over the chart: {grid.max():.4f}")
        print(f"wrote {out}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from baselines.controllers import POLICIES, make_policy
    from baselines.evaluate import RANDOM_OPERATING_POINTS, evaluate, write_table

    if Path(args.policy).is_dir():
        from agents.evaluate import evaluate_run

        path = evaluate_run(args.policy, episodes=args.episodes, seed=args.seed)
        print(path.read_text())
        print(f"wrote {path}")
        return 0
    if args.policy not in (*POLICIES, "all"):
        raise ValueError(
            f"policy must be a run directory or one of {', '.join(POLICIES)}, all; "
            f"got {args.policy!r}"
        )
    names = list(POLICIES) if args.policy == "all" else [args.policy]
    env_kwargs = dict(RANDOM_OPERATING_POINTS) if args.random_operating_points else {}
    fault = _fault(args, args.mesh)
    if args.mesh != "rectangular":
        env_kwargs["mesh"] = args.mesh
    if fault is not None:
        env_kwargs["fault"] = fault
    results = []
    for name in names:
        r = evaluate(
            make_policy(name),
            episodes=args.episodes,
            seed=args.seed,
            env_kwargs=env_kwargs,
            max_episode_steps=args.steps,
        )
        results.append(r)
        print(
            f"{r.policy:>14}: return {r.mean_return:9.1f} +- {r.return_ci95:6.1f}, "
            f"{r.reduction_db:6.2f} dB, |a| {r.mean_abs_action:.3f}, "
            f"saturated {100 * r.saturated_fraction:.1f}%"
        )
    tag = "_random" if args.random_operating_points else ""
    if args.mesh != "rectangular":
        tag += "_geometric"
    if fault is not None:
        tag += f"_{type(fault).__name__.lower()}"
    note = f"Environment: SpurGear-v0 with {env_kwargs}" if env_kwargs else ""
    path = write_table(results, args.out, f"evaluate_{args.policy}{tag}_seed{args.seed}", note)
    print(f"wrote {path}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from agents.train import train

    run = train(
        algo=args.algo,
        action_mode=args.action_mode,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        out=args.out,
        config=args.config,
        resume=args.resume,
        progress_bar=not args.quiet and sys.stderr.isatty(),
    )
    print(f"wrote {run}")
    return 0


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spurgear", description="Spur gearbox dynamics with time-varying mesh stiffness."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="one run: metrics, and with --out signals and plots")
    _add_params_options(sim)
    sim.add_argument("--contact-ratio", type=_number(), help="default: from the geometry")
    sim.add_argument(
        "--mesh-frequency", type=_number(0.0, True), help="Hz; default the params' (570)"
    )
    sim.add_argument("--duration", type=_number(0.0, True), default=1.0, help="s (default 1)")
    sim.add_argument("--samples-per-mesh", type=_count(2), default=64)
    sim.add_argument(
        "--mesh",
        choices=("rectangular", "fourier", "potential_energy"),
        default="rectangular",
        help="eq. 17, eq. 18, or the stiffness from the tooth geometry (its own eps)",
    )
    sim.add_argument("--n-harmonics", type=_count(1), default=20, help="Fourier model only")
    _add_fault_options(sim)
    sim.add_argument("--method", choices=("exact", "bdf", "radau", "lsoda"), default="exact")
    sim.add_argument("--out", type=Path, help="directory to write (refused if it exists)")
    sim.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    sim.set_defaults(func=_cmd_simulate)

    stf = sub.add_parser(
        "stiffness", help="mesh stiffness from the tooth geometry: figures and tables"
    )
    _add_params_options(stf)
    stf.add_argument(
        "--contact-ratio",
        type=_number(),
        help="set equal addenda for this eps (dedendum h_a + 0.25); default the params'",
    )
    _add_fault_options(stf)
    stf.add_argument("--out", type=Path, help="write CSV tables, params and a figure here")
    stf.add_argument("--overwrite", action="store_true")
    stf.set_defaults(func=_cmd_stiffness)

    rep = sub.add_parser(
        "reproduce", help="the seed's contact-ratio study: figures, tables and report.md"
    )
    rep.add_argument("--out", type=Path, default=Path("runs/paper"), help="default runs/paper")
    rep.add_argument(
        "--duration", type=_number(0.0, True), default=1.0, help="s per seed run (default 1)"
    )
    rep.add_argument("--jobs", type=_count(1), default=None, help="processes (default: all cores)")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument(
        "--force", action="store_true", help="replace --out if it exists (else refused)"
    )
    rep.set_defaults(func=_cmd_reproduce)

    mod = sub.add_parser("modal", help="linearised modal analysis (baselines)")
    _add_params_options(mod)
    mod.add_argument("--contact-ratio", type=_number(), default=1.6456)
    mod.add_argument("--out", type=Path, help="write modal.csv and figures here")
    mod.add_argument("--overwrite", action="store_true")
    mod.set_defaults(func=_cmd_modal)

    tr = sub.add_parser("train", help="train a Stable-Baselines3 agent (agents)")
    tr.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    tr.add_argument("--action-mode", choices=("torque", "contact_ratio"), default="torque")
    tr.add_argument("--timesteps", type=_count(1), help="default: the hyperparameter file's")
    tr.add_argument("--n-envs", type=_count(1), help="default: the hyperparameter file's")
    tr.add_argument("--seed", type=_count(0), default=0)
    tr.add_argument("--out", type=Path, default=Path("runs/agent"))
    tr.add_argument("--config", type=Path, help="rl-zoo3-format YAML (default: shipped)")
    tr.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("evaluate", help="the evaluation protocol for a controller")
    ev.add_argument(
        "policy",
        help="a baseline (zero, lqr, feedforward, periodic-lqr), all of them, or a "
        "spurgear train run directory (evaluated beside every baseline)",
    )
    ev.add_argument(
        "--episodes", type=_count(2), default=10, help="episodes (at least 2: the CI needs two)"
    )
    ev.add_argument("--seed", type=_count(0), default=0, help="first seed, >= 0")
    ev.add_argument("--steps", type=_count(1), default=None, help="episode length (default 2048)")
    ev.add_argument(
        "--random-operating-points",
        action="store_true",
        help="draw each episode's mesh frequency (400-900 Hz), load (20-40 N m) and "
        "contact ratio (1.6-1.95) from its seed",
    )
    ev.add_argument(
        "--mesh",
        choices=("rectangular", "potential_energy"),
        default="rectangular",
        help="the environment's mesh stiffness (baselines only)",
    )
    _add_fault_options(ev)
    ev.add_argument("--out", type=Path, default=Path("runs/evaluate"))
    ev.set_defaults(func=_cmd_evaluate)
    return parser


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
    if isinstance(exc, ValueError):
        return str(exc)
    return None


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
