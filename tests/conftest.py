"""Shared fixtures: the presets, a headless matplotlib, and once-per-session builds."""

import fcntl
from contextlib import contextmanager
from pathlib import Path

import matplotlib
import pytest
from threadpoolctl import threadpool_limits

import gear_env

matplotlib.use("Agg")

# Two xdist workers on two cores: one thread each for torch and BLAS, or the small
# matrices of these tests spend their time in oversubscribed thread pools. torch is
# there only with the [agents] extra; the tests of the lower layers run without it.
try:
    import torch
except ImportError:
    pass
else:
    torch.set_num_threads(1)
threadpool_limits(1)


@contextmanager
def _locked(path: Path):
    with path.open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def build_once(tmp_path_factory, worker_id):
    """``build_once(name, make)``: ``make(path)`` run once per test session, shared by
    every xdist worker (one builds under a lock, the others wait); returns ``path``."""
    base = tmp_path_factory.getbasetemp()
    root = base if worker_id == "master" else base.parent  # this session's, not older ones

    def build(name: str, make) -> Path:
        out = root / name
        with _locked(root / f"{name}.lock"):
            if not (root / f"{name}.done").exists():
                make(out)
                (root / f"{name}.done").touch()
        return out

    return build


#: The paper's contact ratios and mesh frequencies.
PAPER_CONTACT_RATIOS = [1.6456 + 0.06 * i for i in range(9)]
PAPER_MESH_FREQUENCIES = [570.0, 833.0]


@pytest.fixture
def paper() -> gear_env.GearboxParams:
    return gear_env.GearboxParams.paper()


@pytest.fixture
def balanced() -> gear_env.GearboxParams:
    return gear_env.GearboxParams.paper().balanced()


@pytest.fixture(scope="session")
def ray_instance():
    """One in-process Ray with 2 CPUs for the tests that need it (xdist group "ray")."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="error")
    yield ray
    ray.shutdown()
