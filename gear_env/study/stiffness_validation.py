"""The mesh-stiffness models against the FE reference on eight geometries.

``spurgear fe-validation --out DIR`` runs the finite-element reference
(:mod:`gear_env.stiffness.fem`, the ``[fem]`` extra) on the geometries of
:data:`GEOMETRIES`: the single-pair stiffness at nine positions along the path, the mean
mesh stiffness over a period and a convergence check at the middle of the path. It
writes ``fe_validation.json`` (the FE's numbers and the geometries they are of) and
``fe_validation.md`` (the tables). The FE numbers of the published run are package data
(``gear_env/data/fe_reference.json``, the same file); :func:`validation_lines` puts the
models beside them, computed afresh (``mesh="potential_energy_wb"``,
``mesh="potential_energy"`` and ISO 6336-1 Method B), and ``spurgear reproduce`` prints
them. Stiffness in N/m; positions in base pitches from the start of active contact.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from importlib import resources
from pathlib import Path

import numpy as np

from gear_env.model.geometry import geometry
from gear_env.model.params import GearboxParams
from gear_env.stiffness.iso6336 import iso_6336_stiffness
from gear_env.stiffness.loaded_mesh import (
    loaded_pair_compliance,
    loaded_potential_energy_mesh,
    mesh_force,
)
from gear_env.stiffness.potential_energy import pair_compliance, potential_energy_mesh
from gear_env.support.validation import InputError

__all__ = [
    "BAND",
    "BODY_SIZE",
    "FE_REFERENCE",
    "GEOMETRIES",
    "geometry_params",
    "load_fe_reference",
    "run_fe_validation",
    "validation_lines",
    "validation_rows",
]

#: The geometries: name -> (what it varies, the fields it changes in Table 1's params).
#: Pinion teeth 17 to 80, ratios 1 to 4, face widths 16 and 40 mm, a profile shift
#: (V-zero, x1 = 0.4), the thinnest body where the new model uses Sainsot's foundation
#: fit as it is (r_f / r_bore 2.0) and a thin gear rim (backup ratio 1.31, r_f / r_bore
#: 1.15: the new model's thin-rim factor, calibrated by ``spurgear fe-rim`` on other
#: bodies). Bores keep the foundation fit's r_f / r_bore <= 7.
GEOMETRIES: dict[str, tuple[str, dict]] = {
    "seed": ("the seed paper's pair (Table 1)", {}),
    "z17-17": (
        "ratio 1, the fewest teeth without undercut",
        {"pinion_teeth": 17, "gear_teeth": 17, "pinion_bore_radius": 0.010,
         "gear_bore_radius": 0.010},
    ),
    "z25-100": (
        "ratio 4",
        {"pinion_teeth": 25, "gear_teeth": 100, "pinion_bore_radius": 0.012,
         "gear_bore_radius": 0.040},
    ),
    "z40-80-b40": (
        "ratio 2, face width 40 mm",
        {"pinion_teeth": 40, "gear_teeth": 80, "face_width": 0.040,
         "pinion_bore_radius": 0.020, "gear_bore_radius": 0.030},
    ),
    "z80-80": (
        "80 teeth each",
        {"pinion_teeth": 80, "gear_teeth": 80, "pinion_bore_radius": 0.030,
         "gear_bore_radius": 0.030},
    ),
    "seed-x0.4": (
        "the seed's pair with profile shift x1 = 0.4, x2 = -0.4",
        {"profile_shift": 0.4},
    ),
    "seed-rim-2": (
        "the seed's pair, gear bore 36.1 mm (r_f / r_bore 2.0, the least where the new "
        "model keeps Sainsot's foundation fit as it is; rim 5.06 tooth depths)",
        {"gear_bore_radius": 0.0361},
    ),
    "seed-thin-rim": (
        "the seed's pair, gear rim 9.3 mm under the root (backup ratio 1.31, "
        "r_f / r_bore 1.15)",
        {"gear_bore_radius": 0.0629},
    ),
}  # fmt: skip
#: Element size of the bodies away from the loaded teeth, in modules: twice the default
#: of :class:`~gear_env.stiffness.fem.reference.FESettings`, so that the convergence
#: check's finer mesh of the largest body (a 100-tooth gear) fits in memory; the check
#: (every size halved) measures what it costs.
BODY_SIZE = 1.0
#: The issue's band: the model between 0.97 x plane-stress FE and 1.03 x plane-strain FE.
BAND = (0.97, 1.03)
#: The published FE numbers (package data, written by ``spurgear fe-validation``).
FE_REFERENCE = "fe_reference.json"
#: What the FE tables keep of the single-pair rows (the FE's own numbers only).
_FE_KEYS = (
    "position",
    "k_fe_stress",
    "k_fe_strain",
    "tooth1_fe_stress",
    "tooth1_fe_strain",
    "tooth2_fe_stress",
    "tooth2_fe_strain",
    "contact_fe_stress",
    "contact_fe_strain",
    "beam1_fe_stress",
    "beam2_fe_stress",
    "half_width",
    "seconds",
)


def geometry_params(name: str) -> GearboxParams:
    """The params of geometry ``name`` of :data:`GEOMETRIES`."""
    if name not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {name!r}")
    return GearboxParams.paper().replace(**GEOMETRIES[name][1])


def _fingerprint(params: GearboxParams) -> str:
    """SHA-256 of the params' TOML text: ties FE numbers to the geometry they are of."""
    import tomli_w

    return hashlib.sha256(tomli_w.dumps(asdict(params)).encode()).hexdigest()


def run_fe_validation(
    out: str | os.PathLike[str],
    names: Sequence[str] | None = None,
    refine: float = 1.0,
    jobs: int = 1,
    force: bool = False,
) -> Path:
    """Run the FE on the geometries ``names`` (default all) and write ``out``.

    Writes ``fe_validation.json`` and ``fe_validation.md`` atomically. Needs the
    ``[fem]`` extra.
    """
    from gear_env.stiffness.fem.comparison import convergence, mesh_mean, single_pair_table
    from gear_env.stiffness.fem.reference import FESettings
    from gear_env.support.atomic import atomic_directory, prepare_output

    names = list(GEOMETRIES) if names is None else list(names)
    for name in names:
        geometry_params(name)
    target = prepare_output(out, "fe-validation", replace=force)
    settings = replace(FESettings(), body_size=BODY_SIZE, refine=refine)
    data: dict = {
        "command": "spurgear fe-validation"
        + ("" if names == list(GEOMETRIES) else f" --geometries {','.join(names)}")
        + f" --fe-refine {refine:g} --jobs {jobs}",
        "settings": asdict(settings),
        "geometries": {},
    }
    for name in names:
        p = geometry_params(name)
        t0 = time.perf_counter()
        single = single_pair_table(p, settings=settings, jobs=jobs)
        mean = mesh_mean(p, settings=settings, jobs=jobs)
        study = convergence(p, refines=(refine, 2.0 * refine), settings=settings, jobs=jobs)
        data["geometries"][name] = {
            "fingerprint": _fingerprint(p),
            "single": [{k: r[k] for k in _FE_KEYS} for r in single],
            "mean": {
                "fe": mean.fe,
                "fe_parallel": mean.fe_parallel,
                "rows": [
                    {k: v for k, v in r.items() if k.startswith(("phase", "pairs", "k_fe"))}
                    for r in mean.rows
                ],
            },
            "convergence": asdict(study),
            "seconds": time.perf_counter() - t0,
        }
        print(f"{name}: FE done in {data['geometries'][name]['seconds']:.0f} s", flush=True)
    with atomic_directory(target, replace=force, command="fe-validation") as tmp:
        (tmp / "fe_validation.json").write_text(json.dumps(data, indent=1) + "\n")
        (tmp / "fe_validation.md").write_text("\n".join(validation_lines(data)) + "\n")
    return target


def load_fe_reference() -> dict:
    """The published FE numbers (package data)."""
    return json.loads(resources.files("gear_env.data").joinpath(FE_REFERENCE).read_text())


def validation_rows(data: dict) -> list[dict]:
    """Per geometry: the models' ratios to the FE along the path and in the mean.

    Each row: ``name``, ``what``, the teeth, face width, contact ratio, line load
    (N/mm), the FE's convergence (largest relative change of either plane state),
    ``single``: per position the FE stiffness and the models' (``wb``, ``pe``), and the
    means (``fe``, ``fe_parallel``, ``wb``, ``pe``, ``iso``, ``iso_at_load``), with
    ``in_band``: whether the new model lies between :data:`BAND`'s 0.97 x plane-stress
    and 1.03 x plane-strain FE at every position and in the mean (pairs in parallel,
    as the model adds them).
    """
    rows = []
    for name, fe in data["geometries"].items():
        p = geometry_params(name)
        if fe["fingerprint"] != _fingerprint(p):
            raise InputError(
                f"FE reference for {name!r} is of other params than GEOMETRIES names now: "
                "run spurgear fe-validation again"
            )
        u = np.array([r["position"] for r in fe["single"]])
        try:
            wb = loaded_pair_compliance(p, u).stiffness
            wb_mean = loaded_potential_energy_mesh(p).mean
            refused = None
        except InputError as exc:  # outside the model's range (said, not extrapolated)
            wb, wb_mean, refused = np.full(u.size, math.nan), math.nan, str(exc)
        pe = pair_compliance(p, u).stiffness
        iso = iso_6336_stiffness(p)
        mean = {
            "fe": fe["mean"]["fe"],
            "fe_parallel": fe["mean"]["fe_parallel"],
            "wb": wb_mean,
            "pe": potential_energy_mesh(p).mean,
            "iso": iso.mesh,
            "iso_at_load": iso.mesh_at_load,
        }
        lo, hi = BAND
        single = [
            {
                "position": float(x),
                "fe_stress": r["k_fe_stress"],
                "fe_strain": r["k_fe_strain"],
                "wb": float(kw),
                "pe": float(kp),
            }
            for x, r, kw, kp in zip(u, fe["single"], wb, pe, strict=True)
        ]
        inside = all(lo * s["fe_stress"] <= s["wb"] <= hi * s["fe_strain"] for s in single)
        par = mean["fe_parallel"]
        inside_mean = bool(lo * par["stress"] <= mean["wb"] <= hi * par["strain"])
        change = fe["convergence"]["change"]
        rows.append(
            {
                "name": name,
                "what": GEOMETRIES[name][0],
                "teeth": (p.pinion_teeth, p.gear_teeth),
                "face_width_mm": p.face_width * 1e3,
                "contact_ratio": geometry(p).contact_ratio,
                "mesh_force_N": mesh_force(p),
                "line_load_N_per_mm": iso.line_load,
                "iso_single": iso.single,
                "iso_single_at_load": iso.single_at_load,
                "convergence": max(change.values()),
                "single": single,
                "mean": mean,
                "in_band": inside and inside_mean,
                "in_band_single": inside,
                "in_band_mean": inside_mean,
                "refused": refused,
            }
        )
    return rows


def _span(values: list[float]) -> str:
    if any(math.isnan(v) for v in values):
        return "refused"
    return f"{min(values):.3f}-{max(values):.3f}"


def _cell(value: float, fmt: str) -> str:
    return "refused" if math.isnan(value) else format(value, fmt)


def _band(row: dict, key: str) -> str:
    return "refused" if row["refused"] else ("yes" if row[key] else "no")


def validation_lines(data: dict) -> list[str]:
    """Markdown tables of :func:`validation_rows` (k in 1e8 N/m, ratios to the FE)."""
    rows = validation_rows(data)
    out = [
        "Single-pair stiffness at nine positions along the path: the range over the nine "
        "of the FE's k (1e8 N/m) and of each ratio. WB: mesh='potential_energy_wb'; PE: "
        "mesh='potential_energy' (release 0.3's); FEs / FEe: the FE in plane stress / "
        "strain; FE change: the single-pair k at mid-path from element sizes /1 to /2.",
        "",
        "| geometry | z1/z2 | b [mm] | eps | F_t/b [N/mm] | FE change /1 to /2 | FEs | FEe "
        "| WB/FEs | WB/FEe | PE/FEs | ISO c' b / max FEs | in band |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = r["single"]
        out.append(
            f"| {r['name']} | {r['teeth'][0]}/{r['teeth'][1]} | {r['face_width_mm']:.0f} | "
            f"{r['contact_ratio']:.4f} | {r['line_load_N_per_mm']:.1f} | "
            f"{r['convergence']:.1e} | "
            f"{_span([x['fe_stress'] / 1e8 for x in s])} | "
            f"{_span([x['fe_strain'] / 1e8 for x in s])} | "
            f"{_span([x['wb'] / x['fe_stress'] for x in s])} | "
            f"{_span([x['wb'] / x['fe_strain'] for x in s])} | "
            f"{_span([x['pe'] / x['fe_stress'] for x in s])} | "
            f"{r['iso_single'] / max(x['fe_stress'] for x in s):.3f} | "
            f"{_band(r, 'in_band_single')} |"
        )
    out += [
        "",
        "Mean mesh stiffness over a period (1e8 N/m). FE coupled: every pair in contact "
        "loaded at once (a load moves the neighbouring teeth through the body); FE "
        "parallel: each pair alone at its share, added as the models add pairs. ISO: "
        "6336-1 Method B c_gamma b, as stated (for F_t / b >= 100 N/mm) and with the "
        "standard's light-load factor (F_t / b / 100)^0.25 at the pair's line load.",
        "",
        "| geometry | FEs coupled | FEe coupled | FEs parallel | FEe parallel | WB "
        "| WB / FEs par. | PE | PE / FEs par. | ISO | ISO at load | in band |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        m = r["mean"]
        par = m["fe_parallel"]
        out.append(
            f"| {r['name']} | {m['fe']['stress'] / 1e8:.3f} | {m['fe']['strain'] / 1e8:.3f} | "
            f"{par['stress'] / 1e8:.3f} | {par['strain'] / 1e8:.3f} | "
            f"{_cell(m['wb'] / 1e8, '.3f')} | {_cell(m['wb'] / par['stress'], '.3f')} | "
            f"{m['pe'] / 1e8:.3f} | {m['pe'] / par['stress']:.3f} | {m['iso'] / 1e8:.3f} | "
            f"{m['iso_at_load'] / 1e8:.3f} | {_band(r, 'in_band_mean')} |"
        )
    for r in rows:
        out += [
            "",
            f"{r['name']} ({r['what']}): single pair, 1e8 N/m",
            "",
            "| position | FEs | FEe | WB | PE | WB/FEs | WB/FEe | PE/FEs |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for x in r["single"]:
            out.append(
                f"| {x['position']:.4f} | {x['fe_stress'] / 1e8:.4f} | "
                f"{x['fe_strain'] / 1e8:.4f} | {_cell(x['wb'] / 1e8, '.4f')} | "
                f"{x['pe'] / 1e8:.4f} | {_cell(x['wb'] / x['fe_stress'], '.3f')} | "
                f"{_cell(x['wb'] / x['fe_strain'], '.3f')} | {x['pe'] / x['fe_stress']:.3f} |"
            )
    outside = [r["name"] for r in rows if not r["in_band"] and not r["refused"]]
    refused = [r for r in rows if r["refused"]]
    accepted = "every geometry" if not refused else "every geometry it accepts"
    out += [
        "",
        f"Band: {BAND[0]} x FE plane stress to {BAND[1]} x FE plane strain. "
        + (
            f"The new model is inside it on {accepted}, at every position and in the mean."
            if not outside
            else f"Outside it: {', '.join(outside)}."
        ),
    ]
    out += [f"Refused by the new model: {r['name']}: {r['refused']}." for r in refused]
    if any(not math.isfinite(r["convergence"]) for r in rows):  # pragma: no cover
        raise InputError("FE reference without a convergence check")
    return out
