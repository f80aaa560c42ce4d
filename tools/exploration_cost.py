"""What exploring costs on a torque task, and what an off-policy learner's training
environments see (docs/agents.md, "Protocol version 2", SAC).

``torques``: the task's reward a step under the open loop (torque 0), uniform random
torques over the whole bound and Gaussian ones of a given standard deviation (clipped at
the bound), each on the same training-stream contexts, with the separations they cause.

``learner``: a ``spurgear train`` run of TD3 or SAC with a callback that logs, every
``--window`` environment steps, the raw reward the training environments returned
(before ``VecNormalize``), the mean absolute action (a fraction of the bound), the
separations and the reward normalisation's running return standard deviation.

``checkpoints``: the actions a run's checkpoints take, deterministically, on episodes of
its task's training distribution (``reset(seed=i)``): each episode's length (a
separation ends it early), mean absolute action and fraction of steps at the bound.

    python tools/exploration_cost.py torques --env SpurGearBenchmark-v0
    python tools/exploration_cost.py learner --config FILE --steps 100000 --out DIR
    python tools/exploration_cost.py checkpoints RUN --timesteps 40000 80000
    python tools/exploration_cost.py checkpoints --controller periodic-lqr
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.learner_penalty import separations
from agents.train import load_checkpoint, make_env, train
from gear_env.support.validation import integer

#: The fraction of the bound above which an action counts as at the bound.
AT_BOUND = 0.95


def torque_costs(
    env_id: str, *, n_envs: int = 8, steps: int = 2000, seed: int = 0, std: float = 0.2
) -> dict[str, dict[str, float]]:
    """Per-step reward statistics of three open-loop torque laws on ``env_id``.

    Returns
    -------
    dict
        For ``zero``, ``uniform`` and ``gaussian``: the mean and median reward a step (the
        task's units), the mean absolute action (fraction of the bound) and the number of
        separations (episodes ended early) over ``n_envs`` x ``steps`` steps.
    """
    if not (std > 0.0 and np.isfinite(std)):
        raise ValueError(f"std must be a positive number, got {std!r}")
    rng = np.random.default_rng(seed)
    laws = {
        "zero": lambda: np.zeros((n_envs, 1)),
        "uniform": lambda: rng.uniform(-1.0, 1.0, (n_envs, 1)),
        "gaussian": lambda: np.clip(rng.normal(0.0, std, (n_envs, 1)), -1.0, 1.0),
    }
    out = {}
    for name, law in laws.items():
        venv = make_env(env_id, n_envs, seed, None)  # the same contexts for every law
        venv.reset()
        rewards, sizes, ends = [], [], 0
        for _ in range(steps):
            action = law().astype(np.float32)
            _, reward, dones, infos = venv.step(action)
            rewards.append(reward)
            sizes.append(np.abs(action))
            ends += int(separations(dones, infos).sum())
        venv.close()
        r = np.concatenate(rewards)
        out[name] = {
            "mean": float(r.mean()),
            "median": float(np.median(r)),
            "abs_action": float(np.mean(sizes)),
            "separations": int(ends),
        }
    return out


def checkpoint_actions(
    run: str | Path, timesteps: Sequence[int], episodes: int = 2
) -> list[dict[str, float]]:
    """What the checkpoints of ``run`` at ``timesteps`` do on ``episodes`` episodes of
    their task's training distribution (``reset(seed=i)``, i = 0, 1, ...).

    Returns
    -------
    list of dict
        Per checkpoint and episode: ``timesteps``, ``episode``, ``steps`` (the episode's
        length: shorter than the task's where a separation ended it), ``abs_action``
        (the mean absolute action, a fraction of the bound) and ``at_bound`` (the
        fraction of steps with an absolute action above :data:`AT_BOUND`).
    """
    rows = []
    for t in timesteps:
        policy = load_checkpoint(run, int(t))
        rows += _episode_actions(policy, policy.env_id, policy.env_kwargs, episodes, int(t))
    return rows


def controller_actions(name: str, env_id: str, episodes: int = 2) -> list[dict[str, float]]:
    """:func:`checkpoint_actions` of a classical controller (``baselines.policies``'
    ``name``, such as ``periodic-lqr``) on ``env_id`` (``timesteps`` 0)."""
    from baselines.policies import make_policy

    return _episode_actions(make_policy(name), env_id, {}, episodes, 0)


class _Recorded:
    """``policy`` with the largest absolute entry of each action it takes recorded."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.sizes: list[float] = []

    def reset(self, env: Any) -> None:
        self.policy.reset(env)

    def act(self, obs: Any, info: dict[str, Any]) -> Any:
        action = self.policy.act(obs, info)
        self.sizes.append(float(np.abs(action).max()))
        return action


def _episode_actions(
    policy: Any, env_id: str, env_kwargs: dict[str, Any], episodes: int, timesteps: int
) -> list[dict[str, float]]:
    import gymnasium as gym

    from baselines.scores import run_episode

    episodes = integer("episodes", episodes, low=1)
    env = gym.make(env_id, **env_kwargs)
    rows = []
    for i in range(episodes):
        recorded = _Recorded(policy)
        result = run_episode(env, recorded, {}, i)  # (reset(seed=i), the scorers' loop)
        a = np.array(recorded.sizes)
        rows.append(
            {
                "timesteps": timesteps,
                "episode": i,
                "steps": result.steps,
                "abs_action": float(a.mean()),
                "at_bound": float(np.mean(a > AT_BOUND)),
            }
        )
    env.close()
    return rows


class LearnerLog(BaseCallback):
    """Log, every ``window`` environment steps, what the training environments gave the
    learner: the raw reward's mean and median, the mean absolute action, the separations
    and VecNormalize's return standard deviation (None without reward normalisation)."""

    def __init__(self, window: int = 10_000) -> None:
        super().__init__()
        self.window = window
        self.rows: list[dict[str, float]] = []
        self._rewards: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []
        self._ends = 0
        self._next = window

    def _on_step(self) -> bool:
        vecnorm = self.model.get_vec_normalize_env()
        reward = self.locals["rewards"] if vecnorm is None else vecnorm.get_original_reward()
        self._rewards.append(np.array(reward, dtype=float))
        self._actions.append(np.abs(np.asarray(self.locals["actions"], dtype=float)))
        self._ends += int(separations(self.locals["dones"], self.locals["infos"]).sum())
        if self.num_timesteps >= self._next:
            r = np.concatenate(self._rewards)
            ret_std = None
            if vecnorm is not None and vecnorm.norm_reward:
                ret_std = float(np.sqrt(vecnorm.ret_rms.var))
            self.rows.append(
                {
                    "timesteps": int(self.num_timesteps),
                    "mean": float(r.mean()),
                    "median": float(np.median(r)),
                    "abs_action": float(np.mean(np.concatenate(self._actions))),
                    "separations": int(self._ends),
                    "return_std": ret_std,
                }
            )
            self._rewards, self._actions, self._ends = [], [], 0
            self._next += self.window
        return True


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("torques", help="the cost of open-loop torque laws")
    t.add_argument("--env", default="SpurGearBenchmark-v0")
    t.add_argument("--n-envs", type=int, default=8)
    t.add_argument("--steps", type=int, default=2000)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--std", type=float, default=0.2, help="Gaussian law's std [bound]")
    s = sub.add_parser("learner", help="log what a TD3/SAC run's environments give it")
    s.add_argument("--algo", choices=("sac", "td3"), default="sac")
    s.add_argument("--env", default="SpurGearBenchmark-v0")
    s.add_argument("--config", required=True)
    s.add_argument("--steps", type=int, default=100_000)
    s.add_argument("--seed", type=int, default=100)
    s.add_argument("--window", type=int, default=10_000)
    s.add_argument("--out", required=True, help="the run's directory (must not exist)")
    c = sub.add_parser("checkpoints", help="the actions a run's checkpoints take")
    c.add_argument("run", nargs="?", help="a spurgear train run directory")
    c.add_argument("--timesteps", type=int, nargs="+")
    c.add_argument("--episodes", type=int, default=2)
    c.add_argument("--controller", help="a classical controller's actions instead")
    c.add_argument("--env", default="SpurGearBenchmark-v0", help="(with --controller)")
    args = parser.parse_args(argv)
    if args.what == "checkpoints":
        by_run = args.run is not None and bool(args.timesteps)
        by_name = args.controller is not None and args.run is None and not args.timesteps
        if not (by_run or by_name) or (by_run and args.controller is not None):
            parser.error("checkpoints takes RUN --timesteps T ... or --controller NAME")
        rows = (
            controller_actions(args.controller, args.env, args.episodes)
            if args.controller
            else checkpoint_actions(args.run, args.timesteps, args.episodes)
        )
        for row in rows:
            print(
                f"{row['timesteps']:8d} episode {row['episode']}  steps {row['steps']:5d}"
                f"  |action| {row['abs_action']:.2f}  at the bound {row['at_bound']:.2f}"
            )
        return
    if args.what == "torques":
        rows = torque_costs(
            args.env, n_envs=args.n_envs, steps=args.steps, seed=args.seed, std=args.std
        )
        for name, row in rows.items():
            print(
                f"{name:9s} reward/step mean {row['mean']:10.2f} median {row['median']:9.2f}"
                f"  |action| {row['abs_action']:.2f}  separations {row['separations']}"
            )
        return
    log = LearnerLog(args.window)
    train(
        args.algo,
        env_id=args.env,
        config=args.config,
        timesteps=args.steps,
        seed=args.seed,
        out=Path(args.out),
        eval_freq=args.steps,
        callbacks=[log],
    )
    for row in log.rows:
        std = "-" if row["return_std"] is None else f"{row['return_std']:.3g}"
        print(
            f"{row['timesteps']:8d} reward/step mean {row['mean']:9.1f} median "
            f"{row['median']:8.2f}  |action| {row['abs_action']:.2f}  separations "
            f"{row['separations']}  return std {std}"
        )


if __name__ == "__main__":
    main()
