"""How the version-2 evaluation sets are drawn: declared distributions, one generator.

The sets of ``gear_env/data/evaluation_sets_v2.toml`` are data; this module is how they
were made, kept so that anyone can check them (a test redraws the file and compares it
byte for byte) and draw a set of another size the same way. Per task:

- **splits**: ``train`` (checkpoint selection during training), ``validation``
  (everything a developer may look at: architectures, tuning, baseline step sizes) and
  ``test`` (sealed: read only by the report, :func:`gear_env.envs.evaluation_sets.evaluation_set`
  with ``unseal=True``);
- **distributions** (CARL's convention): ``interpolation``, uniform in the task's
  training box (its registered ranges), and ``extrapolation``, uniform in a wider box
  with every point outside the training box in at least one context (rejection);
- every context the task's reset takes is written out (the nominal ones too), rounded to
  the precision in :data:`DECIMALS`: a point is a complete ``reset(options=...)``;
- the points of a (task, split, distribution) come from
  ``SeedSequence(ENTROPY).spawn(...)`` children in a fixed order, so that adding a task
  or a split changes no other's points; the episodes' reset seeds are disjoint between
  splits (:data:`EPISODE_SEEDS`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from gear_env.envs.config import CONTEXTS
from gear_env.envs.core import REFERENCE_CONTACT_RATIO
from gear_env.envs.plant import SCALES
from gear_env.envs.registration import IDS
from gear_env.support.validation import InputError

__all__ = [
    "COST_BUDGET",
    "DECIMALS",
    "DESIGNS",
    "ENTROPY",
    "EPISODE_SEEDS",
    "SPLITS",
    "WIDER",
    "TaskDesign",
    "draw_points",
    "render",
]

#: Entropy of the SeedSequence every point is drawn from (the date the sets were made).
ENTROPY = 20261219
#: The splits, and how many points each distribution gives them (interpolation,
#: extrapolation): the sealed test has 64 contexts per task.
SPLITS = {"train": (8, 0), "validation": (16, 16), "test": (32, 32)}
#: The reset seeds of each split's episodes (every point runs with each): disjoint
#: between splits, and from the 128-bit training streams (gear_env.support.seeding).
EPISODE_SEEDS = {"train": (100,), "validation": (200, 201), "test": (300, 301, 302)}
#: The cost budget of every version-2 set: the largest fraction of an episode's steps
#: that may cost (``info["cost"]``: the mesh force below its floor, or an impact). One
#: step in a hundred. Measured on the validation sets: the periodic LQR never costs;
#: the open loop exceeds the budget in 4 of the 64 faulted episodes (docs/environment.md).
COST_BUDGET = 0.01
#: Decimal places each context is written with (Hz, N m, 1, m).
DECIMALS = {
    "mesh_frequency": 1,
    "load_torque": 2,
    "contact_ratio": 4,
    **dict.fromkeys(SCALES, 3),
    "fault_size": 6,
}


@dataclass(frozen=True)
class TaskDesign:
    """The distributions of one task's sets.

    Attributes
    ----------
    env_id : str
        The registered id.
    stem : str
        The sets' name prefix (``benchmark`` gives ``benchmark-test``).
    extrapolation : dict
        Per drawn context, the (low, high) of the wider box; the training box is the
        id's own ranges (:meth:`training_box`).
    """

    env_id: str
    stem: str
    extrapolation: dict[str, tuple[float, float]]
    #: Per split, (interpolation, extrapolation) counts instead of :data:`SPLITS`'s: a
    #: task that trains on one operating point has one interpolation point.
    counts: dict[str, tuple[int, int]] | None = None

    def split_counts(self, split: str) -> tuple[int, int]:
        """(interpolation, extrapolation) points of ``split``."""
        return (self.counts or SPLITS)[split]

    def kwargs(self) -> dict[str, Any]:
        """The id's registered arguments."""
        return next(e.kwargs for e in IDS if e.env_id == self.env_id)

    def training_box(self) -> dict[str, tuple[float, float]]:
        """Per drawn context, the (low, high) the id trains on."""
        kw = self.kwargs()
        box = {}
        if kw.get("mesh_frequency_range") is not None:
            box["mesh_frequency"] = tuple(kw["mesh_frequency_range"])
        if kw.get("load_torque_range") is not None:
            box["load_torque"] = tuple(kw["load_torque_range"])
        for key, spread in kw.get("model_uncertainty", {}).items():
            box[f"{key}_scale"] = (1.0 - spread, 1.0 + spread)
        if kw.get("fault_size_range") is not None:
            box["fault_size"] = tuple(kw["fault_size_range"])
        return {k: (float(a), float(b)) for k, (a, b) in box.items()}

    def fixed(self) -> dict[str, float]:
        """The contexts the id does not draw, at their nominal values (a task on one
        operating point: its speed and load as its reset gives them, unrounded)."""
        fixed = {"contact_ratio": REFERENCE_CONTACT_RATIO, **dict.fromkeys(SCALES, 1.0)}
        box = self.training_box()
        if "mesh_frequency" not in box or "load_torque" not in box:
            fixed |= _nominal_point(self.env_id)
        return {k: float(v) for k, v in fixed.items() if k not in box}

    def inside(self, point: dict[str, float]) -> bool:
        """True if ``point`` lies in the training box (at the nominal value of a context
        the id does not draw)."""
        box = self.training_box()
        fixed = self.fixed()
        one_point = [k for k in ("mesh_frequency", "load_torque") if k not in box]
        return all(lo <= point[k] <= hi for k, (lo, hi) in box.items()) and all(
            point[k] == fixed[k] for k in one_point
        )


@functools.cache
def _nominal_point(env_id: str) -> dict[str, float]:
    """The speed and load ``env_id``'s reset gives without options (built once: a draw
    asks for it at every point)."""
    import gymnasium as gym

    env = gym.make(env_id)
    point = env.unwrapped.nominal
    env.close()
    return {"mesh_frequency": point.mesh_frequency, "load_torque": point.load_torque}


#: The wider box of the benchmark ids' extrapolation sets: half a range width beyond the
#: speed and load ranges, twice the model spreads.
WIDER = {
    "mesh_frequency": (300.0, 900.0),
    "load_torque": (15.0, 45.0),
    "mesh_stiffness_scale": (0.8, 1.2),
    "damping_scale": (0.6, 1.4),
    "bearing_stiffness_scale": (0.8, 1.2),
}
#: SpurGearBacklash-v0 trains on one operating point (570 Hz, its nominal load) with the
#: torque bound active: one interpolation point (that one, several episodes), and
#: extrapolation over the benchmark ids' training box of speeds and loads, where the
#: bound binds harder or less, the model as Table 1 gives it.
BACKLASH_BOX = {"mesh_frequency": (450.0, 750.0), "load_torque": (20.0, 40.0)}
#: The tasks with version-2 sets; the fault task's cracks reach from 0.25 mm to 3.5 mm
#: (the radial-flank tooth models cracks up to 3.6 mm, its centre line). Appending a
#: task changes no other task's points (each draws from its own SeedSequence child).
DESIGNS = (
    TaskDesign("SpurGearBenchmark-v0", "benchmark", WIDER),
    TaskDesign("SpurGearSensors-v0", "sensors", WIDER),
    TaskDesign("SpurGearFault-v0", "fault", {**WIDER, "fault_size": (0.25e-3, 3.5e-3)}),
    TaskDesign(
        "SpurGearBacklash-v0",
        "backlash",
        BACKLASH_BOX,
        counts={"train": (1, 0), "validation": (1, 16), "test": (1, 63)},
    ),
)


def _round(key: str, value: float) -> float:
    return round(float(value), DECIMALS[key])


def draw_points(
    design: TaskDesign, split: str, distribution: str, n: int | None = None
) -> list[dict[str, float]]:
    """The points of ``design``'s ``split`` from ``distribution``.

    ``n`` defaults to the split's count (:data:`SPLITS`). Each point holds every context
    the task's reset takes, rounded (:data:`DECIMALS`); an extrapolation point lies
    outside the training box (after rounding) in at least one context.
    """
    if split not in SPLITS:
        raise InputError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    kinds = ("interpolation", "extrapolation")
    if distribution not in kinds:
        raise InputError(f"distribution must be one of {', '.join(kinds)}, got {distribution!r}")
    count = design.split_counts(split)[kinds.index(distribution)] if n is None else n
    t, s, d = DESIGNS.index(design), list(SPLITS).index(split), kinds.index(distribution)
    root = np.random.SeedSequence(ENTROPY)
    child = root.spawn(len(DESIGNS))[t].spawn(len(SPLITS))[s].spawn(len(kinds))[d]
    rng = np.random.default_rng(child)
    box = design.training_box() if distribution == "interpolation" else design.extrapolation
    fixed = design.fixed()
    points: list[dict[str, float]] = []
    while len(points) < count:
        point = {k: _round(k, rng.uniform(low, high)) for k, (low, high) in box.items()}
        point = {k: point.get(k, fixed.get(k)) for k in _order(design)}
        if distribution == "extrapolation" and design.inside(point):
            continue
        points.append(point)
    return points


def _order(design: TaskDesign) -> list[str]:
    """The contexts of the task's points, in CONTEXTS order."""
    keys = set(design.training_box()) | set(design.fixed())
    return [k for k in CONTEXTS if k in keys]


def _number(value: float) -> str:
    text = repr(float(value))
    if not np.isfinite(value):
        raise InputError(f"a set's number must be finite, got {value!r}")
    return text


def _inline(point: dict[str, Any]) -> str:
    items = [
        f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {_number(v)}" for k, v in point.items()
    ]
    return "{ " + ", ".join(items) + " }"


def render() -> str:
    """The text of ``evaluation_sets_v2.toml``: every design's sets, drawn afresh."""
    out = [
        '# Version-2 evaluation sets (docs/environment.md, "Evaluation sets, version 2").',
        "# Data, read with tomllib by gear_env.envs.evaluation_sets, and drawn by",
        "# gear_env.envs.set_design.render() (python tools/make_evaluation_sets.py writes this",
        "# file; a test checks that it is what the declared distributions give). Every point",
        "# is a complete reset(options=...): nothing of it is drawn by a loader. A set's",
        "# points are its `interpolation` ones (inside the training box), then its",
        "# `extrapolation` ones (beyond it in at least one context). A set with",
        "# sealed = true is the report's: no selection, tuning or design decision reads it.",
        "",
        "version = 2",
        f"entropy = {ENTROPY}",
        "",
    ]
    for design in DESIGNS:
        out.append(f'[tasks."{design.env_id}"]')
        out.append(f'stem = "{design.stem}"')
        one_point = {k: (v, v) for k, v in design.fixed().items() if k in design.extrapolation}
        trained = {**one_point, **design.training_box()}
        for name, box in (("interpolation", trained), ("extrapolation", None)):
            box = box if box is not None else design.extrapolation
            cells = ", ".join(f"{k} = [{_number(a)}, {_number(b)}]" for k, (a, b) in box.items())
            out.append(f"{name} = {{ {cells} }}")
        out.append("")
    for design in DESIGNS:
        for split in SPLITS:
            name = f"{design.stem}-{split}"
            out.append(f'[sets."{name}"]')
            out.append("version = 2")
            out.append(f'env_id = "{design.env_id}"')
            out.append(f'split = "{split}"')
            out.append(f"sealed = {'true' if split == 'test' else 'false'}")
            n_int, n_ext = design.split_counts(split)
            episodes = len(EPISODE_SEEDS[split])
            out.append(
                f'description = "{design.env_id} {split}: {n_int} contexts inside the training '
                f'box, {n_ext} beyond it; {episodes} episode{"s" if episodes > 1 else ""} each"'
            )
            out.append(f"seeds = [{', '.join(str(s) for s in EPISODE_SEEDS[split])}]")
            out.append(f"cost_budget = {_number(COST_BUDGET)}")
            for distribution, count in zip(
                ("interpolation", "extrapolation"), design.split_counts(split), strict=True
            ):
                if count == 0:
                    continue
                out.append(f"{distribution} = [")
                out += [f"    {_inline(p)}," for p in draw_points(design, split, distribution)]
                out.append("]")
            out.append("")
    return "\n".join(out)
