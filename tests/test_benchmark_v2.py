"""Protocol 2's benchmark: common budgets, selection up to each budget on `train`, the
sealed test sets read by the report, entries published one by one."""

import dataclasses
import json
import shutil

import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

from agents.benchmark_v2 import (
    _by_model_error,
    learning_verdict,
    load_spec_v2,
    model_error,
    run_benchmark_v2,
)
from agents.train import load_checkpoint
from gear_env.support.validation import InputError


def test_an_agent_wins_only_where_both_intervals_say_so():
    def est(point, low, high):
        return {"point": point, "ci95": [low, high]}

    assert learning_verdict(est(0.9, 0.85, 0.95), 0.8, est(0.7, 0.6, 0.8)) == "wins"
    assert learning_verdict(est(0.9, 0.85, 0.95), 0.8, est(0.5, 0.4, 0.6)) == "neither"
    assert learning_verdict(est(0.9, 0.75, 0.95), 0.8, est(0.7, 0.6, 0.8)) == "neither"
    assert learning_verdict(est(0.7, 0.65, 0.75), 0.8, est(0.2, 0.1, 0.3)) == "loses"
    assert learning_verdict(est(0.7, 0.65, 0.75), 0.8, est(0.5, 0.4, 0.6)) == "neither"


def test_contexts_are_grouped_by_the_nominal_model_error():
    """model_error: the largest |ln s| of the model scales; _by_model_error: the groups'
    IQMs and P(agent > the best nominal-model controller) on their own episodes."""
    import math
    import types

    assert model_error({"mesh_frequency": 600.0, "load_torque": 30.0}) == 0.0
    point = {"mesh_stiffness_scale": 1.1, "damping_scale": 0.5, "bearing_stiffness_scale": 1.0}
    assert model_error(point) == pytest.approx(math.log(2.0), rel=1e-15)
    # 8 contexts, errors 0.0 .. 0.7 (shuffled), 2 episodes each; the agent beats the
    # controller on the 4 with the largest errors and loses on the others
    errors = [0.3, 0.0, 0.7, 0.1, 0.5, 0.2, 0.6, 0.4]
    frozen = types.SimpleNamespace(points=[{"mesh_stiffness_scale": math.exp(e)} for e in errors])
    episodes = [(i, s) for i in range(8) for s in (0, 1)]

    def rows(score):
        return [{"point": i, "seed": s, "score": score(i)} for i, s in episodes]

    controller = rows(lambda i: 0.9)
    seeds = {
        f"seed_{k:03d}": rows(lambda i, k=k: 0.95 + 0.01 * k if errors[i] >= 0.4 else 0.5)
        for k in range(3)
    }
    record = {
        "baselines": {
            "fxlms": {"score_iqm": 0.5, "scores": rows(lambda i: 0.5)},
            "nominal-lqr": {"score_iqm": 0.9, "scores": controller},
            "periodic-lqr": {"score_iqm": 1.0, "scores": rows(lambda i: 1.0)},
        },
        "budgets": {"1000": {"agents": {}}, "5000": {"agents": seeds}},
    }
    groups = _by_model_error(record, frozen)
    ranges = [x for g in groups for x in g["error_range"]]
    assert ranges == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7], abs=1e-12)
    assert [g["contexts"] for g in groups] == [2] * 4 and [g["episodes"] for g in groups] == [
        4
    ] * 4
    assert {g["controller"] for g in groups} == {"nominal-lqr"}  # (the best nominal one)
    assert [g["improvement"]["point"] for g in groups] == [0.0, 0.0, 1.0, 1.0]
    assert [g["agent_iqm"] for g in groups] == pytest.approx([0.5, 0.5, 0.96, 0.96])
    assert [g["controller_iqm"] for g in groups] == pytest.approx([0.9] * 4)
    flat = types.SimpleNamespace(points=[{"mesh_stiffness_scale": 1.0}] * 8)
    assert _by_model_error(record, flat) == []  # (no model error varies)
    fewer = types.SimpleNamespace(points=frozen.points[:6])
    with pytest.raises(InputError, match="names context 7 of 6"):
        _by_model_error(record, fewer)
    newer = types.SimpleNamespace(points=frozen.points, version=3)
    with pytest.raises(InputError, match="record of version 2 read with the set's version 3"):
        _by_model_error({**record, "set_version": 2}, newer)
    seeds["seed_001"] = seeds["seed_001"][::-1]
    with pytest.raises(InputError, match="not in one order"):
        _by_model_error(record, frozen)


def test_the_version_2_table_is_checked(tmp_path):
    spec = load_spec_v2("agents/benchmark_v2.toml")
    assert spec.budgets == (1_000_000, 5_000_000)
    assert {e.report for e in spec.entries.values()} >= {("benchmark-test",), ("sensors-test",)}
    assert all(e.timesteps == 5_000_000 for e in spec.entries.values())
    head = "version = 2\nbudgets = [200, 400]\nselection_interval = 100\n"
    entry = '[entries.a]\nalgo = "ppo"\nenv = "SpurGearBenchmark-v0"\nconfig = "ppo.yml"\n'
    bad = tmp_path / "b.toml"
    for text, match in (
        (head.replace("[200, 400]", "[250]") + entry + "seeds = 1\n", "not multiples"),
        (head.replace("[200, 400]", "[400, 200]") + entry + "seeds = 1\n", "increasing"),
        (head + "curve = [500]\n" + entry + "seeds = 1\n", "beyond the largest budget"),
        (head + entry + "seeds = 1\ntimesteps = 5\n", "unknown key"),
        (
            head + entry.replace("SpurGearBenchmark-v0", "SpurGear-v0") + "seeds = 1\n",
            "no version-2",
        ),
        (head + entry + 'seeds = 1\nreport = ["sensors-test"]\n', "not SpurGearBenchmark-v0's"),
        (head.replace("version = 2", "version = 3") + entry + "seeds = 1\n", "version must be 2"),
    ):
        bad.write_text(text)
        with pytest.raises(InputError, match=match):
            load_spec_v2(bad)
    # The digest follows what decides an entry's numbers, and nothing else.
    bad.write_text(head + entry + "seeds = 1\n")
    first = load_spec_v2(bad).digests["a"]
    bad.write_text("# a comment\n" + head + entry + "seeds = 1\n")
    assert load_spec_v2(bad).digests["a"] == first
    bad.write_text(head + entry + "seeds = 2\n")
    assert load_spec_v2(bad).digests["a"] != first


def test_a_quick_version_2_benchmark_publishes_entry_by_entry(tmp_path, monkeypatch):
    out, work = tmp_path / "results", tmp_path / "work"
    spec = tmp_path / "v2.toml"
    text = (
        "version = 2\nbudgets = [1000000, 5000000]\nselection_interval = 100000\n"
        '[entries.ppo_full_state]\nalgo = "ppo"\nenv = "SpurGearBenchmark-v0"\n'
        'config = "ppo.yml"\nseeds = 10\n'
        '[entries.ppo_sensors]\nalgo = "ppo"\nenv = "SpurGearSensors-v0"\n'
        'config = "ppo.yml"\nseeds = 5\n'
    )
    spec.write_text(text)
    # One seed a run: the first publishes seed 0 alone, the entry waits for the rest.
    path = run_benchmark_v2(spec, out, work, entries=["ppo_full_state"], quick=True, max_seeds=1)
    first = out / "seeds" / "ppo_full_state" / "seed_000.json"
    assert first.exists() and not (out / "entries" / "ppo_full_state.json").exists()
    assert "Not run yet: ppo_full_state, ppo_sensors." in path.read_text()
    assert not (work / "ppo_full_state" / "runs" / "seed_001").exists()
    stamp = first.stat().st_mtime_ns
    path = run_benchmark_v2(spec, out, work, entries=["ppo_full_state"], quick=True, max_seeds=1)
    assert first.stat().st_mtime_ns == stamp  # seed 0 is not scored again
    record = json.loads((out / "entries" / "ppo_full_state.json").read_text())
    result = record["sets"]["benchmark-test"]
    assert record["seeds"] == 2 and len(result["budgets"]) == 2
    q = record["selection_interval"]
    for b, at in result["budgets"].items():
        for seed, t in at["selected_timesteps"].items():
            run = work / "ppo_full_state" / "runs" / seed
            rows = [
                json.loads(x) for x in (run / "eval" / "protocol.jsonl").read_text().splitlines()
            ]
            before = [r for r in rows if r["timesteps"] <= int(b)]
            assert t == max(before, key=lambda r: r["score"])["timesteps"] and t % q == 0
            # The published model is that checkpoint: it scores what the table holds.
            model = out / "models" / "ppo_full_state" / f"budget_{b}" / seed
            assert json.loads((model / "selection.json").read_text())["timesteps"] == t
            assert load_checkpoint(run, t).env_id == "SpurGearBenchmark-v0"
        # The report read the sealed test set's first points; the reference's check.
        assert len(at["agents"]["seed_000"]) == 2 and at["agents"]["seed_000"][0]["steps"] == 256
        assert at["reference_check"]["max_score"] <= 1.0 + at["reference_check"]["slack"]
        inside = at["by_distribution"]["interpolation"]  # the set's first points
        assert set(at["by_distribution"]) == {"interpolation"} and inside["episodes"] == 2
        assert set(at["statistics"]["improvement_over"]) == {
            "feedforward",
            "fxlms",
            "periodic-lqr",
            "nominal-lqr",
        }
    with pytest.raises(InputError, match=r"model_123_steps\.zip not found"):
        load_checkpoint(run, 123)
    assert result["references"][0]["set"] == "benchmark-test"
    # Wall time to each budget: the run's training time at its last evaluation there.
    walls = record["budget_wall_time_s"]
    for s, seed in enumerate(("seed_000", "seed_001")):
        rows = (work / "ppo_full_state" / "runs" / seed / "eval" / "protocol.jsonl").read_text()
        at_step = {r["timesteps"]: r["wall_time_s"] for r in map(json.loads, rows.splitlines())}
        assert all(walls[b][s] == at_step[int(b)] for b in walls)
        assert 0 < walls[str(q)][s] < walls[str(2 * q)][s] <= record["wall_time_s"][s]
    from stable_baselines3 import PPO

    PPO.load(out / "models" / "ppo_full_state" / "budget_8192" / "seed_001" / "model.zip")
    table = path.read_text()
    assert "| ppo_full_state | benchmark-test |" in table and "Not run yet: ppo_sensors." in table
    assert f"; to {q / 1e6:g} M: " in table
    assert (out / "agents_test_curves.png").stat().st_size > 5000
    # A rerun reuses the published entry (no training: the work folder may go).
    stamp = (out / "entries" / "ppo_full_state.json").stat().st_mtime_ns
    run_benchmark_v2(spec, out, tmp_path / "elsewhere", entries=["ppo_full_state"], quick=True)
    assert (out / "entries" / "ppo_full_state.json").stat().st_mtime_ns == stamp
    assert not (tmp_path / "elsewhere").exists()
    # Another entry of the task is normalised by the references this one published (no
    # MPC computed again); references of other episodes are computed again instead.
    import agents.benchmark_v2 as v2
    import agents.selection

    entry = v2.load_spec_v2(spec).entries["ppo_full_state"]
    shared = v2._shared_references(out / "entries", entry, "another", quick=True)
    assert shared == {"benchmark-test": v2._as_references(result["references"])}
    assert v2._shared_references(out / "entries", entry, "ppo_full_state", quick=True) == {}
    assert v2._shared_references(out / "entries", entry, "another", quick=False) == {}
    computed = []

    def no_reference(*args, **kwargs):
        computed.append(args)
        raise AssertionError("the references were computed again")

    env_kwargs = {"phase_encoding": "one_hot"}
    with monkeypatch.context() as m:
        m.setattr(agents.selection, "reference_table", no_reference)
        judge = v2._judge(entry, "benchmark-test", env_kwargs, True, {}, shared=shared)
        assert judge.references == shared["benchmark-test"] and not computed
        stale = {"benchmark-test": shared["benchmark-test"][:1]}
        with pytest.raises(AssertionError, match="computed again"):
            v2._judge(entry, "benchmark-test", env_kwargs, True, {}, shared=stale)
    # The agent against the classical controllers that know only the nominal model.
    assert "## Where learning wins" in table
    assert "| benchmark-test | ppo_full_state (0.008192 M) |" in table
    # ... and by the nominal model's error (quick: the set's two contexts, one a group)
    assert "## By the nominal model's error" in table
    groups = json.loads((out / "agents.json").read_text())["by_model_error"]
    assert [g["contexts"] for g in groups["ppo_full_state"]["benchmark-test"]] == [1, 1]
    # An entry published before a classical controller joined the table is scored
    # again from its seeds' records (none retrained or rescored), and gets it.
    entry_path = out / "entries" / "ppo_full_state.json"
    older = json.loads(entry_path.read_text())
    del older["sets"]["benchmark-test"]["baselines"]["nominal-lqr"]
    entry_path.write_text(json.dumps(older))
    seed_stamp = first.stat().st_mtime_ns
    # It plays only the missing controller: the published references and the other
    # baselines' episodes are reused.
    import baselines.policies

    played, make = [], baselines.policies.make_policy

    def recompute(*args, **kwargs):
        raise AssertionError("the references were computed again")

    def counted(name, *args, **kwargs):
        played.append(name)
        return make(name, *args, **kwargs)

    monkeypatch.setattr(agents.selection, "reference_table", recompute)
    monkeypatch.setattr(baselines.policies, "make_policy", counted)
    run_benchmark_v2(spec, out, tmp_path / "elsewhere", entries=["ppo_full_state"], quick=True)
    monkeypatch.undo()
    assert played == ["nominal-lqr"]
    again = json.loads(entry_path.read_text())
    assert (
        again["sets"]["benchmark-test"]["baselines"]
        == record["sets"]["benchmark-test"]["baselines"]
    )
    assert (
        again["sets"]["benchmark-test"]["budgets"] == record["sets"]["benchmark-test"]["budgets"]
    )
    assert first.stat().st_mtime_ns == seed_stamp and not (tmp_path / "elsewhere").exists()
    # An entry published before its seeds had records of their own (protocol 2's first
    # entry) is re-derived from its own record: nothing trains, no model is published
    # again, and its curve between the budgets stays the published one (a budget past a
    # curve point here, so that the curve has a point the rebuilt records do not hold).
    shutil.move(out / "seeds" / "ppo_full_state", tmp_path / "kept_seeds")
    entry_path.write_text(json.dumps(older))  # (again without nominal-lqr)
    models = sorted((out / "models" / "ppo_full_state").rglob("model.zip"))
    stamps = [m.stat().st_mtime_ns for m in models]
    quick = v2._quick

    def budget_past_the_curve(spec, entry):
        q = quick(spec, entry)
        return dataclasses.replace(q, budgets=q.budgets[1:])

    monkeypatch.setattr(v2, "_quick", budget_past_the_curve)
    monkeypatch.setattr(baselines.policies, "make_policy", counted)
    played.clear()
    run_benchmark_v2(spec, out, tmp_path / "elsewhere", entries=["ppo_full_state"], quick=True)
    monkeypatch.undo()
    assert played == ["nominal-lqr"] and not (tmp_path / "elsewhere").exists()
    assert [m.stat().st_mtime_ns for m in models] == stamps
    assert not (out / "seeds" / "ppo_full_state").exists()
    rebuilt, published = (
        json.loads(entry_path.read_text())["sets"]["benchmark-test"],
        record["sets"]["benchmark-test"],
    )
    assert rebuilt["curve"] == published["curve"]
    last = max(published["budgets"], key=int)
    assert list(rebuilt["budgets"]) == [last]
    assert rebuilt["budgets"][last] == published["budgets"][last]
    assert rebuilt["baselines"] == published["baselines"]
    shutil.move(tmp_path / "kept_seeds", out / "seeds" / "ppo_full_state")
    # Another seed count keeps the published seeds (a seed's numbers do not depend on
    # it): the entry is assembled again from them, under its new digest; nothing trains.
    spec.write_text(text.replace("seeds = 10", "seeds = 9"))
    seed_files = sorted((out / "seeds" / "ppo_full_state").glob("*.json"))
    seed_stamps = [p.stat().st_mtime_ns for p in seed_files]
    run_benchmark_v2(spec, out, tmp_path / "w4", entries=["ppo_full_state"], quick=True)
    assert not (tmp_path / "w4").exists()
    assert [p.stat().st_mtime_ns for p in seed_files] == seed_stamps
    assert [m.stat().st_mtime_ns for m in models] == stamps
    recounted = json.loads(entry_path.read_text())
    assert recounted["digest"] == load_spec_v2(spec).digests["ppo_full_state"]
    assert recounted["sets"]["benchmark-test"]["budgets"] == published["budgets"]
    assert "| ppo_full_state | benchmark-test |" in (out / "agents.md").read_text()
    # Another version of the entry is refused without --force, and the table says it is
    # not run.
    text = text.replace("[entries.ppo_full_state]\n", '[entries.ppo_full_state]\ntitle = "x"\n')
    spec.write_text(text)
    with pytest.raises(FileExistsError, match="another version of entry ppo_full_state"):
        run_benchmark_v2(spec, out, work, entries=["ppo_full_state"], quick=True)
    # A model folder of someone else's is refused before any work.
    (
        out / "models" / "ppo_full_state" / "budget_8192" / "seed_001" / ".spurgear-run.json"
    ).unlink()
    with pytest.raises(FileExistsError, match="not published by spurgear benchmark"):
        run_benchmark_v2(
            spec, out, tmp_path / "w3", entries=["ppo_full_state"], quick=True, force=True
        )
    assert not (tmp_path / "w3").exists()
    # A folder spurgear benchmark did not make is refused before anything trains.
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    with pytest.raises(FileExistsError, match="not made by spurgear benchmark"):
        run_benchmark_v2(spec, foreign, tmp_path / "w2", entries=["ppo_sensors"], quick=True)
    assert not (tmp_path / "w2").exists()


def test_a_judge_refuses_references_of_another_set():
    from agents.selection import SetJudge
    from baselines.scores import Reference

    wrong = [Reference("benchmark-validation", 2, 0, "x", 12345, -1.0, -0.5, 1.0, 0.5)]
    with pytest.raises(InputError, match="not those of set 'benchmark-validation'"):
        SetJudge("benchmark-validation", "SpurGearBenchmark-v0", references=wrong)
