"""Every baseline controller by name: :func:`make_policy`."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from baselines.controllers import POLICIES, NominalPeriodicLQRPolicy, Policy
from baselines.oracle import ConstrainedMPCPolicy
from baselines.output_feedback import OUTPUT_POLICIES
from gear_env.support.validation import InputError

__all__ = ["ALL_POLICIES", "KNOWN_POLICIES", "NOMINAL_POLICIES", "ORACLES", "make_policy"]

#: The full-state controllers (:data:`baselines.controllers.POLICIES`), then the
#: output-feedback ones (:data:`baselines.output_feedback.OUTPUT_POLICIES`): what
#: ``spurgear evaluate all`` scores.
ALL_POLICIES: dict[str, type] = {**POLICIES, **OUTPUT_POLICIES}
#: The constrained references (:mod:`baselines.oracle`): the MPC keeping contact, and
#: keeping the cost's force floor. Named on their own (``spurgear evaluate mpc``), not
#: among ``all``: they are references, as the periodic optimum is the score's 1.
ORACLES: dict[str, Callable[..., Policy]] = {
    "mpc": ConstrainedMPCPolicy,
    "mpc-cost": partial(ConstrainedMPCPolicy, floor="cost"),
}
#: Controllers designed on the nominal model where the task hides model scales or a
#: fault (the residual policies' bases, :mod:`agents.residual`; the table of where
#: learning wins). Named on their own, not among ``all``, whose tables were published
#: without them.
NOMINAL_POLICIES: dict[str, Callable[..., Policy]] = {"nominal-lqr": NominalPeriodicLQRPolicy}
#: Every name :func:`make_policy` builds.
KNOWN_POLICIES: dict[str, Callable[..., Policy]] = {
    **ALL_POLICIES,
    **NOMINAL_POLICIES,
    **ORACLES,
}


def make_policy(name: str, **kwargs: Any) -> Policy:
    """A controller by name: the full-state ``zero``, ``lqr``, ``feedforward``,
    ``periodic-lqr``, the output-feedback ``lqg``, ``fxlms``, or the constrained
    references ``mpc``, ``mpc-cost``."""
    if name not in KNOWN_POLICIES:
        raise InputError(f"unknown policy {name!r}; known: {', '.join(KNOWN_POLICIES)}")
    return KNOWN_POLICIES[name](**kwargs)
