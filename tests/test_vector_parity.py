"""Every registered id: `gym.make_vec(id, n)` works, and the native vector env gives what
Gymnasium's SyncVectorEnv of single environments gives, over several autoresets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gear_env  # noqa: F401
from gear_env.envs.registration import IDS, action_mode_of

N = 3
#: The torque ids: the batch applies each step's map as a matrix product over the
#: environments, a single environment as a vector-matrix product; the two kernels may add
#: in another order, which moves the float64 state by a few ulps. The observations are
#: scaled to order 1 (the open loop's RMS), where float32's spacing is 1.2e-7: 8 of those
#: absolute (an entry near zero is a difference of order-1 terms) and 2 ulps relative.
#: The rewards (order 1, float64): 1e-9. The design ids step the single environments
#: themselves: bit for bit.
TORQUE_TOL = (2.0**-22, 8 * 2.0**-23)
REWARD_TOL = (1e-9, 1e-9)


def _actions(space: gym.Space, rng: np.random.Generator) -> np.ndarray:
    if isinstance(space, gym.spaces.Discrete):
        return rng.integers(space.n, size=N)
    # Small torques: the linear-mesh ids end an episode at tooth separation.
    return rng.uniform(-0.05, 0.05, size=(N, *space.shape)).astype(np.float32)


@pytest.mark.parametrize("env_id", [entry.env_id for entry in IDS])
def test_make_vec_works_and_the_native_batch_equals_sync(env_id):
    spec = gym.spec(env_id)
    steps = 40 if spec.max_episode_steps > 100 else 5
    default = gym.make_vec(env_id, N, max_episode_steps=steps)
    sync = gym.make_vec(env_id, N, vectorization_mode="sync", max_episode_steps=steps)
    if spec.vector_entry_point is None:  # backlash: the default is SyncVectorEnv
        assert isinstance(default, gym.vector.SyncVectorEnv)
        default.reset(seed=0)
        default.step(_actions(default.single_action_space, np.random.default_rng(0)))
        return
    native = default
    assert not isinstance(native, gym.vector.SyncVectorEnv)
    design = action_mode_of(env_id) == "contact_ratio"
    tol, reward_tol = ((0.0, 0.0), (0.0, 0.0)) if design else (TORQUE_TOL, REWARD_TOL)
    a, _ = native.reset(seed=0)
    b, _ = sync.reset(seed=0)
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(3 * steps + steps // 2):  # three autoresets and part of a fourth episode
        action = _actions(native.single_action_space, rng)
        ra, rb = native.step(action), sync.step(action)
        np.testing.assert_allclose(ra[0], rb[0], rtol=tol[0], atol=tol[1])
        np.testing.assert_allclose(ra[1], rb[1], rtol=reward_tol[0], atol=reward_tol[1])
        for k in (2, 3):  # terminated, truncated
            np.testing.assert_array_equal(ra[k], rb[k])
        resets += int(np.sum(ra[2] | ra[3]))
    assert resets >= 3 * N
