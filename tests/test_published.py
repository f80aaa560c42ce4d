"""The published agents (runs/results/models) load and score to the committed table."""

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

from agents.benchmark import evaluate_published

RESULTS = Path(__file__).resolve().parents[1] / "runs" / "results"


def test_a_published_model_scores_the_committed_numbers():
    summary = json.loads((RESULTS / "agents.json").read_text())
    entry = summary["entries"]["ppo_full_state"]
    committed = entry["results"]["heldout"]["agents"]["seed_000"]
    scores = evaluate_published(RESULTS / "models" / "ppo_full_state" / "seed_000", "heldout")
    assert [s.label for s in scores] == [r["label"] for r in committed]
    for s, r in zip(scores, committed, strict=True):
        # float32 networks: the same machine gives the same bits; another CPU's vector
        # units may round the last digit of an action differently.
        assert s.score == pytest.approx(r["score"], rel=1e-6, abs=1e-9)
        assert s.reduction_db == pytest.approx(r["reduction_db"], rel=1e-6, abs=1e-9)
