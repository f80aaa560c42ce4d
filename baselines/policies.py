"""Every baseline controller by name: :func:`make_policy`."""

from __future__ import annotations

from typing import Any

from baselines.controllers import POLICIES, Policy
from baselines.output_feedback import OUTPUT_POLICIES
from gear_env.support.validation import InputError

__all__ = ["ALL_POLICIES", "make_policy"]

#: The full-state controllers (:data:`baselines.controllers.POLICIES`), then the
#: output-feedback ones (:data:`baselines.output_feedback.OUTPUT_POLICIES`).
ALL_POLICIES: dict[str, type] = {**POLICIES, **OUTPUT_POLICIES}


def make_policy(name: str, **kwargs: Any) -> Policy:
    """A controller by name: the full-state ``zero``, ``lqr``, ``feedforward``,
    ``periodic-lqr``, or the output-feedback ``lqg``, ``fxlms``."""
    if name not in ALL_POLICIES:
        raise InputError(f"unknown policy {name!r}; known: {', '.join(ALL_POLICIES)}")
    return ALL_POLICIES[name](**kwargs)
