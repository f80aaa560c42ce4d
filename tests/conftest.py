"""Shared fixtures: the presets, and a headless matplotlib."""

import matplotlib
import pytest
import torch
from threadpoolctl import threadpool_limits

import gear_env

matplotlib.use("Agg")

# Two xdist workers on two cores: one thread each for torch and BLAS, or the small
# matrices of these tests spend their time in oversubscribed thread pools.
torch.set_num_threads(1)
threadpool_limits(1)

#: The seed's contact ratios and mesh frequencies.
PAPER_CONTACT_RATIOS = [1.6456 + 0.06 * i for i in range(9)]
PAPER_MESH_FREQUENCIES = [570.0, 833.0]


@pytest.fixture
def paper() -> gear_env.GearboxParams:
    return gear_env.GearboxParams.paper()


@pytest.fixture
def balanced() -> gear_env.GearboxParams:
    return gear_env.GearboxParams.paper().balanced()
