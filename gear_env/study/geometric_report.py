"""Section "With stiffness from the geometry" of ``spurgear reproduce``.

Runs the contact-ratio study again with the potential-energy stiffness of each geometry
(:mod:`gear_env.study.geometric`), writes its CSV files and figures and returns its
markdown. Called by :func:`gear_env.study.report.reproduce`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gear_env.model.geometry import max_contact_ratio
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
from gear_env.study.report_io import METRICS, md_table, write_csv
from gear_env.study.sweeps import preset, run_parallel
from gear_env.support.plotting import pyplot, save_figure

__all__ = ["GEOMETRIC_SWEEP_POINTS", "geometric_section"]

#: Contact ratios of the geometric sweep (plus the seed's reachable ones).
GEOMETRIC_SWEEP_POINTS = 100
#: Metrics of the geometric sweep (labels, units and scales from report_io.METRICS).
_KEYS = ("y1_rms", "dte_ptp", "dynamic_factor")


def geometric_section(
    out: Path,
    jobs: int | Executor,
    quiet: bool,
    seed_model_rows: Sequence[dict[str, Any]],
    n_points: int = GEOMETRIC_SWEEP_POINTS,
) -> tuple[str, dict[str, Any]]:
    """Run the geometric study into ``out``; return its markdown and its summary.

    ``seed_model_rows`` are the steady-state rows of the seed's stiffness model (the
    fine sweep, balanced preset), drawn beside the geometric ones.
    """
    base = preset("balanced")
    eps_limit = max_contact_ratio(base)[0]
    reachable = [e for e in CONTACT_RATIOS if e < eps_limit]
    unreachable = [e for e in CONTACT_RATIOS if e >= eps_limit]
    grid = sorted(set(geometric_contact_ratios(base, n_points)) | set(reachable))
    stiffness = stiffness_sweep(base, grid)
    tasks = [GeometricTask(e, f) for f in MESH_FREQUENCIES for e in grid]
    dynamics = run_parallel(geometric_steady_metrics, tasks, jobs, "geometric sweep", quiet)
    write_csv(out / "geometric_stiffness.csv", stiffness)
    write_csv(out / "geometric_sweep.csv", dynamics)
    _fig_stiffness(stiffness, base, out)
    _fig_dynamics(dynamics, seed_model_rows, out)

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
    faults = _fig_faults(base, out)
    first, last = stiffness[0], stiffness[-1]
    h1_best = min(stiffness, key=lambda r: r["k_h1"])
    s: list[str] = []
    add = s.append
    add("## With stiffness from the geometry\n")
    add(
        "The seed sets the contact ratio by the addendum but keeps k_min and k_max fixed. "
        "Here every contact ratio has its own teeth (equal addenda h_a, dedendum h_a + "
        f"{TIP_CLEARANCE} so the tip clearance stays standard) and its own mesh stiffness "
        "from the potential-energy method: Hertzian contact, bending, shear and axial "
        "compression of both teeth, fillet foundation of Sainsot et al. (2004); face width "
        "16 mm, E = 206.8 GPa, bores 12.5 / 20 mm (docs/model.md). Balanced preset, periodic "
        f"steady state, {len(grid)} contact ratios from {grid[0]:.4f} to {grid[-1]:.4f}.\n"
    )
    add(
        f"- Longer teeth are softer: the mean stiffness falls from {first['k_mean']:.4g} to "
        f"{last['k_mean']:.4g} N/m and the largest single-pair stiffness from "
        f"{first['pair_k_max']:.4g} to {last['pair_k_max']:.4g} N/m over the sweep, where the "
        "seed's fixed levels make the mean grow (k_m = k_min + (eps - 1) dk).\n"
        f"- The geometric stiffness is about {first['k_mean'] / base.k_max:.2f} of the seed's "
        f"k_max at eps = {first['contact_ratio']:.4f}: the seed's formula uses b = 0.16 m, "
        "ten times the face width.\n"
        f"- Its first mesh harmonic is smallest at eps = {h1_best['contact_ratio']:.4f} "
        f"({h1_best['k_h1']:.3g} N/m, against {first['k_h1']:.3g} N/m at "
        f"{first['contact_ratio']:.4f}); unlike the rectangular wave, no harmonic vanishes "
        "exactly: the single-pair stiffness varies along the path.\n"
        f"- Contact ratios {', '.join(f'{e:.4f}' for e in unreachable)} are out of reach: "
        f"tip interference starts at eps = {eps_limit:.4f} with equal addenda.\n"
    )
    add("Where the dynamic figures are smallest (steady state, balanced preset):\n")
    rows = [
        [
            f"{m['mesh_frequency']:g}",
            METRICS[m["metric"]][0],
            f"{m['best_contact_ratio']:.4f}",
            f"{m['best_value'] * METRICS[m['metric']][2]:.4g} {METRICS[m['metric']][1]}",
            f"{m['worst_contact_ratio']:.4f}",
        ]
        for m in minima
    ]
    add(
        md_table(["f_mesh [Hz]", "metric", "minimised at CR", "minimum", "maximised at CR"], rows)
        + "\n"
    )
    add("The seed's contact ratios with the geometric stiffness:\n")
    table = []
    for e in reachable:
        k = next(r for r in stiffness if abs(r["contact_ratio"] - e) < 1e-9)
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
                for r in dynamics
                if r["mesh_frequency"] == f and abs(r["requested_contact_ratio"] - e) < 1e-12
            )
            cells.append(f"{d['y1_rms'] * 1e6:.4g}")
        table.append(cells)
    header = ["CR", "h_a", "k_min [N/m]", "k_max [N/m]", "k_mean [N/m]", "k_h1 [N/m]"]
    header += [f"y1 RMS {f:g} Hz [um]" for f in MESH_FREQUENCIES]
    add(md_table(header, table) + "\n")
    add("### Tooth faults\n")
    add(
        "One pinion tooth with a 2 mm root crack (45 deg) or a 2 mm x 4 mm spall at the "
        "pitch circle (standard addenda, eps = 1.6456, 570 Hz, steady state over 10 pinion "
        "revolutions). The stiffness then repeats once per revolution (19 mesh periods) "
        "and y1 carries lines at the pinion shaft rate f_s = 30 Hz around the mesh "
        "harmonics. Amplitude of y1 at the lines, relative to the first mesh harmonic:\n"
    )
    add(
        md_table(
            ["pinion", "k mean [N/m]", "k min [N/m]", "f_m - f_s", "f_m + f_s", "f_s"],
            [
                [
                    name,
                    f"{r['k_mean']:.5g}",
                    f"{r['k_min']:.4g}",
                    f"{r['lower']:.2e}",
                    f"{r['upper']:.2e}",
                    f"{r['shaft']:.2e}",
                ]
                for name, r in faults.items()
            ],
        )
        + "\n"
    )
    add(
        "![tooth faults](geometric_faults.png)\n\n"
        "![stiffness from the geometry](geometric_stiffness.png)\n\n"
        "![dynamics with the geometric stiffness](geometric_dynamics.png)\n\n"
        "Files: `geometric_stiffness.csv` (stiffness figures per contact ratio), "
        "`geometric_sweep.csv` (steady-state metrics).\n"
    )
    summary = {
        "contact_ratios": grid,
        "tip_interference_contact_ratio": eps_limit,
        "unreachable_seed_contact_ratios": unreachable,
        "extremes": minima,
        "tip_clearance_modules": TIP_CLEARANCE,
        "example_geometry": geometry_for_contact_ratio(base, reachable[-1]).to_dict(),
        "faults": faults,
    }
    return "\n".join(s), summary


def _fig_stiffness(stiffness, base, out: Path) -> None:
    plt = pyplot()
    eps = [r["contact_ratio"] for r in stiffness]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for key, label in (
        ("k_max", "mesh k max"),
        ("k_mean", "mesh k mean"),
        ("k_min", "mesh k min"),
        ("pair_k_max", "single pair, max"),
        ("pair_k_min", "single pair, min"),
    ):
        ax.plot(eps, [r[key] / 1e8 for r in stiffness], label=label)
    seed_mean = [base.k_min + (e - 1.0) * (base.k_max - base.k_min) for e in eps]
    ax.plot(eps, [k / 1e9 for k in seed_mean], "k--", label="seed's k_m / 10 (fixed levels)")
    ax.set_xlabel("contact ratio")
    ax.set_ylabel("stiffness [1e8 N/m]")
    ax.set_title("potential-energy stiffness against contact ratio")
    ax.legend(fontsize=8)
    for i in range(1, 6):
        bx.semilogy(eps, [r[f"k_h{i}"] for r in stiffness], label=f"harmonic {i}")
    bx.set_xlabel("contact ratio")
    bx.set_ylabel("amplitude [N/m]")
    bx.set_title("mesh harmonics of k")
    bx.legend(fontsize=8)
    save_figure(fig, out / "geometric_stiffness.png")


def _fig_dynamics(dynamics, seed_rows, out: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    for ax, key in zip(axes, _KEYS, strict=True):
        label, unit, scale = METRICS[key]
        for f, color in zip(MESH_FREQUENCIES, ("C0", "C1"), strict=True):
            sel = [r for r in dynamics if r["mesh_frequency"] == f]
            ax.plot(
                [r["contact_ratio"] for r in sel],
                [r[key] * scale for r in sel],
                color=color,
                label=f"geometric k, {f:g} Hz",
            )
            seed = [r for r in seed_rows if r["mesh_frequency"] == f]
            ax.plot(
                [r["contact_ratio"] for r in seed],
                [r[key] * scale for r in seed],
                color=color,
                ls="--",
                label=f"seed's k, {f:g} Hz",
            )
        ax.set_xlabel("contact ratio")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(fontsize=7)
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
