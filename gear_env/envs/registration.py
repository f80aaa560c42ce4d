"""The registered Gymnasium ids of the package (run when Gymnasium is imported)."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = [
    "BACKLASH",
    "BENCHMARK",
    "CONTACT_RATIO_EPISODE_STEPS",
    "DEFAULT_MAX_EPISODE_STEPS",
    "DESIGN",
    "DESIGN_EFFICIENCY",
    "FAULT",
    "IDS",
    "SENSORS",
    "register_envs",
]

#: Registered episode length: 64 mesh periods at the default 32 control periods each.
DEFAULT_MAX_EPISODE_STEPS = 2048
#: Registered episode length of the contact-ratio mode: 64 designs an episode.
CONTACT_RATIO_EPISODE_STEPS = 64

#: ``SpurGearBenchmark-v0``: the torque task as a benchmark (docs/environment.md,
#: "Benchmark task"). Per episode a mesh frequency, a load and the gearbox's deviation
#: from Table 1 are drawn; the speed and the load are shown (what a test rig knows), the
#: model uncertainty is hidden. The motor acts through a 1 kHz current loop one control
#: period after the action. The action weight 1 keeps the periodic optimum inside the
#: action bound on the heavy corners of the context box (peak 0.92 at 450 Hz, 37.5 N m,
#: softer and less damped; 0.85 at 750 Hz), where v0's 0.01 would ask for 6.7. The
#: separation penalty 10^4 exceeds the open-loop cost of a whole episode anywhere in the
#: training box (at most 7359, at 750 Hz, 37.5 N m, the softer and less damped corner),
#: so that ending an episode early never pays against the open loop (v0's 1000 does at
#: its heavier points). ``info["cost"]`` flags steps whose mesh force falls below a
#: quarter of the static force. A new id rather than ``SpurGear-v1``: Gymnasium warns
#: on every ``make`` of a version that has a successor, and v0 is not superseded.
BENCHMARK = {
    "mesh_frequency_range": (450.0, 750.0),
    "load_torque_range": (22.5, 37.5),
    "model_uncertainty": {"mesh_stiffness": 0.1, "damping": 0.2, "bearing_stiffness": 0.1},
    "observed_contexts": ("mesh_frequency", "load_torque"),
    "actuator": {"cutoff": 1000.0, "delay": 1},
    "action_weight": 1.0,
    "separation_penalty": 1.0e4,
    "cost_fraction": 0.25,
}

#: ``SpurGearSensors-v0``: the benchmark task observed through a test rig's sensors
#: (:mod:`gear_env.envs.sensors`: two shaft encoders and a pinion-bearing accelerometer,
#: with the cited noise and quantisation), one control period late.
SENSORS = {**BENCHMARK, "observation": "sensors", "sensors": {"delay": 1}}

#: The ids on the stiffness of the geometry (Fault, Design) keep the tooth they were
#: published with, the radial flank below the base circle (``"potential_energy_radial"``),
#: so that their frozen sets, reference scores and results stay valid; the generated root
#: fillet (``mesh="potential_energy"``, the default model since release 0.3) is one
#: argument away: ``gym.make(ID, mesh="potential_energy")``.
#:
#: ``SpurGearFault-v0``: the benchmark task on the stiffness of the geometry with a root
#: crack in pinion tooth 0 whose depth is drawn per episode (0.5-3 mm) and hidden: the
#: controls phases run over a pinion revolution (608 per revolution at 32 per mesh).
FAULT = {
    **BENCHMARK,
    "mesh": "potential_energy_radial",
    "fault": {"kind": "crack", "depth": 0.002},
    "fault_size_range": (0.5e-3, 3.0e-3),
}


#: ``SpurGearDesign-v0``: the design task with the stiffness of the geometry and the
#: contact ratio as a continuous design variable (1.2 to 2.05, below the seed's pair's
#: tip-interference limit 2.0567), per operating point drawn from 200-2000 Hz and
#: 15-45 N m; the regret is taken against an 86-point brute force (steps of 0.01).
DESIGN = {
    "action_mode": "contact_ratio",
    "design_space": "continuous",
    "mesh": "potential_energy_radial",
}

#: ``SpurGearDesignEfficiency-v0``: the design task with a second objective, the mesh's
#: sliding losses (issue 14: a design whose best answer moves with the context). Reward
#: -y1 RMS / the reference design's - 0.5 x the mesh power loss over the reference
#: design's at the nominal point (``DesignSelectionEnv.design_loss``: Ohlendorf's tooth
#: loss factor of the teeth times M1 omega_1), so the losses weigh with the transmitted
#: power: at 200-570 Hz and light loads the best design is the quietest (1.89-1.95),
#: at high speed and load the most efficient (1.20-1.41). The generated root fillet
#: (release 0.3's default), design bounds 1.2 to just below its reach (1.9506).
DESIGN_EFFICIENCY = {**DESIGN, "mesh": "potential_energy", "loss_weight": 0.5}

#: ``SpurGearBacklash-v0``: the torque task on which the libraries' default settings learn
#: (issue 18; docs/agents.md, "Library defaults"). Two changes from v0. The action scale
#: is 2.5 N m (v0: 25): uniform random actions at full scale then shake y1 3.3-4.4x the
#: open loop's RMS (mean reward -11 to -19 a step over 5 seeds, against -1) instead of
#: about 400x, so a default Gaussian policy's first rollouts carry a learnable signal.
#: The periodic optimum's 19 N m peak is then out of reach: the bound is active, and the
#: project's periodic LQR, clipped, is no longer the optimum (docs/agents.md). And the
#: teeth have 0.1 mm of backlash with the default impact penalty: no action can end an
#: episode early (v0 ends it at a separation), so every episode runs its 2048 steps; at
#: this action scale the teeth in fact never leave contact under random actions
#: (measured on 5 seeds).
BACKLASH = {"max_torque": 2.5, "backlash": 1.0e-4}

#: Every registered id: (id, episode length, preset arguments). The contact-ratio id is
#: the same environment in contact-ratio mode, under its own id so that tools keyed by id
#: (rl-zoo3's hyperparameter files) can name it.
IDS: tuple[tuple[str, int, dict], ...] = (
    ("SpurGear-v0", DEFAULT_MAX_EPISODE_STEPS, {}),
    ("SpurGearContactRatio-v0", CONTACT_RATIO_EPISODE_STEPS, {"action_mode": "contact_ratio"}),
    ("SpurGearBenchmark-v0", DEFAULT_MAX_EPISODE_STEPS, BENCHMARK),
    ("SpurGearSensors-v0", DEFAULT_MAX_EPISODE_STEPS, SENSORS),
    ("SpurGearFault-v0", DEFAULT_MAX_EPISODE_STEPS, FAULT),
    ("SpurGearDesign-v0", CONTACT_RATIO_EPISODE_STEPS, DESIGN),
    ("SpurGearBacklash-v0", DEFAULT_MAX_EPISODE_STEPS, BACKLASH),
    ("SpurGearDesignEfficiency-v0", CONTACT_RATIO_EPISODE_STEPS, DESIGN_EFFICIENCY),
)


def register_envs() -> None:
    """Register the package's ids (:data:`IDS`), once.

    An id with backlash has no vector entry point (the native vector env does not step
    the contact law): ``gym.make_vec(id, n)`` then builds Gymnasium's ``SyncVectorEnv``.
    """
    for env_id, steps, kwargs in IDS:
        if env_id not in registry:
            native = float(kwargs.get("backlash", 0.0)) == 0.0
            register(
                id=env_id,
                entry_point="gear_env.envs.spur_gear:SpurGearEnv",
                vector_entry_point="gear_env.envs.vector:SpurGearVectorEnv" if native else None,
                max_episode_steps=steps,
                kwargs=dict(kwargs),
            )
