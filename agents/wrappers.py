"""The environment wrappers a hyperparameter file's ``env_wrapper`` may name.

rl-zoo3 names a wrapper by its import path; a file is data, so only these are applied
(nothing is imported by name): a residual policy's task (:mod:`agents.residual`) and the
privileged observation of an asymmetric actor-critic (:mod:`agents.privileged`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from agents.privileged import Privileged
from agents.residual import Residual, ResidualController
from gear_env.support.validation import InputError

__all__ = ["WRAPPERS", "check_arguments"]

#: The wrappers by the import path rl-zoo3 would use
#: (``agents.residual.Residual``, ``agents.privileged.Privileged``).
WRAPPERS: dict[str, type[gym.Wrapper]] = {
    f"{cls.__module__}.{cls.__qualname__}": cls for cls in (Residual, Privileged)
}


def check_arguments(name: str, kwargs: Mapping[str, Any]) -> None:
    """The wrapper's own checks of its arguments, before any environment is built
    (TypeError or InputError)."""
    if WRAPPERS[name] is Residual:
        ResidualController(**kwargs)
    elif kwargs:
        raise InputError(f"takes no arguments, got {', '.join(kwargs)}")
