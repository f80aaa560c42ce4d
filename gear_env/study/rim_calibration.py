"""The FE calibration of the thin-rim factor on Sainsot's foundation term.

``spurgear fe-rim --out DIR`` measures, with the finite-element reference
(:mod:`gear_env.stiffness.fem`, the ``[fem]`` extra; plane stress, bore clamped), the
fillet-foundation compliance of one tooth: the compliance of the point where the line of
action crosses the tooth's centre line, on the whole body, less the same with the tooth
alone clamped across its root (:class:`~gear_env.stiffness.fem.reference.LoadedBody`'s
two regions). It does so for the pinion of Table 1's params with the tooth counts of
:data:`CALIBRATION_TEETH` and :data:`HELD_OUT_TEETH`, the bores of :data:`BORE_RATIOS`
(r_f / r_bore) and :data:`LOADS` load points along each involute, each under a Hertzian
strip of the seed's mesh force (two equal flanks' half width). The measured factor is the
FE's foundation over Sainsot's, relative to the same at r_f / r_bore = 2
(:data:`~gear_env.stiffness.thin_rim.RIM_REFERENCE_RATIO`);
:func:`~gear_env.stiffness.thin_rim.fit_rim_coefficients` fits
:func:`~gear_env.stiffness.thin_rim.rim_factor` to the calibration teeth's points with a
backup ratio of at least :data:`MIN_FIT_BACKUP`, and the held-out teeth measure it. A
convergence check per tooth count repeats the thinnest body's middle point at element
sizes / 2. Writes ``fe_rim.json`` and ``fe_rim.md`` atomically.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from gear_env.model.params import GearboxParams
from gear_env.stiffness.loaded_mesh import mesh_force
from gear_env.stiffness.potential_energy import foundation_lever, tooth_compliance, tooth_profiles
from gear_env.stiffness.thin_rim import (
    MIN_RIM_RATIO,
    RIM_REFERENCE_RATIO,
    fit_rim_coefficients,
    fitted_factor,
)
from gear_env.support.validation import InputError, integer

__all__ = [
    "BORE_RATIOS",
    "CALIBRATION_TEETH",
    "HELD_OUT_TEETH",
    "LOADS",
    "MIN_FIT_BACKUP",
    "fit_points",
    "rim_lines",
    "run_rim_calibration",
]

#: Tooth counts the coefficients are fitted on.
CALIBRATION_TEETH = (17, 22, 28, 35, 70, 100)
#: Tooth counts that only measure the fit.
HELD_OUT_TEETH = (50,)
#: r_f / r_bore of the bodies: the reference 2 first, down to the model's least.
BORE_RATIOS = (2.0, 1.8, 1.6, 1.5, 1.4, 1.3, 1.25, 1.2, 1.15, 1.12, 1.1)
#: Load points per involute, evenly in roll from 5 % to 95 % of its range.
LOADS = 6
#: Least backup ratio (rim under the root over the tooth depth) of a fitted point: a
#: margin below the 1.2 the potential-energy models accept.
MIN_FIT_BACKUP = 1.0
#: The body's element size away from the loaded tooth, in modules (as the validation's).
_BODY_SIZE = 1.0


def _params(teeth: int, bore_ratio: float) -> GearboxParams:
    p = GearboxParams.paper().replace(pinion_teeth=teeth)
    root = tooth_profiles(p)[0].root_radius
    return p.replace(pinion_bore_radius=root / bore_ratio)


def _measure(args: tuple) -> list[dict]:
    """Every bore ratio's points of one tooth count, and its convergence check."""
    from gear_env.stiffness.fem.reference import (
        FESettings,
        LoadedBody,
        gear_bodies,
        hertz_half_width,
    )

    teeth, ratios, loads, refine = args
    settings = replace(FESettings(), body_size=_BODY_SIZE, refine=refine)
    base = _params(teeth, ratios[0])
    e, nu, width = base.youngs_modulus, base.poisson_ratio, base.face_width
    force = mesh_force(GearboxParams.paper())
    body0 = gear_bodies(base)[0]
    lo, hi = body0.roll_range()
    rolls = np.linspace(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), loads)

    def compliance(body, roll, region, s=settings):
        q = body.flank_point(float(roll), 0)
        a = hertz_half_width(force, 0.5 * q.curvature_radius, e, nu, width)
        solved = LoadedBody(body, [q], [a], e, nu, ("stress",), s, region=region)
        return float(solved.solve([a])["stress"].centre_line[0, 0] / width)

    beams = [compliance(body0, r, "tooth") for r in rolls]
    rows = []
    for ratio in ratios:
        p = _params(teeth, ratio)
        body, profile = gear_bodies(p)[0], tooth_profiles(p)[0]
        model = tooth_compliance(profile, rolls, e, nu, width, None, reach="centre_line")
        lever = foundation_lever(profile, rolls)
        depth = body.tip_radius - profile.root_radius
        for k, roll in enumerate(rolls):
            tooth = compliance(body, roll, "body")
            rows.append(
                {
                    "teeth": teeth,
                    "bore_ratio": ratio,
                    "roll": float(roll),
                    "root_half_angle": profile.root_half_angle,
                    "lever": float(lever[k]),
                    "backup_ratio": (profile.root_radius - profile.bore_radius) / depth,
                    "tooth_fe": tooth,
                    "beam_fe": beams[k],
                    "foundation_fe": tooth - beams[k],
                    "sainsot": float(model["foundation"][k]),
                }
            )
    thin = _params(teeth, ratios[-1])
    finer = replace(settings, refine=2.0 * refine)
    middle = rolls[loads // 2]
    pairs = [
        compliance(gear_bodies(thin)[0], middle, "body", s) - compliance(body0, middle, "tooth", s)
        for s in (settings, finer)
    ]
    rows.append({"teeth": teeth, "convergence": abs(pairs[1] / pairs[0] - 1.0)})
    return rows


def fit_points(points: Sequence[dict]) -> list[dict]:
    """The points below the reference ratio with their measured factor ``factor``: the
    FE's foundation over Sainsot's, relative to the same at the reference ratio (same
    teeth and load point)."""
    ref = {
        (p["teeth"], p["roll"]): p["foundation_fe"] / p["sainsot"]
        for p in points
        if p["bore_ratio"] == RIM_REFERENCE_RATIO
    }
    out = []
    for p in points:
        if p["bore_ratio"] >= RIM_REFERENCE_RATIO:
            continue
        key = (p["teeth"], p["roll"])
        if key not in ref:
            raise InputError(f"no point at r_f / r_bore = 2 for {p['teeth']} teeth")
        out.append({**p, "factor": p["foundation_fe"] / p["sainsot"] / ref[key]})
    return out


def _fit(points: Sequence[dict], teeth: Sequence[int]) -> tuple[float, ...]:
    use = [
        p
        for p in fit_points(points)
        if p["teeth"] in teeth and p["backup_ratio"] >= MIN_FIT_BACKUP
    ]
    cols = [[p[k] for p in use] for k in ("bore_ratio", "root_half_angle", "lever", "factor")]
    return fit_rim_coefficients(*cols)


def run_rim_calibration(
    out: str | os.PathLike[str],
    teeth: Sequence[int] = CALIBRATION_TEETH,
    held_out: Sequence[int] = HELD_OUT_TEETH,
    ratios: Sequence[float] = BORE_RATIOS,
    loads: int = LOADS,
    refine: float = 1.0,
    jobs: int = 1,
    force: bool = False,
) -> Path:
    """Run the FE calibration and write ``out`` (``fe_rim.json``, ``fe_rim.md``)."""
    from gear_env.stiffness.fem.reference import FESettings
    from gear_env.support.atomic import atomic_directory, prepare_output

    integer("jobs", jobs, low=1)
    integer("loads", loads, low=2)
    ratios = [float(r) for r in ratios]
    if ratios[0] != RIM_REFERENCE_RATIO or any(r < MIN_RIM_RATIO for r in ratios):
        raise InputError(
            f"bore ratios start at {RIM_REFERENCE_RATIO} and stay at or above {MIN_RIM_RATIO}"
        )
    if set(teeth) & set(held_out):
        raise InputError("a tooth count is both fitted and held out")
    target = prepare_output(out, "fe-rim", replace=force)
    t0 = time.perf_counter()
    tasks = [(int(z), ratios, loads, refine) for z in (*teeth, *held_out)]
    if jobs == 1:
        measured = [_measure(t) for t in tasks]
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
            measured = list(pool.map(_measure, tasks))
    rows = [r for rs in measured for r in rs]
    points = [r for r in rows if "convergence" not in r]
    data = {
        "command": "spurgear fe-rim"
        + f" --teeth {','.join(map(str, teeth))} --held-out {','.join(map(str, held_out))}"
        + ("" if tuple(ratios) == BORE_RATIOS else f" --bore-ratios {','.join(map(str, ratios))}")
        + f" --fe-refine {refine:g} --jobs {jobs}",
        "settings": asdict(replace(FESettings(), body_size=_BODY_SIZE, refine=refine)),
        "reference_ratio": RIM_REFERENCE_RATIO,
        "min_fit_backup": MIN_FIT_BACKUP,
        "teeth": list(teeth),
        "held_out": list(held_out),
        "convergence": {str(r["teeth"]): r["convergence"] for r in rows if "convergence" in r},
        "points": points,
        "coefficients": list(_fit(points, teeth)),
        "seconds": time.perf_counter() - t0,
    }
    with atomic_directory(target, replace=force, command="fe-rim") as tmp:
        (tmp / "fe_rim.json").write_text(json.dumps(data, indent=1) + "\n")
        (tmp / "fe_rim.md").write_text("\n".join(rim_lines(data)) + "\n")
    return target


def rim_lines(data: dict) -> list[str]:
    """Markdown: per tooth count and bore ratio, the measured factor's range and the
    error of the fit of ``data["coefficients"]``."""
    c0, c1, c2, c3 = data["coefficients"]
    out = [
        f"Thin-rim factor on Sainsot's foundation: FE (plane stress, bore clamped) against "
        f"phi = (1 + c) s / (s + c), s = (r_f / r_bore - 1) / (2 - 1), c = {c0:.5f} "
        f"{c1:+.5f} x {c2:+.5f} theta_f {c3:+.5f} x theta_f (fitted on "
        f"{', '.join(map(str, data['teeth']))} teeth, points of backup ratio >= "
        f"{data['min_fit_backup']}; {', '.join(map(str, data['held_out']))} held out). "
        "FE change /1 to /2: the thinnest body's middle point at element sizes halved.",
        "",
    ]
    out += [
        "| teeth | role | theta_f [rad] | r_f / r_bore | backup ratio | FE foundation / "
        "Sainsot | measured phi | fit / measured - 1 | FE change /1 to /2 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    pts = fit_points(data["points"])
    for z in (*data["teeth"], *data["held_out"]):
        fitted = z in data["teeth"]
        for ratio in sorted({p["bore_ratio"] for p in pts if p["teeth"] == z}, reverse=True):
            sel = [p for p in pts if p["teeth"] == z and p["bore_ratio"] == ratio]
            theta = sel[0]["root_half_angle"]
            phi = np.array([p["factor"] for p in sel])
            levers = [p["lever"] for p in sel]
            model = fitted_factor(ratio, theta, levers, data["coefficients"])
            err = model / phi - 1.0
            rho = [p["foundation_fe"] / p["sainsot"] for p in sel]
            role = "held out" if not fitted else "fit"
            if fitted and sel[0]["backup_ratio"] < data["min_fit_backup"]:
                role = "not fitted (backup)"
            out.append(
                f"| {z} | {role} | {theta:.4f} | {ratio:.2f} | {sel[0]['backup_ratio']:.2f} | "
                f"{min(rho):.3f}-{max(rho):.3f} | {phi.min():.3f}-{phi.max():.3f} | "
                f"{err.min():+.3f} to {err.max():+.3f} | "
                f"{data['convergence'][str(z)]:.1e} |"
            )
    return out
