"""The shipped hyperparameter files as Python modules, for rl-zoo3's ``--conf-file``.

rl-zoo3 reads a YAML file's ``policy_kwargs`` string with ``eval`` in its own globals,
where the package's policy parts (:mod:`agents.policies`) are unknown. It also accepts a
module path, whose ``hyperparams`` it takes as they are. The modules here read the YAML
files as data (:func:`agents.config.parse_expression`, no ``eval``) and hand rl-zoo3 the
same entries with ``policy_kwargs`` already a mapping of real classes; every other key
stays as written, for rl-zoo3 to read as it does a YAML file::

    python -m rl_zoo3.train --algo ppo --env SpurGear-v0 --gym-packages gear_env \\
        --conf-file agents.zoo.ppo_phase_linear
"""

from __future__ import annotations

from typing import Any

from agents.config import parse_expression, read_config
from agents.train import HYPERPARAMS

__all__ = ["zoo_hyperparams"]


def zoo_hyperparams(name: str) -> dict[str, dict[str, Any]]:
    """The entries of ``agents/hyperparams/NAME``, ``policy_kwargs`` parsed."""
    path = HYPERPARAMS / name
    out = {}
    for env_id, entry in read_config(path).items():
        entry = dict(entry)
        if isinstance(entry.get("policy_kwargs"), str):
            entry["policy_kwargs"] = parse_expression(
                entry["policy_kwargs"], f"{path}: {env_id}: policy_kwargs"
            )
        out[env_id] = entry
    return out
