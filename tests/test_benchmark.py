"""The agents' benchmark: aggregation, selection on `train`, the quick pipeline end to end."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

from agents.benchmark import benchmark_folders, evaluate_published, load_spec, run_benchmark
from agents.run_files import verify_manifest
from baselines.controllers import ZeroPolicy
from baselines.scores import interquartile_mean, score_set, set_for_task, stratified_iqm
from gear_env.envs.evaluation_sets import evaluation_set
from gear_env.support.validation import InputError


def test_stratified_iqm_against_hand_computed_cases():
    # Pooled IQM of {0, 1, 10, 20}: the middle two, (1 + 10) / 2.
    iqm, ci = stratified_iqm([[0.0, 10.0], [1.0, 20.0]])
    assert iqm == 5.5
    # Stratified resamples draw each column's two runs again: 16 equally likely outcomes,
    # the lowest (0, 0 | 10, 10) has IQM 5 and the highest (1, 1 | 20, 20) 10.5, each
    # with probability 1/16 > 2.5 %, so they are the interval's ends.
    assert ci == (5.0, 10.5)
    # An unstratified bootstrap could draw (0, 1, 1, 0)-like mixtures across columns;
    # here every resample keeps two entries per column, so no IQM below 5 appears.
    assert stratified_iqm([[3.0, 4.0]]) == (3.5, None)  # one run: no interval
    assert stratified_iqm([[2.0, 2.0], [2.0, 2.0]]) == (2.0, None)  # no spread
    assert interquartile_mean([1, 2, 3, 4, 100, -100, 5, 6]) == pytest.approx(3.5)
    with pytest.raises(InputError, match="runs, tasks"):
        stratified_iqm([1.0, 2.0])
    with pytest.raises(InputError, match="NaN"):
        stratified_iqm([[1.0, np.nan], [2.0, 3.0]])


def test_a_set_on_an_agents_task_keeps_observation_arguments_apart():
    s, extra = set_for_task("heldout", "SpurGear-v0", {"phase_encoding": "one_hot"})
    assert (
        s.env_id == "SpurGear-v0" and s.env_kwargs == {} and extra == {"phase_encoding": "one_hot"}
    )
    s, extra = set_for_task("faults", "SpurGearBenchmark-v0", {"action_weight": 2.0})
    assert s.env_kwargs["action_weight"] == 2.0 and s.env_kwargs["fault"]["kind"] == "crack"
    assert extra == {}
    s, _ = set_for_task("faults", "SpurGearFault-v0")  # the set's 2 mm, not a drawn size
    assert s.env_kwargs["fault_size_range"] is None and s.env_kwargs["fault"]["depth"] == 0.002
    # Scoring refuses task-changing arguments given to the policy's environment alone.
    nominal = evaluation_set("nominal")
    with pytest.raises(InputError, match="change the task"):
        score_set(ZeroPolicy(), nominal, steps=16, env_kwargs={"action_weight": 2.0})


def test_benchmark_file_is_checked(tmp_path):
    table = load_spec()
    assert "ppo_full_state" in table and table["ppo_full_state"].seeds >= 10
    bad = tmp_path / "b.toml"
    for text, match in (
        (
            '[entries.a]\nalgo="ppo"\nenv="SpurGearBenchmark-v0"\nconfig="ppo.yml"\nseeds=2\nx=1',
            "unknown key",
        ),
        (
            '[entries.a]\nalgo="ppo"\nenv="CartPole-v1"\nconfig="ppo.yml"\nseeds=2',
            "not a gear_env",
        ),
        (
            '[entries.a]\nalgo="ppo"\nenv="SpurGearSensors-v0"\nconfig="ppo_phase_one_hot.yml"\n'
            "seeds=2",
            "no entry for SpurGearSensors-v0",
        ),
        (
            '[entries.a]\nalgo="ppo"\nenv="SpurGearBenchmark-v0"\nconfig="ppo.yml"\nseeds=0',
            "seeds",
        ),
        (
            '[entries.a]\nalgo="ppo"\nenv="SpurGearBenchmark-v0"\nconfig="ppo.yml"\nseeds=2\n'
            'report=["nope"]',
            "unknown evaluation set",
        ),
    ):
        bad.write_text(text)
        with pytest.raises(InputError, match=match):
            load_spec(bad)


#: Two entries of the shipped table, a torque and a design task: the pipeline in
#: ``make test``; the whole table (SAC, the sensor and fault tasks too) in ``make test-all``.
_TWO_ENTRIES = """
[entries.ppo_full_state]
algo = "ppo"
env = "SpurGearBenchmark-v0"
config = "ppo.yml"
seeds = 10
timesteps = 4000000
[entries.ppo_design]
algo = "ppo"
env = "SpurGearDesignEfficiency-v0"
config = "ppo.yml"
seeds = 5
timesteps = 20000
"""


@pytest.mark.parametrize("table", ["two entries", pytest.param("shipped", marks=pytest.mark.slow)])
def test_quick_benchmark_runs_end_to_end(tmp_path, table):
    out, work = tmp_path / "results", tmp_path / "work"
    spec = None
    if table == "two entries":
        spec = tmp_path / "benchmark.toml"
        spec.write_text("version = 1\n" + _TWO_ENTRIES)
    path = run_benchmark(out, work, quick=True, spec=spec)  # a design task included
    summary = json.loads((out / "agents.json").read_text())
    entry = summary["entries"]["ppo_full_state"]
    agg = entry["aggregates"]["heldout"]
    assert agg["seeds"] == 2 and agg["episodes"] == len(evaluation_set("heldout").episodes())
    assert agg["score_ci95"] is not None and agg["score_ci95"][0] <= agg["score_iqm"]
    assert "ppo_full_state" in path.read_text() and (out / "agents_learning_curves.png").exists()
    # rliable's estimates beside it: the same IQM, the cost rate, P(agent > baseline)
    st = agg["statistics"]
    assert st["aggregates"]["iqm"]["point"] == pytest.approx(agg["score_iqm"], abs=1e-12)
    assert 0.0 <= st["improvement_over"]["fxlms"]["point"] <= 1.0
    assert st["cost"]["budget"] is None and st["cost"]["rate_mean"] >= 0.0  # a v1 set
    assert "## Statistics (rliable's recommendations)" in path.read_text()
    sweep = entry["speed_sweep"]
    assert sweep["mesh_frequency"] == [400.0, 600.0, 900.0] and len(sweep["iqm"]) == 3
    assert (out / "agents_speed_sweep.png").stat().st_size > 5000
    # A design task: regret against brute force on held-out points, beside fixed designs.
    design = summary["designs"]["ppo_design"]["aggregates"]
    assert design["points"] == 4 and design["seeds"] == 2 and np.isfinite(design["regret_mean"])
    assert set(design["baselines"]) == {"lowest design", "highest design"}
    assert (out / "models" / "ppo_design" / "seed_000" / "model.zip").exists()
    assert "## Design tasks" in path.read_text()
    # Selection on the task's version-2 train set: each run's best/ is its evaluation with
    # the highest score there.
    for seed in ("seed_000", "seed_001"):
        run = work / "ppo_full_state" / "runs" / seed
        rows = [json.loads(x) for x in (run / "eval" / "protocol.jsonl").read_text().splitlines()]
        chosen = json.loads((run / "best" / "selection.json").read_text())
        assert (
            chosen["score"] == max(r["score"] for r in rows) and chosen["set"] == "benchmark-train"
        )
    # A published model loads and scores to the numbers of the summary, bit for bit.
    model = out / "models" / "ppo_full_state" / "seed_001"
    scores = evaluate_published(model, "heldout", steps=256)
    published = entry["results"]["heldout"]["agents"]["seed_001"]
    assert [s.score for s in scores] == [r["score"] for r in published]
    # ... and `spurgear evaluate MODEL --set heldout` prints and tabulates the same.
    from gear_env.cli import main

    table = tmp_path / "evaluated"
    assert (
        main(["evaluate", str(model), "--set", "heldout", "--steps", "256", "--out", str(table)])
        == 0
    )
    rows = json.loads((table / "scores_heldout.json").read_text())["scores"]["ppo agent"]
    assert [r["score"] for r in rows] == [r["score"] for r in published]
    assert "fxlms" in (table / "scores_heldout.md").read_text()
    # A table is replaced only with --force, and only by the command that made it ...
    with pytest.raises(FileExistsError, match="pass --force"):
        run_benchmark(out, work, quick=True, spec=spec)
    with pytest.raises(FileExistsError, match="replaced only by the command that made it"):
        run_benchmark(out, work, quick=True, entries=["ppo_full_state"], force=True, spec=spec)
    # ... a rerun continues: no seed is trained again, and the summary is rewritten.
    before = (work / "ppo_full_state" / "runs" / "seed_000" / "train.json").read_text()
    run_benchmark(out, work, quick=True, force=True, spec=spec)
    assert (work / "ppo_full_state" / "runs" / "seed_000" / "train.json").read_text() == before
    assert verify_manifest(model)  # the models' manifest was written anew
    # A published model changed afterwards no longer loads.
    with (model / "config.yml").open("a") as fh:
        fh.write("# edited\n")
    with pytest.raises(InputError, match="does not match its SHA-256"):
        evaluate_published(model, "heldout", steps=16)
    # A folder of someone else's in place of a published model is never replaced.
    (out / "models" / "ppo_full_state" / "seed_000" / ".spurgear-run.json").unlink()
    stamp = (out / "agents.json").stat().st_mtime_ns
    with pytest.raises(FileExistsError, match="not published by spurgear benchmark"):
        run_benchmark(out, work, quick=True, force=True, spec=spec)
    assert (out / "agents.json").stat().st_mtime_ns == stamp  # refused before any work


def test_a_quick_benchmark_never_writes_the_published_folders(tmp_path):
    assert benchmark_folders(False) == (Path("runs/results"), Path("runs/benchmark"))
    out, work = benchmark_folders(True)
    assert "scratch" in out.parts and "scratch" in work.parts
    # A published table (the full command's) is refused to a quick run before any work.
    published = tmp_path / "results"
    published.mkdir()
    (published / "agents.json").write_text(json.dumps({"command": "spurgear benchmark"}))
    with pytest.raises(FileExistsError, match="not of `spurgear benchmark --quick`"):
        run_benchmark(published, tmp_path / "work", quick=True, force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
