"""A run's evaluation log, ``RUN/eval/protocol.jsonl``, and the rule that selects its
checkpoint.

Every evaluation of a ``spurgear train`` run appends one JSON line: the step count, the
protocol's metrics on the task's ``train`` set (``score``, ``reduction_db``, ...), on a
search its ``validation_score`` too, and the wall time. A resumed run may repeat a step
count; its last line of that count is the one that holds.

The checkpoint a run delivers at a budget is its best ``train`` score at or before it,
the earliest of equal ones (:func:`select_at`): the benchmark reports that checkpoint
on the sealed test set, and a search or its confirmation judges a setting by the
validation score of that same checkpoint (:func:`selected_row`), so that a decision
is taken on what the protocol would deliver, not on whichever evaluation came last.

Beside it, ``RUN/train.json`` holds one record a completed sitting (its step count and
wall time); :func:`sittings_wall_time` sums them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from gear_env.support.validation import InputError

__all__ = [
    "protocol_rows",
    "protocol_scores",
    "select_at",
    "selected_row",
    "sittings_wall_time",
]


def protocol_rows(run: Path) -> list[dict[str, Any]]:
    """A run's evaluations in step order, one a step count (the last line of a count:
    a resumed run may repeat one)."""
    text = (Path(run) / "eval" / "protocol.jsonl").read_text()
    rows = {}
    for line in text.splitlines():
        if line.strip():
            row = json.loads(line)
            rows[int(row["timesteps"])] = row
    return [rows[t] for t in sorted(rows)]


def protocol_scores(run: Path, key: str = "score") -> dict[int, float]:
    """A run's protocol ``key`` at each evaluation, keyed by its step count."""
    return {int(r["timesteps"]): float(r[key]) for r in protocol_rows(run)}


def select_at(scores: dict[int, float], budget: int) -> int:
    """The step count of the best ``train`` score at or before ``budget`` (the earliest
    of equal ones): what a run stopped at ``budget`` would have kept."""
    seen = sorted(t for t in scores if t <= budget)
    if not seen:
        raise InputError(f"no evaluation at or before {budget} steps")
    return max(seen, key=lambda t: (scores[t], -t))


def selected_row(run: Path, budget: int | None = None) -> dict[str, Any]:
    """The evaluation of the checkpoint a run selects at ``budget`` (default: its last
    evaluation's step count) by :func:`select_at`: its line of the log."""
    rows = {int(r["timesteps"]): r for r in protocol_rows(run)}
    if not rows:
        raise InputError(f"{run} has no evaluation in eval/protocol.jsonl")
    chosen = select_at(
        {t: float(r["score"]) for t, r in rows.items()}, max(rows) if budget is None else budget
    )
    return rows[chosen]


def sittings_wall_time(run: Path) -> float:
    """The wall time [s] of a run's completed sittings: the sum over ``train.json``."""
    records = json.loads((Path(run) / "train.json").read_text())
    return float(sum(float(r["wall_time_s"]) for r in records))
