"""The ``spurgear`` subcommands of the agents layer: ``train``, ``tune``, ``benchmark``; and
run directories for ``spurgear evaluate``. Found by ``spurgear`` through the
``spurgear.commands`` entry point.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agents.config import ALGO_NAMES
from baselines.cli import RUN_EVALUATORS, RUN_LOADERS
from gear_env.cli import count
from gear_env.support.validation import InputError

__all__ = ["add_commands"]


def _cmd_train(args: argparse.Namespace) -> int:
    from agents.train import train

    run = train(
        algo=args.algo,
        action_mode=args.action_mode,
        env_id=args.env,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        out=args.out,
        config=args.config,
        resume=args.resume,
        eval_freq=args.eval_freq,
        progress_bar=not args.quiet and sys.stderr.isatty(),
        threads=args.threads,
        trust=args.trust,
        validation=args.validation,
    )
    print(f"wrote {run}")
    return 0


#: Seeds one ``tune seeds`` may ask for: each is a whole training run.
MAX_SEEDS = 10_000


def _seeds(text: str) -> list[int]:
    """``0,1,5`` or ``0:10`` (0 to 9): distinct integers >= 0, at most :data:`MAX_SEEDS`."""
    import argparse

    try:
        if ":" in text:
            low, high = (int(t) for t in text.split(":"))
            seeds: range | list[int] = range(low, high)
        else:
            seeds = [int(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds are A,B,C or LOW:HIGH, got {text!r}") from None
    if len(seeds) == 0:
        raise argparse.ArgumentTypeError(f"{text!r} names no seed (LOW:HIGH runs LOW..HIGH-1)")
    if len(seeds) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(
            f"{len(seeds):,} seeds, more than {MAX_SEEDS:,} training runs: ask for fewer"
        )
    if min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"seeds must be distinct integers >= 0, got {text!r}")
    return list(seeds)


def _cmd_tune(args: argparse.Namespace) -> int:
    from agents.tune import CONFIRM_SEEDS, confirm_search, run_trials
    from gear_env.support.validation import InputError

    if (args.kind == "confirm") != (args.search is not None):
        raise InputError("--search DIR goes with confirm, and confirm needs it")
    if args.kind == "seeds" and args.search_seed is not None:
        raise InputError("--search-seed goes with search: a seed grid proposes no settings")
    if args.kind == "confirm":
        given = [f for f, d in _SEARCH_OWN.items() if getattr(args, d) is not None]
        if given:
            raise InputError(
                f"confirm trains with the search's own settings: {', '.join(given)} "
                "is not one of its options"
            )
        rows = confirm_search(
            args.search,
            args.out,
            top=args.top,
            seeds=CONFIRM_SEEDS if args.seeds is None else args.seeds,
            jobs=args.jobs,
            address=args.address,
        )
        failed = [r for r in rows if r["error"]]
        print(f"wrote {args.out / 'summary.md'} ({len(rows)} runs, {len(failed)} failed)")
        return 1 if failed else 0
    rows = run_trials(
        args.kind,
        args.out,
        algo=args.algo or "ppo",
        action_mode=args.action_mode,
        env_id=args.env,
        seeds=[0] if args.seeds is None else args.seeds,
        trials=8 if args.trials is None else args.trials,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        config=args.config,
        eval_freq=args.eval_freq,
        grace_period=args.grace_period,
        jobs=args.jobs,
        address=args.address,
        search_seed=0 if args.search_seed is None else args.search_seed,
    )
    failed = [r for r in rows if r["error"]]
    print(f"wrote {args.out / 'summary.md'} ({len(rows)} trials, {len(failed)} failed)")
    return 1 if failed else 0


#: ``tune`` options that ``confirm`` takes from its search (flag -> argument name).
_SEARCH_OWN = {
    "--algo": "algo",
    "--action-mode": "action_mode",
    "--env": "env",
    "--trials": "trials",
    "--timesteps": "timesteps",
    "--n-envs": "n_envs",
    "--config": "config",
    "--eval-freq": "eval_freq",
    "--grace-period": "grace_period",
    "--search-seed": "search_seed",
}


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from agents.benchmark import run_benchmark
    from agents.benchmark_v2 import is_v2, run_benchmark_v2

    common = {
        "work": args.work,
        "entries": args.entries.split(",") if args.entries else None,
        "quick": args.quick,
        "jobs": args.jobs,
        "address": args.address,
        "force": args.force,
    }
    if is_v2(args.spec):
        path = run_benchmark_v2(args.spec, args.out, max_seeds=args.max_seeds, **common)
    else:
        if args.max_seeds is not None:
            raise InputError("--max-seeds is for a version-2 spec (protocol 2)")
        path = run_benchmark(args.out, spec=args.spec, **common)
    print(path.read_text())
    print(f"wrote {path}")
    return 0


def _load_run(run: Path, trust: bool) -> Any:
    from agents.train import load_agent

    return load_agent(run, trust=trust)


def _evaluate_run(run: Path, episodes: int, seed: int, trust: bool, replace: bool) -> Path:
    from agents.evaluate import evaluate_run

    return evaluate_run(run, episodes=episodes, seed=seed, trust=trust, replace=replace)


def _cmd_convert_run(args: argparse.Namespace) -> int:
    from agents.run_files import convert_run

    for run in args.runs:
        written = convert_run(run, trust=args.trust)
        print(f"{run}: {len(written)} statistics files rewritten as npz")
    return 0


def add_commands(sub: Any) -> None:
    """Add ``train``, ``tune`` and ``benchmark`` to the ``spurgear`` subparsers ``sub``;
    teach ``evaluate`` runs."""
    RUN_EVALUATORS.append(_evaluate_run)
    RUN_LOADERS.append(_load_run)
    tr = sub.add_parser("train", help="train a Stable-Baselines3 agent (agents)")
    tr.add_argument("--algo", choices=ALGO_NAMES, default="ppo")
    tr.add_argument(
        "--action-mode",
        choices=("torque", "contact_ratio"),
        help="without --env: SpurGear-v0 (torque, the default) or SpurGearContactRatio-v0",
    )
    tr.add_argument("--env", help="a registered gear_env id (e.g. SpurGearBenchmark-v0)")
    tr.add_argument("--timesteps", type=count(1), help="default: the hyperparameter file's")
    tr.add_argument("--n-envs", type=count(1), help="default: the hyperparameter file's")
    tr.add_argument("--seed", type=count(0), help="default 0; a resumed run keeps its own")
    tr.add_argument("--out", type=Path, default=Path("runs/agent"))
    tr.add_argument("--config", type=Path, help="rl-zoo3-format YAML (default: shipped)")
    tr.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    tr.add_argument(
        "--eval-freq",
        type=count(1),
        help="environment steps between train-set evaluations and checkpoints "
        "(default: a tenth of the run, at least a rollout)",
    )
    tr.add_argument("--threads", type=count(1), default=1, help="torch threads (default 1)")
    tr.add_argument(
        "--validation",
        action="store_true",
        help="also score each evaluation on the task's validation set (a developer's "
        "measurement; the checkpoint is still selected on train)",
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument(
        "--trust",
        action="store_true",
        help="--resume: read checkpoint files only a pickle holds (older runs); they can run code",
    )
    tr.set_defaults(func=_cmd_train)

    tu = sub.add_parser(
        "tune",
        help="many train runs as Ray Tune trials: seeds, or an Optuna search (agents)",
        description="Run the seeds of a benchmark, or a hyperparameter search (Optuna with "
        "ASHA early stopping), or a search's best trials again over seeds (confirm), as "
        "Ray Tune trials, one spurgear train run each in OUT/runs/. Rerun the same "
        "command to resume. See docs/scale-out.md.",
    )
    tu.add_argument("kind", choices=("seeds", "search", "confirm"))
    tu.add_argument("--algo", choices=("ppo", "sac", "td3"), help="default ppo")
    tu.add_argument("--action-mode", choices=("torque", "contact_ratio"))
    tu.add_argument("--env", help="a registered gear_env id (default: the mode's)")
    tu.add_argument(
        "--seeds", type=_seeds, help="A,B,C or LOW:HIGH (default 0; confirm: 100,101,102)"
    )
    tu.add_argument(
        "--search", type=Path, help="confirm: the finished search experiment's directory"
    )
    tu.add_argument("--top", type=count(1), default=3, help="confirm: its best trials (3)")
    tu.add_argument("--trials", type=count(1), help="search: trials (8)")
    tu.add_argument("--timesteps", type=count(1), help="per trial; default the file's")
    tu.add_argument("--n-envs", type=count(1), help="per trial; default the file's")
    tu.add_argument("--config", type=Path, help="rl-zoo3-format YAML (default: shipped)")
    tu.add_argument("--eval-freq", type=count(1), help="environment steps between reports")
    tu.add_argument("--grace-period", type=count(1), help="search: steps before ASHA stops")
    tu.add_argument(
        "--search-seed",
        type=count(0),
        help="search: seed of Optuna's sampler (0); another seed proposes other settings",
    )
    tu.add_argument("--jobs", type=count(1), help="CPUs of the in-process Ray (all cores)")
    tu.add_argument("--address", help="Ray cluster (default RAY_ADDRESS, else in-process)")
    tu.add_argument("--out", type=Path, required=True, help="the experiment directory")
    tu.set_defaults(func=_cmd_tune)

    be = sub.add_parser(
        "benchmark",
        help="the agents' results table: train all seeds, select on train, score on "
        "heldout, aggregate, publish (agents)",
        description="Rerun the agents' table of agents/benchmark.toml: every seed of "
        "every entry trained (checkpoint selected on the frozen train set), scored on "
        "the report sets beside the optimum and the baselines, IQM with stratified-"
        "bootstrap intervals, learning curves; OUT/agents.md, the selected models "
        "under OUT/models. A rerun continues. See docs/agents.md.",
    )
    be.add_argument(
        "--out",
        type=Path,
        help="table, figure, models (default runs/results; --quick: runs/scratch/benchmark-quick)",
    )
    be.add_argument(
        "--work",
        type=Path,
        help="the training runs (default runs/benchmark; --quick: runs/scratch/...-work)",
    )
    be.add_argument(
        "--force", action="store_true", help="replace a table this same command made in --out"
    )
    be.add_argument("--entries", help="comma-separated entry names (default all)")
    be.add_argument(
        "--quick", action="store_true", help="2 seeds, one rollout each: the pipeline only"
    )
    be.add_argument("--jobs", type=count(1), default=1, help="seeds at once, on Ray (1: here)")
    be.add_argument("--address", help="a Ray cluster for the seeds")
    be.add_argument(
        "--max-seeds",
        type=count(1),
        help="protocol 2: train at most this many unpublished seeds of an entry now; each "
        "is published alone and the entry when all are (an entry over several sittings)",
    )
    be.add_argument(
        "--spec",
        type=Path,
        help="another benchmark file (TOML); one with version = 2 runs protocol 2 "
        "(agents/benchmark_v2.toml: budgets, the sealed test sets; default folders "
        "runs/results/v2 and runs/benchmark-v2)",
    )
    be.set_defaults(func=_cmd_benchmark)

    cv = sub.add_parser(
        "convert-run",
        help="rewrite a run's pickled statistics (vecnormalize*.pkl) as npz (agents)",
        description="Runs written before the statistics became plain arrays hold "
        "VecNormalize pickles, which can run code when read. This reads them once (pass "
        "--trust only for runs you made or trust) and writes vecnormalize*.npz in their "
        "place. See docs/reliability.md.",
    )
    cv.add_argument("runs", type=Path, nargs="+", help="spurgear train run directories")
    cv.add_argument("--trust", action="store_true", help="required: the pickles are read")
    cv.set_defaults(func=_cmd_convert_run)
