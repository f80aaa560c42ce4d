"""``spurgear train``: Stable-Baselines3 agents on the batched ``SpurGear-v0``.

A run directory holds everything needed to evaluate or resume::

    RUN/config.yml          resolved hyperparameters and settings
    RUN/model.zip           the final model
    RUN/vecnormalize.pkl    its observation/reward normalisation statistics
    RUN/checkpoints/        CheckpointCallback: model_<steps>_steps.zip and
                            model_vecnormalize_<steps>_steps.pkl
    RUN/best/               EvalCallback's best model (and its statistics)
    RUN/eval/               EvalCallback's evaluations.npz, protocol metrics (JSON lines)
    RUN/tb/                 TensorBoard logs
    RUN/train.json          timesteps and wall time
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    EvalCallback,
)
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

from agents.vec_env import SpurGearVecEnv

__all__ = [
    "ALGOS",
    "ENV_IDS",
    "AgentPolicy",
    "load_agent",
    "load_hyperparams",
    "make_env",
    "train",
]

ALGOS = {"ppo": PPO, "sac": SAC}
#: Environment id per action mode (the keys of the hyperparameter files).
ENV_IDS = {"torque": "SpurGear-v0", "contact_ratio": "SpurGearContactRatio-v0"}
EPISODE_STEPS = {"torque": 2048, "contact_ratio": 64}
HYPERPARAMS = Path(__file__).parent / "hyperparams"
#: Keys of an rl-zoo3 entry that are not arguments of the algorithm.
_NOT_ALGO_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "env_wrapper",
    "frame_stack",
    "env_kwargs",
)


def load_hyperparams(
    algo: str, action_mode: str, path: str | Path | None = None
) -> dict[str, Any]:
    """The rl-zoo3 entry for the mode's environment id from ``path`` (default shipped file).

    ``policy_kwargs`` and ``normalize`` are rl-zoo3 strings such as ``"dict(net_arch=[64])"``;
    they are evaluated with only ``dict`` and ``torch.nn`` in scope.
    """
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    if action_mode not in ENV_IDS:
        raise ValueError(f"action_mode must be one of {', '.join(ENV_IDS)}, got {action_mode!r}")
    if algo == "sac" and action_mode != "torque":
        raise ValueError("SAC needs a continuous action: use it in torque mode")
    path = HYPERPARAMS / f"{algo}.yml" if path is None else Path(path)
    with open(path) as fh:
        data = yaml.safe_load(fh)
    env_id = ENV_IDS[action_mode]
    if not isinstance(data, dict) or env_id not in data:
        raise ValueError(f"{path}: no entry for {env_id}")
    hp = dict(data[env_id])
    scope = {"dict": dict, "nn": torch.nn, "__builtins__": {}}
    for key in ("policy_kwargs", "normalize", "env_kwargs"):
        if isinstance(hp.get(key), str):
            hp[key] = eval(hp[key], scope)
    return hp


def make_env(
    action_mode: str,
    n_envs: int,
    seed: int,
    normalize: dict[str, Any] | bool | None,
    training: bool = True,
    env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """The batched environment (VecNormalize on top when the settings ask for it).

    ``env_kwargs`` (a gear_env extension of the rl-zoo3 format: an ``env_kwargs`` entry
    in the hyperparameter file) are passed to :class:`SpurGearEnv`.
    """
    kwargs: dict[str, Any] = {**(env_kwargs or {}), "action_mode": action_mode}
    venv: VecEnv = VecMonitor(
        SpurGearVecEnv(n_envs, max_episode_steps=EPISODE_STEPS[action_mode], **kwargs)
    )
    venv.seed(seed)
    if normalize:
        options = normalize if isinstance(normalize, dict) else {}
        venv = VecNormalize(venv, training=training, gamma=0.99, **options)
        if not training:
            venv.norm_reward = False
    return venv


class ProtocolMetrics(BaseCallback):
    """After each evaluation: the protocol's metrics for the current model, logged.

    Torque mode: y1 reduction against open loop (dB), mean |action| and saturated
    fraction (``baselines.evaluate``); contact-ratio mode: mean regret against the
    brute-force best design. Written to TensorBoard and ``eval/protocol.jsonl``.
    """

    def __init__(
        self,
        action_mode: str,
        path: Path,
        episodes: int = 2,
        steps: int = 512,
        env_kwargs: dict[str, Any] | None = None,
    ):
        super().__init__()
        self.env_kwargs = dict(env_kwargs or {})
        self.action_mode = action_mode
        self.path = path
        self.episodes = episodes
        self.steps = steps

    def _on_step(self) -> bool:
        from agents.evaluate import contact_ratio_regret

        policy = AgentPolicy(
            self.model, _find_vecnormalize(self.training_env), env_kwargs=self.env_kwargs
        )
        if self.action_mode == "torque":
            from baselines.evaluate import evaluate

            r = evaluate(
                policy,
                episodes=self.episodes,
                seed=10_000,
                env_kwargs=self.env_kwargs,
                max_episode_steps=self.steps,
            )
            metrics = {
                "reduction_db": r.reduction_db,
                "mean_abs_action": r.mean_abs_action,
                "saturated_fraction": r.saturated_fraction,
            }
        else:
            metrics = contact_ratio_regret(policy, points=16, seed=10_000)
        for key, value in metrics.items():
            self.logger.record(f"protocol/{key}", value)
        with self.path.open("a") as fh:
            fh.write(json.dumps({"timesteps": self.num_timesteps, **metrics}) + "\n")
        return True


def _find_vecnormalize(env: VecEnv | None) -> VecNormalize | None:
    while env is not None:
        if isinstance(env, VecNormalize):
            return env
        env = getattr(env, "venv", None)
    return None


class AgentPolicy:
    """A trained SB3 model behind the baselines' policy interface (deterministic)."""

    def __init__(
        self,
        model: Any,
        vecnormalize: VecNormalize | None,
        name: str = "agent",
        env_kwargs: dict[str, Any] | None = None,
    ):
        self.model = model
        self.vecnormalize = vecnormalize
        self.name = name
        #: Environment arguments the agent was trained with (its observation encoding).
        self.env_kwargs = dict(env_kwargs or {})

    def reset(self, env: Any) -> None:
        pass

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)[None]
        if self.vecnormalize is not None:
            x = self.vecnormalize.normalize_obs(x)
        action, _ = self.model.predict(x, deterministic=True)
        return np.asarray(action)[0]


def load_agent(run: str | Path, which: str = "model") -> AgentPolicy:
    """The agent of a run directory: ``which`` = ``"model"`` (final) or ``"best"``."""
    run = Path(run)
    config = yaml.safe_load((run / "config.yml").read_text())
    cls = ALGOS[config["algo"]]
    if which == "best":
        model_path, stats = run / "best" / "best_model.zip", run / "best" / "vecnormalize.pkl"
    else:
        model_path, stats = run / "model.zip", run / "vecnormalize.pkl"
    if not model_path.exists():
        raise FileNotFoundError(f"{model_path} not found: is {run} a spurgear train run?")
    model = cls.load(model_path, device="cpu")
    vecnorm = None
    if stats.exists():
        env_kwargs = _env_kwargs(config)
        dummy = make_env(config["action_mode"], 1, 0, None, env_kwargs=env_kwargs)
        vecnorm = VecNormalize.load(str(stats), dummy)
        vecnorm.training = False
        vecnorm.norm_reward = False
    return AgentPolicy(
        model, vecnorm, name=f"{config['algo']} agent", env_kwargs=_env_kwargs(config)
    )


def _env_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    raw = config.get("hyperparams", {}).get("env_kwargs")
    if isinstance(raw, str):
        return eval(raw, {"dict": dict, "__builtins__": {}})
    return dict(raw or {})


class _SaveNormalizeWithBest(BaseCallback):
    """Keep the VecNormalize statistics beside EvalCallback's best model."""

    def __init__(self, path: Path):
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        vecnorm = _find_vecnormalize(self.training_env)
        if vecnorm is not None:
            vecnorm.save(str(self.path))
        return True


def _latest_checkpoint(run: Path) -> tuple[Path, Path | None, int]:
    found = []
    for path in (run / "checkpoints").glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", path.name)
        if m:
            found.append((int(m.group(1)), path))
    if not found:
        raise FileNotFoundError(f"no checkpoint in {run / 'checkpoints'} to resume from")
    steps, path = max(found)
    stats = run / "checkpoints" / f"model_vecnormalize_{steps}_steps.pkl"
    return path, stats if stats.exists() else None, steps


def train(
    algo: str = "ppo",
    action_mode: str = "torque",
    timesteps: int | None = None,
    n_envs: int | None = None,
    seed: int = 0,
    out: str | Path = "runs/agent",
    config: str | Path | None = None,
    resume: bool = False,
    progress_bar: bool = False,
    eval_freq: int | None = None,
    verbose: int = 0,
) -> Path:
    """Train an agent and write its run directory (see the module docstring).

    Parameters
    ----------
    algo : {"ppo", "sac"}
    action_mode : {"torque", "contact_ratio"}
    timesteps, n_envs : int, optional
        Override the hyperparameter file's ``n_timesteps`` and ``n_envs``.
    seed : int
        Seeds the algorithm and the environments (environment i: seed + i).
    out : path
        Run directory. Refused if it holds a run, unless ``resume``.
    config : path, optional
        An rl-zoo3-format YAML file instead of the shipped one.
    resume : bool
        Continue from the latest checkpoint of ``out`` (model and statistics) up to
        ``timesteps`` in total.
    eval_freq : int, optional
        Environment steps between evaluations (default: 10 per run).
    """
    run = Path(out)
    if (run / "config.yml").exists() and not resume:
        raise FileExistsError(f"{run} holds a run; pass --resume to continue it")
    hp = load_hyperparams(algo, action_mode, config)
    n_envs = int(n_envs or hp.pop("n_envs", 1))
    hp.pop("n_envs", None)
    total = int(timesteps or hp.get("n_timesteps", 1e5))
    normalize = hp.get("normalize", False)
    algo_kwargs = {k: v for k, v in hp.items() if k not in _NOT_ALGO_KEYS}
    run.mkdir(parents=True, exist_ok=True)
    settings = {
        "algo": algo,
        "action_mode": action_mode,
        "env_id": ENV_IDS[action_mode],
        "timesteps": total,
        "n_envs": n_envs,
        "seed": seed,
        "hyperparams": {
            k: (repr(v) if k in ("policy_kwargs", "env_kwargs") else v) for k, v in hp.items()
        },
    }
    (run / "config.yml").write_text(yaml.safe_dump(settings, sort_keys=False))

    env_kwargs = hp.get("env_kwargs") or {}
    env = make_env(action_mode, n_envs, seed, normalize, env_kwargs=env_kwargs)
    eval_env = make_env(
        action_mode, 1, seed + 1000, normalize, training=False, env_kwargs=env_kwargs
    )
    cls = ALGOS[algo]
    done = 0
    if resume:
        path, stats, done = _latest_checkpoint(run)
        if stats is not None and isinstance(env, VecNormalize):
            env = VecNormalize.load(str(stats), env.venv)
        model = cls.load(path, env=env, device="cpu", tensorboard_log=str(run / "tb"))
    else:
        model = cls(
            hp.get("policy", "MlpPolicy"),
            env,
            seed=seed,
            device="cpu",
            tensorboard_log=str(run / "tb"),
            verbose=verbose,
            **algo_kwargs,
        )
    freq = max((eval_freq or max(total // 10, 1)) // n_envs, 1)
    (run / "eval").mkdir(exist_ok=True)
    (run / "best").mkdir(exist_ok=True)
    evaluation = EvalCallback(
        eval_env,
        n_eval_episodes=1,
        eval_freq=freq,
        log_path=str(run / "eval"),
        best_model_save_path=str(run / "best"),
        deterministic=True,
        callback_after_eval=ProtocolMetrics(
            action_mode, run / "eval" / "protocol.jsonl", env_kwargs=env_kwargs
        ),
        callback_on_new_best=_SaveNormalizeWithBest(run / "best" / "vecnormalize.pkl"),
        verbose=0,
    )
    checkpoints = CheckpointCallback(
        save_freq=freq,
        save_path=str(run / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
    )
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=max(total - done, 0),
        callback=CallbackList([checkpoints, evaluation]),
        reset_num_timesteps=not resume,
        progress_bar=progress_bar,
        tb_log_name=algo,
    )
    wall = time.perf_counter() - t0
    model.save(run / "model.zip")
    vecnorm = _find_vecnormalize(env)
    if vecnorm is not None:
        vecnorm.save(str(run / "vecnormalize.pkl"))
    record = {"timesteps": int(model.num_timesteps), "wall_time_s": wall, "resumed_from": done}
    history = []
    if (run / "train.json").exists():
        history = json.loads((run / "train.json").read_text())
    (run / "train.json").write_text(json.dumps([*history, record], indent=2) + "\n")
    env.close()
    eval_env.close()
    return run
