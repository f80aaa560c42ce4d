"""Section "With stiffness from the geometry" of ``spurgear reproduce``.

Runs the contact-ratio study again with the potential-energy stiffness of each geometry
(:mod:`gear_env.study.geometric`), writes its CSV files and figures and returns its
markdown. Called by :func:`gear_env.study.report.reproduce`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gear_env.stiffness.iso6336 import iso_6336_stiffness
from gear_env.stiffness.potential_energy import (
    MESH_ROOTS,
    pair_compliance,
    potential_energy_mesh,
    reachable_contact_ratio,
    tooth_profiles,
)
from gear_env.study.executors import Executor
from gear_env.study.geometric import (
    TIP_CLEARANCE,
    GeometricTask,
    geometric_contact_ratios,
    geometric_steady_metrics,
    geometry_for_contact_ratio,
    stiffness_sweep,
)
from gear_env.study.paper import CONTACT_RATIOS, MESH_FREQUENCIES
from gear_env.study.paper_runs import preset, run_parallel
from gear_env.study.report_io import METRICS, md_table, write_csv
from gear_env.study.report_summary import template
from gear_env.study.stiffness_validation import load_fe_reference, validation_lines
from gear_env.support.plotting import pyplot, save_figure

__all__ = ["GEOMETRIC_SWEEP_POINTS", "geometric_section"]

#: Contact ratios of the geometric sweep (plus the paper's reachable ones).
GEOMETRIC_SWEEP_POINTS = 100
#: A mean stiffness that stays within this fraction of its first value over the sweep is
#: "not softer" (the generated teeth's stays within 1 %; the radial flank's falls 13 %).
MEAN_FLAT = 0.05
#: Metrics of the geometric sweep (labels, units and scales from report_io.METRICS).
_KEYS = ("y1_rms", "dte_ptp", "dynamic_factor")


#: The two tooth roots of the study: the default model and the one it replaced.
_MESHES = ("potential_energy", "potential_energy_radial")
_ROOT_NAMES = {
    "potential_energy": "generated fillet",
    "potential_energy_radial": "radial flank (release 0.1)",
}


def geometric_section(
    out: Path,
    jobs: int | Executor,
    quiet: bool,
    paper_model_rows: Sequence[dict[str, Any]],
    n_points: int = GEOMETRIC_SWEEP_POINTS,
) -> tuple[str, dict[str, Any]]:
    """Run the geometric study into ``out``; return its markdown and its summary.

    The study runs with the generated root fillet (``mesh="potential_energy"``, the
    default) and, beside it, with the radial flank of the model it replaced
    (``"potential_energy_radial"``). ``paper_model_rows`` are the steady-state rows of
    the paper's stiffness model (the fine sweep, balanced preset), drawn beside them.
    """
    base = preset("balanced")
    runs = {}
    for mesh in _MESHES:
        reach = reachable_contact_ratio(base, mesh)
        reachable = [e for e in CONTACT_RATIOS if e < reach]
        grid = sorted(set(geometric_contact_ratios(base, n_points, mesh)) | set(reachable))
        stiffness = stiffness_sweep(base, grid, mesh=mesh)
        tasks = [GeometricTask(e, f, mesh=mesh) for f in MESH_FREQUENCIES for e in grid]
        label = f"geometric sweep ({_ROOT_NAMES[mesh]})"
        dynamics = run_parallel(geometric_steady_metrics, tasks, jobs, label, quiet)
        runs[mesh] = {
            "reach": reach,
            "reachable": reachable,
            "grid": grid,
            "stiffness": stiffness,
            "dynamics": dynamics,
            "minima": _minima(dynamics),
        }
    new, old = runs["potential_energy"], runs["potential_energy_radial"]
    write_csv(out / "geometric_stiffness.csv", new["stiffness"])
    write_csv(out / "geometric_sweep.csv", new["dynamics"])
    write_csv(out / "geometric_stiffness_radial.csv", old["stiffness"])
    write_csv(out / "geometric_sweep_radial.csv", old["dynamics"])
    _fig_stiffness(runs, base, out)
    _fig_dynamics(runs, paper_model_rows, out)
    iso_rows = _iso_comparison(base)
    faults = _fig_faults(base, out)

    text = template("geometric.md").substitute(
        tip_clearance=TIP_CLEARANCE,
        iso_table=_iso_table(iso_rows),
        iso_reading=_iso_reading(iso_rows),
        fe_validation="\n".join(validation_lines(load_fe_reference())),
        findings=_findings(runs, base),
        minima_table=_minima_table(runs),
        minima_reading=_minimum_sentence(runs),
        paper_ratios_table=_paper_ratios_table(new),
        faults_table=_faults_table(faults),
    )
    unreachable = [e for e in CONTACT_RATIOS if e >= new["reach"]]
    summary = {
        "contact_ratios": new["grid"],
        "reachable_contact_ratio": new["reach"],
        "tip_interference_contact_ratio": old["reach"],
        "unreachable_seed_contact_ratios": unreachable,
        "extremes": new["minima"],
        "extremes_radial": old["minima"],
        "iso_6336": iso_rows,
        "tip_clearance_modules": TIP_CLEARANCE,
        "example_geometry": geometry_for_contact_ratio(base, new["reachable"][-1]).to_dict(),
        "faults": faults,
    }
    return text, summary


def _iso_table(iso_rows: dict[str, Any]) -> str:
    header = ["tooth root", "k mean [N/m]", "1-pair level [N/m]", "2-pair level [N/m]"]
    header += ["single pair max [N/m]", "mean / c_gamma", "single max / c'"]
    rows = [
        [
            r["root"],
            f"{r['mean']:.4g}",
            f"{r['single_level']:.4g}",
            f"{r['double_level']:.4g}",
            f"{r['pair_max']:.4g}",
            f"{r['mean_ratio']:.3f}",
            f"{r['single_ratio']:.3f}",
        ]
        for r in iso_rows["rows"]
    ]
    return md_table(header, rows)


def _iso_reading(iso_rows: dict[str, Any]) -> str:
    """ISO's two numbers, and how the two roots compare (the root angle says why)."""
    generated, radial = iso_rows["rows"][0], iso_rows["rows"][1]
    ratio = generated["mean"] / radial["mean"]
    text = (
        f"ISO 6336-1 Method B: c' = {iso_rows['iso_single']:.4g} N/m (single pair), "
        f"c_gamma_alpha = {iso_rows['iso_mesh']:.4g} N/m (mean). The 1- and 2-pair levels "
        "are the means of k over the single- and double-contact phases. The generated root "
        f"is {ratio:.3f} times as stiff as the radial flank"
    )
    thicker = iso_rows["theta_generated"] > iso_rows["theta_radial"]
    if ratio > 1.0 and thicker:
        text += (
            ": the fillet thickens the root (root half angle "
            f"{iso_rows['theta_generated']:.4f} rad against {iso_rows['theta_radial']:.4f}), "
            "which stiffens the foundation and the bending of the lower tooth."
        )
    else:
        text += (
            f" (root half angle {iso_rows['theta_generated']:.4f} rad against "
            f"{iso_rows['theta_radial']:.4f})."
        )
    return text


def _findings(runs: dict[str, Any], base: Any) -> str:
    """What the sweep of the generated teeth shows, each statement from its numbers."""
    new, old = runs["potential_energy"], runs["potential_energy_radial"]
    f_new, l_new = new["stiffness"][0], new["stiffness"][-1]
    f_old, l_old = old["stiffness"][0], old["stiffness"][-1]
    k_top = max(new["stiffness"], key=lambda r: r["k_mean"])
    h1_best = min(new["stiffness"], key=lambda r: r["k_h1"])
    unreachable = [e for e in CONTACT_RATIOS if e >= new["reach"]]
    per_pair = (l_new["k_mean"] / l_new["contact_ratio"]) / (
        f_new["k_mean"] / f_new["contact_ratio"]
    )
    per_pair_old = (l_old["k_mean"] / l_old["contact_ratio"]) / (
        f_old["k_mean"] / f_old["contact_ratio"]
    )
    spread = _spread(new["stiffness"])
    flat = spread < MEAN_FLAT
    head = (
        "Longer teeth are not softer in the mean."
        if flat
        else "Longer teeth change the mean stiffness."
    )
    mean = (
        f"- **{head}** With the generated root the mean stiffness stays within "
        f"{spread:.1%} over eps = {f_new['contact_ratio']:.4f} to "
        f"{l_new['contact_ratio']:.4f} ({f_new['k_mean']:.4g} N/m, largest "
        f"{k_top['k_mean']:.4g} at {k_top['contact_ratio']:.4f}, {l_new['k_mean']:.4g} at the "
        f"end), where the radial flank made it go from {f_old['k_mean']:.4g} to "
        f"{l_old['k_mean']:.4g} N/m over eps up to {l_old['contact_ratio']:.4f}. The mean is "
        "eps times the path average of the single-pair stiffness: longer teeth bend more "
        f"(the path average goes to {per_pair:.3f} of its value, and the largest single-pair "
        f"stiffness from {f_new['pair_k_max']:.4g} to {l_new['pair_k_max']:.4g} N/m), but "
        "more pairs share the load (eps grows by "
        f"{l_new['contact_ratio'] / f_new['contact_ratio'] - 1:.1%})."
    )
    if per_pair > per_pair_old:
        mean += (
            " The thick generated root makes the first loss smaller than with the radial "
            f"flank ({per_pair_old:.3f} there, over a longer sweep)"
            + (", so the two nearly cancel; the claim rested on the root model." if flat else ".")
        )
    unlike = (
        "unlike the rectangular wave, no harmonic vanishes exactly: the single-pair "
        "stiffness varies along the path"
        if h1_best["k_h1"] > 0.0
        else "it vanishes there"
    )
    return "\n".join(
        [
            mean,
            f"- **Reach.** The generated teeth reach eps = {new['reach']:.4f}: beyond it the "
            "deeper rack of the longer teeth undercuts the 19-tooth pinion into its active "
            "flank (the gear's tip would meet the fillet; refused, "
            "`gear_env.model.tooth_form.tooth_form_problems`). The radial flank reached tip "
            f"interference at {old['reach']:.4f}. Contact ratios "
            f"{', '.join(f'{e:.4f}' for e in unreachable)} are out of reach.",
            f"- The geometric stiffness is about {f_new['k_mean'] / base.k_max:.2f} of the "
            f"paper's k_max at eps = {f_new['contact_ratio']:.4f}: the paper's formula uses "
            "b = 0.16 m, ten times the face width.",
            f"- Its first mesh harmonic is smallest at eps = {h1_best['contact_ratio']:.4f} "
            f"({h1_best['k_h1']:.3g} N/m, against {f_new['k_h1']:.3g} N/m at "
            f"{f_new['contact_ratio']:.4f}); {unlike}.",
        ]
    )


def _minima_table(runs: dict[str, Any]) -> str:
    rows = [
        [
            _ROOT_NAMES[mesh],
            f"{m['mesh_frequency']:g}",
            METRICS[m["metric"]][0],
            f"{m['best_contact_ratio']:.4f}",
            f"{m['best_value'] * METRICS[m['metric']][2]:.4g} {METRICS[m['metric']][1]}",
            f"{m['worst_contact_ratio']:.4f}",
        ]
        for mesh in _MESHES
        for m in runs[mesh]["minima"]
    ]
    header = ["tooth root", "f_mesh [Hz]", "metric", "minimised at CR", "minimum"]
    return md_table([*header, "maximised at CR"], rows)


def _paper_ratios_table(new: dict[str, Any]) -> str:
    table = []
    for e in new["reachable"]:
        k = next(r for r in new["stiffness"] if abs(r["contact_ratio"] - e) < 1e-9)
        cells = [
            f"{e:.4f}",
            f"{k['addendum_coefficient']:.4f}",
            f"{k['k_min']:.4g}",
            f"{k['k_max']:.4g}",
            f"{k['k_mean']:.4g}",
            f"{k['k_h1']:.3g}",
        ]
        for f in MESH_FREQUENCIES:
            d = next(
                r
                for r in new["dynamics"]
                if r["mesh_frequency"] == f and abs(r["requested_contact_ratio"] - e) < 1e-12
            )
            cells.append(f"{d['y1_rms'] * 1e6:.4g}")
        table.append(cells)
    header = ["CR", "h_a", "k_min [N/m]", "k_max [N/m]", "k_mean [N/m]", "k_h1 [N/m]"]
    header += [f"y1 RMS {f:g} Hz [um]" for f in MESH_FREQUENCIES]
    return md_table(header, table)


def _faults_table(faults: dict[str, dict[str, float]]) -> str:
    rows = [
        [
            name,
            f"{r['k_mean']:.5g}",
            f"{r['k_min']:.4g}",
            f"{r['lower']:.2e}",
            f"{r['upper']:.2e}",
            f"{r['shaft']:.2e}",
        ]
        for name, r in faults.items()
    ]
    return md_table(
        ["pinion", "k mean [N/m]", "k min [N/m]", "f_m - f_s", "f_m + f_s", "f_s"], rows
    )


def _minimum_sentence(runs) -> str:
    """Where the generated root's y1 RMS and DTE are smallest, against the radial flank's."""
    new, old = runs["potential_energy"], runs["potential_energy_radial"]
    end = new["grid"][-1]
    parts = []
    for key in ("y1_rms", "dte_ptp"):
        for mesh, run in (("generated", new), ("radial", old)):
            for m in run["minima"]:
                if m["metric"] == key:
                    parts.append((key, mesh, m["mesh_frequency"], m["best_contact_ratio"]))
    at_end = [p for p in parts if p[1] == "generated" and abs(p[3] - end) < 1e-12]
    worst = [
        m["worst_contact_ratio"] for m in new["minima"] if m["metric"] in ("y1_rms", "dte_ptp")
    ]
    old_best = sorted({round(p[3], 4) for p in parts if p[1] == "radial"})
    text = (
        f"With the generated root, {len(at_end)} of the 4 y1 RMS and DTE minima (2 metrics x "
        f"2 frequencies) sit at the end of the reachable range, eps = {end:.4f}, after their "
        f"largest values at eps {min(worst):.4f} to {max(worst):.4f}; the radial flank's "
        f"minima are at eps {', '.join(f'{e:.4f}' for e in old_best)}"
    )
    beyond = all(e > new["reach"] for e in old_best)
    text += ", beyond that reach." if beyond else "."
    if new["reach"] < 2.0:
        text += (
            ' The "close to 2 is best" result needs teeth that reach 2 (a positive profile '
            "shift on the pinion, or a rack that undercuts it less), which this study's "
            f"equal-addenda family does not have (it reaches {new['reach']:.4f})."
        )
    return text


def _spread(rows: Sequence[dict[str, Any]]) -> float:
    """Largest relative distance of the mean stiffness from its first value."""
    first = rows[0]["k_mean"]
    return max(abs(r["k_mean"] / first - 1.0) for r in rows)


def _minima(dynamics: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    minima = []
    for f in MESH_FREQUENCIES:
        sel = [r for r in dynamics if r["mesh_frequency"] == f]
        for key in _KEYS:
            best = min(sel, key=lambda r, key=key: r[key])
            worst = max(sel, key=lambda r, key=key: r[key])
            minima.append(
                {
                    "mesh_frequency": f,
                    "metric": key,
                    "best_contact_ratio": best["contact_ratio"],
                    "best_value": best[key],
                    "worst_contact_ratio": worst["contact_ratio"],
                    "worst_value": worst[key],
                }
            )
    return minima


def _iso_comparison(base) -> dict[str, Any]:
    """The paper's pair with both roots beside ISO 6336-1 Method B (c', c_gamma_alpha)."""
    import numpy as np

    iso = iso_6336_stiffness(base)
    rows = []
    for mesh in _MESHES:
        root = MESH_ROOTS[mesh]
        k = potential_energy_mesh(base, root=root)
        levels = k.zone_means()
        u = np.linspace(0.0, k.contact_ratio, 1001)
        pair_max = float(pair_compliance(base, u, root=root).stiffness.max())
        rows.append(
            {
                "root": _ROOT_NAMES[mesh],
                "mesh": mesh,
                "mean": k.mean,
                "single_level": levels[1],
                "double_level": levels[2],
                "pair_max": pair_max,
                "mean_ratio": k.mean / iso.mesh,
                "single_ratio": pair_max / iso.single,
            }
        )
    return {
        "iso_single": iso.single,
        "iso_mesh": iso.mesh,
        "rows": rows,
        "theta_generated": tooth_profiles(base)[0].root_half_angle,
        "theta_radial": tooth_profiles(base, "radial")[0].root_half_angle,
    }


def _fig_stiffness(runs, base, out: Path) -> None:
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for mesh, ls in zip(_MESHES, ("-", ":"), strict=True):
        stiffness = runs[mesh]["stiffness"]
        eps = [r["contact_ratio"] for r in stiffness]
        for (key, label), color in zip(
            (
                ("k_max", "mesh k max"),
                ("k_mean", "mesh k mean"),
                ("k_min", "mesh k min"),
                ("pair_k_max", "single pair, max"),
                ("pair_k_min", "single pair, min"),
            ),
            ("C0", "C1", "C2", "C3", "C4"),
            strict=True,
        ):
            ax.plot(
                eps,
                [r[key] / 1e8 for r in stiffness],
                color=color,
                ls=ls,
                label=f"{label}, {_ROOT_NAMES[mesh]}" if ls == "-" or key == "k_mean" else None,
            )
    eps = [r["contact_ratio"] for r in runs["potential_energy_radial"]["stiffness"]]
    paper_mean = [base.k_min + (e - 1.0) * (base.k_max - base.k_min) for e in eps]
    ax.plot(eps, [k / 1e9 for k in paper_mean], "k--", label="paper's k_m / 10 (fixed levels)")
    ax.axvline(runs["potential_energy"]["reach"], color="grey", lw=0.6, ls="--")
    ax.set_xlabel("contact ratio")
    ax.set_ylabel("stiffness [1e8 N/m]")
    ax.set_title("potential-energy stiffness (solid: generated root; dotted: radial flank)")
    ax.legend(fontsize=7)
    stiffness = runs["potential_energy"]["stiffness"]
    eps = [r["contact_ratio"] for r in stiffness]
    for i in range(1, 6):
        bx.semilogy(eps, [r[f"k_h{i}"] for r in stiffness], label=f"harmonic {i}")
    bx.set_xlabel("contact ratio")
    bx.set_ylabel("amplitude [N/m]")
    bx.set_title("mesh harmonics of k (generated root)")
    bx.legend(fontsize=8)
    save_figure(fig, out / "geometric_stiffness.png")


def _fig_dynamics(runs, paper_rows, out: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    for ax, key in zip(axes, _KEYS, strict=True):
        label, unit, scale = METRICS[key]
        for f, color in zip(MESH_FREQUENCIES, ("C0", "C1"), strict=True):
            for mesh, ls in zip(_MESHES, ("-", ":"), strict=True):
                sel = [r for r in runs[mesh]["dynamics"] if r["mesh_frequency"] == f]
                ax.plot(
                    [r["contact_ratio"] for r in sel],
                    [r[key] * scale for r in sel],
                    color=color,
                    ls=ls,
                    label=f"{_ROOT_NAMES[mesh]}, {f:g} Hz",
                )
            rows = [r for r in paper_rows if r["mesh_frequency"] == f]
            ax.plot(
                [r["contact_ratio"] for r in rows],
                [r[key] * scale for r in rows],
                color=color,
                ls="--",
                lw=0.8,
                label=f"paper's k, {f:g} Hz",
            )
        ax.axvline(runs["potential_energy"]["reach"], color="grey", lw=0.6, ls="--")
        ax.set_xlabel("contact ratio")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(fontsize=6)
    axes[0].set_title("steady state, balanced preset")
    save_figure(fig, out / "geometric_dynamics.png")


def _fig_faults(base, out: Path) -> dict[str, dict[str, float]]:
    """Healthy, cracked and spalled pinion: k over a revolution and the y1 spectrum."""
    import numpy as np

    from gear_env.dynamics.simulation import simulate
    from gear_env.stiffness.faults import RootCrack, Spall

    plt = pyplot()
    f_m, f_s = base.mesh_frequency, base.input_shaft_frequency
    cases = {
        "healthy": None,
        "2 mm root crack": RootCrack(2e-3),
        "2 x 4 mm spall": Spall(2e-3, 4e-3),
    }
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 7), constrained_layout=True)
    phase = np.linspace(0.0, base.pinion_teeth, 19 * 400, endpoint=False)
    rows = {}
    # Healthy wide and light underneath, the faults thin on top: where a fault changes
    # nothing the healthy curve still shows around it.
    styles = (
        {"color": "0.6", "lw": 3.0, "zorder": 1},
        {"color": "C3", "lw": 0.9, "zorder": 3},
        {"color": "C0", "lw": 0.9, "ls": "--", "zorder": 2},
    )
    for (name, fault), style in zip(cases.items(), styles, strict=True):
        sim = simulate(
            base,
            mesh="potential_energy",
            fault=fault,
            duration=10.0 / f_s,
            initial_state="periodic",
        )
        ax.plot(phase, sim.mesh.at_phase(phase) / 1e8, label=name, **style)
        f, psd = sim.psd(nperseg=int(sim.steady.sum()))  # one segment: 3 Hz lines
        bx.semilogy(f, psd, label=name, **style)
        h1, lower, upper, shaft = sim.amplitude_at([f_m, f_m - f_s, f_m + f_s, f_s])
        rows[name] = {
            "k_mean": sim.mesh.mean,
            "k_min": sim.mesh.k_min,
            "lower": float(lower / h1),
            "upper": float(upper / h1),
            "shaft": float(shaft / h1),
        }
    ax.set_xlim(0.0, 4.0)  # tooth 0 meshes in the first two periods; the rest repeats
    ax.set_xlabel("mesh periods (first 4 of the 19 in a pinion revolution)")
    ax.set_ylabel("k [1e8 N/m]")
    ax.set_title("mesh stiffness from the geometry, fault on pinion tooth 0")
    ax.legend(fontsize=8)
    for h in (1, 2, 3):
        bx.axvline(h * f_m, color="grey", lw=0.5, ls="--")
    bx.set_xlim(0, 3.5 * f_m)
    bx.set_ylim(bottom=1e-30)
    bx.set_xlabel("frequency [Hz]")
    bx.set_ylabel("PSD of y1 [m^2/Hz]")
    bx.set_title("y1 spectrum: shaft-rate sidebands around the mesh harmonics")
    bx.legend(fontsize=8)
    save_figure(fig, out / "geometric_faults.png")
    return rows
