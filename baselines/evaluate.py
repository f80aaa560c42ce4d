"""The evaluation protocol shared by baselines and agents.

``evaluate(policy, episodes, seed)`` runs ``episodes`` episodes of ``SpurGear-v0``
(torque mode), episode i reset with seed ``seed + i`` (so every policy sees the same
operating points), and reports per policy: the mean undiscounted return with a 95 %
confidence interval (Student t over episodes), the y1 vibration reduction in dB against
open loop on the same episodes, 20 log10(rms_open / rms), the DTE peak-to-peak, the mean
absolute action and the fraction of saturated (clipped) steps.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import stats

import gear_env  # noqa: F401  (registers SpurGear-v0)
from baselines.controllers import Policy, ZeroPolicy
from gear_env.model.gearbox import Y1
from gear_env.support.validation import InputError

__all__ = [
    "RANDOM_OPERATING_POINTS",
    "EvaluationResult",
    "contact_ratio_regret",
    "design_episodes",
    "evaluate",
    "write_table",
]

#: Operating-point ranges of the protocol's randomised variant (``--random-operating-points``).
RANDOM_OPERATING_POINTS = {
    "mesh_frequency_range": (400.0, 900.0),
    "load_torque_range": (20.0, 40.0),
    "contact_ratio_range": (1.6, 1.95),
}


@dataclass(frozen=True)
class EvaluationResult:
    """Summary of one policy over the protocol's episodes (see module docstring)."""

    policy: str
    episodes: int
    seed: int
    mean_return: float
    return_ci95: float
    y1_rms: float
    reduction_db: float
    dte_ptp: float
    mean_abs_action: float
    saturated_fraction: float
    returns: list[float]


def _run(policy: Policy, episodes: int, seed: int, env_kwargs: dict[str, Any], steps: int | None):
    kwargs = dict(env_kwargs)
    if steps is not None:
        kwargs["max_episode_steps"] = steps
    env = gym.make("SpurGear-v0", **kwargs)
    out = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        policy.reset(env)
        model = env.unwrapped.plant.model
        static = env.unwrapped.plant.static
        ret, y1, dte, acts, clipped = 0.0, [], [], [], 0
        done = False
        while not done:
            action = policy.act(obs, info)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += reward
            x = info["state"]
            y1.append(x[Y1] - static[Y1])
            dte.append(model.mesh_deflection(x))
            acts.append(min(abs(float(action[0])), 1.0))
            clipped += info["clipped"]
            done = terminated or truncated
        n = len(y1)
        out.append(
            dict(
                ret=ret,
                rms=math.sqrt(float(np.mean(np.square(y1)))),
                dte_ptp=float(np.ptp(dte)),
                abs_action=float(np.mean(acts)),
                saturated=clipped / n,
            )
        )
    env.close()
    return out


def evaluate(
    policy: Policy,
    episodes: int = 10,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    max_episode_steps: int | None = None,
) -> EvaluationResult:
    """Run the protocol for one policy (and open loop, for the dB reference).

    Parameters
    ----------
    policy : Policy
    episodes : int
        Number of episodes, >= 2 (for the confidence interval).
    seed : int
        Episode i is reset with seed + i.
    env_kwargs : dict, optional
        Arguments of ``gym.make("SpurGear-v0", ...)`` (torque mode).
    max_episode_steps : int, optional
        Shorter episodes than the registered 2048.
    """
    if episodes < 2:
        raise InputError(f"episodes must be at least 2, got {episodes!r}")
    env_kwargs = dict(env_kwargs or {})
    if env_kwargs.get("action_mode", "torque") != "torque":
        raise InputError("the controllers act in torque mode")
    runs = _run(policy, episodes, seed, env_kwargs, max_episode_steps)
    if isinstance(policy, ZeroPolicy):
        opens = runs
    else:
        opens = _run(ZeroPolicy(), episodes, seed, env_kwargs, max_episode_steps)
    returns = np.array([r["ret"] for r in runs])
    ci = float(stats.t.ppf(0.975, episodes - 1) * returns.std(ddof=1) / math.sqrt(episodes))
    rms = np.array([r["rms"] for r in runs])
    ref = np.array([r["rms"] for r in opens])
    return EvaluationResult(
        policy=policy.name,
        episodes=episodes,
        seed=seed,
        mean_return=float(returns.mean()),
        return_ci95=ci,
        y1_rms=float(rms.mean()),
        reduction_db=float(np.mean(20.0 * np.log10(ref / rms))),
        dte_ptp=float(np.mean([r["dte_ptp"] for r in runs])),
        mean_abs_action=float(np.mean([r["abs_action"] for r in runs])),
        saturated_fraction=float(np.mean([r["saturated"] for r in runs])),
        returns=returns.tolist(),
    )


def write_table(
    results: list[EvaluationResult],
    directory: str | Path,
    name: str,
    note: str = "",
    *,
    replace: bool = False,
) -> Path:
    """Write ``{name}.md`` and ``{name}.json`` into ``directory``; returns the .md path.

    ``note``, if given, is a line under the title (for example the environment's
    arguments). The files are written atomically with
    :func:`gear_env.support.atomic.results_directory`: a table of the same name is replaced only
    with ``replace`` (``--force``), in a directory spurgear made.
    """
    from gear_env.support.atomic import results_directory

    header = (
        "| policy | mean return (95% CI) | y1 RMS [nm] | reduction [dB] | DTE p-p [nm] | "
        "mean abs action | saturated |\n|---|---|---|---|---|---|---|\n"
    )
    rows = "".join(
        f"| {r.policy} | {r.mean_return:.1f} +- {r.return_ci95:.1f} | {r.y1_rms * 1e9:.3g} | "
        f"{r.reduction_db:.2f} | {r.dte_ptp * 1e9:.4g} | {r.mean_abs_action:.3f} | "
        f"{100 * r.saturated_fraction:.1f}% |\n"
        for r in results
    )
    first = results[0]
    last_seed = first.seed + first.episodes - 1
    text = f"# Evaluation: {first.episodes} episodes, seeds {first.seed}..{last_seed}\n\n"
    if note:
        text += note + "\n\n"
    text += header + rows
    with results_directory(directory, "evaluate", replace=replace) as write:
        md = write(f"{name}.md", text)
        write(f"{name}.json", json.dumps([asdict(r) for r in results], indent=2) + "\n")
    return md


def design_episodes(
    policy: Any,
    points: int,
    seed: int,
    env_id: str = "SpurGearContactRatio-v0",
    best_rewards: list[float] | None = None,
) -> dict[str, Any]:
    """A design policy on ``points`` operating points (point i: the first of an episode
    reset with seed + i): its ``rewards``, the brute force's ``best`` rewards (computed
    unless given: they do not depend on the policy), the ``regrets`` (best - reward) and
    the environment's ``design_space``."""
    env = gym.make(env_id, **getattr(policy, "env_kwargs", {}))
    rewards, best = [], []
    for i in range(points):
        obs, info = env.reset(seed=seed + i)
        if best_rewards is None:
            best.append(float(env.unwrapped.brute_force()["best_reward"]))
        else:
            best.append(float(best_rewards[i]))
        _, reward, _, _, _ = env.step(policy.act(obs, info))
        rewards.append(float(reward))
    space = env.unwrapped.design_space
    env.close()
    regrets = [b - r for b, r in zip(best, rewards, strict=True)]
    return {"rewards": rewards, "best": best, "regrets": regrets, "design_space": space}


def contact_ratio_regret(
    policy: Any, points: int = 64, seed: int = 0, env_id: str = "SpurGearContactRatio-v0"
) -> dict[str, float]:
    """Regret of a design policy against brute force on ``points`` operating points.

    Operating point i is the first of an episode reset with seed + i. Returns the mean
    and largest regret (best reward - reward; rewards are -y1_rms / y1_rms of the
    standard design), the fraction of points where the policy's design is the best one
    (on the grid: the same design; continuous: within 1e-3 of the fine grid's best
    reward, which the policy may beat between grid points) and its mean reward. The
    brute force of a continuous design space is its fine grid (``contact_ratios``).
    """
    run = design_episodes(policy, points, seed, env_id)
    rewards, regrets = run["rewards"], run["regrets"]
    hits = sum(r <= (1e-12 if run["design_space"] == "grid" else 1e-3) for r in regrets)
    return {
        "mean_regret": float(np.mean(regrets)),
        "max_regret": float(np.max(regrets)),
        "optimal_fraction": hits / points,
        "mean_reward": float(np.mean(rewards)),
    }
