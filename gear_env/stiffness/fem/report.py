"""Text of ``spurgear stiffness --fe``: the FE and the potential-energy model side by side."""

from __future__ import annotations

from gear_env.stiffness.fem.comparison import ConvergenceStudy, MeanComparison

__all__ = ["convergence_rows", "fe_lines"]


def fe_lines(single: list[dict], mean: MeanComparison, study: ConvergenceStudy) -> list[str]:
    """The printed tables: single pair along the path, the period's mean, convergence."""
    out = [
        "single pair alone along its path (k in 1e8 N/m; compliance in 1e-9 m/N; PE = "
        "mesh='potential_energy', WB = mesh='potential_energy_wb', at the operating load)",
        f"{'position':>9} {'FE stress':>9} {'FE strain':>9} {'PE':>7} {'PE/FEs':>7} "
        f"{'WB':>7} {'WB/FEs':>7} {'WB/FEe':>7} {'tooth1 FEs':>10} {'PE':>6} {'WB':>6} "
        f"{'tooth2 FEs':>10} {'PE':>6} {'WB':>6} {'contact FEs':>11} {'FEe':>6} {'PE':>6} "
        f"{'WB':>6} {'a [um]':>7}",
    ]
    for r in single:
        out.append(
            f"{r['position']:9.4f} {r['k_fe_stress'] / 1e8:9.4f} {r['k_fe_strain'] / 1e8:9.4f} "
            f"{r['k_pe'] / 1e8:7.4f} {r['k_pe'] / r['k_fe_stress']:7.3f} "
            f"{r['k_wb'] / 1e8:7.4f} {r['k_wb'] / r['k_fe_stress']:7.3f} "
            f"{r['k_wb'] / r['k_fe_strain']:7.3f} {r['tooth1_fe_stress'] * 1e9:10.4f} "
            f"{r['tooth1_pe'] * 1e9:6.3f} {r['tooth1_wb'] * 1e9:6.3f} "
            f"{r['tooth2_fe_stress'] * 1e9:10.4f} {r['tooth2_pe'] * 1e9:6.3f} "
            f"{r['tooth2_wb'] * 1e9:6.3f} {r['contact_fe_stress'] * 1e9:11.4f} "
            f"{r['contact_fe_strain'] * 1e9:6.3f} {r['contact_pe'] * 1e9:6.3f} "
            f"{r['contact_wb'] * 1e9:6.3f} {r['half_width'] * 1e6:7.2f}"
        )
    out += [
        "",
        "each tooth split into its beam (the FE's tooth clamped across its root; PE: bending "
        "+ shear + axial; WB: the same to the centre line) and its foundation (the FE's "
        "tooth less its beam; PE and WB: Sainsot's), plane stress, model / FE:",
        f"{'position':>9} {'beam1 PE':>8} {'WB':>6} {'beam2 PE':>8} {'WB':>6} {'found1':>7} "
        f"{'found2':>7}",
    ]
    for r in single:
        out.append(
            f"{r['position']:9.4f} {r['beam1_pe'] / r['beam1_fe_stress']:8.3f} "
            f"{r['beam1_wb'] / r['beam1_fe_stress']:6.3f} "
            f"{r['beam2_pe'] / r['beam2_fe_stress']:8.3f} "
            f"{r['beam2_wb'] / r['beam2_fe_stress']:6.3f} "
            f"{r['foundation1_pe'] / r['foundation1_fe_stress']:7.3f} "
            f"{r['foundation2_pe'] / r['foundation2_fe_stress']:7.3f}"
        )
    out += [
        "",
        "mesh stiffness over one period, mean in 1e8 N/m (FE at Gauss points of each zone):",
        f"  FE, pairs coupled through the bodies: stress {mean.fe['stress'] / 1e8:.4f}, "
        f"strain {mean.fe['strain'] / 1e8:.4f}",
        f"  FE, pairs in parallel:                stress {mean.fe_parallel['stress'] / 1e8:.4f},"
        f" strain {mean.fe_parallel['strain'] / 1e8:.4f}",
        f"  potential energy (PE): {mean.pe / 1e8:.4f} (at the same points "
        f"{mean.pe_points / 1e8:.4f})",
        f"  at the operating load (WB): {mean.wb / 1e8:.4f} (at the same points "
        f"{mean.wb_points / 1e8:.4f})",
        "",
        f"convergence at position {study.position:.4f} (single pair), k in 1e8 N/m:",
    ]
    for i, refine in enumerate(study.refines):
        dofs = study.dofs[i]
        out.append(
            f"  sizes / {refine:g}: stress {study.stiffness['stress'][i] / 1e8:.6f}, strain "
            f"{study.stiffness['strain'][i] / 1e8:.6f} ({dofs[0]} + {dofs[1]} unknowns)"
        )
    out.append(
        f"  change: stress {study.change['stress']:.2e}, strain {study.change['strain']:.2e}"
    )
    return out


def convergence_rows(study: ConvergenceStudy) -> list[dict]:
    """The convergence study as CSV rows."""
    return [
        {
            "position": study.position,
            "refine": refine,
            "k_fe_stress": study.stiffness["stress"][i],
            "k_fe_strain": study.stiffness["strain"][i],
            "dofs_pinion": study.dofs[i][0],
            "dofs_gear": study.dofs[i][1],
        }
        for i, refine in enumerate(study.refines)
    ]
