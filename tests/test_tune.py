"""`spurgear tune`: train runs as Ray Tune trials (a seed grid; an Optuna search with ASHA
early stopping), each in its own run directory, and the experiment resumed by a rerun."""

import json
import shutil

import pytest

pytest.importorskip("ray.tune")
pytest.importorskip("optuna")

from agents.tune import confirm_search, run_trials
from gear_env.support.validation import InputError

#: End to end: whole commands, examples or other libraries, in subprocesses.
pytestmark = pytest.mark.e2e

SHORT = {"timesteps": 2048, "n_envs": 2, "eval_freq": 1024}


@pytest.mark.xdist_group("ray")
def test_seeds_run_as_trials_and_a_rerun_resumes(ray_instance, tmp_path):
    out = tmp_path / "seeds"
    rows = run_trials("seeds", out, seeds=[0, 1], **SHORT)
    assert [r["trial"] for r in rows] == ["seed_000", "seed_001"]
    assert all(r["error"] == "" and r["timesteps"] == 2048 for r in rows)
    for r in rows:
        run = out / "runs" / r["trial"]
        config = (run / "config.yml").read_text()
        assert f"seed: {r['seed']}" in config and (run / "model.zip").exists()
        last = json.loads((run / "eval" / "protocol.jsonl").read_text().splitlines()[-1])
        assert last["score"] == r["score"]  # Tune got the protocol's number (train set)
    assert rows[0]["score"] != rows[1]["score"]  # seeds differ
    models = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/model.zip")}
    again = run_trials("seeds", out, seeds=[0, 1], **SHORT)
    assert again == rows
    assert {p: p.stat().st_mtime_ns for p in models} == models  # nothing retrained
    # a run deleted since is trained again (the runs are the state, not Tune's record)
    shutil.rmtree(out / "runs" / "seed_001")
    assert run_trials("seeds", out, seeds=[0, 1], **SHORT) == rows
    assert (out / "runs" / "seed_001" / "model.zip").exists()
    assert (out / "runs" / "seed_000" / "model.zip").stat().st_mtime_ns == models[
        out / "runs" / "seed_000" / "model.zip"
    ]
    assert "IQM" in (out / "summary.md").read_text()
    with pytest.raises(InputError, match=r"another experiment \(differs in timesteps\)"):
        run_trials("seeds", out, seeds=[0, 1], **{**SHORT, "timesteps": 4096})
    # a later sitting with other seeds joins the grid (seed 1 is finished: reported, kept)
    assert run_trials("seeds", out, seeds=[1], **SHORT) == rows[1:]
    assert json.loads((out / "experiment.json").read_text())["seeds"] == [0, 1]
    # serial sittings' runs (spurgear train's folders, no experiment record) are adopted
    serial = tmp_path / "serial"
    shutil.copytree(out / "runs", serial / "runs")
    copied = {p: p.stat().st_mtime_ns for p in (serial / "runs").glob("*/model.zip")}
    assert run_trials("seeds", serial, seeds=[0], **SHORT) == rows[:1]
    assert json.loads((serial / "experiment.json").read_text())["seeds"] == [0, 1]
    assert {p: p.stat().st_mtime_ns for p in copied} == copied  # nothing retrained
    # ... but not runs of another algorithm, task or seed
    other = tmp_path / "other"
    shutil.copytree(out / "runs", other / "runs")
    with pytest.raises(InputError, match=r"trained with --algo ppo .* not seed 0 of this grid"):
        run_trials("seeds", other, seeds=[0], algo="sac", **SHORT)
    (other / "runs" / "seed_001").rename(other / "runs" / "seed_002")
    with pytest.raises(InputError, match="--seed 1: it is not seed 2 of this grid"):
        run_trials("seeds", other, seeds=[0], **SHORT)
    assert not (other / "experiment.json").exists()
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    with pytest.raises(InputError, match="not a spurgear tune experiment"):
        run_trials("seeds", stranger, **SHORT)


@pytest.mark.xdist_group("ray")
def test_optuna_search_with_early_stopping_runs_end_to_end(ray_instance, tmp_path):
    out = tmp_path / "search"
    rows = run_trials(
        "search", out, trials=2, timesteps=4096, n_envs=2, eval_freq=1024, grace_period=1024
    )
    assert len(rows) == 2 and all(r["error"] == "" for r in rows)
    for r in rows:
        assert 1e-5 <= r["learning_rate"] <= 1e-3 and r["n_steps"] in (128, 256, 512, 1024)
        written = (out / "configs" / f"{r['trial']}.yml").read_text()
        assert f"n_steps: {r['n_steps']}" in written  # the trial trained with its settings
        assert 1024 <= r["timesteps"] <= 4096
    assert rows[0]["learning_rate"] != rows[1]["learning_rate"]
    assert "Best:" in (out / "summary.md").read_text()

    # The search's best trial that ran the whole budget, trained again on two seeds
    full = [r for r in rows if r["timesteps"] == max(q["timesteps"] for q in rows)]
    best = max(full, key=lambda r: r["score"])
    confirm = tmp_path / "confirm"
    runs = confirm_search(out, confirm, top=1, seeds=[5, 6])
    assert [(r["trial"], r["candidate"], r["seed"]) for r in runs] == [
        (f"{best['trial']}_seed_005", best["trial"], 5),
        (f"{best['trial']}_seed_006", best["trial"], 6),
    ]
    assert all(r["error"] == "" and r["timesteps"] == best["timesteps"] for r in runs)
    config = (confirm / "runs" / runs[0]["trial"] / "config.yml").read_text()
    assert f"n_steps: {best['n_steps']}" in config and "seed: 5" in config
    record = json.loads((confirm / "confirm.json").read_text())
    assert record["chosen"] == best["trial"]
    assert record["candidates"][0]["per_seed"] == [r["score"] for r in runs]
    assert (confirm / "best.yml").read_text() == (
        out / "configs" / f"{best['trial']}.yml"
    ).read_text()
    assert "## Confirmation on seeds 5, 6" in (confirm / "summary.md").read_text()
    recorded = json.loads((confirm / "experiment.json").read_text())["search"]
    assert recorded == f"../{out.name}"  # beside it, named relative: no machine's path
    assert confirm_search(out, confirm, top=1, seeds=[5, 6]) == runs  # resumed: kept
    with pytest.raises(InputError, match=r"another experiment \(differs in seeds\)"):
        confirm_search(out, confirm, top=1, seeds=[5, 7])
    with pytest.raises(InputError, match="not a search"):
        confirm_search(confirm, tmp_path / "again")


def _kill_session_of(pid):
    """SIGKILL what a killed driver's Ray instance left: the processes with a file open in
    its session directory (``/tmp/ray/session_..._PID``; their titles hide the path)."""
    import os
    import signal

    tag = f"_{pid}"
    for other in filter(str.isdigit, os.listdir("/proc")):
        try:
            targets = [
                os.readlink(f"/proc/{other}/fd/{fd}") for fd in os.listdir(f"/proc/{other}/fd")
            ]
        except OSError:
            continue
        if any(
            part.startswith("session_") and part.endswith(tag)
            for t in targets
            for part in t.split("/")
        ):
            os.kill(int(other), signal.SIGKILL)


@pytest.mark.slow  # two Ray start-ups in subprocesses and a 8192-step run
def test_a_trial_killed_with_its_driver_continues_from_its_checkpoint(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "gear_env.cli",
        "tune",
        "seeds",
        "--seeds",
        "0",
        "--timesteps",
        "8192",
        "--n-envs",
        "2",
        "--eval-freq",
        "1024",
        "--jobs",
        "1",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    checkpoints = out / "runs" / "seed_000" / "checkpoints"
    deadline = time.monotonic() + 300
    while len(list(checkpoints.glob("model_*_steps.zip"))) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint to resume"
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _kill_session_of(proc.pid)
    assert not (out / "runs" / "seed_000" / "model.zip").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    history = json.loads((out / "runs" / "seed_000" / "train.json").read_text())
    assert history[-1]["timesteps"] == 8192 and history[-1]["resumed_from"] >= 2048
    assert json.loads((out / "trials.json").read_text())[0]["timesteps"] == 8192
