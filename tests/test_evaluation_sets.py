"""The evaluation sets: version 1 frozen as published; version 2 drawn from its declared
distributions, complete as written, split into train, validation and a sealed test."""

from __future__ import annotations

import ast
import hashlib
import json
import tomllib
from pathlib import Path

import gymnasium as gym
import pytest

import gear_env  # noqa: F401
from gear_env.envs.evaluation_sets import evaluation_set, evaluation_set_names
from gear_env.envs.set_design import DESIGNS, EPISODE_SEEDS, SPLITS, render
from gear_env.support.validation import InputError

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "gear_env" / "data"
#: sha256 of version 1's data (tomllib's reading, keys sorted) as published in release
#: 0.1.0: a comment may change, a point, seed, argument or description may not.
V1_DATA = "e44bdb1fb405c6041539aa4d3b8ee336661fff469d377285ae29fd88dba7aec3"
V2_SETS = [f"{d.stem}-{split}" for d in DESIGNS for split in SPLITS]
#: The one module that may read a sealed set: the report.
REPORT_MODULES = {"agents/benchmark.py", "agents/benchmark_v2.py"}


def _digest(path: Path) -> str:
    data = tomllib.loads(path.read_text())
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def test_version_one_is_the_published_data():
    assert _digest(DATA / "evaluation_sets.toml") == V1_DATA
    assert {"nominal", "train", "heldout", "faults"} <= set(evaluation_set_names())


def test_version_two_is_what_its_declared_distributions_draw():
    """The file is the design's output byte for byte (tools/make_evaluation_sets.py)."""
    assert (DATA / "evaluation_sets_v2.toml").read_text() == render()


@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: d.env_id)
def test_version_two_splits_sizes_and_distributions(design):
    seen: set[tuple[float, ...]] = set()
    for split in SPLITS:
        n_int, n_ext = design.split_counts(split)
        s = evaluation_set(f"{design.stem}-{split}", unseal=True)
        assert (s.version, s.env_id, s.split) == (2, design.env_id, split)
        assert s.sealed == (split == "test")
        assert s.distributions == ("interpolation",) * n_int + ("extrapolation",) * n_ext
        assert s.seeds == EPISODE_SEEDS[split]
        for point, kind in zip(s.points, s.distributions, strict=True):
            assert design.inside(point) == (kind == "interpolation"), (split, point)
            seen.add(tuple(point.values()))
    test = evaluation_set(f"{design.stem}-test", unseal=True)
    assert len(test.points) >= 64 and len(test.seeds) >= 2
    # no context is shared between splits, nor repeated within one
    # (a task on one operating point shares that one point between its splits)
    shared = sum(design.split_counts(s)[0] for s in SPLITS) - 1 if not design.training_box() else 0
    assert len(seen) == sum(sum(design.split_counts(s)) for s in SPLITS) - shared
    all_seeds = [s for seeds in EPISODE_SEEDS.values() for s in seeds]
    assert len(all_seeds) == len(set(all_seeds))


@pytest.mark.parametrize("name", V2_SETS)
def test_a_version_two_point_as_written_is_the_whole_episode(name):
    """Each point of the file, passed to reset() as tomllib reads it, is the episode's
    every context: nothing is drawn, nothing filled in by a loader."""
    raw = tomllib.loads((DATA / "evaluation_sets_v2.toml").read_text())["sets"][name]
    env = gym.make(raw["env_id"])
    for point in raw["interpolation"] + raw.get("extrapolation", []):
        for seed in raw["seeds"][:1]:
            env.reset(seed=seed, options=point)
            actual = env.unwrapped.operating_point
            for key, value in point.items():
                assert getattr(actual, key) == value, (name, key)
            # the contexts the point does not write are the ones the task does not have
            assert actual.fault_size is None or "fault_size" in point
    env.close()


def test_a_sealed_set_is_refused_unless_the_report_unseals_it():
    with pytest.raises(InputError, match="sealed: only the report"):
        evaluation_set("benchmark-test")
    assert evaluation_set("benchmark-test", unseal=True).sealed
    assert "benchmark-test" not in evaluation_set_names(version=2)
    assert "benchmark-test" in evaluation_set_names(version=2, sealed=True)
    assert "benchmark-validation" in evaluation_set_names(version=None)
    assert evaluation_set_names() == evaluation_set_names(version=1)  # release 0.1's


def _unsealing_calls(source: str) -> list[int]:
    """Lines that unseal a set or read the version-2 file directly."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call):
            # The report's own reader (agents.benchmark.report_set) unseals too.
            name = getattr(node.func, "id", getattr(node.func, "attr", None))
            if name == "report_set":
                lines.append(node.lineno)
            for kw in node.keywords:
                if kw.arg in ("unseal", "sealed") and not (
                    isinstance(kw.value, ast.Constant) and kw.value.value is False
                ):
                    lines.append(node.lineno)
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if "evaluation_sets_v2" in node.value or node.value.endswith("-test"):
                lines.append(node.lineno)
    return lines


def test_the_scanner_finds_what_it_looks_for():
    assert _unsealing_calls("evaluation_set('x', unseal=True)") == [1]
    assert _unsealing_calls("names(sealed=flag)") == [1]
    assert _unsealing_calls("s = 'fault-test'") == [1]
    assert _unsealing_calls("from agents import benchmark\nbenchmark.report_set('x')") == [2]
    assert _unsealing_calls("evaluation_set('x', unseal=False)\nf('a')") == []


def test_no_code_but_the_report_reads_a_sealed_set():
    found = {}
    for layer in ("agents", "baselines"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            rel = str(path.relative_to(ROOT))
            lines = _unsealing_calls(path.read_text())
            if lines and rel not in REPORT_MODULES:
                found[rel] = lines
    assert not found, f"a sealed test set is read outside the report: {found}"


def test_the_evaluate_command_refuses_a_sealed_set(capsys, tmp_path):
    from gear_env.cli import main

    out = tmp_path / "ev"
    assert main(["evaluate", "zero", "--set", "benchmark-test", "--out", str(out)]) == 2
    assert "is sealed" in capsys.readouterr().err
    assert not out.exists()


def test_the_evaluate_command_scores_the_unsealed_version_two_sets(capsys, tmp_path):
    from gear_env.cli import main

    out = tmp_path / "ev"
    assert main(["evaluate", "zero", "--set", "v2", "--steps", "4", "--out", str(out)]) == 0
    for name in evaluation_set_names(version=2):
        scores = json.loads((out / f"scores_{name}.json").read_text())
        assert scores["aggregate"]["zero"]["score_iqm"] == pytest.approx(0.0, abs=1e-9)
    assert not list(out.glob("*-test*"))


def test_version_two_scores_carry_the_cost_rate_and_its_violation():
    """A faulted extrapolation point where the open loop costs: its score row has the
    cost rate and the violation of the set's budget; the LQR's row none."""
    import dataclasses

    from baselines.controllers import ZeroPolicy
    from baselines.policies import make_policy
    from baselines.scores import _make, aggregate, run_episode, score_set

    s = evaluation_set("fault-validation")
    assert s.cost_budget == 0.01 and evaluation_set("faults").cost_budget is None
    env = _make(s, None)
    costly = [
        (p, seed)
        for _, p, seed in s.episodes()
        if (r := run_episode(env, ZeroPolicy(), p, seed)).cost / r.steps > s.cost_budget
    ]
    assert costly, "no faulted validation episode exceeds the budget in the open loop"
    point, seed = costly[0]
    one = dataclasses.replace(s, points=(point,), seeds=(seed,), distributions=("x",))
    zero = score_set(make_policy("zero"), one)[0]
    assert zero.cost_rate == pytest.approx(zero.cost / zero.steps)
    assert zero.violation == pytest.approx(zero.cost_rate - 0.01) and zero.violation > 0
    lqr = score_set(make_policy("periodic-lqr"), one)
    agg = aggregate(lqr)
    assert lqr[0].violation == 0.0 and agg["within_budget"] == 1.0
    assert aggregate([zero])["within_budget"] == 0.0


def test_each_task_names_its_version_two_sets_and_the_report_may_unseal_them(tmp_path):
    from agents.benchmark import load_spec
    from gear_env.envs.evaluation_sets import task_set

    assert task_set("SpurGearBenchmark-v0", "train") == "benchmark-train"
    assert task_set("SpurGearFault-v0", "test") == "fault-test"
    assert task_set("SpurGear-v0", "train") is None  # selection falls back to version 1
    with pytest.raises(InputError, match="split must be one of"):
        task_set("SpurGear-v0", "heldout")
    # the report's spec may name a sealed set (the report is its one reader)
    spec = tmp_path / "benchmark.toml"
    spec.write_text(
        'version = 1\n[entries.a]\nalgo = "ppo"\nenv = "SpurGearBenchmark-v0"\n'
        'config = "ppo.yml"\nseeds = 1\nreport = ["benchmark-test"]\n'
    )
    assert load_spec(spec)["a"].report == ("benchmark-test",)
