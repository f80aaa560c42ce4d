"""The ``spurgear`` subcommand of the agents layer: ``train``; and run directories for
``spurgear evaluate``. Found by ``spurgear`` through the ``spurgear.commands`` entry point.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from baselines.cli import RUN_EVALUATORS
from gear_env.cli import count

__all__ = ["add_commands"]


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


def _evaluate_run(run: Path, episodes: int, seed: int) -> Path:
    from agents.evaluate import evaluate_run

    return evaluate_run(run, episodes=episodes, seed=seed)


def add_commands(sub: Any) -> None:
    """Add ``train`` to the ``spurgear`` subparsers ``sub``; teach ``evaluate`` runs."""
    RUN_EVALUATORS.append(_evaluate_run)
    tr = sub.add_parser("train", help="train a Stable-Baselines3 agent (agents)")
    tr.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    tr.add_argument("--action-mode", choices=("torque", "contact_ratio"), default="torque")
    tr.add_argument("--timesteps", type=count(1), help="default: the hyperparameter file's")
    tr.add_argument("--n-envs", type=count(1), help="default: the hyperparameter file's")
    tr.add_argument("--seed", type=count(0), default=0)
    tr.add_argument("--out", type=Path, default=Path("runs/agent"))
    tr.add_argument("--config", type=Path, help="rl-zoo3-format YAML (default: shipped)")
    tr.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_cmd_train)
