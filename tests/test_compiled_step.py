"""The vector env's compiled step (Numba) gives the numpy step's numbers bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gear_env  # noqa: F401
from gear_env.envs import compiled_step, sensors
from gear_env.envs.sensors import MIN_SHARE, Sensors, SensorState
from gear_env.envs.vector import DesignVectorEnv, SpurGearVectorEnv
from gear_env.support.validation import InputError

needs_numba = pytest.mark.skipif(not compiled_step.available(), reason="Numba not installed")

N = 5
STEPS = 1100  # crosses a noise block of the sensors (1024 steps)

# (id, arguments): every path of the step: shared and per-env maps, the actuator, its
# rate limit, the sensors with and without delay and quantisation, faults, both autoreset
# modes, episodes ending by truncation and by tooth separation.
CASES = {
    "v0": ("SpurGear-v0", {"max_episode_steps": 300}),
    "v0 per-env points": ("SpurGear-v0", {"mesh_frequency_range": (450.0, 700.0)}),
    "benchmark": ("SpurGearBenchmark-v0", {"max_episode_steps": 400}),
    "benchmark shared, same step": (
        "SpurGearBenchmark-v0",
        {
            "mesh_frequency_range": None,
            "load_torque_range": None,
            "model_uncertainty": None,
            "autoreset_mode": "SameStep",
            "max_episode_steps": 250,
        },
    ),
    "rate limit": ("SpurGearBenchmark-v0", {"actuator": {"cutoff": 1000.0, "rate_limit": 2e4}}),
    "sensors": ("SpurGearSensors-v0", {}),
    "sensors shared": (
        "SpurGearSensors-v0",
        {"mesh_frequency_range": None, "load_torque_range": None, "model_uncertainty": None},
    ),
    "sensors delayed, unquantised": (
        "SpurGearSensors-v0",
        {"sensors": {"delay": 3, "encoder_counts": 0}, "max_episode_steps": 700},
    ),
    "faults": ("SpurGearFault-v0", {"max_episode_steps": 200}),
}


def _actions(rng: np.random.Generator, t: int) -> np.ndarray:
    """Small corrections and, now and then, clipped full-scale bursts (|a| > 1) that part
    the teeth (an end by termination) on the unbounded ids."""
    scale = 1.5 if t % 97 < 3 else 0.05
    return rng.uniform(-scale, scale, (N, 1)).astype(np.float32)


def _run(env_id: str, kwargs: dict, kernel: str, steps: int) -> list[np.ndarray]:
    venv = gym.make_vec(
        env_id, num_envs=N, vectorization_mode="vector_entry_point", kernel=kernel, **kwargs
    )
    assert venv.unwrapped.kernel == kernel
    out = [venv.reset(seed=11)[0]]
    rng = np.random.default_rng(3)
    for t in range(steps):
        obs, reward, terminated, truncated, infos = venv.step(_actions(rng, t))
        out += [obs, reward, terminated, truncated]
        for key in sorted(infos):
            out += [np.asarray(key), np.asarray(infos[key])]
    venv.close()
    return out


@needs_numba
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_step_equals_the_numpy_step_bit_for_bit(case):
    env_id, kwargs = CASES[case]
    steps = STEPS if "sensors" in case else 500
    fast = _run(env_id, kwargs, "numba", steps)
    slow = _run(env_id, kwargs, "numpy", steps)
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)


@needs_numba
@pytest.mark.parametrize(
    ("case", "key"),
    [("v0", "terminated"), ("benchmark", "truncated"), ("rate limit", "rate_limited")],
)
def test_the_cases_reach_every_path(case, key):
    # the equality test is worth something only if its runs clip, limit and end
    env_id, kwargs = CASES[case]
    venv = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=11)
    rng = np.random.default_rng(3)
    seen = {"terminated": 0, "truncated": 0, "rate_limited": 0, "clipped": 0}
    for t in range(500):
        _, _, terminated, truncated, infos = venv.step(_actions(rng, t))
        seen["terminated"] += int(terminated.sum())
        seen["truncated"] += int(truncated.sum())
        seen["clipped"] += int(infos["clipped"].sum())
        seen["rate_limited"] += int(infos.get("rate_limited", np.zeros(1)).sum())
    assert seen[key] > 0 and seen["clipped"] > 0


@needs_numba
def test_compiled_step_refuses_a_non_finite_action_and_changes_nothing():
    kw = {"vectorization_mode": "vector_entry_point", "kernel": "numba"}
    a, b = (gym.make_vec("SpurGearSensors-v0", num_envs=3, **kw) for _ in range(2))
    a.reset(seed=2)
    b.reset(seed=2)
    bad = np.array([[0.1], [np.nan], [0.2]], dtype=np.float32)
    with pytest.raises(ValueError, match="finite"):
        a.step(bad)
    good = np.array([[0.1], [0.3], [-0.2]], dtype=np.float32)
    for _ in range(3):
        oa, ra, *_ = a.step(good)
        ob, rb, *_ = b.step(good)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)


@pytest.mark.parametrize(
    ("kernel", "threads", "mode"),
    [("numpy", 2, "NextStep"), ("numba", 2, "NextStep"), ("numba", 3, "SameStep")],
)
def test_noise_drawn_ahead_changes_no_number(kernel, threads, mode):
    # Threads draw each env's next noise block ahead; the run crosses blocks switched in
    # from the other bank, episodes ended by separation mid-block and by a reset with a
    # new seed (their blocks drawn ahead are undone before the resets draw), and by
    # truncation (none is drawn ahead of it).
    if kernel == "numba" and not compiled_step.available():
        pytest.skip("Numba not installed")
    n = 2 * MIN_SHARE + 3  # enough envs for two workers to share a job
    kw = {"vectorization_mode": "vector_entry_point", "kernel": kernel, "autoreset_mode": mode}
    one = gym.make_vec("SpurGearSensors-v0", num_envs=n, threads=1, **kw)
    many = gym.make_vec("SpurGearSensors-v0", num_envs=n, threads=threads, **kw)
    options = [{"phase": i % 3} for i in range(n)]
    np.testing.assert_array_equal(
        one.reset(seed=4, options=options)[0], many.reset(seed=4, options=options)[0]
    )
    rng = np.random.default_rng(5)
    shaker = np.arange(n) % 5 == 0  # these envs are shaken apart mid-block
    ended = 0
    for t in range(2300):
        a = rng.uniform(-0.05, 0.05, (n, 1)).astype(np.float32)
        if 1200 <= t < 1260:
            a[shaker, 0] = 1.0 if (t // 3) % 2 else -1.0  # parts the teeth in ~25 steps
        if t == 2100:
            np.testing.assert_array_equal(one.reset(seed=9)[0], many.reset(seed=9)[0])
        out_one, out_many = one.step(a), many.step(a)
        for x, y in zip(out_one[:4], out_many[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert sorted(out_one[4]) == sorted(out_many[4])
        for key in out_one[4]:
            np.testing.assert_array_equal(out_one[4][key], out_many[4][key])
        ended += int(out_one[2].sum())
    state = many.unwrapped._sensors
    assert ended > 0  # some episodes ended by separation mid-block
    assert state.n_undone > 0  # blocks drawn ahead were undone
    assert state._bank.any()  # blocks drawn ahead were switched in
    assert many.unwrapped._pool is not None
    many.close()
    assert many.unwrapped._pool is None
    assert all(job is None or job.done() for job in state._job)


def test_noise_is_drawn_ahead_exactly_when_an_episode_will_use_it():
    # With episodes ended by truncation only, no refill draws in the stepping thread and
    # no block drawn ahead is wasted (undone), across two episodes of 2048 steps.
    venv = gym.make_vec(
        "SpurGearSensors-v0", num_envs=3, vectorization_mode="vector_entry_point", threads=2
    )
    venv.reset(seed=0)
    state = venv.unwrapped._sensors
    drawn_now = []
    draw = state._draw_many
    state._draw_many = lambda envs, rngs: (drawn_now.extend(envs), draw(envs, rngs))
    zero = np.zeros((3, 1), dtype=np.float32)
    truncated = 0
    for _ in range(2 * 2048 + 2):
        truncated += int(venv.step(zero)[3].sum())
    assert truncated == 6 and drawn_now == [] and state.n_undone == 0
    venv.close()


def test_a_fork_waits_for_the_noise_drawn_ahead():
    venv = gym.make_vec(
        "SpurGearSensors-v0", num_envs=40, vectorization_mode="vector_entry_point", threads=2
    )
    venv.reset(seed=0)  # queues every env's second block
    state = venv.unwrapped._sensors
    assert any(job is not None for job in state._job)
    sensors._settle_all()  # what runs before a fork
    assert all(job is None or job.done() for job in state._job)
    with pytest.raises(ValueError, match="banks=2"):
        SensorState(Sensors(), 2, np.ones(5)).draw_ahead(lambda: None, 1, 100)
    venv.close()


def test_kernel_argument_is_checked(monkeypatch):
    with pytest.raises(InputError, match="kernel must be"):
        SpurGearVectorEnv(num_envs=2, kernel="fortran")
    with pytest.raises(InputError, match="threads"):
        SpurGearVectorEnv(num_envs=2, threads=0)
    monkeypatch.setattr(compiled_step, "available", lambda: False)
    with pytest.raises(InputError, match=r"gear_env\[fast\]"):
        SpurGearVectorEnv(num_envs=2, kernel="numba")
    # "auto" without Numba falls back to the numpy step
    assert SpurGearVectorEnv(num_envs=2).kernel == "numpy"


def test_design_task_has_no_compiled_step():
    venv = DesignVectorEnv(num_envs=2)
    assert venv.kernel == "numpy"


@needs_numba
def test_kernels_compile_without_a_cache_directory(monkeypatch):
    from numba.core import caching

    # no locator: Numba refuses cache=True (a read-only install without a home directory)
    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])
    with pytest.raises(RuntimeError, match="no locator"):
        compiled_step._build(cache=True)
    monkeypatch.setattr(compiled_step, "_KERNELS", None)
    actions, _ = compiled_step.kernels()
    out = np.empty(2)
    flags = np.empty(2, dtype=bool)
    counts = np.zeros(2, dtype=np.int64)
    x = np.zeros((2, 3))
    empty = np.zeros(0)
    ok = actions(
        np.array([0.5, 2.0]), out, flags, counts, False, empty, empty,
        np.zeros(0, dtype=bool), counts, x, 2,
    )  # fmt: skip
    assert ok and out.tolist() == [0.5, 1.0] and flags.tolist() == [False, True]
    assert x[:, 2].tolist() == [0.5, 1.0] and counts.tolist() == [0, 1]
