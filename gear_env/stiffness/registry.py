"""Mesh-stiffness models and tooth faults by name: the one table the package looks in.

The simulator (``simulate(mesh=...)``), the environments (``mesh=``, ``fault=``), the
study and the command line find models and faults here, and nowhere else. Adding one is a
new module with the class (and, for a model, a builder function) plus one line below::

    register_mesh_model("my_model", build_my_model)        # build(params, contact_ratio, ...)
    register_fault(MyFault)                                  # a ToothFault subclass

See docs/architecture.md for the recipe.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from gear_env.model.params import GearboxParams
from gear_env.stiffness.base import MeshStiffness
from gear_env.stiffness.faults import RootCrack, Spall, ToothFault
from gear_env.stiffness.loaded_mesh import build_potential_energy_wb
from gear_env.stiffness.potential_energy import (
    build_potential_energy,
    build_potential_energy_radial,
)
from gear_env.stiffness.rectangular import (
    DEFAULT_N_HARMONICS,
    FourierMeshStiffness,
    RectangularMeshStiffness,
    build_fourier,
    build_rectangular,
)
from gear_env.support.validation import InputError, mapping

__all__ = [
    "DEFAULT_N_HARMONICS",
    "FAULTS",
    "MESH_KINDS",
    "MESH_MODELS",
    "FourierMeshStiffness",
    "MeshModel",
    "MeshStiffness",
    "RectangularMeshStiffness",
    "RootCrack",
    "Spall",
    "ToothFault",
    "fault_from_dict",
    "is_geometric",
    "mesh_names",
    "mesh_stiffness_model",
    "register_fault",
    "register_mesh_model",
]


@dataclass(frozen=True)
class MeshModel:
    """A registered model: its builder and what the builder takes.

    Attributes
    ----------
    name : str
    build : callable
        ``build(params, contact_ratio, **options) -> MeshStiffness``.
    options : tuple of str
        Keyword options of ``build`` besides ``fault`` (for example ``n_harmonics``).
    takes_fault : bool
        Whether ``build`` takes a tooth ``fault``.
    """

    name: str
    build: Callable[..., MeshStiffness]
    options: tuple[str, ...]
    takes_fault: bool


#: Registered mesh-stiffness models, by name.
MESH_MODELS: dict[str, MeshModel] = {}
#: Registered tooth faults, by their ``kind``.
FAULTS: dict[str, type[ToothFault]] = {}


def register_mesh_model(name: str, build: Callable[..., MeshStiffness]) -> None:
    """Make ``build(params, contact_ratio, **options)`` the model called ``name``."""
    if not isinstance(name, str) or not name:
        raise InputError(f"a mesh model needs a non-empty name, got {name!r}")
    keywords = [
        p.name
        for p in list(inspect.signature(build).parameters.values())[2:]
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    ]
    MESH_MODELS[name] = MeshModel(
        name, build, tuple(k for k in keywords if k != "fault"), "fault" in keywords
    )


def register_fault(cls: type[ToothFault]) -> type[ToothFault]:
    """Make the fault class known by its ``kind`` (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, ToothFault) and cls.kind):
        raise InputError(f"a fault must be a ToothFault subclass with a kind, got {cls!r}")
    FAULTS[cls.kind] = cls
    return cls


def is_geometric(kind: str) -> bool:
    """Whether the model ``kind`` takes its stiffness from the teeth (and so a contact
    ratio means the teeth that have it, and a tooth fault applies)."""
    model = MESH_MODELS.get(kind) if isinstance(kind, str) else None
    return model is not None and model.takes_fault


def mesh_names(fault: bool = False) -> tuple[str, ...]:
    """Names of the registered models (only those that take a fault, if ``fault``)."""
    return tuple(n for n, m in MESH_MODELS.items() if m.takes_fault or not fault)


def mesh_stiffness_model(
    params: GearboxParams,
    contact_ratio: float | None,
    kind: str = "rectangular",
    n_harmonics: int = DEFAULT_N_HARMONICS,
    fault: ToothFault | None = None,
    **options: Any,
) -> MeshStiffness:
    """The mesh-stiffness model ``kind`` of :data:`MESH_MODELS` for ``params``.

    Parameters
    ----------
    params : GearboxParams
        Source of k_min and k_max (the paper's formula), or of the geometry and material.
    contact_ratio : float or None
        1 <= eps <= :func:`gear_env.model.geometry.contact_ratio_limit`. The models that
        take the stiffness from the teeth read it as the teeth with that contact ratio:
        the params' own when it is within 1e-4 of theirs (or None), else equal addenda
        (:func:`gear_env.model.geometry.equal_addenda`).
    kind : str
        A name of :func:`mesh_names`: ``"rectangular"`` (eq. 17, generalised),
        ``"fourier"`` (eq. 18), ``"potential_energy"`` (from the tooth geometry, with
        the generated root fillet), ``"potential_energy_radial"`` (the same with the
        radial flank below the base circle, the model of release 0.1),
        ``"potential_energy_wb"`` (the generated teeth at the operating load, with
        Weber and Banaschek's contact term and the beams to the centre line; checked
        against the FE reference, :mod:`gear_env.stiffness.loaded_mesh`).
    n_harmonics : int
        Harmonics of the Fourier model (ignored by the others).
    fault : ToothFault, optional
        Pinion tooth fault, for the models that take one.
    **options
        Further options of the model's builder; unknown ones raise ``TypeError``.
    """
    if not isinstance(params, GearboxParams):
        raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
    model = MESH_MODELS.get(kind) if isinstance(kind, str) else None
    if model is None:
        raise InputError(f"mesh must be one of {', '.join(MESH_MODELS)}, got {kind!r}")
    if fault is not None and not model.takes_fault:
        raise InputError(
            f"a tooth fault needs mesh={' or '.join(map(repr, mesh_names(fault=True)))}, "
            f"got mesh={kind!r}"
        )
    unknown = set(options) - set(model.options)
    if unknown:
        raise TypeError(f"mesh {kind!r} takes no option(s) {', '.join(sorted(unknown))}")
    if "n_harmonics" in model.options:
        options.setdefault("n_harmonics", n_harmonics)
    if model.takes_fault:
        options["fault"] = fault
    return model.build(params, contact_ratio, **options)


def fault_from_dict(data: Mapping[str, object]) -> ToothFault:
    """Build a fault from ``{"kind": name, ...fields}`` (command line and configs).

    Raises
    ------
    InputError
        On an unknown kind or unknown fields.
    """
    data = dict(mapping("fault", data))
    kind = data.pop("kind", None)
    if kind not in FAULTS:
        raise InputError(f"fault kind must be one of {', '.join(map(repr, FAULTS))}, got {kind!r}")
    try:
        return FAULTS[kind](**data)
    except TypeError as exc:
        raise InputError(f"bad {kind} fault fields {sorted(data)}: {exc}") from None


register_mesh_model("rectangular", build_rectangular)
register_mesh_model("fourier", build_fourier)
register_mesh_model("potential_energy", build_potential_energy)
register_mesh_model("potential_energy_radial", build_potential_energy_radial)
register_mesh_model("potential_energy_wb", build_potential_energy_wb)
register_fault(RootCrack)
register_fault(Spall)

#: Names of the built-in models (the registry may hold more).
MESH_KINDS: tuple[str, ...] = mesh_names()
