"""The registered Gymnasium ids of the package (run when Gymnasium is imported)."""

from __future__ import annotations

from typing import Any, NamedTuple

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
    "TASK_ENTRY_POINTS",
    "RegisteredId",
    "action_mode_of",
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
#: fillet is one argument away: ``gym.make(ID, mesh="potential_energy")``.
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
#: contact ratio as a continuous design variable (1.2 to 2.05, below the paper's pair's
#: tip-interference limit 2.0567), per operating point drawn from 200-2000 Hz and
#: 15-45 N m; the regret is taken against an 86-point brute force (steps of 0.01).
DESIGN = {
    "design_space": "continuous",
    "mesh": "potential_energy_radial",
}

#: ``SpurGearDesignEfficiency-v0``: the design task with a second objective, the mesh's
#: sliding losses (a design whose best answer moves with the context). Reward
#: -y1 RMS / the reference design's - 0.5 x the mesh power loss over the reference
#: design's at the nominal point (``DesignTask.design_loss``: Ohlendorf's tooth
#: loss factor of the teeth times M1 omega_1), so the losses weigh with the transmitted
#: power: at 200-570 Hz and light loads the best design is the quietest (1.89-1.95),
#: at high speed and load the most efficient (1.20-1.41). The generated root fillet
#: (``mesh="potential_energy"``), design bounds 1.2 to just below its reach (1.9506).
DESIGN_EFFICIENCY = {**DESIGN, "mesh": "potential_energy", "loss_weight": 0.5}

#: ``SpurGearBacklash-v0``: the torque task on which the libraries' default settings learn
#: (docs/agents.md, "Library defaults"). Two changes from v0. The action scale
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

#: The class and the native vector env of each task (by its ``action_mode``).
TASK_ENTRY_POINTS = {
    "torque": ("gear_env.envs.torque:TorqueTask", "gear_env.envs.vector:SpurGearVectorEnv"),
    "contact_ratio": ("gear_env.envs.design:DesignTask", "gear_env.envs.vector:DesignVectorEnv"),
}


class RegisteredId(NamedTuple):
    """A registered id: its name, its episode length, its task and its preset arguments."""

    env_id: str
    episode_steps: int
    action_mode: str
    kwargs: dict[str, Any]


#: Every registered id. The design ids are the design task's; the torque ids preset the
#: torque task's arguments.
IDS: tuple[RegisteredId, ...] = (
    RegisteredId("SpurGear-v0", DEFAULT_MAX_EPISODE_STEPS, "torque", {}),
    RegisteredId("SpurGearContactRatio-v0", CONTACT_RATIO_EPISODE_STEPS, "contact_ratio", {}),
    RegisteredId("SpurGearBenchmark-v0", DEFAULT_MAX_EPISODE_STEPS, "torque", BENCHMARK),
    RegisteredId("SpurGearSensors-v0", DEFAULT_MAX_EPISODE_STEPS, "torque", SENSORS),
    RegisteredId("SpurGearFault-v0", DEFAULT_MAX_EPISODE_STEPS, "torque", FAULT),
    RegisteredId("SpurGearDesign-v0", CONTACT_RATIO_EPISODE_STEPS, "contact_ratio", DESIGN),
    RegisteredId("SpurGearBacklash-v0", DEFAULT_MAX_EPISODE_STEPS, "torque", BACKLASH),
    RegisteredId(
        "SpurGearDesignEfficiency-v0",
        CONTACT_RATIO_EPISODE_STEPS,
        "contact_ratio",
        DESIGN_EFFICIENCY,
    ),
)


def action_mode_of(env_id: str) -> str:
    """The task (``"torque"`` or ``"contact_ratio"``) of a registered id.

    Raises
    ------
    KeyError
        ``env_id`` is not one of the package's tasks.
    """
    for entry in IDS:
        if entry.env_id == env_id:
            return entry.action_mode
    entry_point = registry[env_id].entry_point if env_id in registry else None
    for mode, (task, _) in TASK_ENTRY_POINTS.items():
        if entry_point == task:
            return mode
    raise KeyError(f"{env_id!r} is not a gear_env task")


def register_envs() -> None:
    """Register the package's ids (:data:`IDS`), once.

    An id with backlash has no vector entry point (the native vector env does not step
    the contact law): ``gym.make_vec(id, n)`` then builds Gymnasium's ``SyncVectorEnv``.
    """
    for entry in IDS:
        if entry.env_id not in registry:
            task, vector = TASK_ENTRY_POINTS[entry.action_mode]
            native = float(entry.kwargs.get("backlash", 0.0)) == 0.0
            register(
                id=entry.env_id,
                entry_point=task,
                vector_entry_point=vector if native else None,
                max_episode_steps=entry.episode_steps,
                kwargs=dict(entry.kwargs),
            )
