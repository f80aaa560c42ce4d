"""The published agents (runs/results/models) load and score to the committed table."""

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

from agents.benchmark import evaluate_published
from agents.run_files import MANIFEST, verify_manifest

RESULTS = Path(__file__).resolve().parents[1] / "runs" / "results"
MODELS = RESULTS / "models"
#: Relative tolerance of a published float32 policy's scores across CPUs. A dot product
#: of n float32 terms is exact to about n 2^-24 relative, and the order and fusing of its
#: additions (FMA, vector width) differ between CPUs: 64- and 256-wide layers give up to
#: 4e-6 and 1.5e-5 relative per action. The loop is stable, so the episode's dB and score
#: move by that order; measured between two CPUs: 2.2e-6. 1e-4 leaves a factor of 7 over
#: the bound, and is 50 times below the table's printed precision (0.01 dB of 8 dB).
FLOAT32_REL = 1e-4


def test_a_published_model_scores_the_committed_numbers():
    summary = json.loads((RESULTS / "agents.json").read_text())
    entry = summary["entries"]["ppo_full_state"]
    committed = entry["results"]["heldout"]["agents"]["seed_000"]
    scores = evaluate_published(MODELS / "ppo_full_state" / "seed_000", "heldout")
    assert [s.label for s in scores] == [r["label"] for r in committed]
    for s, r in zip(scores, committed, strict=True):
        assert s.score == pytest.approx(r["score"], rel=FLOAT32_REL, abs=1e-9)
        assert s.reduction_db == pytest.approx(r["reduction_db"], rel=FLOAT32_REL, abs=1e-9)


def test_the_published_models_match_their_manifest_and_hold_no_pickle():
    listed = json.loads((MODELS / MANIFEST).read_text())["files"]
    summary = json.loads((RESULTS / "agents.json").read_text())
    tables = {**summary["entries"], **summary["designs"]}
    runs = sorted(p.parent for p in MODELS.glob("*/seed_*/config.yml"))
    assert len(runs) == sum(t["seeds"] for t in tables.values())
    for run in runs:
        assert verify_manifest(run)
        assert (run / "vecnormalize.npz").is_file()
    assert not list(MODELS.rglob("*.pkl"))
    on_disk = {p.relative_to(MODELS).as_posix() for p in MODELS.rglob("*") if p.is_file()}
    assert on_disk - {MANIFEST} == set(listed)


def test_a_published_protocol_two_model_scores_its_committed_test_numbers():
    """runs/results/v2: a model of the first published entry loads and scores two
    episodes of its sealed test set to the committed numbers (the report's own reading)."""
    import dataclasses

    from gear_env.envs.evaluation_sets import evaluation_set

    entry = json.loads((RESULTS / "v2" / "entries" / "ppo_fault.json").read_text())
    at = entry["sets"]["fault-test"]["budgets"]["5000000"]
    model = RESULTS / "v2" / "models" / "ppo_fault" / "budget_5000000" / "seed_000"
    assert verify_manifest(model)
    selection = json.loads((model / "selection.json").read_text())
    assert selection["timesteps"] == at["selected_timesteps"]["seed_000"]
    full = evaluation_set("fault-test", unseal=True)
    two = dataclasses.replace(
        full, points=full.points[:1], seeds=full.seeds[:2], distributions=full.distributions[:1]
    )
    committed = at["agents"]["seed_000"][:2]  # point 0, seeds 300 and 301
    scores = evaluate_published(model, two)
    for s, r in zip(scores, committed, strict=True):
        assert (s.point, s.seed) == (r["point"], r["seed"])
        assert s.score == pytest.approx(r["score"], rel=FLOAT32_REL, abs=1e-9)
        assert s.reduction_db == pytest.approx(r["reduction_db"], rel=FLOAT32_REL, abs=1e-9)
