"""The ``spurgear`` subcommands of the baselines layer: ``modal`` and ``evaluate``.

Found by ``spurgear`` through the ``spurgear.commands`` entry point. A higher layer may
add what ``evaluate`` does with a run directory (:data:`RUN_EVALUATORS`: the agents).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gear_env.cli import (
    add_fault_options,
    add_params_options,
    check_out,
    check_time,
    count,
    fault_from_args,
    number,
    params_from_args,
)
from gear_env.stiffness.registry import mesh_names
from gear_env.support.atomic import OutputExistsError
from gear_env.support.validation import InputError

__all__ = ["RUN_EVALUATORS", "RUN_LOADERS", "add_commands"]

#: ``evaluate(run_dir, episodes, seed, trust, replace) -> table path`` for ``spurgear evaluate
#: RUN_DIR``, registered by the layers that train (the last one wins).
RUN_EVALUATORS: list[Callable[[Path, int, int, bool, bool], Path]] = []
#: ``load(run_dir, trust) -> policy`` for ``spurgear evaluate RUN_DIR --set ...``: a policy with
#: ``name``, ``env_id`` (its registered task) and ``env_kwargs`` (its own arguments),
#: registered by the layers that train (the last one wins).
RUN_LOADERS: list[Callable[[Path, bool], Any]] = []


#: File-name tags of the evaluated mesh models (others by their name): the default
#: geometric model keeps the name its tables have had.
_MESH_TAGS = {
    "rectangular": "",
    "potential_energy": "_geometric",
    "potential_energy_radial": "_geometric_radial",
}


def _cmd_modal(args: argparse.Namespace) -> int:
    import csv

    import numpy as np

    from baselines.figures import campbell_figure, frequency_response_figure, stability_figure
    from baselines.linear import modal_analysis

    check_out(args, "modal")
    p = params_from_args(args)
    m = modal_analysis(p, args.contact_ratio)
    rows = m.table()
    print(f"{'f_n [Hz]':>12} {'f_d [Hz]':>12} {'zeta':>8}  {'kind':<12} dominant DOF")
    for r in rows:
        print(
            f"{r['natural_frequency_hz']:12.5g} {r['damped_frequency_hz']:12.5g} "
            f"{r['damping_ratio']:8.4f}  {r['kind']:<12} {r['dominant_dof']}"
        )
    if args.out is not None:
        from gear_env.support.atomic import atomic_directory
        from gear_env.support.plotting import pyplot

        plt = pyplot()

        with atomic_directory(args.out, replace=args.force, command="modal") as out:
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


def _set_names(text: str) -> list[str]:
    from gear_env.envs.evaluation_sets import evaluation_set, evaluation_set_names

    # "all" keeps its meaning of release 0.1, the version-1 sets; "v2" is version 2's
    # unsealed sets (train and validation of each task, on their own tasks).
    groups = {"all": evaluation_set_names(version=1), "v2": evaluation_set_names(version=2)}
    names = list(groups[text]) if text in groups else text.split(",")
    for name in names:
        evaluation_set(name)  # an unknown name is refused before any work
    return names


def _cmd_evaluate_sets(args: argparse.Namespace) -> int:
    import dataclasses

    import gymnasium as gym

    from baselines.policies import KNOWN_POLICIES, make_policy
    from baselines.scores import (
        aggregate,
        reference_table,
        score_set,
        write_set_tables,
        write_summary,
    )
    from gear_env.envs.evaluation_sets import evaluation_set
    from gear_env.envs.registration import action_mode_of

    known = KNOWN_POLICIES
    if Path(args.policy).is_dir():
        return _evaluate_run_on_sets(args)
    if args.policy not in (*known, "all"):
        raise InputError(f"policy must be one of {', '.join(known)}, all; got {args.policy!r}")
    for flag in ("random_operating_points", "crack_depth", "spall_length"):
        if getattr(args, flag, None):
            raise InputError(f"--{flag.replace('_', '-')} does not combine with --set")
    if args.mesh != "rectangular":
        raise InputError("--mesh does not combine with --set (a set names its own mesh)")
    env_ids = args.env.split(",") if args.env else [None]
    for env_id in env_ids:
        if env_id is not None and env_id not in gym.registry:
            raise InputError(f"--env {env_id!r} is not a registered environment")
        if env_id is None:
            continue
        try:
            mode = action_mode_of(env_id)
        except KeyError:
            raise InputError(f"--env {env_id!r} is not a gear_env task") from None
        if mode != "torque":
            raise InputError(f"--env {env_id!r} is a design task: the sets score torque control")

    def placed(env_id: str | None, set_name: str) -> tuple[Any, Path]:
        s = evaluation_set(set_name)
        if env_id is not None and env_id != s.env_id:
            s = dataclasses.replace(s, env_id=env_id)
        return s, args.out if len(env_ids) == 1 else args.out / s.env_id

    tables = [args.out / "summary.md"]
    for env_id in env_ids:
        for set_name in _set_names(args.eval_set):
            s, out = placed(env_id, set_name)
            tables += [out / f"scores_{s.name}.md", out / f"reference_{s.name}.md"]
    _refuse_existing(tables, args.force)
    summary: dict[str, dict[str, dict[str, Any]]] = {}
    for env_id in env_ids:
        for set_name in _set_names(args.eval_set):
            s, out = placed(env_id, set_name)
            names = _set_baselines(s.env_id) if args.policy == "all" else [args.policy]
            refs = reference_table(s, steps=args.steps)
            scores = {n: score_set(make_policy(n), s, refs, steps=args.steps) for n in names}
            for name, items in scores.items():
                _print_score(s.env_id, set_name, name, items)
            note = f"Episodes of {args.steps} steps." if args.steps else ""
            path = write_set_tables(s, refs, scores, out, note, replace=args.force)
            print(f"wrote {path}")
            summary.setdefault(s.env_id, {})[set_name] = {
                name: aggregate(items) for name, items in scores.items()
            }
    path = write_summary(summary, args.out, replace=args.force)
    print(f"wrote {path}")
    return 0


def _evaluate_run_on_sets(args: argparse.Namespace) -> int:
    """A trained run's agent on the sets, placed on its own task, beside the baselines."""
    from baselines.policies import make_policy
    from baselines.scores import (
        reference_table,
        score_set,
        set_for_task,
        write_set_tables,
    )

    if not RUN_LOADERS:
        raise InputError(
            f"{args.policy} is a directory: evaluating a trained run needs the agents layer "
            "(pip install 'gear_env[agents]')"
        )
    agent = RUN_LOADERS[-1](Path(args.policy), args.trust)
    if args.env and args.env != agent.env_id:
        raise InputError(f"--env: the run was trained on {agent.env_id}; its sets run there")
    names = _set_baselines(agent.env_id)
    placed = [set_for_task(n, agent.env_id, agent.env_kwargs) for n in _set_names(args.eval_set)]
    files = [args.out / f"{k}_{s.name}.md" for s, _ in placed for k in ("scores", "reference")]
    _refuse_existing(files, args.force)
    for s, observation in placed:
        refs = reference_table(s, steps=args.steps)
        scores = {agent.name: score_set(agent, s, refs, args.steps, env_kwargs=observation)}
        scores |= {n: score_set(make_policy(n), s, refs, steps=args.steps) for n in names}
        _print_score(s.env_id, s.name, agent.name, scores[agent.name])
        note = f"Agent: {args.policy}." + (
            f" Episodes of {args.steps} steps." if args.steps else ""
        )
        path = write_set_tables(s, refs, scores, args.out, note, replace=args.force)
        print(f"wrote {path}")
    return 0


def _set_baselines(env_id: str) -> list[str]:
    """The baselines scored on a set on ``env_id``: all but the open loop (the score's 0),
    LQG only on the sensor task."""
    import gymnasium as gym

    from baselines.policies import ALL_POLICIES

    sensors = gym.spec(env_id).kwargs.get("observation") == "sensors"
    return [n for n in ALL_POLICIES if n != "zero" and (sensors or n != "lqg")]


def _print_score(env_id: str, set_name: str, name: str, items: list[Any]) -> None:
    from baselines.scores import aggregate

    agg = aggregate(items)
    print(
        f"{env_id} {set_name:>8} {name:>14}: score IQM {agg['score_iqm']:8.3f}, "
        f"{agg['reduction_db_iqm']:6.2f} dB (optimum "
        f"{agg['optimum_reduction_db_iqm']:.2f} dB), ended early "
        f"{agg['terminated']}/{agg['episodes']}"
    )


#: Seconds an episode of 2048 steps takes a classical controller at least (measured 0.1 s).
SECONDS_PER_EPISODE = 0.05


def _check_episodes(args: argparse.Namespace, policies: int) -> None:
    steps = args.steps or 2048
    check_time(
        "evaluate",
        SECONDS_PER_EPISODE * args.episodes * policies * steps / 2048,
        f"--episodes {args.episodes} of {steps} steps for {policies} policies",
        "fewer --episodes or --steps",
    )


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from baselines.controllers import POLICIES
    from baselines.evaluate import RANDOM_OPERATING_POINTS, evaluate, write_table
    from baselines.policies import ORACLES, make_policy

    if args.eval_set is not None:
        return _cmd_evaluate_sets(args)
    if Path(args.policy).is_dir():
        _check_episodes(args, 6)
        if not RUN_EVALUATORS:
            raise InputError(
                f"{args.policy} is a directory: evaluating a trained run needs the agents "
                "layer (pip install 'gear_env[agents]')"
            )
        run = Path(args.policy)
        _refuse_existing([run / "evaluation.md"], args.force)
        path = RUN_EVALUATORS[-1](run, args.episodes, args.seed, args.trust, args.force)
        print(path.read_text())
        print(f"wrote {path}")
        return 0
    if args.policy not in (*POLICIES, *ORACLES, "all"):
        raise InputError(
            f"policy must be a run directory or one of {', '.join((*POLICIES, *ORACLES))}, "
            f"all; got {args.policy!r}"
        )
    names = list(POLICIES) if args.policy == "all" else [args.policy]
    _check_episodes(args, len(names))
    env_kwargs = dict(RANDOM_OPERATING_POINTS) if args.random_operating_points else {}
    fault = fault_from_args(args, args.mesh)
    tag = "_random" if args.random_operating_points else ""
    tag += _MESH_TAGS.get(args.mesh, f"_{args.mesh}")
    if fault is not None:
        tag += f"_{type(fault).__name__.lower()}"
    table = f"evaluate_{args.policy}{tag}_seed{args.seed}"
    _refuse_existing([args.out / f"{table}.md"], args.force)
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
    note = f"Environment: SpurGear-v0 with {env_kwargs}" if env_kwargs else ""
    path = write_table(results, args.out, table, note, replace=args.force)
    print(f"wrote {path}")
    return 0


def _refuse_existing(paths: list[Path], force: bool) -> None:
    """Refuse, before any work, tables the command would replace without ``--force``."""
    found = [p for p in paths if p.exists()]
    if found and not force:
        raise OutputExistsError(
            f"{found[0]} exists: pass --force to replace it, or choose another --out"
        )


def add_commands(sub: Any) -> None:
    """Add ``modal`` and ``evaluate`` to the ``spurgear`` subparsers ``sub``."""
    mod = sub.add_parser("modal", help="linearised modal analysis (baselines)")
    add_params_options(mod)
    mod.add_argument("--contact-ratio", type=number(), default=1.6456)
    mod.add_argument("--out", type=Path, help="write modal.csv and figures here")
    mod.add_argument(
        "--force", "--overwrite", action="store_true", help="replace a completed run in --out"
    )
    mod.set_defaults(func=_cmd_modal)

    ev = sub.add_parser("evaluate", help="the evaluation protocol for a controller")
    ev.add_argument(
        "policy",
        help="a baseline (zero, lqr, feedforward, periodic-lqr, mpc, mpc-cost; with --set "
        "also lqg, fxlms, nominal-lqr), all of them, or a spurgear train run directory "
        "(evaluated beside every baseline)",
    )
    ev.add_argument(
        "--episodes", type=count(2), default=10, help="episodes (at least 2: the CI needs two)"
    )
    ev.add_argument("--seed", type=count(0), default=0, help="first seed, >= 0")
    ev.add_argument("--steps", type=count(1), default=None, help="episode length (default 2048)")
    ev.add_argument(
        "--random-operating-points",
        action="store_true",
        help="draw each episode's mesh frequency (400-900 Hz), load (20-40 N m) and "
        "contact ratio (1.6-1.95) from its seed",
    )
    ev.add_argument(
        "--mesh",
        choices=mesh_names(),
        default="rectangular",
        help="the environment's mesh stiffness (baselines only)",
    )
    add_fault_options(ev)
    ev.add_argument(
        "--set",
        dest="eval_set",
        help="score on frozen evaluation set(s) instead: version 1's nominal, train, "
        "heldout, faults (all: these four), version 2's TASK-train and TASK-validation "
        "(TASK benchmark, sensors or fault; v2: these six), comma-separated (normalised "
        "score: 0 open loop, 1 the periodic optimum); the sealed TASK-test sets are the "
        "report's",
    )
    ev.add_argument(
        "--env",
        help="with --set: score on these registered ids instead of the set's own "
        "(comma-separated; each gets a subfolder of --out when there are several)",
    )
    ev.add_argument("--out", type=Path, default=Path("runs/evaluate"))
    ev.add_argument(
        "--force", action="store_true", help="replace the tables this command wrote before"
    )
    ev.add_argument(
        "--trust",
        action="store_true",
        help="a run directory: read files only a pickle holds (older runs); they can run code",
    )
    ev.set_defaults(func=_cmd_evaluate)
