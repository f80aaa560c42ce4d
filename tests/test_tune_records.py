"""How `spurgear tune` judges and adopts from its records, without Ray: a search ranked
on the checkpoint its runs' train sets select, and a confirmation's runs adopted into a
fresh folder."""

import json
import shutil

import pytest
import yaml

pytest.importorskip("stable_baselines3")  # agents.tune reads runs of agents.train

from agents.tune import VALIDATION_METRIC, _ranked, _recorded_settings
from gear_env.support.validation import InputError

ENV = "SpurGearBenchmark-v0"  # a task with version-2 sets: judged on validation


def _run(folder, lines, seed=0, hyperparams=None):
    (folder / "eval").mkdir(parents=True)
    text = "".join(json.dumps(line) + "\n" for line in lines)
    (folder / "eval" / "protocol.jsonl").write_text(text)
    config = {"algo": "sac", "action_mode": "torque", "env_id": ENV, "seed": seed}
    config["hyperparams"] = hyperparams or {"learning_rate": 1e-4}
    (folder / "config.yml").write_text(yaml.safe_dump(config))


def _search(tmp_path):
    """A search recorded before the selected-checkpoint metric: its trials.json holds
    the last evaluation's validation score only."""
    search = tmp_path / "search"
    found = {"kind": "search", "action_mode": "torque", "env_id": ENV}
    rows = []
    # a: the best last validation score, but its train set keeps an early, worse point;
    # b: falls back after its best, which its train set keeps; c: stopped early by ASHA.
    logs = {
        "trial_a": [(100, 0.5, -0.4), (200, 0.2, 0.3), (300, 0.1, 0.1)],
        "trial_b": [(100, 0.1, -0.9), (200, 0.6, 0.2), (300, 0.3, -0.5)],
        "trial_c": [(100, 0.9, 0.9)],
    }
    for name, points in logs.items():
        lines = [{"timesteps": t, "score": s, "validation_score": v} for t, s, v in points]
        _run(search / "runs" / name, lines)
        (search / "configs").mkdir(exist_ok=True)
        (search / "configs" / f"{name}.yml").write_text(
            yaml.safe_dump({ENV: {"learning_rate": 1e-4}})
        )
        last = lines[-1]
        rows.append(
            {
                "trial": name,
                "timesteps": last["timesteps"],
                "validation_score": last["validation_score"],
                "error": "",
            }
        )
    return search, found, rows


def test_a_search_is_ranked_on_the_checkpoint_its_train_set_selects(tmp_path):
    search, found, rows = _search(tmp_path)
    metric, ranked = _ranked(search, found, rows, top=3)
    assert metric == VALIDATION_METRIC[0]
    # a's last validation (0.1) beats b's (-0.5), but a keeps 100 (-0.4) and b 200 (0.2);
    # c did not run the whole budget
    assert [(r["trial"], r[metric]) for r in ranked] == [("trial_b", 0.2), ("trial_a", -0.4)]
    assert [r["trial"] for r in _ranked(search, found, rows, top=1)[1]] == ["trial_b"]


def test_a_confirmations_runs_are_adopted_only_as_its_own(tmp_path):
    search, _, _ = _search(tmp_path)
    settings = {
        "kind": "confirm",
        "algo": "sac",
        "env_id": ENV,
        "search": str(search),
        "candidates": ["trial_b", "trial_a"],
        "seeds": [100, 101],
    }
    line = [{"timesteps": 100, "score": 0.1, "validation_score": 0.1}]
    out = tmp_path / "again"
    for name in ("trial_a_seed_100", "trial_b_seed_101"):
        _run(out / "runs" / name, line, seed=int(name[-3:]))
    marker = out / "experiment.json"
    assert _recorded_settings(out, marker, "confirm", settings) == settings
    # not a candidate, not one of the seeds, another seed inside, other settings: refused
    for name, seed, hyperparams, message in [
        ("trial_c_seed_100", 100, None, "not a spurgear tune experiment"),
        ("trial_a_seed_102", 102, None, "not a spurgear tune experiment"),
        ("trial_a_seed_101", 100, None, "--seed 100: it is not seed 101 of this confirmation"),
        ("trial_b_seed_100", 100, {"learning_rate": 3e-4}, "not trained with .*trial_b.yml"),
    ]:
        stray = out / "runs" / name
        _run(stray, line, seed=seed, hyperparams=hyperparams)
        with pytest.raises(InputError, match=message):
            _recorded_settings(out, marker, "confirm", settings)
        shutil.rmtree(stray)
    assert _recorded_settings(out, marker, "confirm", settings) == settings
    assert not marker.exists()  # read, never written here


def test_a_trial_reports_its_selected_checkpoints_validation_score(tmp_path):
    """What a trial adds to each report (agents.tune._selected): the validation score
    of its train set's choice so far; nothing for a run without validation scores."""
    from agents.tune import _selected

    run = tmp_path / "run"
    lines = [(100, 0.5, -0.4), (200, 0.2, 0.3)]
    _run(run, [{"timesteps": t, "score": s, "validation_score": v} for t, s, v in lines])
    assert _selected(run) == {VALIDATION_METRIC[0]: -0.4}
    plain = tmp_path / "plain"
    _run(plain, [{"timesteps": 100, "score": 0.5}])
    assert _selected(plain) == {}
    regret = tmp_path / "regret"  # the contact-ratio mode: no score at all
    _run(regret, [{"timesteps": 100, "mean_regret": 0.1}])
    assert _selected(regret) == {}


def test_a_confirmation_records_its_search_relative_and_reads_an_absolute_one(tmp_path):
    """experiment.json names the search relative to the confirmation's folder (no
    machine's paths in a published record); a record an older release wrote with the
    absolute path is the same experiment, and its candidates' files are found either
    way."""
    search, _, _ = _search(tmp_path)
    out = tmp_path / "confirm"
    settings = {
        "kind": "confirm",
        "algo": "sac",
        "env_id": ENV,
        "search": "../search",
        "candidates": ["trial_b"],
        "seeds": [100],
    }
    out.mkdir()
    marker = out / "experiment.json"
    marker.write_text(json.dumps({**settings, "search": str(search)}))
    assert _recorded_settings(out, marker, "confirm", settings)["search"] == str(search)
    elsewhere = tmp_path / "other"
    shutil.copytree(search, elsewhere)
    marker.write_text(json.dumps({**settings, "search": str(elsewhere)}))
    with pytest.raises(InputError, match=r"another experiment \(differs in search\)"):
        _recorded_settings(out, marker, "confirm", settings)
    # a fresh folder of its runs, the search named relative: adopted as before
    again = tmp_path / "again"
    _run(again / "runs" / "trial_b_seed_100", [{"timesteps": 1, "score": 0.0}], seed=100)
    assert _recorded_settings(again, again / "experiment.json", "confirm", settings) == settings


def test_a_base_config_is_recorded_relative_and_an_absolute_record_is_the_same(tmp_path):
    """A search's or seed grid's base settings file is named relative to the
    experiment's folder (as a confirmation's search), resolved back for the trials; an
    older record naming it absolute is the same experiment, another file is not."""
    from agents.tune import _recorded_path

    base = tmp_path / "configs" / "base.yml"
    base.parent.mkdir()
    base.write_text(yaml.safe_dump({ENV: {"learning_rate": 1e-4}}))
    out = tmp_path / "search"
    settings = {"kind": "search", "algo": "sac", "env_id": ENV, "config": "../configs/base.yml"}
    assert _recorded_path(out, settings, "config") == base.resolve()
    assert _recorded_path(out, {**settings, "config": None}, "config") is None
    out.mkdir()
    marker = out / "experiment.json"
    marker.write_text(json.dumps({**settings, "config": str(base.resolve())}))
    assert _recorded_settings(out, marker, "search", settings)["config"] == str(base.resolve())
    other = tmp_path / "configs" / "other.yml"
    other.write_text(base.read_text())
    marker.write_text(json.dumps({**settings, "config": str(other)}))
    with pytest.raises(InputError, match=r"another experiment \(differs in config\)"):
        _recorded_settings(out, marker, "search", settings)
