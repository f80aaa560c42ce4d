"""``spurgear reproduce``: the paper's contact-ratio study, as a self-contained report.

Writes into one directory (atomically: a temporary sibling, renamed into place at the
end): ``report.md``, its figures (PNG) and every number as CSV/JSON. See
:func:`reproduce`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gear_env.dynamics.energy import energy_balance
from gear_env.dynamics.simulation import simulate
from gear_env.model.geometry import addendum_for_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import DEFAULT_N_HARMONICS, mesh_stiffness_model
from gear_env.study.executors import Executor, make_executor
from gear_env.study.geometric_report import GEOMETRIC_SWEEP_POINTS, geometric_section
from gear_env.study.paper import CONTACT_RATIOS, MESH_FREQUENCIES, TABLE_2_ERRATA
from gear_env.study.paper_runs import (
    PRESETS,
    SteadyTask,
    TransientTask,
    natural_frequencies,
    preset,
    run_parallel,
    steady_metrics,
    stiffness_table,
    transient_metrics,
)
from gear_env.study.report_io import METRICS, md_table, write_csv
from gear_env.support.atomic import atomic_directory, prepare_output
from gear_env.support.blas import single_thread
from gear_env.support.plotting import pyplot, save_figure
from gear_env.support.validation import InputError

__all__ = ["FINE_CONTACT_RATIOS", "FINE_MESH_FREQUENCIES", "METRICS", "reproduce"]

#: The finer contact-ratio sweep: 101 points over the paper's range, plus eps = 2.
FINE_CONTACT_RATIOS: tuple[float, ...] = tuple(
    float(x) for x in np.union1d(np.linspace(1.6456, 2.1256, 101), [2.0])
)
#: Mesh frequencies of the steady-state sweep, Hz: 200 to 2000 by 50, plus the paper's two.
FINE_MESH_FREQUENCIES: tuple[float, ...] = tuple(
    float(x) for x in np.union1d(np.arange(200.0, 2000.1, 50.0), MESH_FREQUENCIES)
)
#: "Close to 2" in the paper's sense: the sweep points within 0.07 of 2.
NEAR_TWO = 0.07
#: Values within this fraction of the minimum are reported as ties of the minimum.
TIE = 0.005


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}"


# ---------------------------------------------------------------------- the study
def _verdicts(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for name in PRESETS:
        for f in MESH_FREQUENCIES:
            sel = [r for r in rows if r["preset"] == name and r["mesh_frequency"] == f]
            for key in METRICS:
                best = min(sel, key=lambda r: r[key])
                worst = max(sel, key=lambda r: r[key])
                ties = [
                    r["contact_ratio"]
                    for r in sel
                    if r is not best and r[key] <= best[key] * (1.0 + TIE)
                ]
                out.append(
                    {
                        "preset": name,
                        "mesh_frequency": f,
                        "metric": key,
                        "best_contact_ratio": best["contact_ratio"],
                        "best_value": best[key],
                        "ties_within_0.5%": " ".join(f"{e:.4f}" for e in ties),
                        "worst_contact_ratio": worst["contact_ratio"],
                        "worst_value": worst[key],
                        "supports_near_2": abs(best["contact_ratio"] - 2.0) < NEAR_TWO,
                    }
                )
    return out


def _checks(params: GearboxParams, transient: list[dict[str, Any]], steady18) -> dict[str, Any]:
    """Physics checks the report states, computed in this run."""
    k_int = mesh_stiffness_model(params, 2.0)
    means = [mesh_stiffness_model(params, e).mean for e in CONTACT_RATIOS]
    kw = dict(contact_ratio=1.6456, mesh_frequency=570.0, duration=0.02)
    bal = preset("balanced")
    exact = simulate(bal, **kw)
    bdf = simulate(bal, method="bdf", rtol=1e-8, **kw)
    exact_vs_bdf = max(
        float(np.abs(exact.signal(n) - bdf.signal(n)).max() / np.ptp(exact.signal(n)))
        for n in ("y1", "dte", "mesh_force")
    )
    eb = energy_balance(simulate(bal, initial_state=np.zeros(12), **kw))
    pairs = {
        (r["contact_ratio"], r["mesh_frequency"]): r
        for r in transient
        if r["preset"] == "balanced"
    }
    periodic_gap = max(
        abs(s[key] / pairs[(s["contact_ratio"], s["mesh_frequency"])][key] - 1.0)
        for s in steady18
        for key in ("y1_rms", "dte_ptp", "dynamic_factor")
    )
    geometry = {}
    for eps in CONTACT_RATIOS:
        try:
            geometry[eps] = f"h_a = {addendum_for_contact_ratio(params, eps):.4f}"
        except ValueError as exc:
            geometry[eps] = str(exc).split(": ", 1)[-1]
    above_2 = [r["dynamic_factor"] for r in transient if r["contact_ratio"] > 2.0]
    high, low = mesh_stiffness_model(params, 2.5).levels
    return {
        "dynamic_factor_above_2": float(np.median(above_2)),
        "jump_ratio_above_2": float(high / low),
        "jump_ratio_below_2": float(params.k_max / params.k_min),
        "harmonics_at_eps_2_max_over_dk": float(
            k_int.harmonic_amplitudes(50).max() / k_int.delta_k
        ),
        "mean_stiffness_increasing": bool(np.all(np.diff(means) > 0)),
        "mean_stiffness": means,
        "exact_vs_bdf_max_rel_error": exact_vs_bdf,
        "energy_residual_rel": float(np.abs(eb.residual).max() / eb.scale),
        "periodic_vs_1s_max_rel_gap": float(periodic_gap),
        "geometry": {repr(k): v for k, v in geometry.items()},
    }


# ---------------------------------------------------------------------- figures
def _fig_time_and_psd(sims: dict[str, Any], out: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(len(sims), 2, figsize=(10, 6.5), constrained_layout=True)
    for row, (name, sim) in zip(axes, sims.items(), strict=True):
        spm = sim.samples_per_mesh
        for ax, part, title in (
            (row[0], slice(0, 12 * spm + 1), "first 12 mesh periods"),
            (row[1], slice(-5 * spm - 1, None), "last 5 mesh periods"),
        ):
            ax.plot(sim.t[part] * 1e3, sim.y1[part] * 1e6, lw=0.9)
            ax.set_title(f"{name}: {title}")
            ax.set_xlabel("time [ms]")
            ax.set_ylabel("y1 [um]")
    fig.suptitle("Fig. 2 analogue: pinion y1, perfect gear, eps = 1.6456, 570 Hz, static start")
    save_figure(fig, out / "fig2_y1_time.png")

    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    f_mesh = 570.0
    for name, sim in sims.items():
        f, p = sim.psd("y1")
        ax.semilogy(f, p, label=name)
    for h in range(1, 9):
        ax.axvline(h * f_mesh, color="grey", lw=0.6, ls="--")
    ax.set_xlim(0, 8.5 * f_mesh)
    ax.set_xlabel("frequency [Hz] (dashed: mesh harmonics of 570 Hz)")
    ax.set_ylabel("PSD of y1 [m^2/Hz]")
    ax.set_title("Fig. 3 analogue: spectrum of y1 (Welch, steady-state half)")
    ax.legend()
    save_figure(fig, out / "fig3_y1_psd.png")


def _fig_stiffness_time(params: GearboxParams, out: Path) -> None:
    plt = pyplot()
    f = 570.0
    t = np.linspace(0.0, 3.0 / f, 3001)
    rect = mesh_stiffness_model(params, 1.6456, "rectangular")
    four = mesh_stiffness_model(params, 1.6456, "fourier", DEFAULT_N_HARMONICS)
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ax.plot(t * 1e3, rect.at_time(t, f) / 1e8, label="rectangular (eq. 17)")
    ax.plot(
        t * 1e3,
        four.at_time(t, f) / 1e8,
        label=f"Fourier, {DEFAULT_N_HARMONICS} harmonics (eq. 18)",
    )
    ax.axhline(rect.mean / 1e8, color="k", ls=":", label=f"k_m = {rect.mean:.4g} N/m")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("mesh stiffness k(t) [1e8 N/m]")
    ax.set_title("Fig. 4 analogue: k(t), eps = 1.6456, 570 Hz")
    ax.legend(loc="lower right")
    save_figure(fig, out / "fig4_stiffness_time.png")


def _fig_stiffness_tables(tables: dict[float, list[dict[str, float]]], out: Path) -> None:
    plt = pyplot()
    for number, f in zip((5, 6), MESH_FREQUENCIES, strict=True):
        rows = tables[f]
        eps = [r["contact_ratio"] for r in rows]
        fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
        for key, style, color, label in (
            ("paper", "o-", "k", f"seed, Table {2 if f == 570 else 3}"),
            ("fourier", "s--", "C0", f"Fourier, {DEFAULT_N_HARMONICS} harmonics"),
            ("rect", "^:", "C1", "rectangular"),
        ):
            for end, fill in (("min", color), ("max", "none")):
                ax.plot(
                    eps,
                    [r[f"{key}_{end}"] / 1e8 for r in rows],
                    style,
                    color=color,
                    mfc=fill,
                    label=f"{end}, {label}",
                )
        ax.set_xlabel("contact ratio")
        ax.set_ylabel("tooth (mesh) stiffness [1e8 N/m]")
        ax.set_title(
            f"Fig. {number} analogue: min and max stiffness against contact ratio, {f:g} Hz"
        )
        ax.legend(fontsize=7, ncol=2)
        save_figure(fig, out / f"fig{number}_stiffness_{f:g}Hz.png")


def _fig_metrics(rows: list[dict[str, Any]], out: Path) -> list[str]:
    plt = pyplot()
    names = []
    for key, (label, unit, scale) in METRICS.items():
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
        for name in PRESETS:
            for f, marker in zip(MESH_FREQUENCIES, "os", strict=True):
                sel = [r for r in rows if r["preset"] == name and r["mesh_frequency"] == f]
                ax.plot(
                    [r["contact_ratio"] for r in sel],
                    [r[key] * scale for r in sel],
                    marker=marker,
                    ls="-" if name == "balanced" else "--",
                    label=f"{name}, {f:g} Hz",
                )
        ax.set_xlabel("contact ratio")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.set_title(f"{label} against contact ratio (1 s, static start, last half)")
        ax.legend(fontsize=8)
        fname = f"metric_{key}.png"
        save_figure(fig, out / fname)
        names.append(fname)
    return names


def _fig_heatmap(
    fine: list[dict[str, Any]],
    lines: dict[float, list[float]],
    grid_eps: Sequence[float],
    grid_f: Sequence[float],
    out: Path,
) -> None:
    plt = pyplot()
    eps = np.array(grid_eps)
    freqs = np.array(grid_f)
    grid = np.array([r["dynamic_factor"] for r in fine]).reshape(freqs.size, eps.size)
    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    mesh = ax.pcolormesh(eps, freqs, grid, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="dynamic factor (max / static mesh force)")
    fn = np.array([lines[e][0] for e in grid_eps])
    label_box = {"boxstyle": "round,pad=0.15", "facecolor": "black", "alpha": 0.55, "lw": 0}
    for i in range(1, 9):
        y = fn / i
        if np.any((y > freqs[0]) & (y < freqs[-1])):
            ax.plot(eps, y, "w--", lw=0.9)
            # The label sits beside the line (at the first contact ratio whose line is
            # inside the axes), not on it.
            j = int(np.argmax(y < freqs[-1]))
            ax.annotate(
                f"{i} f_m = f_n",
                (eps[j], y[j]),
                xytext=(4, 5),
                textcoords="offset points",
                color="w",
                fontsize=9,
                bbox=label_box,
            )
    for f in MESH_FREQUENCIES:
        ax.axhline(f, color="#ff3030", lw=1.8)
        ax.annotate(
            f"{f:g} Hz",
            (eps[-1], f),
            xytext=(-4, 4),
            textcoords="offset points",
            ha="right",
            color="#ff3030",
            fontsize=10,
            fontweight="bold",
            bbox={**label_box, "alpha": 0.7},
        )
    ax.set_ylim(freqs[0], freqs[-1])
    ax.set_xlabel("contact ratio")
    ax.set_ylabel("mesh frequency [Hz] (red lines: the paper's 570 and 833)")
    ax.set_title("Dynamic factor on the periodic steady state (balanced load); dashed: f_n / i")
    save_figure(fig, out / "fig_heatmap_dynamic_factor.png")

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    for ax, key in zip(axes, ("dynamic_factor", "y1_rms", "dte_ptp"), strict=True):
        label, unit, scale = METRICS[key]
        for f in MESH_FREQUENCIES:
            sel = [r for r in fine if r["mesh_frequency"] == f]
            ax.plot(
                [r["contact_ratio"] for r in sel], [r[key] * scale for r in sel], label=f"{f:g} Hz"
            )
        ax.set_xlabel("contact ratio")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend()
    fig.suptitle(
        f"Finer sweep ({len(grid_eps)} contact ratios), periodic steady state, balanced load"
    )
    save_figure(fig, out / "fig_fine_sweep.png")


# ---------------------------------------------------------------------- the report
def _report_md(
    duration: float,
    transient: list[dict[str, Any]],
    tables: dict[float, list[dict[str, float]]],
    verdicts: list[dict[str, Any]],
    fine_best: list[dict[str, Any]],
    checks: dict[str, Any],
    metric_figs: list[str],
    fn_example: list[float],
    grid_eps: Sequence[float],
    grid_f: Sequence[float],
    geometric_md: str = "",
) -> str:
    s: list[str] = []
    add = s.append
    n_support = sum(v["supports_near_2"] for v in verdicts)
    add("# The paper's contact-ratio study, reproduced\n")
    add(
        'Command: `spurgear reproduce` (this directory). Seed: "Effect of contact ratio on '
        'spur gears using model-based analysis and simulation" (6-DOF spur gearbox, '
        "eqs. 1-18, Table 1). Model, conventions and errata: `docs/model.md`.\n"
    )
    add("## Summary\n")
    add(
        f"- Of the {len(verdicts)} (preset, frequency, metric) combinations of the paper's "
        f"sweep, {n_support} have their minimum at a contact ratio within {NEAR_TWO} of 2 "
        "(1.9456, 2.0056 or 2.0656). Per metric below.\n"
        '- The paper\'s Tables 2-3 ("minimum and maximum tooth stiffness") are not outputs '
        "of its own eqs. 17-18: the model's stiffness extremes depend on the contact ratio "
        "only through the wave's levels and do not depend on the mesh frequency at all, "
        "while the paper's tables differ between 570 and 833 Hz.\n"
        "- With k_max and k_min held fixed (the paper's assumption), the mean stiffness "
        "grows with the contact ratio and every stiffness harmonic vanishes at eps = 2; "
        "the dynamic response follows the harmonics, not the extremes.\n"
        "- The dynamic factor is the exception: above eps = 2 it is "
        f"{checks['dynamic_factor_above_2']:.3f} (median) whatever the contact ratio and "
        "frequency. The rectangular wave steps the stiffness under a held deflection: the "
        "deflection settles under two pairs, then the third pair enters and the force steps "
        "by (k_min + 2 dk) / (k_min + dk) = "
        f"{checks['jump_ratio_above_2']:.4f} (below 2, likewise by k_max / k_min = "
        f"{checks['jump_ratio_below_2']:.3f}, approached when the single-pair zone is long). "
        "That step belongs to the idealised wave (real pairs take load gradually); it is not "
        "a vibration, and the dynamic factor's verdict here is no evidence either way.\n"
    )
    add("## Setup\n")
    add(
        "- Presets: `paper` is Table 1 literally (M1 = 11.9 N m, M2 = 48.8 N m: the torques do "
        "not balance and the train decelerates at 1350.5 rad/s^2; the 30 Hz input would stop "
        "in 0.14 s, while the mesh switches on the clock, as in the paper). `balanced` is the "
        "same with M2 = M1 Rb2/Rb1 = 30.06 N m, a steady operating point.\n"
        f"- Protocol (the paper's): static start (preload under the nominal torques with the "
        f"mean stiffness, nominal speeds), {duration:g} s at 64 samples per mesh period, exact "
        "piecewise-LTI propagation, rectangular stiffness (eq. 17 generalised to eps >= 2), "
        "metrics over the second half. Contact ratio set directly, k_max and k_min fixed.\n"
        "- Metrics: RMS and peak-to-peak of the dynamic part of y1 (y1 minus its mean), DTE "
        "(mesh deflection) peak-to-peak, dynamic factor (max mesh force / static mesh force), "
        "y1 amplitude at mesh harmonics 1-5 (DFT over whole mesh periods).\n"
    )
    add("## Fig. 2 and Fig. 3 analogues: the perfect-gear response\n")
    add("![y1 time response](fig2_y1_time.png)\n")
    add("![y1 spectrum](fig3_y1_psd.png)\n")
    add("## Fig. 4 analogue: the mesh stiffness\n")
    add("![k(t)](fig4_stiffness_time.png)\n")
    add("## Tables 2 and 3 analogues: minimum and maximum tooth stiffness\n")
    add(
        "Definition used here: the extremes over a mesh period of k(t) from the paper's "
        f"eq. 18 with {DEFAULT_N_HARMONICS} harmonics (the truncated series overshoots "
        "the rectangular levels, Gibbs); the rectangular wave's own extremes are shown "
        "beside. Relative difference = (paper - Fourier) / Fourier. Table 2's printed "
        + ", ".join(f"{v:.3g}" for v in TABLE_2_ERRATA.values())
        + " are read as 10^8 (errata).\n"
    )
    for number, f in zip((2, 3), MESH_FREQUENCIES, strict=True):
        add(f"### Table {number} analogue, {f:g} Hz (N/m)\n")
        rows = [
            [
                f"{r['contact_ratio']:.4f}",
                f"{r['rect_min']:.3e}",
                f"{r['rect_max']:.3e}",
                f"{r['fourier_min']:.3e}",
                f"{r['fourier_max']:.3e}",
                f"{r['paper_min']:.3e}",
                f"{r['paper_max']:.3e}",
                f"{100 * r['rel_diff_min']:+.1f}%",
                f"{100 * r['rel_diff_max']:+.1f}%",
            ]
            for r in tables[f]
        ]
        add(
            md_table(
                [
                    "CR",
                    "rect min",
                    "rect max",
                    "Fourier min",
                    "Fourier max",
                    "paper min",
                    "paper max",
                    "diff min",
                    "diff max",
                ],
                rows,
            )
            + "\n"
        )
        add(f"![Fig. {number + 3} analogue](fig{number + 3}_stiffness_{f:g}Hz.png)\n")
    add(
        'The paper reads these tables as "contact ratio close to 2 gives the highest tooth '
        'stiffness". In eqs. 17-18 the extremes are set by k_min, k_max and the number of '
        "pairs in contact: for 1 < eps < 2 the rectangular wave spans k_min..k_max whatever "
        "eps is, and above 2 it spans k_min + dk..k_min + 2 dk. The jump at 2 is the third "
        "pair, not an optimum.\n"
    )
    add("## What the paper should have measured: the dynamic response\n")
    for name in PRESETS:
        for f in MESH_FREQUENCIES:
            sel = [r for r in transient if r["preset"] == name and r["mesh_frequency"] == f]
            add(f"### {name}, {f:g} Hz\n")
            header = ["CR"] + [f"{METRICS[k][0]} [{METRICS[k][1]}]" for k in METRICS]
            rows = [
                [f"{r['contact_ratio']:.4f}"] + [_fmt(r[k] * METRICS[k][2]) for k in METRICS]
                for r in sel
            ]
            add(md_table(header, rows) + "\n")
    add("### Verdict per metric\n")
    rows = [
        [
            v["preset"],
            f"{v['mesh_frequency']:g}",
            METRICS[v["metric"]][0],
            f"{v['best_contact_ratio']:.4f}",
            v["ties_within_0.5%"] or "-",
            f"{v['worst_contact_ratio']:.4f}",
            "yes" if v["supports_near_2"] else "no",
        ]
        for v in verdicts
    ]
    add(
        md_table(
            [
                "preset",
                "f_mesh [Hz]",
                "metric",
                "minimised at CR",
                "within 0.5% of the minimum",
                "maximised at CR",
                "supports 'CR close to 2 is best'",
            ],
            rows,
        )
        + "\n"
    )
    for fig in metric_figs:
        add(f"![{fig}]({fig})\n")
    add("## Finer sweep and speed sweep\n")
    add(
        f"{len(grid_eps)} contact ratios from {min(grid_eps):g} to {max(grid_eps):g} and "
        f"{len(grid_f)} mesh frequencies from {min(grid_f):g} to {max(grid_f):g} Hz, on "
        "the periodic steady-state orbit (found from the exact one-period map, so no "
        "transient and no settle time), balanced load. Dashed lines: mesh frequencies at "
        "which a harmonic i f_m meets the natural frequency f_n of the time-averaged "
        f"model (the mesh mode, f_n = {fn_example[0]:.0f} Hz at eps = {grid_eps[0]:g}).\n"
    )
    add("![heat map](fig_heatmap_dynamic_factor.png)\n")
    add("![fine sweep](fig_fine_sweep.png)\n")
    rows = [
        [
            f"{b['mesh_frequency']:g}",
            METRICS[b["metric"]][0],
            f"{b['best_contact_ratio']:.4f}",
            _fmt(b["best_value"] * METRICS[b["metric"]][2]),
            f"{b['worst_contact_ratio']:.4f}",
        ]
        for b in fine_best
    ]
    add(
        md_table(["f_mesh [Hz]", "metric", "minimised at CR", "minimum", "maximised at CR"], rows)
        + "\n"
    )
    if geometric_md:
        add(geometric_md)
    add("## Physics checks (computed in this run)\n")
    add(
        f"- Harmonics of the rectangular stiffness at eps = 2: largest of 50 is "
        f"{checks['harmonics_at_eps_2_max_over_dk']:.1e} of dk (they vanish at integer eps).\n"
        f"- Mean stiffness grows with the contact ratio over the sweep: "
        f"{'yes' if checks['mean_stiffness_increasing'] else 'NO'} "
        f"({checks['mean_stiffness'][0]:.4g} to {checks['mean_stiffness'][-1]:.4g} N/m).\n"
        f"- Exact propagation against scipy BDF (rtol 1e-8), 0.02 s, eps = 1.6456, 570 Hz: "
        f"largest difference {checks['exact_vs_bdf_max_rel_error']:.1e} of peak-to-peak on "
        "y1, DTE and mesh force.\n"
        f"- Energy balance (input work = stored + dissipated - injected at switches), "
        f"undeformed start: residual {checks['energy_residual_rel']:.1e} of the largest term.\n"
        f"- The paper's 1 s protocol against the periodic steady state, balanced load, 18 "
        f"points: largest relative gap {checks['periodic_vs_1s_max_rel_gap']:.1e} on y1 RMS, "
        "DTE peak-to-peak and dynamic factor.\n"
    )
    add("### Geometry of the sweep (equal addenda, dedendum 1.25 modules)\n")
    add("The paper varies the addendum to set the contact ratio. What the addendum would be:\n")
    add(
        md_table(
            ["CR", "addendum coefficient or why not"],
            [[f"{float(k):.4f}", v] for k, v in checks["geometry"].items()],
        )
        + "\n"
    )
    add("## The paper's errata, as applied here\n")
    add(
        "- Diametral pitch 0.2032 m^-1 read as 8 teeth/inch: module 3.175 mm.\n"
        '- Coupling damping 5.0e5 "Nm/rad" read as N m s/rad.\n'
        "- b = 0.16 m kept in k_max = 14e9 (E/2.1e11) b s (face width 0.016 m): k_max = "
        "1.0368e9 N/m, k_min = 5.677e8 N/m, the magnitude of Tables 2-3.\n"
        "- M2 = 48.8 N m does not balance M1 = 11.9 N m (needs 30.06): both presets run.\n"
        "- Eq. 2 sign fixed: m2 y2'' = -(F_k + F_c) - F_l - F_lc (energy consistency).\n"
        "- Eq. 15 k_p read as k_g (equal).\n"
        "- k_m = k_min + (eps - 1) dk (the printed k_m is garbled).\n"
        "- Eq. 17 generalised to eps >= 2: ceil(eps) pairs for frac(eps) of the period, "
        "floor(eps) for the rest.\n"
        "- Table 2's 9.95e9 and 9.56e9 read as 10^8.\n"
        "- ode15s is BDF/NDF (not Runge-Kutta); the exact propagator is used, BDF cross-checks.\n"
        "- Angles are deviations from the nominal rotation.\n"
    )
    add("## Files\n")
    add(
        "`metrics.csv` (the paper's protocol, both presets), `stiffness_570Hz.csv`, "
        "`stiffness_833Hz.csv`, `verdicts.csv`, `fine_sweep.csv` (steady state over "
        "contact ratio x mesh frequency), `natural_frequencies.csv`, `summary.json` "
        "(checks, verdicts, settings).\n"
    )
    return "\n".join(s)


def reproduce(
    out: str | os.PathLike[str] = "runs/paper",
    duration: float = 1.0,
    jobs: int | None = None,
    quiet: bool = False,
    force: bool = False,
    *,
    executor: str = "processes",
    address: str | None = None,
    fine_contact_ratios: Sequence[float] = FINE_CONTACT_RATIOS,
    fine_mesh_frequencies: Sequence[float] = FINE_MESH_FREQUENCIES,
    geometric_points: int = GEOMETRIC_SWEEP_POINTS,
    speed_sweep: Sequence[float] | None = None,
) -> Path:
    """Run the paper's study and write the report into ``out``.

    Parameters
    ----------
    out : path
        Output directory. Written atomically: everything goes into a temporary sibling,
        renamed into place at the end.
    duration : float
        Simulated time of each run of the paper's protocol, s.
    jobs : int, optional
        Processes (or CPUs of an in-process Ray) for the sweeps; default the machine's
        cores.
    quiet : bool
        No progress bars (they are shown only on a terminal anyway).
    force : bool
        Replace an existing ``out`` (the old one is removed only after the new one is
        complete). Without it an existing ``out`` is refused before any work.
    fine_contact_ratios, fine_mesh_frequencies : sequence of float
        Grids of the steady-state sweep: contact ratios (default
        :data:`FINE_CONTACT_RATIOS`, 102 points) and mesh frequencies in Hz (default
        :data:`FINE_MESH_FREQUENCIES`, 39 points), which must include the paper's 570 and
        833 Hz.
    geometric_points : int
        Contact ratios of the sweep with the stiffness from the geometry (plus the
        paper's reachable ones), >= 2.
    executor : {"processes", "local", "ray"}
        Where the sweeps run (:func:`gear_env.study.executors.make_executor`); the
        outputs are byte-identical whatever it is.
    address : str, optional
        Ray cluster address (``executor="ray"``; default ``RAY_ADDRESS`` or a new
        in-process instance).
    speed_sweep : sequence of float, optional
        The old name of ``fine_mesh_frequencies`` (deprecated, removed in 0.3.0).

    Returns
    -------
    Path
        ``out``.
    """
    if speed_sweep is not None:
        import warnings

        warnings.warn(
            "reproduce(speed_sweep=) is deprecated and goes away in release 0.3.0: "
            "use fine_mesh_frequencies=",
            DeprecationWarning,
            stacklevel=2,
        )
        fine_mesh_frequencies = speed_sweep
    target = prepare_output(out, "reproduce", replace=force)
    if not duration > 0:
        raise InputError(f"duration must be positive, got {duration!r}")
    missing = [f for f in MESH_FREQUENCIES if f not in fine_mesh_frequencies]
    if missing:
        raise InputError(
            f"fine_mesh_frequencies must include the paper's frequencies, missing {missing}"
        )
    if len(fine_contact_ratios) < 2 or min(fine_contact_ratios) < 1.0:
        raise InputError("fine_contact_ratios needs at least 2 contact ratios, all >= 1")
    if (
        isinstance(geometric_points, bool)
        or not isinstance(geometric_points, int)
        or (geometric_points < 2)
    ):
        raise InputError(f"geometric_points must be an integer >= 2, got {geometric_points!r}")
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs!r}")
    # One BLAS thread everywhere, in this process and in the workers: the numbers
    # then do not depend on the machine's core count, on --jobs or on the executor.
    with (
        make_executor(executor, jobs, address) as pool,
        atomic_directory(target, replace=force, command="reproduce") as tmp,
        single_thread(),
    ):
        _run(
            tmp,
            duration,
            pool,
            quiet,
            list(fine_contact_ratios),
            list(fine_mesh_frequencies),
            geometric_points,
        )
    return target


def _run(
    out: Path,
    duration: float,
    jobs: Executor,
    quiet: bool,
    grid_eps: list[float],
    grid_f: list[float],
    geometric_points: int,
) -> None:
    params = preset("paper")
    tasks = [
        TransientTask(name, eps, f, duration)
        for name in PRESETS
        for f in MESH_FREQUENCIES
        for eps in CONTACT_RATIOS
    ]
    transient = run_parallel(transient_metrics, tasks, jobs, "paper sweep", quiet)
    steady18 = run_parallel(
        steady_metrics,
        [SteadyTask("balanced", eps, f) for f in MESH_FREQUENCIES for eps in CONTACT_RATIOS],
        jobs,
        "steady states",
        quiet,
    )
    fine_tasks = [SteadyTask("balanced", e, f) for f in grid_f for e in grid_eps]
    fine = run_parallel(steady_metrics, fine_tasks, jobs, "fine x speed sweep", quiet)
    tables = {f: stiffness_table(params, CONTACT_RATIOS, f) for f in MESH_FREQUENCIES}
    lines = {e: natural_frequencies(preset("balanced"), e).tolist() for e in grid_eps}
    verdicts = _verdicts(transient)
    fine_best = []
    for f in MESH_FREQUENCIES:
        sel = [r for r in fine if r["mesh_frequency"] == f]
        for key in ("dynamic_factor", "y1_rms", "dte_ptp"):
            best, worst = min(sel, key=lambda r: r[key]), max(sel, key=lambda r: r[key])
            fine_best.append(
                {
                    "mesh_frequency": f,
                    "metric": key,
                    "best_contact_ratio": best["contact_ratio"],
                    "best_value": best[key],
                    "worst_contact_ratio": worst["contact_ratio"],
                }
            )
    checks = _checks(params, transient, steady18)
    seed_rows = [r for r in fine if r["mesh_frequency"] in MESH_FREQUENCIES]
    geometric_md, geometric = geometric_section(out, jobs, quiet, seed_rows, geometric_points)

    sims = {
        name: simulate(preset(name), contact_ratio=1.6456, mesh_frequency=570.0, duration=duration)
        for name in PRESETS
    }
    _fig_time_and_psd(sims, out)
    _fig_stiffness_time(params, out)
    _fig_stiffness_tables(tables, out)
    metric_figs = _fig_metrics(transient, out)
    _fig_heatmap(fine, lines, grid_eps, grid_f, out)

    write_csv(out / "metrics.csv", transient)
    for f, rows in tables.items():
        write_csv(out / f"stiffness_{f:g}Hz.csv", rows)
    write_csv(out / "verdicts.csv", verdicts)
    write_csv(out / "fine_sweep.csv", fine)
    write_csv(
        out / "natural_frequencies.csv",
        [
            {"contact_ratio": e, "natural_frequencies_hz": " ".join(repr(x) for x in v)}
            for e, v in lines.items()
        ],
    )
    summary = {
        "duration_s": duration,
        "samples_per_mesh": 64,
        "contact_ratios": list(CONTACT_RATIOS),
        "mesh_frequencies_hz": list(MESH_FREQUENCIES),
        "near_two": NEAR_TWO,
        "checks": checks,
        "verdicts": verdicts,
        "fine_sweep_extremes": fine_best,
        "geometric": geometric,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "report.md").write_text(
        _report_md(
            duration,
            transient,
            tables,
            verdicts,
            fine_best,
            checks,
            metric_figs,
            lines[grid_eps[0]],
            grid_eps,
            grid_f,
            geometric_md,
        )
    )


def __getattr__(name: str) -> object:
    if name == "SPEED_SWEEP":  # the old name, until release 0.3.0
        import warnings

        warnings.warn(
            "gear_env.study.report.SPEED_SWEEP is deprecated and goes away in release "
            "0.3.0: use FINE_MESH_FREQUENCIES",
            DeprecationWarning,
            stacklevel=2,
        )
        return FINE_MESH_FREQUENCIES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
