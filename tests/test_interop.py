"""Other RL libraries on the package's ids, unchanged: TorchRL's GymEnv with num_envs,
Tianshou's vector envs, a CleanRL-style loop (the examples, run as written)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

#: End to end: whole commands, examples or other libraries, in subprocesses.
pytestmark = pytest.mark.e2e

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_torchrl_gym_env_with_num_envs_runs():
    pytest.importorskip("torchrl")
    text = _run("torchrl_rollout.py", "8")
    # every info entry stacked as a tensor: the operating point's seven numbers included
    assert "'reward': (4, 8, 1)" in text and "'operating_point': (4, 8, 7)" in text


def test_tianshou_vector_envs_run():
    pytest.importorskip("tianshou")
    assert "mean reward a step:" in _run("tianshou_vector.py", "16")


def test_a_cleanrl_style_loop_runs_without_ending_an_episode():
    pytest.importorskip("torch")
    sys.path.insert(0, str(EXAMPLES))
    try:
        from cleanrl_loop import main
    finally:
        sys.path.remove(str(EXAMPLES))
    result = main(64)
    assert result["terminated"] == 0  # default exploration does not end episodes here
    assert -100.0 < result["mean_reward"] < 0.0
