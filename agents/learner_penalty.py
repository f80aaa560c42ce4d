"""The separation penalty a learner is trained on, apart from the task's.

The benchmark tasks end an episode when the teeth separate and charge a penalty (10^4
on ``SpurGearBenchmark-v0``) that exceeds the open-loop cost of a whole episode, so that
ending early never pays in the task's undiscounted return. A learner with discount
factor gamma weighs the cost of continuing over about 1/(1-gamma) steps only, so a far
smaller terminal value already makes separating worse than continuing for it, and the
few terminal transitions then do not dominate a critic's squared loss. (It does not set
the reward normalisation's scale: an exploring torque's own cost does, docs/agents.md,
"Protocol version 2".)

:class:`LearnerPenalty` replaces the task's penalty by another in what the learner
sees: at a step that terminates (not one that is truncated by the time limit) the
reward is ``reward + task_penalty - learner_penalty``. Every score, log and selection
still uses the task's own reward: the wrapper sits above ``VecMonitor``, whose logged
episode returns (and so EvalCallback's, whose environment is wrapped alike because SB3
syncs the normalisation along the chain) are the task's, and the frozen sets that
select and score a checkpoint are played on unwrapped environments.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from gear_env.support.validation import InputError, real_number

__all__ = ["LearnerPenalty", "separations"]


def separations(dones: Sequence[bool], infos: Sequence[dict[str, Any]]) -> np.ndarray:
    """Which of a vector step's episodes ended by a separation: done, and not truncated
    by the time limit (SB3's ``info["TimeLimit.truncated"]``)."""
    truncated = [info.get("TimeLimit.truncated", False) for info in infos]
    return np.asarray(dones, dtype=bool) & ~np.asarray(truncated, dtype=bool)


class LearnerPenalty(VecEnvWrapper):
    """Train on a separation penalty of ``penalty`` in place of the task's.

    Parameters
    ----------
    venv : VecEnv
        The training environments; every one must have the same ``separation_penalty``.
    penalty : float
        The learner's penalty at a terminating step, in the task's reward units (>= 0).
    """

    def __init__(self, venv: VecEnv, penalty: float) -> None:
        super().__init__(venv)
        self.penalty = real_number("learner_separation_penalty", penalty, low=0.0)
        task = {float(p) for p in venv.get_attr("separation_penalty")}
        if len(task) != 1:
            raise InputError(f"the environments' separation penalties differ: {sorted(task)}")
        #: What a terminating step's reward gains: the task's penalty less the learner's.
        self.shift = task.pop() - self.penalty

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, dones, infos = self.venv.step_wait()
        terminated = separations(dones, infos)
        if terminated.any():
            reward = reward.copy()
            reward[terminated] += self.shift
        return obs, reward, dones, infos
