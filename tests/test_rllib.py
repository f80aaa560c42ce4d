"""RLlib runs the README's example: PPO on "gear_env:SpurGear-v0" with remote env runners
and the native vector env (slow: Ray starts a local cluster)."""

import subprocess
import sys
from pathlib import Path

import pytest

#: End to end: whole commands, examples or other libraries, in subprocesses.
pytestmark = pytest.mark.e2e

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rllib_ppo.py"


@pytest.mark.slow
def test_rllib_ppo_example_samples_from_remote_env_runners(tmp_path):
    pytest.importorskip("ray.rllib")  # the [rllib] extra (imported here: not at collection)
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), "2"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    steps = [
        int(line.split(":")[1].split()[0])
        for line in out.stdout.splitlines()
        if line.startswith("iteration")
    ]
    assert steps[-1] >= 1024 and steps[-1] > steps[0]
