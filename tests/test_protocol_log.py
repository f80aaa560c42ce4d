"""A run's evaluation log and the checkpoint-selection rule that the benchmark's report
and a search's judge share."""

import json

import pytest

from agents.protocol_log import (
    protocol_rows,
    protocol_scores,
    select_at,
    selected_row,
    sittings_wall_time,
)
from gear_env.support.validation import InputError


def test_a_budget_keeps_the_best_train_score_at_or_before_it():
    scores = {100: 0.2, 200: 0.5, 300: 0.5, 400: 0.9}
    assert select_at(scores, 100) == 100
    assert select_at(scores, 350) == 200  # the earliest of equal scores
    assert select_at(scores, 400) == 400
    with pytest.raises(InputError, match="no evaluation at or before 50"):
        select_at(scores, 50)


def _log(run, rows):
    (run / "eval").mkdir(parents=True)
    text = "".join(json.dumps(r) + "\n" for r in rows)
    (run / "eval" / "protocol.jsonl").write_text(text + "\n")  # a blank line is skipped


def test_the_selected_row_is_the_train_sets_choice_not_the_last_or_the_best_validation(
    tmp_path,
):
    run = tmp_path / "run"
    _log(
        run,
        [
            {"timesteps": 100, "score": 0.1, "validation_score": 0.9},
            {"timesteps": 200, "score": 0.6, "validation_score": 0.2},
            {"timesteps": 300, "score": 0.4, "validation_score": 0.1},
            # a resumed run evaluates 300 again: its last line holds
            {"timesteps": 300, "score": 0.7, "validation_score": 0.3},
            {"timesteps": 400, "score": 0.7, "validation_score": -1.0},
        ],
    )
    assert [r["timesteps"] for r in protocol_rows(run)] == [100, 200, 300, 400]
    assert protocol_scores(run) == {100: 0.1, 200: 0.6, 300: 0.7, 400: 0.7}
    # the best train score, the earliest of equal ones: not 400 (last), not 100 (best
    # validation)
    assert selected_row(run)["validation_score"] == 0.3
    assert selected_row(run, budget=250)["timesteps"] == 200
    empty = tmp_path / "empty"
    _log(empty, [])
    with pytest.raises(InputError, match="has no evaluation"):
        selected_row(empty)


def test_a_runs_wall_time_sums_its_completed_sittings(tmp_path):
    (tmp_path / "train.json").write_text(
        json.dumps(
            [{"timesteps": 100, "wall_time_s": 12.5}, {"timesteps": 300, "wall_time_s": 30}]
        )
    )
    assert sittings_wall_time(tmp_path) == 42.5
