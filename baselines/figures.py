"""Figures of the linearised analysis: mode shapes, frequency response, Campbell, Floquet."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import control
import numpy as np

from baselines.floquet import stability_chart
from baselines.linear import averaged_system, modal_analysis
from gear_env.model.paper import CONTACT_RATIOS, MESH_FREQUENCIES
from gear_env.model.params import GearboxParams
from gear_env.support.plotting import pyplot

__all__ = ["campbell_figure", "frequency_response_figure", "stability_figure"]


def frequency_response_figure(params: GearboxParams, contact_ratio: float, path: Path) -> None:
    """|G| from motor torque and from the stiffness variation to y1 and DTE (Bode magnitude)."""
    plt = pyplot()
    sys = averaged_system(params, contact_ratio)
    omega = 2 * np.pi * np.logspace(1, 5, 600)
    resp = control.frequency_response(sys, omega=omega)
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True, sharex=True)
    for col, (inp, unit) in enumerate((("motor_torque", "N m"), ("stiffness_variation", "N/m"))):
        for row, out in enumerate(("y1", "dte")):
            ax = axes[row, col]
            mag = np.abs(resp.complex[sys.output_labels.index(out), sys.input_labels.index(inp)])
            ax.loglog(omega / (2 * np.pi), mag)
            for f, color in zip(MESH_FREQUENCIES, ("C1", "C2"), strict=True):
                for h in range(1, 6):
                    ax.axvline(
                        h * f,
                        color=color,
                        lw=0.6,
                        ls="--",
                        label=f"{f:g} Hz harmonics" if h == 1 else None,
                    )
            ax.set_ylabel(f"|{out} / {inp}| [m/{unit}]")
            ax.set_title(f"{inp} -> {out}")
            ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    fig.suptitle(
        f"Averaged model, eps = {contact_ratio:g}: frequency response (control.frequency_response)"
    )
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def campbell_figure(
    params: GearboxParams, path: Path, contact_ratios: Sequence[float] = CONTACT_RATIOS
) -> None:
    """Mesh-harmonic frequencies against input speed, over the natural frequencies."""
    plt = pyplot()
    speed_rpm = np.linspace(0, 6000, 200)
    f_mesh = speed_rpm / 60.0 * params.pinion_teeth
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    for h in range(1, 7):
        ax.plot(speed_rpm, h * f_mesh, "k-", lw=0.8)
        ax.text(speed_rpm[-1], h * f_mesh[-1], f" {h}x", va="center", fontsize=8)
    for eps in contact_ratios:
        m = modal_analysis(params, eps)
        for row in m.table():
            if row["kind"] == "oscillatory":
                ax.axhline(row["natural_frequency_hz"], color="C0", lw=0.5, alpha=0.7)
    for f in MESH_FREQUENCIES:
        ax.axvline(f / params.pinion_teeth * 60, color="C3", ls=":", lw=0.8)
    ax.set_ylim(0, 12000)
    ax.set_xlabel("input (pinion) speed [rpm] (red: the paper's 570 and 833 Hz)")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title("Campbell diagram: mesh harmonics and natural frequencies (blue), paper's CRs")
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def stability_figure(
    params: GearboxParams,
    path: Path,
    contact_ratios: Sequence[float],
    mesh_frequencies: Sequence[float],
) -> np.ndarray:
    """Floquet stability chart (elastic spectral radius); returns the grid."""
    plt = pyplot()
    grid = stability_chart(params, contact_ratios, mesh_frequencies)
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    mesh = ax.pcolormesh(contact_ratios, mesh_frequencies, grid, shading="nearest", cmap="magma")
    fig.colorbar(mesh, ax=ax, label="largest elastic Floquet multiplier |mu| (>= 1: unstable)")
    if grid.max() >= 1.0:
        ax.contour(contact_ratios, mesh_frequencies, grid, levels=[1.0], colors="c")
    ax.set_xlabel("contact ratio")
    ax.set_ylabel("mesh frequency [Hz]")
    ax.set_title(f"Floquet stability chart: max |mu| = {grid.max():.3f}")
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return grid
