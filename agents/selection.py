"""Scoring agents on the frozen evaluation sets of their own task.

A frozen set (:mod:`gear_env.envs.evaluation_sets`) is written for one registered id;
an agent trains on another (``SpurGear-v0``, ``SpurGearBenchmark-v0``, ...) with
arguments of its own. :func:`baselines.scores.set_for_task` places the set's points on
the agent's task: the set's id becomes the agent's, the agent's arguments that change
the task are added to the set's (so the open loop and the periodic optimum of each
episode are computed on the agent's own physics; a set's fault keeps its size where the
task would draw one), and the arguments that change only the observation
(:data:`baselines.scores.OBSERVATION_ONLY`, the one-hot phase) go to the agent's
environment alone.

:class:`SetJudge` holds one such set with its references, computed once, and scores a
policy on it: checkpoint selection during training runs it on ``train`` (never on
``heldout``), the benchmark's report on ``heldout``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.scores import (
    Reference,
    Score,
    aggregate,
    reference_table,
    score_set,
    set_for_task,
)
from gear_env.envs.evaluation_sets import EvaluationSet
from gear_env.support.validation import InputError

__all__ = ["SetJudge", "set_for_task", "summary_metrics"]


def summary_metrics(scores: list[Score]) -> dict[str, float]:
    """The protocol's numbers of a set's scores: score and dB IQMs, the optimum's dB,
    the mean saturated fraction and the episodes ended early."""
    agg = aggregate(scores)
    return {
        "score": agg["score_iqm"],
        "reduction_db": agg["reduction_db_iqm"],
        "optimum_reduction_db": agg["optimum_reduction_db_iqm"],
        "saturated_fraction": float(np.mean([s.saturated for s in scores])),
        "ended_early": float(agg["terminated"]),
    }


class SetJudge:
    """One frozen set on an agent's task, references computed once.

    Parameters
    ----------
    name : str or EvaluationSet
        A shipped set (``train``, ``heldout``, ...), or a set of one's own.
    env_id : str
        The agent's registered id.
    env_kwargs : dict, optional
        The agent's extra environment arguments (its hyperparameter file's
        ``env_kwargs``).
    steps : int, optional
        Episode length (default the id's registered one).
    references : list of Reference, optional
        The set's references as published before (the open loop and the optimum on each
        episode, in the set's order): used instead of computing them again. Refused if
        they are not of this set (its name, version and episodes).
    """

    def __init__(
        self,
        name: str | EvaluationSet,
        env_id: str,
        env_kwargs: dict[str, Any] | None = None,
        steps: int | None = None,
        references: list[Reference] | None = None,
    ) -> None:
        self.set, self.observation_kwargs = set_for_task(name, env_id, env_kwargs)
        self.steps = steps
        if references is None:
            self.references = reference_table(self.set, steps)
            return
        episodes = [(i, seed) for i, _, seed in self.set.episodes()]
        given = [(r.point, r.seed) for r in references]
        if given != episodes or any(
            (r.set, r.set_version) != (self.set.name, self.set.version) for r in references
        ):
            raise InputError(
                f"the references given are not those of set {self.set.name!r} version "
                f"{self.set.version} (its episodes, in order)"
            )
        self.references = list(references)

    def scores(self, policy: Any) -> list[Score]:
        """``policy``'s score on every episode of the set."""
        return score_set(
            policy, self.set, self.references, self.steps, env_kwargs=self.observation_kwargs
        )

    def metrics(self, policy: Any) -> dict[str, float]:
        """:func:`summary_metrics` of ``policy`` on the set."""
        return summary_metrics(self.scores(policy))
