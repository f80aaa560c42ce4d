"""The examples in the docstrings run and print what they say."""

import doctest
import importlib

import pytest

MODULES = [
    "gear_env.model.params",
    "gear_env.model.geometry",
    "gear_env.model.mesh_losses",
    "gear_env.model.tooth_form",
    "gear_env.stiffness.rectangular",
    "gear_env.stiffness.potential_energy",
    "gear_env.stiffness.iso6336",
    "gear_env.stiffness.tooth_strength",
    "gear_env.model.gearbox",
    "gear_env.envs.torque",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
