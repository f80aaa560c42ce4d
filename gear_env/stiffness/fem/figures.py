"""The figure of ``spurgear stiffness --fe``."""

from __future__ import annotations

from pathlib import Path

from gear_env.stiffness.fem.comparison import MeanComparison
from gear_env.support.plotting import pyplot

__all__ = ["fe_figure"]


def fe_figure(single: list[dict], mean: MeanComparison, path: Path) -> None:
    """Single-pair stiffness and its compliance split along the path, and the mesh
    stiffness at the Gauss points, FE against the potential-energy model; PNG at ``path``."""
    plt = pyplot()
    u = [r["position"] for r in single]
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 10), constrained_layout=True)
    for key, label, style in (
        ("k_fe_stress", "FE, plane stress", "o-"),
        ("k_fe_strain", "FE, plane strain", "s-"),
        ("k_pe", "potential energy", "k--"),
        ("k_wb", "potential energy at the load (WB)", "k-"),
    ):
        ax1.plot(u, [r[key] / 1e8 for r in single], style, label=label)
    ax1.set_xlabel("contact position [base pitches from the start of contact]")
    ax1.set_ylabel("single pair k [1e8 N/m]")
    ax1.legend()
    for part, colour in (("tooth1", "C0"), ("tooth2", "C1"), ("contact", "C2")):
        ax2.plot(
            u,
            [r[f"{part}_fe_stress"] * 1e9 for r in single],
            "o-",
            color=colour,
            label=f"{part}, FE stress",
        )
        ax2.plot(
            u,
            [r[f"{part}_pe"] * 1e9 for r in single],
            "--",
            color=colour,
            label=f"{part}, potential energy",
        )
        ax2.plot(
            u,
            [r[f"{part}_wb"] * 1e9 for r in single],
            ":",
            color=colour,
            label=f"{part}, at the load (WB)",
        )
    ax2.set_xlabel("contact position [base pitches]")
    ax2.set_ylabel("compliance [1e-9 m/N]")
    ax2.legend(fontsize=7, ncol=2)
    ph = [r["phase"] for r in mean.rows]
    for key, label, style in (
        ("k_fe_stress", "FE stress, pairs coupled", "o"),
        ("k_fe_strain", "FE strain, pairs coupled", "s"),
        ("k_fe_parallel_stress", "FE stress, pairs in parallel", "^"),
        ("k_pe", "potential energy", "kx"),
        ("k_wb", "potential energy at the load (WB)", "k+"),
    ):
        ax3.plot(ph, [r[key] / 1e8 for r in mean.rows], style, label=label)
    ax3.set_xlabel("phase [mesh periods]")
    ax3.set_ylabel("mesh k [1e8 N/m]")
    ax3.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
