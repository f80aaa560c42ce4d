"""Run folders are data: loading one never runs code from it (docs/reliability.md)."""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

from agents.run_files import (
    UntrustedFileError,
    convert_run,
    load_normalization,
    read_run_config,
    save_normalization,
    verify_manifest,
    write_manifest,
)
from agents.train import load_agent, make_env, run_task, train
from gear_env.cli import main
from gear_env.support.validation import InputError

PUBLISHED = Path(__file__).resolve().parents[1] / "runs" / "results" / "models"


class _Payload:
    """Unpickling this creates a file: proof that code ran."""

    def __init__(self, target: Path):
        self.target = target

    def __reduce__(self):
        return (os.system, (f"touch {self.target}",))


def _hostile(target: Path) -> bytes:
    return pickle.dumps(_Payload(target))


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A copy of a published model as a user's own train run (no manifest above it)."""
    out = tmp_path / "run"
    out.mkdir()
    for name in ("config.yml", "model.zip", "vecnormalize.npz"):
        shutil.copy2(PUBLISHED / "ppo_full_state" / "seed_000" / name, out / name)
    return out


def _rewrite_data(path: Path, change) -> None:
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    data = json.loads(members["data"])
    change(data)
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, blob in members.items():
            archive.writestr(name, blob)


def _serialized(blob: bytes) -> dict[str, str]:
    return {":type:": "<class 'object'>", ":serialized:": base64.b64encode(blob).decode()}


def test_pickled_entries_of_a_model_are_never_unpickled(run, tmp_path):
    pwned = tmp_path / "PWNED"
    _rewrite_data(run / "model.zip", lambda d: d.update(lr_schedule=_serialized(_hostile(pwned))))
    agent = load_agent(run)  # the schedule comes from config.yml, not from the file
    assert not pwned.exists()
    assert agent.model.lr_schedule(1.0) == pytest.approx(3e-4)  # config.yml's rate
    # An entry the loader does not know is refused ...
    _rewrite_data(run / "model.zip", lambda d: d.update(extra=_serialized(_hostile(pwned))))
    with pytest.raises(UntrustedFileError, match="extra of its 'data' are pickled"):
        load_agent(run)
    assert not pwned.exists()
    # ... and unpickled only when trusted: the payload is live.
    with pytest.warns(UserWarning, match="unpickling extra"):
        load_agent(run, trust=True)
    assert pwned.exists()


def test_a_pickled_statistics_file_is_refused_unless_trusted(run, tmp_path):
    pwned = tmp_path / "PWNED"
    (run / "vecnormalize.npz").unlink()
    (run / "vecnormalize.pkl").write_bytes(_hostile(pwned))
    with pytest.raises(UntrustedFileError, match=r"vecnormalize\.pkl is a pickle"):
        load_agent(run)
    assert not pwned.exists()
    with pytest.raises(UntrustedFileError, match="pass --trust"):
        convert_run(run)
    assert not pwned.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "{run}"],
        ["evaluate", "{run}", "--set", "nominal", "--steps", "8", "--out", "{tmp}/t"],
        ["train", "--env", "SpurGearBenchmark-v0", "--resume", "--out", "{run}"],
    ],
    ids=["evaluate", "evaluate-set", "train-resume"],
)
def test_no_command_runs_code_from_a_run_folder(argv, run, tmp_path, capsys):
    pwned = tmp_path / "PWNED"
    (run / "vecnormalize.npz").unlink()
    (run / "vecnormalize.pkl").write_bytes(_hostile(pwned))
    (run / "checkpoints").mkdir()
    shutil.copy2(run / "model.zip", run / "checkpoints" / "model_64_steps.zip")
    (run / "checkpoints" / "model_vecnormalize_64_steps.pkl").write_bytes(_hostile(pwned))
    argv = [a.replace("{run}", str(run)).replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"spurgear {argv[0]}: error: ") and "is a pickle" in err[-1]
    assert not pwned.exists()


def test_a_zip_bomb_is_refused_before_it_is_read(run):
    with zipfile.ZipFile(run / "model.zip", "a", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("policy.extra.pth", b"\0" * (32 * 2**20))
    with pytest.raises(InputError, match="a zip bomb"):
        load_agent(run)
    (run / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="is not a zip archive"):
        load_agent(run)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("- 1\n- 2\n", "must hold a mapping, not list"),
        ("hyperparams: {}\n", "algo is missing"),
        ("algo: ppo\nhyperparams: [\n", "not valid YAML (line 3)"),
        ("algo: ppo\nhyperparams: 3\n", "hyperparams is missing or not a dict"),
    ],
)
def test_a_damaged_config_is_named(run, text, message):
    (run / "config.yml").write_text(text)
    with pytest.raises(InputError, match=re.escape(message)):
        read_run_config(run)
    with pytest.raises(InputError, match=re.escape(message)):
        load_agent(run)


def test_resume_keeps_the_runs_seed(run, tmp_path):
    (run / "checkpoints").mkdir()
    with pytest.raises(InputError, match="a resumed run keeps its seed"):
        train("ppo", env_id="SpurGearBenchmark-v0", resume=True, out=run, seed=7)


def test_statistics_survive_npz_and_pickles_convert_once(run):
    config = read_run_config(run)
    venv = make_env(run_task(config), 1, 0, None, env_kwargs=config["hyperparams"]["env_kwargs"])
    stats = load_normalization(run / "vecnormalize.npz", venv, training=False)
    # The legacy form, made from the same statistics: convert_run gives them back exactly.
    stats.venv = None
    (run / "vecnormalize.npz").unlink()
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(stats))
    assert convert_run(run, trust=True) == [run / "vecnormalize.npz"]
    assert not (run / "vecnormalize.pkl").exists()
    again = load_normalization(run / "vecnormalize.npz", venv, training=False)
    for a, b in ((stats.obs_rms, again.obs_rms), (stats.ret_rms, again.ret_rms)):
        np.testing.assert_array_equal(a.mean, b.mean)
        np.testing.assert_array_equal(a.var, b.var)
        assert a.count == b.count
    assert (again.clip_obs, again.gamma, again.norm_obs) == (stats.clip_obs, stats.gamma, True)
    # A statistics file of another shape is named, not broadcast.
    buffer = io.BytesIO()
    np.savez(buffer, obs_mean=np.zeros(3))
    (run / "bad.npz").write_bytes(buffer.getvalue())
    with pytest.raises(InputError, match="lacks"):
        load_normalization(run / "bad.npz", venv, training=False)
    save_normalization(again, run / "copy.npz")
    with np.load(run / "copy.npz", allow_pickle=False) as f:
        assert f["obs_mean"].shape == venv.observation_space.shape


def test_a_manifest_catches_a_changed_added_or_missing_file(run, tmp_path):
    root = tmp_path
    write_manifest(root)
    assert verify_manifest(run)
    with (run / "config.yml").open("a") as fh:
        fh.write("# edited\n")
    with pytest.raises(InputError, match="does not match its SHA-256"):
        load_agent(run)
    write_manifest(root)
    (run / "extra.txt").write_text("x")
    with pytest.raises(InputError, match="added after publication"):
        verify_manifest(run)
    (run / "extra.txt").unlink()
    (run / "vecnormalize.npz").unlink()
    with pytest.raises(InputError, match=r"listed in .* but missing"):
        verify_manifest(run)
    assert not verify_manifest(Path("/tmp"))  # no manifest above: a run of your own
