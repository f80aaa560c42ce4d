"""``spurgear evaluate RUN_DIR``: a trained agent against every baseline, same episodes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import gear_env  # noqa: F401  (registers the environments)
from agents.run_files import read_run_config
from agents.train import load_agent
from baselines.controllers import POLICIES
from baselines.evaluate import contact_ratio_regret, evaluate, write_table
from baselines.policies import make_policy
from gear_env.model.gearbox import Y1
from gear_env.support.plotting import pyplot
from gear_env.support.validation import InputError

__all__ = ["contact_ratio_regret", "evaluate_run", "plot_y1"]  # regret: re-exported


class _FixedDesign:
    def __init__(self, index: int, eps: float):
        self.index, self.name = index, f"always eps = {eps:.4f}"

    def act(self, obs: Any, info: Any) -> np.ndarray:
        return np.array(self.index)


def plot_y1(policies: list[Any], path: Path, seed: int, steps: int = 320) -> None:
    """y1 (dynamic part) over one episode, with and without control."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    for policy in policies:
        kwargs = getattr(policy, "env_kwargs", {})
        env = gym.make("SpurGear-v0", max_episode_steps=steps, **kwargs)
        obs, info = env.reset(seed=seed)
        policy.reset(env)
        static = env.unwrapped.plant.static[Y1]
        f = env.unwrapped.plant.point.mesh_frequency * env.unwrapped.samples_per_mesh
        y = []
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            y.append(info["state"][Y1] - static)
            done = terminated or truncated
        ax.plot(np.arange(1, len(y) + 1) / f * 1e3, np.array(y) * 1e9, label=policy.name)
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("y1 - static [nm]")
    ax.set_title("Pinion displacement with and without control")
    ax.legend()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def evaluate_run(
    run: str | Path,
    episodes: int = 10,
    seed: int = 0,
    out: str | Path | None = None,
    trust: bool = False,
    replace: bool = False,
) -> Path:
    """Evaluate a run's agent with the protocol, beside every baseline; returns the table.

    ``trust``: see :func:`agents.train.load_agent`. ``out`` (default the run) keeps an
    earlier evaluation unless ``replace`` (``--force``).

    Torque mode: :func:`baselines.evaluate.evaluate` for the agent and each controller
    on the same seeds, a table (Markdown and JSON) and ``y1_control.png``. Contact-ratio
    mode: regret against brute force for the agent and for fixed designs.
    """
    from gear_env.support.atomic import results_directory

    run = Path(run)
    config = read_run_config(run)
    out = run if out is None else Path(out)
    agent = load_agent(run, trust=trust)
    if config["action_mode"] == "torque" and agent.env_id != "SpurGear-v0":
        raise InputError(
            f"{run} was trained on {agent.env_id}: score it on the frozen sets with "
            f"`spurgear evaluate {run} --set heldout` (or nominal, train, faults)"
        )
    if config["action_mode"] == "torque":
        results = [evaluate(make_policy(name), episodes=episodes, seed=seed) for name in POLICIES]
        results.append(evaluate(agent, episodes=episodes, seed=seed, env_kwargs=agent.env_kwargs))
        path = write_table(results, out, "evaluation", replace=replace)
        with results_directory(out, "evaluate", replace=replace) as write:
            write(
                "y1_control.png",
                lambda p: plot_y1(
                    [make_policy("zero"), agent, make_policy("periodic-lqr")], p, seed
                ),
            )
        return path
    env = gym.make("SpurGearContactRatio-v0")
    grid = env.unwrapped.contact_ratios
    env.close()
    rows = {agent.name: contact_ratio_regret(agent, points=episodes, seed=seed)}
    for i in (0, int(np.argmin([abs(c - 2.0) for c in grid]))):
        rows[_FixedDesign(i, grid[i]).name] = contact_ratio_regret(
            _FixedDesign(i, grid[i]), points=episodes, seed=seed
        )
    lines = [
        f"# Contact-ratio mode: {episodes} operating points, seeds {seed}..{seed + episodes - 1}",
        "",
        "| policy | mean regret | max regret | optimal choices | mean reward |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {name} | {r['mean_regret']:.4f} | {r['max_regret']:.4f} | "
        f"{100 * r['optimal_fraction']:.0f}% | {r['mean_reward']:.4f} |"
        for name, r in rows.items()
    ]
    with results_directory(out, "evaluate", replace=replace) as write:
        path = write("evaluation.md", "\n".join(lines) + "\n")
        write("evaluation.json", json.dumps(rows, indent=2) + "\n")
    return path
