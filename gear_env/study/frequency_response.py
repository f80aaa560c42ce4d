"""Speed sweeps up and down with the state carried over: the frequency response of the
nonlinear mesh, where the teeth separate and the response jumps (Kahraman and Singh,
J. Sound Vib. 1990).

At each mesh frequency of the sweep the run starts from the state the previous one
ended in (at phase 0: every run is a whole number of mesh periods), settles for
``settle`` mesh periods and is measured over ``measure`` more. Swept up, then down, the
nonlinear system can follow different branches over the same frequencies; the linear
mesh has one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gear_env.dynamics.simulation import simulate
from gear_env.model.params import GearboxParams
from gear_env.stiffness.transmission_error import TransmissionError

__all__ = ["MAX_ORBIT_PERIOD", "ORBIT_TOLERANCE", "orbit_period", "speed_sweep"]

#: Longest orbit, in mesh periods, :func:`orbit_period` looks for.
MAX_ORBIT_PERIOD = 8
#: Relative distance of two Poincare points that counts as the same point.
ORBIT_TOLERANCE = 1e-6


def orbit_period(
    trajectory: np.ndarray,
    samples_per_period: int,
    max_period: int = MAX_ORBIT_PERIOD,
    tol: float = ORBIT_TOLERANCE,
) -> int:
    """The period, in mesh periods, of a settled run.

    Parameters
    ----------
    trajectory : ndarray, shape (n, m)
        Coordinates sampled ``samples_per_period`` times per mesh period from the start
        of one; its Poincare section (the stroboscopic map of the mesh period) is every
        ``samples_per_period``-th row.
    samples_per_period : int
    max_period : int
        The longest period looked for; at most (points of the section - 1) // 2, so that
        every point is compared with the one p later at least twice.
    tol : float
        Two points of the section are the same when every coordinate differs by less
        than ``tol`` of its range over the whole trajectory.

    Returns
    -------
    int
        The smallest p <= ``max_period`` with x_{n+p} = x_n over the whole section, or 0
        when there is none (quasi-periodic or chaotic, not settled, or a section too
        short to tell).
    """
    x = np.asarray(trajectory, dtype=float)
    section = x[::samples_per_period]
    max_period = min(max_period, (section.shape[0] - 1) // 2)
    scale = np.ptp(x, axis=0) + 1e-300
    for period in range(1, max_period + 1):
        if np.all(np.abs(section[period:] - section[:-period]) <= tol * scale):
            return period
    return 0


def speed_sweep(
    params: GearboxParams,
    frequencies: Sequence[float],
    contact_ratio: float,
    backlash: float,
    transmission_error: TransmissionError | None = None,
    settle: int = 150,
    measure: int = 50,
    samples_per_mesh: int = 64,
) -> list[dict[str, Any]]:
    """Rows (direction, mesh_frequency, y1_rms, dynamic_factor, orbit_period, and with a
    contact law impacts_per_mesh, gap_fraction and back_fraction) of a sweep up over
    ``frequencies`` (sorted) and back down. ``orbit_period`` is the settled response's
    period in mesh periods (:func:`orbit_period`; 0 for none up to
    :data:`MAX_ORBIT_PERIOD`).

    The first run starts on the periodic orbit of drive-side contact at the first
    frequency; each later run from the end state of the one before.
    """
    freqs = sorted(float(f) for f in frequencies)
    rows = []
    state: Any = "periodic"
    for direction, order in (("up", freqs), ("down", freqs[::-1])):
        for f in order:
            periods = settle + measure
            sim = simulate(
                params,
                contact_ratio=contact_ratio,
                mesh_frequency=f,
                duration=periods / f,
                samples_per_mesh=samples_per_mesh,
                initial_state=state,
                settle_time=settle / f,
                backlash=backlash,
                transmission_error=transmission_error,
            )
            m = sim.metrics()
            # The mesh's own coordinates: y1, y2, the mesh deflection and its rate (the
            # angles also carry the coupling's creep, 0.09 1/s, which no orbit repeats).
            held = sim.elastic_states[settle * samples_per_mesh :]
            mesh_coordinates = np.column_stack(
                [
                    held[:, :2],
                    sim.model.mesh_deflection(held),
                    sim.model.mesh_deflection_rate(held),
                ]
            )
            row = {
                "direction": direction,
                "mesh_frequency": f,
                "y1_rms": m["y1_rms"],
                "dynamic_factor": m["dynamic_factor"],
                "orbit_period": orbit_period(mesh_coordinates, samples_per_mesh),
            }
            if sim.contact is not None:
                row.update(sim.contact_summary())
            rows.append(row)
            state = np.array(sim.elastic_states[-1])
    return rows


#: Largest ratio of the plotted values on linear axes.
_LOG_SPAN = 100.0


def plot_speed_sweep(
    rows: Sequence[dict[str, Any]], linear: Sequence[dict[str, Any]], path: Any, title: str
) -> None:
    """y1 RMS and the dynamic factor against mesh frequency: up, down and linear.

    The axes are logarithmic when the values span more than :data:`_LOG_SPAN` (a linear
    mesh near a parametric resonance grows without bound, by orders of magnitude)."""
    from gear_env.support.plotting import pyplot, save_figure

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    styles = {"up": ("tab:red", "-", "swept up"), "down": ("tab:blue", "--", "swept down")}
    for key, ax, scale in (("y1_rms", ax1, 1e9), ("dynamic_factor", ax2, 1.0)):
        for direction, (color, ls, label) in styles.items():
            sel = sorted(
                (r for r in rows if r["direction"] == direction),
                key=lambda r: r["mesh_frequency"],
            )
            ax.plot(
                [r["mesh_frequency"] for r in sel],
                [r[key] * scale for r in sel],
                color=color,
                ls=ls,
                marker=".",
                ms=3,
                label=label,
            )
        lin = sorted(linear, key=lambda r: r["mesh_frequency"])
        ax.plot(
            [r["mesh_frequency"] for r in lin],
            [r[key] * scale for r in lin],
            color="grey",
            lw=1.0,
            label="linear mesh (no backlash)",
        )
    for key, ax in (("y1_rms", ax1), ("dynamic_factor", ax2)):
        values = [r[key] for r in (*rows, *linear) if r[key] > 0]
        if values and max(values) > _LOG_SPAN * min(values):
            ax.set_yscale("log")
    ax1.set_ylabel("y1 RMS [nm]")
    ax2.set_ylabel("dynamic factor [-]")
    ax2.set_xlabel("mesh frequency [Hz]")
    ax1.legend(fontsize=8)
    ax1.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
