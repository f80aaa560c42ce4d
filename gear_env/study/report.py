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
from gear_env.study.paper import CONTACT_RATIOS, MESH_FREQUENCIES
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
from gear_env.study.report_io import METRICS, write_csv
from gear_env.study.report_summary import NEAR_TWO, StudySummary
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
#: Values within this fraction of the minimum are reported as ties of the minimum.
TIE = 0.005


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
    report = StudySummary(
        params=params,
        duration=duration,
        transient=transient,
        tables=tables,
        verdicts=verdicts,
        fine_best=fine_best,
        checks=checks,
        metric_figs=metric_figs,
        natural_frequency=lines[grid_eps[0]][0],
        grid_eps=grid_eps,
        grid_f=grid_f,
        geometric_md=geometric_md,
    )
    (out / "report.md").write_text(report.render())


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
