"""Frozen evaluation sets: named, versioned operating points shipped with the package.

Version 1 lives in ``gear_env/data/evaluation_sets.toml``, version 2 in
``evaluation_sets_v2.toml`` (data, read with :mod:`tomllib`; both frozen). Each set names
the registered id it is for, extra environment arguments (a tooth fault), the seeds and
the points, each point a ``reset(options=...)``. Scores on a set are comparable across
codes and versions as long as the set's version is the same; the scores themselves are
computed in :mod:`baselines.scores`.

Version 2 (drawn by :mod:`gear_env.envs.set_design`) has, per task, a ``train``,
``validation`` and sealed ``test`` split from declared interpolation and extrapolation
distributions; every context of a point is written in the file (a point missing one is
refused), so the file stands alone. A sealed set is returned only with ``unseal=True``,
which only the report passes (a test holds agents/ and baselines/ to it). Version 1's
points may leave contexts unset: the loader fills in the nominal ones, as it always did.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

from gear_env.envs.core import CONTEXTS, REFERENCE_CONTACT_RATIO
from gear_env.envs.plant import SCALES
from gear_env.envs.registration import IDS
from gear_env.support.validation import (
    InputError,
    integer,
    mapping,
    positive_number,
    real_number,
)

__all__ = ["EvaluationSet", "evaluation_set", "evaluation_set_names", "task_set"]

#: Values of the contexts a point may leave unset.
NOMINAL = {"contact_ratio": REFERENCE_CONTACT_RATIO, **dict.fromkeys(SCALES, 1.0)}
#: The package resources holding the sets, by version.
_RESOURCES = {
    1: ("gear_env", "data/evaluation_sets.toml"),
    2: ("gear_env", "data/evaluation_sets_v2.toml"),
}
#: The splits of a version-2 set.
SPLITS = ("train", "validation", "test")


@dataclass(frozen=True)
class EvaluationSet:
    """One frozen set of operating points.

    Attributes
    ----------
    name, description : str
    version : int
        Bumped whenever a point, a seed or an argument changes.
    env_id : str
        The registered environment the set is for.
    env_kwargs : dict
        Extra arguments of ``gym.make`` (for example a tooth fault).
    points : tuple of dict
        The reset options of each point (contexts by name).
    seeds : tuple of int
        The seeds every point runs with.
    split : str
        Version 2: ``train``, ``validation`` or ``test``; "" for a version-1 set.
    sealed : bool
        The report's set (read with ``unseal=True`` only).
    distributions : tuple of str
        Version 2: per point, ``interpolation`` or ``extrapolation``; () for version 1.
    cost_budget : float or None
        Version 2: the largest fraction of an episode's steps that may cost
        (``info["cost"]``); None for version 1.
    """

    name: str
    description: str
    version: int
    env_id: str
    points: tuple[dict[str, float], ...]
    seeds: tuple[int, ...]
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    split: str = ""
    sealed: bool = False
    distributions: tuple[str, ...] = ()
    cost_budget: float | None = None

    def episodes(self) -> list[tuple[int, dict[str, float], int]]:
        """(point index, reset options, seed) of every episode of the set, in order."""
        return [(i, dict(p), s) for i, p in enumerate(self.points) for s in self.seeds]

    @staticmethod
    def label(point: dict[str, float]) -> str:
        """A short text for a point: its frequency, load and any other context off nominal."""
        text = f"{point['mesh_frequency']:g} Hz, {point['load_torque']:.4g} N m"
        for key, value in point.items():
            if key in ("mesh_frequency", "load_torque") or value == NOMINAL.get(key):
                continue
            text += f", {key.removesuffix('_scale').replace('_', ' ')} {value:g}"
        return text


def _point(raw: Any, where: str, required: tuple[str, ...] | None) -> dict[str, float]:
    """A point's contexts; ``required`` (version 2): the contexts it must write out."""
    raw = mapping(where, raw)
    unknown = set(raw) - set(CONTEXTS)
    if unknown:
        raise InputError(f"{where}: unknown context(s) {', '.join(sorted(unknown))}")
    needed = ("mesh_frequency", "load_torque") if required is None else required
    missing = [key for key in needed if key not in raw]
    if missing:
        raise InputError(f"{where}: a point needs {', '.join(missing)}")
    point = {key: positive_number(f"{where} {key}", value) for key, value in raw.items()}
    if required is None:
        # Version 1: an unset scale is the nominal gearbox's 1, an unset contact ratio
        # the reference design's (drawn from a range otherwise).
        for key, value in NOMINAL.items():
            point.setdefault(key, value)
    return point


def _contexts_of(env_id: str) -> tuple[str, ...]:
    """The contexts a version-2 point of ``env_id`` writes: all, ``fault_size`` with a fault."""
    entry = next((e for e in IDS if e.env_id == env_id), None)
    if entry is None:
        raise InputError(f"env_id {env_id!r} is not a registered gear_env id")
    return tuple(k for k in CONTEXTS if k != "fault_size" or "fault" in entry.kwargs)


def _parse(name: str, raw: Any, file_version: int) -> EvaluationSet:
    where = f"evaluation set {name!r}"
    raw = mapping(where, raw)
    known = {"version", "env_id", "description", "seeds", "points", "env_kwargs"}
    if file_version >= 2:
        known = (known - {"points"}) | {
            "split",
            "sealed",
            "interpolation",
            "extrapolation",
            "cost_budget",
        }
    unknown = set(raw) - known
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    kinds = ("interpolation", "extrapolation")
    if file_version >= 2:
        groups = {k: raw.get(k, []) for k in kinds}
        if not all(isinstance(g, list) for g in groups.values()):
            raise InputError(f"{where}: interpolation and extrapolation must be lists of points")
        points = [p for k in kinds for p in groups[k]]
        distributions = tuple(k for k in kinds for _ in groups[k])
    else:
        points, distributions = raw.get("points"), ()
    if not isinstance(points, list) or not points:
        raise InputError(f"{where}: points must be a non-empty list")
    seeds = raw.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise InputError(f"{where}: seeds must be a non-empty list")
    env_id = str(raw.get("env_id", "SpurGearBenchmark-v0"))
    required = _contexts_of(env_id) if file_version >= 2 else None
    split, sealed, budget = "", False, None
    if file_version >= 2:
        budget = real_number(f"{where} cost_budget", raw.get("cost_budget"), low=0.0, high=1.0)
        split = str(raw.get("split"))
        if split not in SPLITS:
            raise InputError(f"{where}: split must be one of {', '.join(SPLITS)}, got {split!r}")
        sealed = raw.get("sealed")
        if not isinstance(sealed, bool):
            raise InputError(f"{where}: sealed must be true or false")
    return EvaluationSet(
        name=name,
        description=str(raw.get("description", "")),
        version=integer(f"{where} version", raw.get("version"), low=1),
        env_id=env_id,
        points=tuple(_point(p, f"{where} point {i}", required) for i, p in enumerate(points)),
        seeds=tuple(integer(f"{where} seed", s, low=0) for s in seeds),
        env_kwargs=dict(mapping(f"{where} env_kwargs", raw.get("env_kwargs", {}))),
        split=split,
        sealed=sealed,
        distributions=distributions,
        cost_budget=budget,
    )


def _read(version: int) -> str:
    package, path = _RESOURCES[version]
    return resources.files(package).joinpath(path).read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _all_sets() -> dict[str, EvaluationSet]:
    found: dict[str, EvaluationSet] = {}
    for version in _RESOURCES:
        data = tomllib.loads(_read(version))
        sets = mapping(f"evaluation sets version {version}", data.get("sets", {}))
        for name, raw in sets.items():
            if name in found:
                raise InputError(f"evaluation set {name!r} is defined twice")
            found[name] = _parse(name, raw, version)
    return found


def evaluation_set_names(*, version: int | None = 1, sealed: bool = False) -> tuple[str, ...]:
    """The names of the shipped sets of ``version`` (1, as in release 0.1, by default;
    None: every version's), in file order; the sealed ones only with ``sealed``."""
    return tuple(
        name
        for name, s in _all_sets().items()
        if (sealed or not s.sealed) and (version is None or s.version == version)
    )


def evaluation_set(name: str, *, unseal: bool = False) -> EvaluationSet:
    """The shipped set ``name``: version 1's ``nominal``, ``train``, ``heldout``,
    ``faults``; version 2's ``{task}-{split}`` (``benchmark-validation``, ...).

    A sealed set (a version-2 ``test``) is refused unless ``unseal``: it is the report's
    (``spurgear benchmark``), never read for selection, tuning or a design decision.
    """
    sets = _all_sets()
    if name not in sets:
        known = ", ".join(evaluation_set_names(version=None))
        raise InputError(f"unknown evaluation set {name!r}; known: {known}")
    if sets[name].sealed and not unseal:
        raise InputError(
            f"evaluation set {name!r} is sealed: only the report (spurgear benchmark) "
            f"scores on it; decide on {name.rsplit('-', 1)[0]}-validation"
        )
    return sets[name]


def task_set(env_id: str, split: str) -> str | None:
    """The name of ``env_id``'s version-2 set of ``split`` (``train``, ``validation``,
    ``test``), or None for an id without version-2 sets."""
    if split not in SPLITS:
        raise InputError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    for name, s in _all_sets().items():
        if s.version >= 2 and s.env_id == env_id and s.split == split:
            return name
    return None
