"""SHA-256 digests of every registered id's trajectories, and of task variants.

A refactoring tool: run it before and after a change that must leave behaviour bit for
bit unchanged, and compare the two outputs (``diff``). The digests depend on the CPU's
floating-point kernels, so they are compared on one machine, never stored as a test.

    python tools/trajectory_digest.py > before.txt
"""

from __future__ import annotations

import hashlib
import sys

import gymnasium as gym
import numpy as np

import gear_env  # noqa: F401  (registers the ids)
from gear_env.envs.registration import IDS

#: Variants beyond the registered ids: (name, gym id, overrides).
SPALL = {"kind": "spall", "length": 0.002, "width": 0.004}
CRACK = {"kind": "crack", "depth": 0.002}
TIP_RELIEF = {"kind": "tip_relief", "amplitude": 1e-5, "length": 0.003}
VARIANTS = (
    ("sensors-lag", "SpurGear-v0", {"observation": "sensors", "actuator": {"cutoff": 800.0}}),
    ("one-hot", "SpurGear-v0", {"phase_encoding": "one_hot", "control_periods_per_mesh": 16}),
    ("spall", "SpurGear-v0", {"mesh": "potential_energy", "fault": SPALL}),
    ("tip-relief", "SpurGear-v0", {"transmission_error": TIP_RELIEF}),
    ("design-grid-pe", "SpurGearContactRatio-v0", {"mesh": "potential_energy"}),
    ("design-bounds", "SpurGearDesign-v0", {"design_bounds": (1.3, 1.8)}),
    ("two-faults", "SpurGearFault-v0", {"fault": [CRACK, SPALL]}),
    (
        "ranges",
        "SpurGear-v0",
        {
            "mesh_frequency_range": (500.0, 700.0),
            "contact_ratio_range": (1.6, 1.9),
            "model_uncertainty": {"damping": 0.1},
            "observed_contexts": ["contact_ratio", "damping_scale"],
        },
    ),
)


def digest(env_id: str, overrides: dict, steps: int = 150, episodes: int = 3) -> str:
    h = hashlib.sha256()
    env = gym.make(env_id, **overrides)
    env.action_space.seed(7)
    for episode in range(episodes):
        obs, info = env.reset(seed=100 + episode if episode != 1 else None)
        h.update(np.asarray(obs).tobytes())
        h.update(np.asarray(info["operating_point"]).tobytes())
        for _ in range(steps):
            a = env.action_space.sample()
            obs, r, term, trunc, info = env.step(a)
            h.update(np.asarray(obs).tobytes())
            h.update(np.float64(r).tobytes())
            h.update(np.asarray(info["state"]).tobytes())
            if term or trunc:
                break
    env.close()
    return h.hexdigest()[:16]


def main() -> None:
    rows = [(env_id, env_id, {}) for env_id, *_ in IDS]
    rows += list(VARIANTS)
    for name, env_id, overrides in rows:
        print(f"{name:32s} {digest(env_id, overrides)}")
        sys.stdout.flush()
    for env_id, *_ in IDS:
        vec = gym.make_vec(env_id, 3)
        h = hashlib.sha256()
        vec.action_space.seed(3)
        obs, _ = vec.reset(seed=5)
        h.update(obs.tobytes())
        for _ in range(80):
            obs, r, *_ = vec.step(vec.action_space.sample())
            h.update(obs.tobytes())
            h.update(np.asarray(r, np.float64).tobytes())
        print(f"vec {env_id:28s} {h.hexdigest()[:16]}")
        vec.close()


if __name__ == "__main__":
    main()
