"""rl-zoo3 runs SpurGear-v0 from the shipped hyperparameter file: train, enjoy, optimize,
record_video (a few hundred steps each, as the README's "Use with other tools" shows).
Optimize and record_video retrain a run first and take a minute: `make test-all`."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

#: End to end: whole commands, examples or other libraries, in subprocesses.
pytestmark = pytest.mark.e2e

pytest.importorskip("rl_zoo3")  # the [zoo] extra

HYPERPARAMS = Path(__file__).resolve().parents[1] / "agents" / "hyperparams" / "ppo.yml"


def _run(args, cwd):
    out = subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout + out.stderr


COMMON = ["--algo", "ppo", "--env", "SpurGear-v0", "--gym-packages", "gear_env"]
#: 512 steps of rl-zoo3's train with the shipped file
TRAIN = ["-m", "rl_zoo3.train", *COMMON, "-n", "512", "--conf-file", str(HYPERPARAMS)]


def _train(tmp_path):
    """rl-zoo3's train into a log folder of its own; returns the folder."""
    logs = str(tmp_path / "logs")
    small = ["-params", "n_envs:2", "n_steps:256", "batch_size:256"]
    _run([*TRAIN, "-f", logs, "--seed", "0", "--eval-freq", "-1", *small], tmp_path)
    run = tmp_path / "logs" / "ppo" / "SpurGear-v0_1"
    assert (run / "SpurGear-v0.zip").exists() and (
        run / "SpurGear-v0" / "vecnormalize.pkl"
    ).exists()
    return logs


def test_rl_zoo3_trains_and_enjoys(tmp_path):
    logs = _train(tmp_path)
    enjoy = ["-m", "rl_zoo3.enjoy", *COMMON, "-f", logs, "--exp-id", "1", "-n", "200"]
    _run([*enjoy, "--no-render", "--deterministic"], tmp_path)


@pytest.mark.slow
def test_rl_zoo3_optimizes_and_records_video(tmp_path):
    logs = _train(tmp_path)
    search = ["-optimize", "--n-trials", "2", "--n-jobs", "1", "--sampler", "random"]
    search += ["--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "1"]
    opt = str(tmp_path / "opt")
    text = _run([*TRAIN, "-f", opt, "--seed", "0", *search, "-params", "n_envs:2"], tmp_path)
    assert re.search(r"Number of finished trials:\s+2\b", text)
    (report,) = (tmp_path / "opt" / "ppo").glob("report_SpurGear-v0_2-trials-*.csv")
    assert len(report.read_text().strip().splitlines()) == 3  # a header and 2 trials
    # record_video takes no --gym-packages: import the package, then run the module
    video = tmp_path / "video"
    code = (
        "import runpy, sys, gear_env; sys.argv = ['record_video', '--algo', 'ppo', '--env', "
        f"'SpurGear-v0', '-f', {logs!r}, '--exp-id', '1', '-n', '64', '-o', {str(video)!r}, "
        "'--deterministic']; runpy.run_module('rl_zoo3.record_video', run_name='__main__')"
    )
    _run(["-c", code], tmp_path)
    assert list(video.glob("*.mp4"))


def test_rl_zoo3_runs_the_phase_linear_head_from_its_module(tmp_path):
    # rl-zoo3 evals a YAML file's policy_kwargs in its own globals, where the package's
    # PhaseLinearExtractor is unknown; agents.zoo hands it the class.
    args = ["-m", "rl_zoo3.train", "--algo", "ppo", "--env", "SpurGear-v0", "--gym-packages"]
    args += ["gear_env", "-n", "512", "--conf-file", "agents.zoo.ppo_phase_linear"]
    args += ["-f", str(tmp_path / "logs"), "--seed", "0", "--eval-freq", "-1"]
    _run([*args, "-params", "n_envs:2", "n_steps:256", "batch_size:256"], tmp_path)
    run = tmp_path / "logs" / "ppo" / "SpurGear-v0_1"
    assert (run / "SpurGear-v0.zip").exists()
    assert "PhaseLinearExtractor" in (run / "SpurGear-v0" / "config.yml").read_text()
