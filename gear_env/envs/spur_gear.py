"""The old way to build a task: ``SpurGearEnv(action_mode=..., **arguments)``.

Each task is its own class, built from its config
(:class:`~gear_env.envs.torque.TorqueTask`, :class:`~gear_env.envs.design.DesignTask`;
:mod:`gear_env.envs.config`), and each registered id names one
(:mod:`gear_env.envs.registration`). :func:`SpurGearEnv` keeps the call of release 0.1
working, with a ``DeprecationWarning``, until release 0.3.0 (CHANGELOG.md). The manual is
docs/environment.md.
"""

from __future__ import annotations

import warnings
from typing import Any

from gear_env.envs.core import SpurGearTask
from gear_env.envs.design import DesignTask
from gear_env.envs.torque import TorqueTask
from gear_env.support.validation import InputError

__all__ = ["TASKS", "SpurGearEnv"]

#: The task class of each action mode.
TASKS: dict[str, type[SpurGearTask]] = {
    "torque": TorqueTask,
    "contact_ratio": DesignTask,
}


def SpurGearEnv(action_mode: str = "torque", **kwargs: Any) -> SpurGearTask:
    """The task of ``action_mode`` with ``kwargs`` as its arguments (deprecated).

    ``SpurGearEnv()`` is ``TorqueTask()``, ``SpurGearEnv(action_mode="contact_ratio")``
    is ``DesignTask()``; both classes take the same keywords.

    Raises
    ------
    InputError
        An unknown action mode, or an argument the task does not take.
    """
    if action_mode not in TASKS:
        raise InputError(f"action_mode must be 'torque' or 'contact_ratio', got {action_mode!r}")
    warnings.warn(
        f"SpurGearEnv(action_mode={action_mode!r}) is deprecated and goes away in release "
        f"0.3.0: use {TASKS[action_mode].__name__}(...) or gym.make(id)",
        DeprecationWarning,
        stacklevel=2,
    )
    return TASKS[action_mode](**kwargs)
