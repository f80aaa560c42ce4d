"""``spurgear train``: Stable-Baselines3 agents on the batched gear_env tasks (any
registered id: ``SpurGear-v0`` by default, the benchmark ids with ``env_id``).

A run directory holds everything needed to evaluate or resume::

    RUN/config.yml          resolved hyperparameters and settings
    RUN/model.zip           the final model
    RUN/vecnormalize.npz    its observation/reward normalisation statistics (plain
                            arrays: agents.run_files)
    RUN/checkpoints/        model_<steps>_steps.zip and
                            model_vecnormalize_<steps>_steps.npz
    RUN/best/               the selected model and its statistics: torque mode, the best
                            score on the frozen ``train`` set (selection.json); contact-
                            ratio mode, EvalCallback's best
    RUN/eval/               EvalCallback's evaluations.npz, protocol metrics (JSON lines)
    RUN/tb/                 TensorBoard logs
    RUN/train.json          timesteps and wall time

Loading a run unpickles nothing from it (:mod:`agents.run_files`); a run written before
the statistics became npz is read only with ``trust=True``.
"""

from __future__ import annotations

import inspect
import json
import pickle
import re
import shutil
import sys
import time
import warnings
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import yaml
from sb3_contrib import RecurrentPPO
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    EvalCallback,
)
from stable_baselines3.common.vec_env import (
    VecEnv,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
    unwrap_vec_normalize,
)

from agents.config import (
    ALGO_NAMES,
    LEARNER_PENALTY,
    NOISE_KEYS,
    PRIVILEGED_WRAPPER,
    QUIET_START,
    RESIDUAL_WRAPPER,
    START_LOG_STD_KEY,
    action_noise,
    parse_expression,
    read_config,
    resolve_entry,
)
from agents.learner_penalty import LearnerPenalty
from agents.policies import policy_argument
from agents.policy_wrapper import AgentPolicyWrapper
from agents.protocol_log import protocol_rows, sittings_wall_time
from agents.run_files import (
    NORMALIZATION,
    UntrustedFileError,
    has_normalization,
    load_model,
    load_normalization,
    read_run_config,
    save_normalization,
    verify_manifest,
)
from agents.vec_env import SeededDummyVecEnv, SpurGearVecEnv
from gear_env.envs.evaluation_sets import task_set
from gear_env.envs.registration import IDS, action_mode_of
from gear_env.support.atomic import (
    OutputExistsError,
    TargetLock,
    is_completed_run,
    read_marker,
    write_marker,
)
from gear_env.support.budget import check_time
from gear_env.support.validation import InputError, integer

if TYPE_CHECKING:
    from agents.privileged import PrivilegedAgentPolicy

__all__ = [
    "ALGOS",
    "ENV_IDS",
    "NOT_ALGO_KEYS",
    "AgentPolicy",
    "ResidualAgentPolicy",
    "Task",
    "agent_policy",
    "finished_run",
    "has_checkpoint",
    "is_train_run",
    "load_agent",
    "load_checkpoint",
    "load_hyperparams",
    "load_raw_hyperparams",
    "make_env",
    "resolve_task",
    "run_task",
    "train",
]

#: The algorithms by rl-zoo3's names: SB3's PPO, SAC and TD3, and sb3-contrib's
#: RecurrentPPO ("ppo_lstm": an LSTM in the actor and the critic, its state carried
#: through each episode).
ALGOS = dict(zip(ALGO_NAMES, (PPO, SAC, TD3, RecurrentPPO), strict=True))
#: The on-policy algorithms: their rollout is ``n_steps`` x ``n_envs``.
ON_POLICY = ("ppo", "ppo_lstm")
#: The off-policy algorithms: a continuous action only.
OFF_POLICY = ("sac", "td3")
#: Environment id per action mode (the keys of the hyperparameter files), when no
#: ``env_id`` is given.
ENV_IDS = {"torque": "SpurGear-v0", "contact_ratio": "SpurGearContactRatio-v0"}
HYPERPARAMS = Path(__file__).parent / "hyperparams"
#: Keys of an rl-zoo3 entry that are not arguments of the algorithm (they shape the
#: environment, the normalisation or the exploration noise).
NOT_ALGO_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "env_wrapper",
    "frame_stack",
    "env_kwargs",
    *NOISE_KEYS,
    QUIET_START,
    START_LOG_STD_KEY,
    LEARNER_PENALTY,
)


@dataclass(frozen=True)
class Task:
    """A registered environment an agent trains on.

    Attributes
    ----------
    env_id : str
        The registered id (the key of the hyperparameter files).
    action_mode : {"torque", "contact_ratio"}
    kwargs : dict
        The id's registered arguments (``gymnasium.spec(env_id).kwargs``).
    episode_steps : int
        The id's registered episode length.
    """

    env_id: str
    action_mode: str
    kwargs: dict[str, Any]
    episode_steps: int


def resolve_task(action_mode: str | None = None, env_id: str | None = None) -> Task:
    """The task of ``env_id`` (any registered gear_env id), else of the action mode's id.

    Raises
    ------
    InputError
        An unknown id or mode, or a mode that contradicts the id's.
    """
    if env_id is None:
        mode = "torque" if action_mode is None else action_mode
        if mode not in ENV_IDS:
            raise InputError(f"action_mode must be one of {', '.join(ENV_IDS)}, got {mode!r}")
        env_id = ENV_IDS[mode]
    ids = [entry.env_id for entry in IDS]
    if env_id not in ids:
        raise InputError(f"env {env_id!r} is not a gear_env id; known: {', '.join(ids)}")
    spec = gym.spec(env_id)
    mode = action_mode_of(env_id)
    if action_mode is not None and action_mode != mode:
        raise InputError(f"{env_id} is a {mode} task, not {action_mode}")
    return Task(env_id, mode, dict(spec.kwargs), int(spec.max_episode_steps))


def _task(task: Task | str) -> Task:
    """A task from a Task, an env id or an action mode."""
    if isinstance(task, Task):
        return task
    return resolve_task(action_mode=task) if task in ENV_IDS else resolve_task(env_id=task)


def _algo_parameters(algo: str) -> set[str]:
    params = set(inspect.signature(ALGOS[algo].__init__).parameters)
    return params - {"self", "policy", "env", "seed", "device", "tensorboard_log", "verbose"}


def _check_modes(algo: str, task: Task) -> None:
    if algo not in ALGOS:
        raise InputError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    if algo in OFF_POLICY and task.action_mode != "torque":
        design = task.kwargs.get("design_space") == "continuous"
        if not design:
            raise InputError(f"{algo.upper()} needs a continuous action: use it in torque mode")


def _raw_entry(algo: str, task: Task | str, path: str | Path | None) -> tuple[dict, str]:
    """The entry for the task's environment id as written in the file, and where it is."""
    task = _task(task)
    _check_modes(algo, task)
    path = HYPERPARAMS / f"{algo}.yml" if path is None else Path(path)
    data = read_config(path)
    env_id = task.env_id
    if env_id not in data:
        raise InputError(f"{path}: no entry for {env_id}")
    if not isinstance(data[env_id], dict):
        raise InputError(f"{path}: {env_id} must be a mapping of settings")
    return dict(data[env_id]), f"{path}: {env_id}"


def load_raw_hyperparams(
    algo: str, action_mode: str, path: str | Path | None = None
) -> dict[str, Any]:
    """The entry of ``path`` (default the shipped file) for ``action_mode``'s id, or for
    the registered id ``action_mode`` names, as written, unresolved."""
    return _raw_entry(algo, action_mode, path)[0]


def load_hyperparams(
    algo: str, action_mode: str, path: str | Path | None = None
) -> dict[str, Any]:
    """The rl-zoo3 entry for the mode's environment id (or for the registered id
    ``action_mode`` names) from ``path`` (default the shipped file).

    The file is data: ``policy_kwargs``, ``normalize`` and ``env_kwargs`` strings such as
    ``"dict(net_arch=[64])"`` are read by :mod:`agents.config`'s grammar (no ``eval``),
    ``lin_<value>`` schedules become SB3 schedules, and an unknown key is refused.

    Raises
    ------
    InputError
        Naming the file and key, on anything the file gets wrong.
    """
    raw, where = _raw_entry(algo, action_mode, path)
    return resolve_entry(raw, where, _algo_parameters(algo))


def make_env(
    task: Task | str,
    n_envs: int,
    seed: int,
    normalize: dict[str, Any] | bool | None,
    training: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    frame_stack: int | None = None,
    env_wrapper: tuple[str, dict[str, Any]] | None = None,
    learner_penalty: float | None = None,
) -> VecEnv:
    """The batched environment of ``task`` (VecNormalize on top when the settings ask,
    then ``VecFrameStack`` of ``frame_stack`` observations: rl-zoo3's order).

    ``env_wrapper`` (name, arguments), as :func:`agents.config.env_wrapper` reads it:
    each environment wrapped in it (a residual policy's task, :mod:`agents.residual`),
    under SB3's ``DummyVecEnv``; the privileged observation (:mod:`agents.privileged`)
    is the native batch's own (``privileged=True``), but with backlash.

    ``task``: a :class:`Task`, a registered id or an action mode. ``env_kwargs`` (the
    ``env_kwargs`` entry of the hyperparameter file, as rl-zoo3 reads it) are passed to
     the task on top of the id's registered arguments. The native batch
    (:class:`SpurGearVecEnv`) steps every id but those with backlash, which its contact
    law is not batched for: they run as SB3's ``DummyVecEnv`` of single environments
    (the same trajectories, slower). Either is seeded from the run seed's independent
    streams ("train", or "evaluation" when not ``training``).

    ``learner_penalty``: the separation penalty the learner sees in place of the task's
    (:class:`agents.learner_penalty.LearnerPenalty`, above ``VecMonitor``, whose logged
    returns stay the task's; below VecNormalize, which normalises what the learner sees).
    """
    task = _task(task)
    kwargs: dict[str, Any] = {**task.kwargs, **(env_kwargs or {})}
    inner: SpurGearVecEnv | SeededDummyVecEnv
    backlash = float(kwargs.get("backlash", 0.0)) > 0.0
    # The native batch appends the privileged observation itself (the same numbers).
    native_privileged = (
        env_wrapper is not None and env_wrapper[0] == PRIVILEGED_WRAPPER and not backlash
    )
    if env_wrapper is not None and not native_privileged:
        from agents.wrappers import WRAPPERS

        name, wrapper_kwargs = env_wrapper
        steps = task.episode_steps

        def wrapped() -> gym.Env:
            env = gym.make(task.env_id, max_episode_steps=steps, **(env_kwargs or {}))
            return WRAPPERS[name](env, **wrapper_kwargs)

        inner = SeededDummyVecEnv([wrapped] * n_envs)
    elif backlash:
        steps = task.episode_steps
        inner = SeededDummyVecEnv(
            [lambda: gym.make(task.env_id, max_episode_steps=steps, **(env_kwargs or {}))] * n_envs
        )
    else:
        inner = SpurGearVecEnv(
            n_envs,
            max_episode_steps=task.episode_steps,
            action_mode=task.action_mode,
            privileged=native_privileged,
            **kwargs,
        )
    inner.stream = "train" if training else "evaluation"
    venv: VecEnv = VecMonitor(inner)
    venv.seed(seed)
    if learner_penalty is not None:
        venv = LearnerPenalty(venv, learner_penalty)
    if normalize:
        options = {"gamma": 0.99, **(normalize if isinstance(normalize, dict) else {})}
        venv = VecNormalize(venv, training=training, **options)
        if not training:
            venv.norm_reward = False
    if frame_stack is not None and frame_stack > 1:
        venv = VecFrameStack(venv, frame_stack)
    return venv


class ProtocolMetrics(BaseCallback):
    """After each evaluation: the protocol's metrics for the current model, logged.

    Torque mode: the model on the frozen selection set on the run's own task
    (:class:`agents.selection.SetJudge`): the task's version-2 ``TASK-train`` set where it
    has one (``benchmark-train``, ...), else version 1's ``train``. The normalised score's
    and the dB reduction's IQM over the set, the optimum's dB, the saturated fraction.
    The model with the best score so far is kept in ``best/`` (with its statistics and
    ``best/selection.json``, which names the set): the checkpoint is selected on a train
    set, never on a validation or test set. With ``validation`` (a search's trials) the
    task's version-2 validation set scores it too: ``validation_score`` and
    ``validation_reduction_db``, what a search is judged on. Contact-ratio mode:
    mean regret against the brute-force best design on 16 operating points (EvalCallback
    keeps ``best/`` there). Written to TensorBoard and ``eval/protocol.jsonl``; each line
    of the file also has ``wall_time_s``, the run's training wall time to that evaluation
    [s], evaluations included: ``time.perf_counter()`` less ``started``, the counter's
    value at which the run's training time would be zero (default: now).
    """

    def __init__(
        self,
        task: Task,
        path: Path,
        env_kwargs: dict[str, Any] | None = None,
        on_evaluation: Callable[[int, dict[str, float]], object] | None = None,
        best: Path | None = None,
        frame_stack: int | None = None,
        validation: bool = False,
        env_wrapper: tuple[str, dict[str, Any]] | None = None,
        started: float | None = None,
    ):
        super().__init__()
        self._started = time.perf_counter() if started is None else float(started)
        self.frame_stack = frame_stack
        self.env_wrapper = env_wrapper
        # Also the task's version-2 validation set (a search's judge), where it has one.
        self.validation_set = task_set(task.env_id, "validation") if validation else None
        self._validation_judge: Any = None
        self.on_evaluation = on_evaluation
        self.env_kwargs = dict(env_kwargs or {})
        self.task = task
        self.path = path
        self.best = best
        self._judge: Any = None
        self.best_score = -np.inf
        # Selection on the task's version-2 train set where it has one (release 0.2),
        # else on version 1's; a resumed run keeps the set its best was selected on.
        self.selection_set = task_set(task.env_id, "train") or "train"
        if best is not None and (best / "selection.json").exists():
            recorded = json.loads((best / "selection.json").read_text())
            self.best_score = float(recorded["score"])
            self.selection_set = str(recorded.get("set", "train"))

    def _on_step(self) -> bool:
        policy = agent_policy(
            self.model,
            unwrap_vec_normalize(self.training_env),
            env_kwargs=self.env_kwargs,
            env_id=self.task.env_id,
            frame_stack=self.frame_stack,
            env_wrapper=self.env_wrapper,
        )
        if self.task.action_mode == "torque":
            from agents.selection import SetJudge

            if self._judge is None:
                self._judge = SetJudge(self.selection_set, self.task.env_id, self.env_kwargs)
            metrics = self._judge.metrics(policy)
            if self.best is not None and metrics["score"] > self.best_score:
                self.best_score = metrics["score"]
                self._save_best(metrics)
            if self.validation_set is not None:
                if self._validation_judge is None:
                    self._validation_judge = SetJudge(
                        self.validation_set, self.task.env_id, self.env_kwargs
                    )
                seen = self._validation_judge.metrics(policy)
                metrics |= {f"validation_{k}": seen[k] for k in ("score", "reduction_db")}
        else:
            from baselines.evaluate import contact_ratio_regret

            metrics = contact_ratio_regret(policy, points=16, seed=10_000, env_id=self.task.env_id)
        for key, value in metrics.items():
            self.logger.record(f"protocol/{key}", value)
        with self.path.open("a") as fh:
            wall = time.perf_counter() - self._started
            line = {"timesteps": self.num_timesteps, **metrics, "wall_time_s": wall}
            fh.write(json.dumps(line) + "\n")
        if self.on_evaluation is not None:
            self.on_evaluation(int(self.num_timesteps), metrics)
        return True

    def _save_best(self, metrics: dict[str, float]) -> None:
        assert self.best is not None
        self.model.save(self.best / "best_model.zip")
        vecnorm = unwrap_vec_normalize(self.training_env)
        if vecnorm is not None:
            save_normalization(vecnorm, self.best / NORMALIZATION)
        record = {"timesteps": int(self.num_timesteps), "set": self.selection_set, **metrics}
        (self.best / "selection.json").write_text(json.dumps(record, indent=2) + "\n")


class AgentPolicy:
    """A trained SB3 model behind the baselines' policy interface (deterministic).

    With ``frame_stack`` n it keeps the last n normalised observations as
    ``VecFrameStack`` does in training (zeros before the episode's first; oldest first).
    A recurrent model (sb3-contrib's RecurrentPPO) carries its LSTM state through the
    episode, from zeros at its first step, as in training; each episode of a batch keeps
    its own.
    """

    def __init__(
        self,
        model: Any,
        vecnormalize: VecNormalize | None,
        name: str = "agent",
        env_kwargs: dict[str, Any] | None = None,
        env_id: str = "SpurGear-v0",
        frame_stack: int | None = None,
    ):
        self.frame_stack = frame_stack if frame_stack and frame_stack > 1 else None
        self._frames: np.ndarray | None = None
        self._batch_frames: np.ndarray | None = None
        self._batch = 0
        #: Whether the model keeps a recurrent state (an LSTM policy).
        self.recurrent = isinstance(model, RecurrentPPO)
        self._state: Any = None
        self._batch_state: Any = None
        self.model = model
        self.vecnormalize = vecnormalize
        self.name = name
        #: Environment arguments the agent was trained with beyond its id's registered
        #: ones (its hyperparameter file's ``env_kwargs``: the observation encoding).
        self.env_kwargs = dict(env_kwargs or {})
        #: The registered id it was trained on.
        self.env_id = env_id

    def reset(self, env: Any) -> None:
        self._frames = None
        self._state = None

    def _predict(self, x: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        """The deterministic actions of inputs ``x`` and, for a recurrent model, its next
        state (``state`` None: the episodes' first step)."""
        if not self.recurrent:
            action, _ = self.model.predict(x, deterministic=True)
            return action, None
        starts = np.full(x.shape[0], state is None)
        return self.model.predict(x, state=state, episode_start=starts, deterministic=True)

    def _inputs(
        self, x: np.ndarray, frames: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The network's input for observations ``x`` (rows), normalised and, with a frame
        stack, appended to ``frames`` (zeros before an episode's first): (input, frames)."""
        if self.vecnormalize is not None:
            x = self.vecnormalize.normalize_obs(x)
        if self.frame_stack is None:
            return x, frames
        if frames is None:
            frames = np.zeros((x.shape[0], x.shape[1] * self.frame_stack), dtype=np.float32)
        frames = np.roll(frames, -x.shape[1], axis=1)
        frames[:, -x.shape[1] :] = x
        return frames, frames

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        x, self._frames = self._inputs(np.asarray(obs, dtype=np.float32)[None], self._frames)
        action, self._state = self._predict(x, self._state)
        return np.asarray(action)[0]

    def reset_batch(self, n: int, envs: Sequence[Any] | None = None) -> None:
        """Start ``n`` episodes side by side (:func:`baselines.scores.run_episodes`;
        ``envs``, their environments, are not needed)."""
        self._batch_frames = None
        self._batch_state = None
        self._batch = integer("episodes", n, low=1)

    def act_batch(
        self, obs: np.ndarray, infos: Sequence[dict[str, Any]] | None = None
    ) -> np.ndarray:
        """The actions of a batch of observations, (episodes, n) -> (episodes, m), as
        :meth:`act` gives each (one forward pass; each episode keeps its own frames;
        ``infos`` are not needed)."""
        x = np.asarray(obs, dtype=np.float32)
        if x.ndim != 2 or x.shape[0] != self._batch:
            raise InputError(
                f"act_batch takes ({self._batch}, n) observations, got shape {x.shape}"
            )
        x, self._batch_frames = self._inputs(x, self._batch_frames)
        action, self._batch_state = self._predict(x, self._batch_state)
        return np.asarray(action)


class ResidualAgentPolicy(AgentPolicyWrapper):
    """A model trained on a residual task (:mod:`agents.residual`) acting on the raw
    task: the base controller runs on the policy's side, the model's action corrects
    it, and the policy returns the command, so that the baselines and the references
    play the same episodes as it does.

    A batch of episodes (:meth:`reset_batch`, :meth:`act_batch`) has one base controller
    per episode, designed at its environment's reset, and the model's one forward pass
    for all of them.
    """

    def __init__(self, agent: AgentPolicy, env_wrapper: tuple[str, dict[str, Any]]):
        from agents.residual import ResidualController

        super().__init__(agent)
        _, kwargs = env_wrapper  # (the one wrapper of agents.residual.WRAPPERS)
        self._kwargs = dict(kwargs)
        self.controller = ResidualController(**kwargs)
        self._batch: list[Any] = []

    def reset(self, env: Any) -> None:
        self.controller.reset(env)
        self.agent.reset(env)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        features = self.controller.features(np.asarray(obs, dtype=np.float32), info)
        correction = self.agent.act(features, info)
        return np.array([self.controller.command(correction)], dtype=np.float32)

    def reset_batch(self, n: int, envs: Sequence[Any] | None = None) -> None:
        """Start ``n`` episodes side by side, one in each of ``envs``, just reset (the
        bases are designed for them: :func:`baselines.scores.run_episodes` passes them)."""
        from agents.residual import ResidualController

        if envs is None or len(envs) != n:
            got = "none" if envs is None else len(envs)
            raise InputError(
                f"a residual policy's batch of {n} needs its {n} environments, got {got}"
            )
        self._batch = [ResidualController(**self._kwargs) for _ in envs]
        for controller, env in zip(self._batch, envs, strict=True):
            controller.reset(env)
        self.agent.reset_batch(n)

    def act_batch(
        self, obs: np.ndarray, infos: Sequence[dict[str, Any]] | None = None
    ) -> np.ndarray:
        """The commands of a batch of observations with their step's ``infos``, (episodes,
        n) -> (episodes, 1), as :meth:`act` gives each."""
        x = np.asarray(obs, dtype=np.float32)
        if infos is None or x.ndim != 2 or len(infos) != len(self._batch) or len(x) != len(infos):
            raise InputError(
                f"act_batch takes ({len(self._batch)}, n) observations and as many infos, "
                f"got shape {x.shape} and {'no' if infos is None else len(infos)} infos"
            )
        features = np.stack(
            [c.features(o, i) for c, o, i in zip(self._batch, x, infos, strict=True)]
        )
        corrections = self.agent.act_batch(features)
        return np.array(
            [[c.command(a)] for c, a in zip(self._batch, corrections, strict=True)],
            dtype=np.float32,
        )


def agent_policy(
    model: Any,
    vecnormalize: VecNormalize | None,
    *,
    env_wrapper: tuple[str, dict[str, Any]] | None = None,
    **kwargs: Any,
) -> AgentPolicy | ResidualAgentPolicy | PrivilegedAgentPolicy:
    """The policy of a trained model on its raw task: :class:`AgentPolicy` (``kwargs``
    its arguments), under :class:`ResidualAgentPolicy` when it was trained with a
    residual ``env_wrapper``, under :class:`agents.privileged.PrivilegedAgentPolicy`
    with the privileged observation."""
    agent = AgentPolicy(model, vecnormalize, **kwargs)
    if env_wrapper is None:
        return agent
    if env_wrapper[0] == PRIVILEGED_WRAPPER:
        from agents.privileged import PrivilegedAgentPolicy

        policy = model.policy  # an AsymmetricActorCriticPolicy (resolve_entry checks)
        frame = policy.frame_entries or int(np.prod(model.observation_space.shape))
        return PrivilegedAgentPolicy(agent, frame - policy.actor_entries)
    return ResidualAgentPolicy(agent, env_wrapper)


def load_agent(
    run: str | Path, which: str = "model", trust: bool = False
) -> AgentPolicy | ResidualAgentPolicy | PrivilegedAgentPolicy:
    """The agent of a run directory: ``which`` = ``"model"`` (final) or ``"best"`` (in
    torque mode the checkpoint with the best score on the ``train`` set).

    Nothing in the run is unpickled (:mod:`agents.run_files`): the model's pickled
    settings are rebuilt from its ``config.yml``, the statistics are plain arrays. A run
    inside a published folder is first checked against that folder's SHA-256 manifest.
    ``trust=True`` reads what only a pickle holds (statistics of runs written before
    the npz), with a warning.
    """
    run = Path(run)
    if which not in ("model", "best"):
        raise InputError(f"which must be 'model' or 'best', got {which!r}")
    where = run / "best" if which == "best" else run
    model_path = where / ("best_model.zip" if which == "best" else "model.zip")
    return _load_policy(run, model_path, where / NORMALIZATION, trust)


def load_checkpoint(
    run: str | Path, steps: int, trust: bool = False
) -> AgentPolicy | ResidualAgentPolicy | PrivilegedAgentPolicy:
    """The agent of a run's checkpoint after ``steps`` environment steps
    (``RUN/checkpoints/model_STEPS_steps.zip`` with its statistics), read as
    :func:`load_agent` reads a run: nothing unpickled."""
    run = Path(run)
    steps = integer("steps", steps, low=0)
    folder = run / "checkpoints"
    stats = folder / f"model_vecnormalize_{steps}_steps.npz"
    return _load_policy(run, folder / f"model_{steps}_steps.zip", stats, trust)


def _load_policy(
    run: Path, model_path: Path, stats: Path, trust: bool
) -> AgentPolicy | ResidualAgentPolicy | PrivilegedAgentPolicy:
    """A run's model file with its statistics file (if the run normalises)."""
    verify_manifest(run)
    config = read_run_config(run)
    algo = config["algo"]
    if algo not in ALGOS:
        raise InputError(f"{run / 'config.yml'}: algo must be one of {', '.join(ALGOS)}")
    cls = ALGOS[algo]
    task = run_task(config)
    hp = _run_hyperparams(run, config)
    if not model_path.exists():
        raise InputError(f"{model_path} not found: is {run} a spurgear train run?")
    env_kwargs = _env_kwargs(config)
    stack, wrapper = hp.get("frame_stack"), hp.get("env_wrapper")
    # One environment gives the model's spaces (frames stacked as in training) and the
    # statistics' (a residual task's base is designed at its construction: once).
    dummy = make_env(task, 1, 0, None, env_kwargs=env_kwargs, env_wrapper=wrapper)
    shaped = VecFrameStack(dummy, stack) if stack is not None and stack > 1 else dummy
    spaces = (shaped.observation_space, shaped.action_space)
    model = load_model(cls, model_path, hyperparams=hp, spaces=spaces, trust=trust, device="cpu")
    vecnorm = None
    if has_normalization(stats.parent, stats.stem):
        vecnorm = load_normalization(stats, dummy, training=False, trust=trust)
        vecnorm.norm_reward = False
    else:
        dummy.close()
    return agent_policy(
        model,
        vecnorm,
        name=f"{algo} agent",
        env_kwargs=env_kwargs,
        env_id=task.env_id,
        frame_stack=stack,
        env_wrapper=wrapper,
    )


def _run_hyperparams(run: Path, config: dict[str, Any]) -> dict[str, Any]:
    """A run's settings, resolved from its ``config.yml`` by the same grammar as a
    hyperparameter file (data only)."""
    where = f"{run / 'config.yml'}: hyperparams"
    return resolve_entry(dict(config["hyperparams"]), where, _algo_parameters(config["algo"]))


def run_task(config: dict[str, Any]) -> Task:
    """The task of a run from its ``config.yml`` (runs before 0.4 name only the mode)."""
    return resolve_task(config.get("action_mode"), config.get("env_id"))


def _env_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """The env arguments a run was trained with, read from its ``config.yml`` (as data)."""
    raw = config.get("hyperparams", {}).get("env_kwargs")
    if isinstance(raw, str):
        raw = parse_expression(raw, "config.yml: hyperparams: env_kwargs")
    return dict(raw or {})


class _SaveNormalizeWithBest(BaseCallback):
    """Keep the VecNormalize statistics beside EvalCallback's best model."""

    def __init__(self, path: Path):
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        vecnorm = unwrap_vec_normalize(self.training_env)
        if vecnorm is not None:
            save_normalization(vecnorm, self.path)
        return True


class _Checkpoints(CheckpointCallback):
    """SB3's checkpoints, with the statistics as npz (``model_vecnormalize_N_steps.npz``)
    instead of VecNormalize's pickle."""

    def _on_step(self) -> bool:
        saving = self.n_calls % self.save_freq == 0
        result = super()._on_step()
        vecnorm = self.model.get_vec_normalize_env()
        if saving and vecnorm is not None:
            save_normalization(vecnorm, self._checkpoint_path("vecnormalize_", extension="npz"))
        return result


def _checkpoints(run: Path) -> list[tuple[int, Path, Path | None]]:
    """Checkpoints of a run, newest first: (steps, model, statistics or None)."""
    found = []
    for path in (run / "checkpoints").glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", path.name)
        if m:
            steps = int(m.group(1))
            stats = run / "checkpoints" / f"model_vecnormalize_{steps}_steps.npz"
            present = has_normalization(run / "checkpoints", stats.stem)  # npz or pkl
            found.append((steps, path, stats if present else None))
    return sorted(found, key=lambda c: c[0], reverse=True)


def finished_run(run: str | Path, timesteps: int | None = None) -> bool:
    """True if ``run`` is a complete ``train`` run of at least ``timesteps`` steps (of any
    length when None); a shorter or interrupted run is not (``resume`` continues it)."""
    run = Path(run)
    if not is_completed_run(run, "train") or read_marker(run).get("status") != "complete":
        return False
    done = int(json.loads((run / "train.json").read_text())[-1]["timesteps"])
    return timesteps is None or done >= timesteps


def has_checkpoint(run: str | Path) -> bool:
    """True if ``run`` holds a checkpoint that ``train(..., resume=True)`` can continue."""
    return bool(_checkpoints(Path(run)))


#: What a damaged (truncated, killed while saving) checkpoint raises when loaded.
_DAMAGED = (zipfile.BadZipFile, EOFError, pickle.UnpicklingError, ValueError, KeyError, OSError)


def _resume_from(
    run: Path, cls: Any, env: VecEnv, tb: str, hp: dict[str, Any], trust: bool
) -> tuple[Any, VecEnv, int]:
    """Load the newest checkpoint that loads whole; older ones stand in for damaged ones
    (a file that would need unpickling is not damage: it is refused, unless trusted)."""
    candidates = _checkpoints(run)
    if not candidates:
        raise InputError(f"{run}: no checkpoint in {run / 'checkpoints'} to resume from")
    for steps, path, stats in candidates:
        try:
            venv = env
            stacked = env.stacked_obs.n_stack if isinstance(env, VecFrameStack) else None
            inner = env.venv if stacked else env
            if stats is not None and isinstance(inner, VecNormalize):
                venv = load_normalization(stats, inner.venv, training=True, trust=trust)
                if stacked:
                    venv = VecFrameStack(venv, stacked)
            spaces = (venv.observation_space, venv.action_space)
            model = load_model(
                cls,
                path,
                hyperparams=hp,
                spaces=spaces,
                trust=trust,
                env=venv,
                device="cpu",
                tensorboard_log=tb,
            )
        except UntrustedFileError:
            raise
        except _DAMAGED as exc:
            warnings.warn(
                f"checkpoint {path.name} is damaged ({type(exc).__name__}: {exc}); "
                "trying the one before it",
                stacklevel=2,
            )
            continue
        if path is not candidates[0][1]:
            print(f"resuming from {path.name} (newer checkpoints are damaged)", file=sys.stderr)
        return model, venv, steps
    raise InputError(f"{run}: every checkpoint is damaged; nothing to resume from")


def _eval_interval(
    algo: str, hp: dict[str, Any], total: int, n_envs: int, given: int | None
) -> int:
    """Vector steps between evaluations and checkpoints.

    At most 10 a run (``total // 10`` environment steps) and never more often than once
    a PPO rollout (``n_steps`` x ``n_envs``) or 1000 SAC steps: a short run evaluates
    rarely or only at the end, instead of on every vector step.
    """
    if given is not None:
        return max(integer("eval_freq", given, low=1) // n_envs, 1)
    rollout = int(hp.get("n_steps", 2048)) * n_envs
    floor = rollout if algo in ON_POLICY else max(1000, n_envs)
    return max(max(total // 10, floor) // n_envs, 1)


def _load_evaluations(callback: EvalCallback, path: Path) -> None:
    """Start EvalCallback from the history of earlier sessions (kept on resume)."""
    if not path.exists():
        return
    with np.load(path) as data:
        callback.evaluations_timesteps = [int(t) for t in data["timesteps"]]
        callback.evaluations_results = [list(r) for r in data["results"]]
        callback.evaluations_length = [list(r) for r in data["ep_lengths"]]
        if "successes" in data:
            callback.evaluations_successes = [list(r) for r in data["successes"]]
    if callback.evaluations_results:
        callback.best_mean_reward = float(max(np.mean(r) for r in callback.evaluations_results))


def is_train_run(run: Path) -> bool:
    """Whether ``run`` is a run directory of :func:`train` (its ``config.yml``; a marker,
    where there is one, of ``spurgear train``)."""
    marker = read_marker(run)
    return (run / "config.yml").exists() and (marker is None or marker.get("command") == "train")


def train(
    algo: str = "ppo",
    action_mode: str | None = None,
    *,
    timesteps: int | None = None,
    n_envs: int | None = None,
    seed: int | None = None,
    out: str | Path = "runs/agent",
    config: str | Path | None = None,
    resume: bool = False,
    progress_bar: bool = False,
    eval_freq: int | None = None,
    verbose: int = 0,
    on_evaluation: Callable[[int, dict[str, float]], object] | None = None,
    env_id: str | None = None,
    threads: int | None = 1,
    trust: bool = False,
    validation: bool = False,
    callbacks: Sequence[BaseCallback] = (),
) -> Path:
    """Train an agent and write its run directory (see the module docstring).

    Parameters
    ----------
    algo : {"ppo", "sac", "td3", "ppo_lstm"}
    action_mode : {"torque", "contact_ratio"}, optional
        Without ``env_id``: its id (``SpurGear-v0``, ``SpurGearContactRatio-v0``; torque
        by default). With it: must be the id's mode if given.
    timesteps, n_envs : int, optional
        Override the hyperparameter file's ``n_timesteps`` and ``n_envs`` (each >= 1).
    seed : int, optional
        Seeds the algorithm and the environments (independent streams of
        ``SeedSequence(seed)``: :func:`gear_env.support.seeding.stream_seeds`), >= 0;
        default 0. A resumed run keeps its own (another one is refused).
    out : path
        Run directory. Refused if it holds anything, unless ``resume``.
    config : path, optional
        An rl-zoo3-format YAML (or TOML) file instead of the shipped one; read as data.
    resume : bool
        Continue the run in ``out`` from its newest intact checkpoint up to ``timesteps``
        in total, with the settings stored in its ``config.yml`` (left as it is).
    eval_freq : int, optional
        Environment steps between evaluations and checkpoints (default:
        :func:`_eval_interval`).
    on_evaluation : callable, optional
        Called after each evaluation with the timesteps so far and the protocol's metrics
        (what ``eval/protocol.jsonl`` gets); a Ray Tune trial reports them through it.
    env_id : str, optional
        Any registered gear_env id (``SpurGearBenchmark-v0``, ``SpurGearSensors-v0``,
        ...): its registered arguments, episode length and hyperparameter entry.
    threads : int or None
        torch's intra-op threads for this process (default 1: the networks are small and
        a second thread is slower on these 2-core machines when runs share the cores;
        None leaves torch's setting).
    trust : bool
        On ``resume``: read checkpoints' statistics that only a pickle holds (runs written
        before the npz files), with a warning (:mod:`agents.run_files`).
    validation : bool
        Also score each evaluation on the task's version-2 validation set
        (``validation_score``, ``validation_reduction_db`` in the metrics; a search's
        trials are judged on them). Selection stays on the train set.
    callbacks : sequence of stable_baselines3 callbacks, optional
        Called with the run's own (checkpoints, evaluations), after them, at every step:
        to log what the learner sees (``tools/exploration_cost.py``).

    Notes
    -----
    The settings, environments and model are all built before the directory is
    created, so a mistake leaves nothing behind; a run that fails before its first
    checkpoint removes the directory it created. One process at a time may write a run
    (a lock beside it). The marker file says ``running`` or ``complete``.
    """
    run = Path(out)
    task = resolve_task(action_mode, env_id)
    if validation and task_set(task.env_id, "validation") is None:
        raise InputError(f"{task.env_id} has no validation set to score on (--validation)")
    settings = _settings(
        run,
        algo=algo,
        task=task,
        timesteps=timesteps,
        n_envs=n_envs,
        seed=seed,
        config=config,
        resume=resume,
        eval_freq=eval_freq,
    )
    if threads is not None:
        import torch

        torch.set_num_threads(integer("threads", threads, low=1))
    created = not run.exists()
    run.parent.mkdir(parents=True, exist_ok=True)
    with TargetLock(run):
        env = eval_env = None
        try:
            env, eval_env = _make_envs(settings)
            if resume:
                model, env, done = _resume_from(
                    run, ALGOS[algo], env, str(run / "tb"), settings.hp, trust
                )
            else:
                model, done = _new_model(run, settings, env, verbose), 0
            write_marker(run, "train", "running")
            _learn(
                run,
                settings,
                model,
                env,
                eval_env,
                done=done,
                progress_bar=progress_bar,
                on_evaluation=on_evaluation,
                validation=validation,
                callbacks=callbacks,
            )
        except BaseException:
            if created and not _checkpoints(run):
                shutil.rmtree(run, ignore_errors=True)
            raise
        finally:
            for e in (env, eval_env):
                if e is not None:
                    e.close()
    return run


@dataclass(frozen=True)
class TrainingSettings:
    """A checked request of :func:`train`: what a run is trained with.

    Attributes
    ----------
    algo : str
    task : Task
    raw : dict
        The hyperparameter entry as written (``config.yml`` keeps it so).
    where : str
        Where the entry was read (for messages).
    hp : dict
        The entry resolved (:func:`agents.config.resolve_entry`).
    total, n_envs, seed, freq : int
        Timesteps in total, environments, seed, steps between evaluations.
    resume : bool
    """

    algo: str
    task: Task
    raw: dict[str, Any]
    where: str
    hp: dict[str, Any]
    total: int
    n_envs: int
    seed: int
    freq: int
    resume: bool

    @property
    def normalize(self) -> Any:
        return self.hp.get("normalize", False)

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.hp.get("env_kwargs") or {})

    @property
    def frame_stack(self) -> int | None:
        return self.hp.get("frame_stack")

    @property
    def env_wrapper(self) -> tuple[str, dict[str, Any]] | None:
        return self.hp.get("env_wrapper")

    @property
    def algo_kwargs(self) -> dict[str, Any]:
        return {k: v for k, v in self.hp.items() if k not in NOT_ALGO_KEYS}


def _settings(
    run: Path,
    *,
    algo: str,
    task: Task,
    timesteps: int | None,
    n_envs: int | None,
    seed: int | None,
    config: str | Path | None,
    resume: bool,
    eval_freq: int | None,
) -> TrainingSettings:
    """The checked settings of a new run, or of the run in ``run`` to resume."""
    _check_modes(algo, task)
    if timesteps is not None:
        timesteps = integer("timesteps", timesteps, low=1)
    if n_envs is not None:
        n_envs = integer("n_envs", n_envs, low=1)
    if seed is not None:
        seed = integer("seed", seed, low=0)
    if resume:
        if not is_train_run(run):
            raise InputError(f"{run} is not a spurgear train run: nothing to resume")
        recorded = read_run_config(run)
        if (recorded.get("algo"), run_task(recorded).env_id) != (algo, task.env_id):
            raise InputError(
                f"{run} was trained with --algo {recorded.get('algo')} --env "
                f"{run_task(recorded).env_id}; resume it with the same"
            )
        if config is not None:
            raise InputError("--resume uses the run's own config.yml; do not pass --config")
        raw = dict(recorded["hyperparams"])
        where = f"{run / 'config.yml'}: hyperparams"
        n_envs = int(recorded["n_envs"]) if n_envs is None else n_envs
        if seed is not None and seed != int(recorded["seed"]):
            raise InputError(
                f"{run} was trained with --seed {recorded['seed']}; a resumed run keeps "
                f"its seed (drop --seed {seed}, or train a new run)"
            )
        seed = int(recorded["seed"])
        total = int(recorded["timesteps"]) if timesteps is None else timesteps
    else:
        if run.exists() and (not run.is_dir() or any(run.iterdir())):
            what = (
                "holds a run; pass --resume to continue it"
                if is_train_run(run)
                else ("exists and is not empty; choose another --out")
            )
            raise OutputExistsError(f"{run} {what}")
        raw, where = _raw_entry(algo, task, config)
        seed = 0 if seed is None else seed
    hp = resolve_entry(raw, where, _algo_parameters(algo))
    if n_envs is None:
        n_envs = int(hp.get("n_envs", 1))
    if not resume:
        total = int(timesteps if timesteps is not None else hp.get("n_timesteps", 100_000))
    # SB3 on these tasks: 1-3 k steps/s on a core; 10 k/s bounds the time from below.
    check_time(1e-4 * total, f"--timesteps {total}", "fewer --timesteps (or a cluster: tune)")
    freq = _eval_interval(algo, hp, total, n_envs, eval_freq)
    return TrainingSettings(
        algo=algo,
        task=task,
        raw=raw,
        where=where,
        hp=hp,
        total=total,
        n_envs=n_envs,
        seed=seed,
        freq=freq,
        resume=resume,
    )


def _make_envs(settings: TrainingSettings) -> tuple[VecEnv, VecEnv]:
    """The training environments and the evaluation environment: the run seed's
    "train" and "evaluation" streams (:func:`gear_env.support.seeding.stream_seeds`)."""
    # The evaluation environment gets the same wrappers (SB3's EvalCallback requires it
    # to sync VecNormalize); what it reports is VecMonitor's, the task's return.
    common = dict(
        env_kwargs=settings.env_kwargs,
        frame_stack=settings.frame_stack,
        env_wrapper=settings.env_wrapper,
        learner_penalty=settings.hp.get(LEARNER_PENALTY),
    )
    env = make_env(settings.task, settings.n_envs, settings.seed, settings.normalize, **common)
    eval_env = make_env(
        settings.task, 1, settings.seed, settings.normalize, training=False, **common
    )
    return env, eval_env


def _check_actor_entries(settings: TrainingSettings, env: VecEnv) -> None:
    """Refuse an asymmetric actor-critic whose actor would read privileged entries, or
    not all of the task's: ``actor_entries`` must be the task's observation size."""
    kwargs = settings.hp.get("policy_kwargs") or {}
    stack = settings.frame_stack if (settings.frame_stack or 1) > 1 else None
    frame = int(np.prod(env.observation_space.shape)) // (stack or 1)
    task_entries = frame - int(env.get_attr("privileged_size")[0])
    if kwargs.get("actor_entries") != task_entries or kwargs.get("frame_entries") != (
        frame if stack else None
    ):
        stacked = f", frame_entries={frame}" if stack else ""
        raise InputError(
            f"{settings.where}: policy_kwargs must give actor_entries={task_entries}"
            f"{stacked} (the task's observation, followed by the privileged entries in "
            f"each frame), got actor_entries={kwargs.get('actor_entries')!r}, "
            f"frame_entries={kwargs.get('frame_entries')!r}"
        )


def _new_model(run: Path, settings: TrainingSettings, env: VecEnv, verbose: int) -> Any:
    """The algorithm's model for a new run, and the run's ``config.yml``."""
    cls = ALGOS[settings.algo]
    hp = settings.hp
    kwargs = settings.algo_kwargs
    noise = action_noise(hp, int(np.prod(env.action_space.shape or (1,))))
    if noise is not None:
        kwargs["action_noise"] = noise
    policy = policy_argument(cls, hp.get("policy", "MlpPolicy"))
    if settings.env_wrapper is not None and settings.env_wrapper[0] == PRIVILEGED_WRAPPER:
        _check_actor_entries(settings, env)
    try:
        model = cls(
            policy,
            env,
            seed=settings.seed,
            device="cpu",
            tensorboard_log=str(run / "tb"),
            verbose=verbose,
            **kwargs,
        )
    except (AssertionError, TypeError, ValueError, KeyError) as exc:
        raise InputError(f"{settings.where}: refused by {cls.__name__}: {exc}") from None
    residual = settings.env_wrapper is not None and settings.env_wrapper[0] == RESIDUAL_WRAPPER
    if settings.algo in OFF_POLICY and (residual or hp.get(QUIET_START)):
        from agents.residual import START_LOG_STD, start_at_base

        # A residual starts at its base (PPO's does by SB3's init); quiet_start: at 0.
        start_at_base(model, log_std=hp.get(START_LOG_STD_KEY, START_LOG_STD))
    run.mkdir(exist_ok=True)
    record = {
        "algo": settings.algo,
        "action_mode": settings.task.action_mode,
        "env_id": settings.task.env_id,
        "timesteps": settings.total,
        "n_envs": settings.n_envs,
        "seed": settings.seed,
        "hyperparams": settings.raw,
    }
    (run / "config.yml").write_text(yaml.safe_dump(record, sort_keys=False))
    return model


def _time_before(run: Path, done: int) -> float:
    """The training wall time [s] a run resumed at step ``done`` had spent: the time of
    its evaluation at that step (checkpoints are taken where it evaluates, so an
    interrupted sitting counts up to its last checkpoint), else the completed sittings'
    (``train.json``), else 0."""
    if done == 0:
        return 0.0
    if (run / "eval" / "protocol.jsonl").exists():
        at = [r for r in protocol_rows(run) if int(r["timesteps"]) == done]
        if at and "wall_time_s" in at[0]:
            return float(at[0]["wall_time_s"])
    if (run / "train.json").exists():
        return sittings_wall_time(run)
    return 0.0
    path = run / "eval" / "protocol.jsonl"
    rows = [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []
    at = [r["wall_time_s"] for r in rows if r.get("timesteps") == done and "wall_time_s" in r]
    if at:
        return float(at[-1])
    if (run / "train.json").exists():
        return sum(float(r["wall_time_s"]) for r in json.loads((run / "train.json").read_text()))
    return 0.0


def _learn(
    run: Path,
    settings: TrainingSettings,
    model: Any,
    env: VecEnv,
    eval_env: VecEnv,
    *,
    done: int,
    progress_bar: bool,
    on_evaluation: Callable[[int, dict[str, float]], object] | None = None,
    validation: bool = False,
    callbacks: Sequence[BaseCallback] = (),
) -> None:
    task, algo, freq, total = settings.task, settings.algo, settings.freq, settings.total
    env_kwargs, frame_stack, resume = settings.env_kwargs, settings.frame_stack, settings.resume
    (run / "eval").mkdir(exist_ok=True)
    (run / "best").mkdir(exist_ok=True)
    # The sitting's clock; the evaluations' training time adds the earlier sittings'.
    t0 = time.perf_counter()
    # Torque mode: best/ is the protocol's choice on the train set; contact-ratio mode:
    # EvalCallback's on its own evaluation episode.
    torque = task.action_mode == "torque"
    evaluation = EvalCallback(
        eval_env,
        n_eval_episodes=1,
        eval_freq=freq,
        log_path=str(run / "eval"),
        best_model_save_path=None if torque else str(run / "best"),
        deterministic=True,
        callback_after_eval=ProtocolMetrics(
            task,
            run / "eval" / "protocol.jsonl",
            env_kwargs=env_kwargs,
            on_evaluation=on_evaluation,
            best=run / "best" if torque else None,
            frame_stack=frame_stack,
            validation=validation,
            env_wrapper=settings.env_wrapper,
            started=t0 - _time_before(run, done),
        ),
        callback_on_new_best=None
        if torque
        else _SaveNormalizeWithBest(run / "best" / NORMALIZATION),
        verbose=0,
    )
    _load_evaluations(evaluation, run / "eval" / "evaluations.npz")
    checkpoints = _Checkpoints(freq, str(run / "checkpoints"), name_prefix="model")
    model.learn(
        total_timesteps=max(total - done, 0),
        callback=CallbackList([checkpoints, evaluation, *callbacks]),
        reset_num_timesteps=not resume,
        progress_bar=progress_bar,
        tb_log_name=algo,
    )
    wall = time.perf_counter() - t0
    model.save(run / "model.zip")
    # The final model is also the newest checkpoint: a later --resume starts from it.
    steps = int(model.num_timesteps)
    model.save(run / "checkpoints" / f"model_{steps}_steps.zip")
    vecnorm = unwrap_vec_normalize(env)
    if vecnorm is not None:
        save_normalization(vecnorm, run / NORMALIZATION)
        save_normalization(vecnorm, run / "checkpoints" / f"model_vecnormalize_{steps}_steps.npz")
    record = {"timesteps": steps, "wall_time_s": wall, "resumed_from": done}
    history = json.loads((run / "train.json").read_text()) if (run / "train.json").exists() else []
    (run / "train.json").write_text(json.dumps([*history, record], indent=2) + "\n")
    write_marker(run, "train", "complete")
