"""The layered house: import contracts that hold and fail, extension by registration."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import gear_env
from gear_env.stiffness import registry
from gear_env.stiffness.base import MeshStiffness
from gear_env.stiffness.faults import ToothFault

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(LINT), "--no-cache"], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_the_contracts_hold():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "0 broken" in result.stdout


BREAKS = [
    (
        "gear_env/model/gearbox.py",
        "from gear_env.dynamics import simulation",
        "gear_env in layers",
    ),
    ("gear_env/dynamics/energy.py", "import gymnasium", "import neither gymnasium"),
    ("gear_env/study/paper.py", "from gear_env.study import report", "No import cycles"),
    ("gear_env/study/report.py", "from gear_env.model.geometry import _problems", "private name"),
    ("baselines/linear.py", "import agents.train", "Packages in layers"),
]


@pytest.fixture(scope="module")
def lint_copy(tmp_path_factory):
    """The packages, the contracts and their tool, copied where they may be broken."""
    root = tmp_path_factory.mktemp("lint")
    for name in ("gear_env", "baselines", "agents", "tools"):
        shutil.copytree(ROOT / name, root / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", root / "pyproject.toml")
    return root


@pytest.mark.parametrize(("path", "line", "contract"), BREAKS, ids=[b[2] for b in BREAKS])
def test_each_contract_fails_when_broken(lint_copy, path, line, contract):
    target = lint_copy / path
    original = target.read_text()
    target.write_text(original + f"\n{line}  # noqa\n")
    try:
        result = _lint(lint_copy)
    finally:
        target.write_text(original)
    assert result.returncode != 0
    broken = result.stdout.split("Broken contracts")[-1]
    assert contract in broken, result.stdout[-3000:]


def test_the_physics_imports_no_learning_or_control_library():
    code = (
        "import sys, gear_env, gear_env.model, gear_env.stiffness.registry, "
        "gear_env.dynamics.simulation, gear_env.dynamics.energy, gear_env.study.report\n"
        "print(sorted(m for m in ('gymnasium', 'torch', 'stable_baselines3', 'control') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "code",
    [
        "import gear_env, gymnasium as gym; gym.make('SpurGear-v0').reset(seed=0)",
        "import gymnasium as gym, gear_env; gym.make('SpurGear-v0').reset(seed=0)",
        "import gear_env.envs, gymnasium as gym; gym.make('SpurGearContactRatio-v0')",
    ],
)
def test_gym_make_works_whichever_is_imported_first(code):
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_old_module_paths_still_work_with_a_warning():
    from gear_env.model.paper import CONTACT_RATIOS

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys.modules.pop("gear_env.model.seed", None)
        from gear_env.model.seed import CONTACT_RATIOS as old
    assert old is CONTACT_RATIOS
    assert any(issubclass(w.category, DeprecationWarning) for w in caught)


# ---------------------------------------------------------------- extension recipes
@dataclass(frozen=True)
class ConstantMeshStiffness(MeshStiffness):
    """The recipe's toy model: k constant at k_min (the same as k_max)."""

    piecewise_constant = True

    def at_phase(self, phase):
        return np.full(np.shape(phase), self.k_min)

    def integral(self, phase):
        return self.k_min * np.asarray(phase, dtype=float)

    @property
    def switching_phases(self):
        return np.empty(0)

    def fourier_coefficients(self, n):
        return np.zeros(n), np.zeros(n)


def build_constant(params, contact_ratio=None):
    k = params.k_min + (2.0 - 1.0) * (params.k_max - params.k_min)  # two pairs, always
    return ConstantMeshStiffness(k, k, 2.0)


@dataclass(frozen=True)
class Pit(ToothFault):
    """The recipe's toy fault: 1 mm less contact line over a tenth of the path."""

    kind = "pit"

    def contact_edges(self, path):
        return 0.3, 0.4

    @property
    def lost_width(self):
        return 1e-3


def test_a_new_mesh_model_is_one_registration(balanced):
    registry.register_mesh_model("constant", build_constant)
    try:
        assert "constant" in registry.mesh_names()
        toy = gear_env.simulate(balanced, mesh="constant", duration=0.02)
        # At eps = 2 the paper's wave is constant at k_min + dk: the same system.
        rect = gear_env.simulate(balanced, contact_ratio=2.0, duration=0.02)
        np.testing.assert_allclose(toy.states, rect.states, rtol=1e-12, atol=1e-18)
        with pytest.raises(ValueError, match="a tooth fault needs"):
            gear_env.simulate(balanced, mesh="constant", fault=Pit())
    finally:
        registry.MESH_MODELS.pop("constant")


def test_a_new_fault_is_one_registration(balanced):
    from gear_env.stiffness.potential_energy import potential_energy_mesh

    registry.register_fault(Pit)
    try:
        pit = registry.fault_from_dict({"kind": "pit"})
        healthy, pitted = potential_energy_mesh(balanced), potential_energy_mesh(balanced, pit)
        assert pitted.period == balanced.pinion_teeth
        # The shorter contact line softens tooth 0 where it meets the pit, and only there.
        assert pitted.at_phase(0.35) < healthy.at_phase(0.35)
        assert pitted.at_phase(0.25) == pytest.approx(healthy.at_phase(0.25), rel=1e-14)
        phase = np.linspace(1.0, 19.0, 500, endpoint=False)  # the healthy teeth
        np.testing.assert_allclose(pitted.at_phase(phase), healthy.at_phase(phase), rtol=1e-12)
    finally:
        registry.FAULTS.pop("pit")


def test_the_diagram_in_the_docs_is_the_code():
    from tools.layer_diagram import mermaid

    assert mermaid() in (ROOT / "docs" / "architecture.md").read_text()


def test_the_task_diagram_in_the_docs_is_drawn_from_the_code():
    from tools.task_diagram import mermaid

    assert mermaid() in (ROOT / "docs" / "architecture.md").read_text()
