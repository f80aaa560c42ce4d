"""Independent seeds: every run's environments draw from their own streams of
``SeedSequence(seed)``, so that no two runs (or environments, or purposes) share contexts
or noise."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from gymnasium.utils import seeding

from gear_env.support.seeding import STREAMS, stream_seeds
from gear_env.support.validation import InputError

RUNS, ENVS, DRAWS = 10, 8, 256


def _first_draws(seeds: list[int]) -> list[np.ndarray]:
    """What each environment's generator draws first, made as Gymnasium's reset makes it."""
    return [seeding.np_random(s)[0].random(DRAWS) for s in seeds]


def _overlaps(streams: list[np.ndarray]) -> int:
    return sum(np.intersect1d(a, b).size > 0 for a, b in itertools.combinations(streams, 2))


def test_ten_runs_of_eight_environments_share_no_stream():
    seeds = [s for run in range(RUNS) for p in STREAMS for s in stream_seeds(run, p, ENVS)]
    assert len(set(seeds)) == RUNS * len(STREAMS) * ENVS
    assert _overlaps(_first_draws(seeds)) == 0
    # the convention it replaces, seed + i, gives ten runs 17 distinct streams of 80
    old = [run + i for run in range(RUNS) for i in range(ENVS)]
    assert len(set(old)) == RUNS + ENVS - 1
    assert _overlaps(_first_draws(old)) > 0


def test_stream_seeds_are_reproducible_and_checked():
    assert stream_seeds(3, "train", 4) == stream_seeds(3, "train", 4)
    # a longer run's first environments are the shorter one's
    assert stream_seeds(3, "train", 8)[:4] == stream_seeds(3, "train", 4)
    assert all(0 <= s < 2**128 for s in stream_seeds(0, "evaluation", 4))
    with pytest.raises(InputError, match="purpose must be one of"):
        stream_seeds(0, "test", 1)
    with pytest.raises(InputError, match="seed must be"):
        stream_seeds(-1, "train", 1)
    with pytest.raises(InputError, match="n must be"):
        stream_seeds(0, "train", 0)


def test_training_environments_reset_from_their_streams():
    pytest.importorskip("stable_baselines3")
    from agents.train import make_env

    contexts = []
    for run in (0, 1):
        venv = make_env("SpurGearBenchmark-v0", 4, run, normalize=None)
        inner = venv.venv
        assert inner._seeds == stream_seeds(run, "train", 4)
        venv.reset()
        contexts += [env.unwrapped.operating_point.mesh_frequency for env in inner.venv.envs]
        venv.close()
    ev = make_env("SpurGearBenchmark-v0", 1, 0, normalize=None, training=False)
    assert ev.venv._seeds == stream_seeds(0, "evaluation", 1)
    ev.close()
    assert len(set(contexts)) == 8  # eight environments of two runs, eight speeds
