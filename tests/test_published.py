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
#: On the sensor task the scores move further: the quantised encoders turn such float32
#: differences into other counts, so an episode's score moves by up to 7e-4 between a
#: batch of 192 episodes (the report's) and one of 2 (measured on sensors-train,
#: docs/agents.md "Scoring in batches"; 1.3e-4 on ppo_sensors' first test episode).
#: 2e-3 leaves a factor of 3 over that, and is 5 times below the printed precision.
SENSOR_ABS = 2e-3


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


def _published_v2() -> list[tuple[str, str, int, list[dict]]]:
    """(entry, report set, selected timesteps, committed scores of its first episode on
    each of the first two test contexts) of seed 0 at the 5 M budget, for every
    protocol-2 entry with a published seed: from its seed record, or from the entry's
    table (entries published before the seed records)."""
    v2 = RESULTS / "v2"
    out = {}

    def first_two(rows: list[dict]) -> list[dict]:
        return [next(r for r in rows if r["point"] == p) for p in (0, 1)]

    for path in sorted((v2 / "entries").glob("[!.]*.json")):  # (not the run marker)
        ((set_name, at),) = json.loads(path.read_text())["sets"].items()
        budget = at["budgets"]["5000000"]
        chosen = budget["selected_timesteps"]["seed_000"]
        rows = first_two(budget["agents"]["seed_000"])
        out[path.stem] = (path.stem, set_name, chosen, rows)
    for path in sorted((v2 / "seeds").glob("*/seed_000.json")):
        ((set_name, at),) = json.loads(path.read_text())["sets"].items()
        point = at["5000000"]
        entry = path.parent.name
        out.setdefault(entry, (entry, set_name, point["timesteps"], first_two(point["scores"])))
    return [out[k] for k in sorted(out)]


@pytest.mark.parametrize(("entry", "set_name", "chosen", "committed"), _published_v2())
def test_a_published_protocol_two_model_scores_its_committed_test_numbers(
    entry, set_name, chosen, committed
):
    """runs/results/v2: seed 0's 5 M-step model of every published entry loads with
    plain SB3 and through the package, and scores the first two contexts of its sealed
    test set (the first episode seed each) to the committed numbers (the report's own
    reading)."""
    import dataclasses

    from agents.run_files import read_run_config
    from agents.train import ALGOS
    from gear_env.envs.evaluation_sets import evaluation_set

    model = RESULTS / "v2" / "models" / entry / "budget_5000000" / "seed_000"
    assert verify_manifest(model)  # (before anything in it is read)
    selection = json.loads((model / "selection.json").read_text())
    assert selection["timesteps"] == chosen
    algo = read_run_config(model)["algo"]
    plain = ALGOS[algo].load(model / "model.zip", device="cpu")  # the project's own file
    assert plain.observation_space.shape is not None
    full = evaluation_set(set_name, unseal=True)
    two = dataclasses.replace(
        full, points=full.points[:2], seeds=full.seeds[:1], distributions=full.distributions[:2]
    )
    scores = evaluate_published(model, two)
    counts = set_name.startswith("sensors")  # (quantised encoders: see SENSOR_ABS)
    for s, r in zip(scores, committed, strict=True):
        assert (s.point, s.seed) == (r["point"], r["seed"])
        tol = dict(rel=FLOAT32_REL, abs=SENSOR_ABS if counts else 1e-9)
        assert s.score == pytest.approx(r["score"], **tol)
        # dB, with counts: measured 6.6e-4 dB beside the score's 1.3e-4 (5 dB per unit
        # of score), so SENSOR_ABS of the score is 0.01 dB; 0.02 dB leaves a factor 2
        tol_db = dict(rel=FLOAT32_REL, abs=0.02 if counts else 1e-9)
        assert s.reduction_db == pytest.approx(r["reduction_db"], **tol_db)


def test_the_reference_bounds_every_published_test_episode():
    """Protocol 2's reference (the constrained MPC where a bound binds, the periodic LQR
    elsewhere) scores at least as high as every published agent on every test episode,
    at every budget and point of the curve: no recorded score exceeds 1 by more than the
    benchmark's slack (its own reference_check), on the backlash task's active torque
    bound too."""
    slack = 1e-3  # agents.benchmark_v2's reference_check slack
    records = sorted((RESULTS / "v2" / "seeds").glob("*/seed_*.json"))
    assert any("ppo_backlash" in str(r) for r in records)
    for path in records:
        data = json.loads(path.read_text())
        for name, budgets in data["sets"].items():
            for budget, at in budgets.items():
                worst = max(e["score"] for e in at["scores"])
                assert worst <= 1.0 + slack, (path.parent.name, name, budget, worst)


def test_the_tuned_sac_settings_are_their_confirmations_choice():
    """agents/hyperparams/sac_tuned.yml is the published confirmation's best.yml (the
    search's budget in place of the base file's n_timesteps), and that record chose it
    by the best IQM of the candidates' per-seed values."""
    import yaml

    record = RESULTS / "confirm_sac_benchmark_selected"
    confirm = json.loads((record / "confirm.json").read_text())
    iqms = {c["candidate"]: c["iqm"] for c in confirm["candidates"]}
    assert confirm["chosen"] == max(iqms, key=iqms.get)
    assert confirm["metric"] == "selected_validation_score"
    env = "SpurGearBenchmark-v0"
    best = yaml.safe_load((record / "best.yml").read_text())[env]
    shipped = Path(__file__).resolve().parents[1] / "agents" / "hyperparams" / "sac_tuned.yml"
    tuned = yaml.safe_load(shipped.read_text())[env]
    budget = json.loads((record / "experiment.json").read_text())["timesteps"]
    assert tuned == {**best, "n_timesteps": float(budget)}
    # sac_full_state's file: the same settings with the learner's penalty, decided after
    penalty = yaml.safe_load((shipped.parent / "sac_tuned_penalty.yml").read_text())[env]
    assert penalty == {**tuned, "learner_separation_penalty": 100}
