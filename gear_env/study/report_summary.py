"""What ``spurgear reproduce``'s report says: the numbers, the conclusions drawn from them
by code, and their rendering through the template ``templates/report.md``.

:class:`StudySummary` holds the study's results (the rows the report's CSV files hold);
:meth:`StudySummary.conclusions` derives each statement of the summary from them, so a
sentence changes when the numbers do; :meth:`StudySummary.render` fills the template
(package data, :class:`string.Template` placeholders) with the tables and the statements.
What is explanation rather than a finding lives in docs/paper-study.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from string import Template
from typing import Any

from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import DEFAULT_N_HARMONICS
from gear_env.study.paper import MESH_FREQUENCIES, TABLE_2_ERRATA
from gear_env.study.paper_runs import PRESETS
from gear_env.study.report_io import METRICS, md_table

__all__ = ["NEAR_TWO", "REL_EQUAL", "StudySummary", "template"]

#: "Close to 2" in the paper's sense: the sweep points within 0.07 of 2.
NEAR_TWO = 0.07
#: Two stiffness levels closer than this, relative, are the same level (the tables are
#: computed from the same two numbers; 1e-9 is far above their rounding, 1e-16).
REL_EQUAL = 1e-9
#: A harmonic below this fraction of dk has vanished (the computed ones are 1e-16 of dk).
VANISHED = 1e-9
#: The dynamic factor above 2 is the stiffness step if the two agree to this fraction.
STEP_MATCH = 0.01


def template(name: str) -> Template:
    """The report template ``name`` kept as package data (``gear_env/study/templates``)."""
    text = resources.files("gear_env.study").joinpath("templates", name).read_text("utf-8")
    return Template(text)


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}"


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=REL_EQUAL)


@dataclass(frozen=True)
class StudySummary:
    """The results the report states, as computed in one run.

    Attributes
    ----------
    params : GearboxParams
        The paper's gearbox (its k_min and k_max set the rectangular levels).
    duration : float
        Simulated time of each run of the paper's protocol, s.
    transient : list of dict
        The paper's sweep, both presets (``metrics.csv``).
    tables : dict
        The stiffness tables per mesh frequency (``stiffness_*Hz.csv``).
    verdicts : list of dict
        Per (preset, frequency, metric): where it is smallest (``verdicts.csv``).
    fine_best : list of dict
        The fine sweep's extremes per frequency and metric.
    checks : dict
        The physics checks (``summary.json``'s ``checks``).
    metric_figs : list of str
        The per-metric figures' file names.
    natural_frequency : float
        The mesh mode's natural frequency at the first fine contact ratio, Hz.
    grid_eps, grid_f : sequence of float
        The fine sweep's contact ratios and mesh frequencies (Hz).
    geometric_md : str
        The section with the stiffness from the geometry, rendered.
    """

    params: GearboxParams
    duration: float
    transient: list[dict[str, Any]]
    tables: dict[float, list[dict[str, float]]]
    verdicts: list[dict[str, Any]]
    fine_best: list[dict[str, Any]]
    checks: dict[str, Any]
    metric_figs: list[str]
    natural_frequency: float
    grid_eps: Sequence[float]
    grid_f: Sequence[float]
    geometric_md: str = ""

    # ------------------------------------------------------------------ conclusions
    def conclusions(self) -> dict[str, Any]:
        """The statements of the summary, each derived from the numbers.

        Returns
        -------
        dict
            ``n_support`` and ``n_verdicts`` (how many minima lie within
            :data:`NEAR_TWO` of 2); ``model_tables_frequency_free`` (the model's extremes
            are the same at both frequencies) and ``paper_tables_differ`` (the paper's are
            not); ``levels_below_2`` and ``levels_above_2`` (the rectangular extremes are
            k_min..k_max at every contact ratio below 2, k_min + dk..k_min + 2 dk above);
            ``mean_increasing``; ``harmonics_vanish_at_2``; ``dynamic_factor_is_step``
            (the dynamic factor above 2 equals the stiffness step) and its spread.
        """
        p = self.params
        dk = p.k_max - p.k_min
        first, second = (self.tables[f] for f in MESH_FREQUENCIES)
        keys = ("rect_min", "rect_max", "fourier_min", "fourier_max")
        model_same = all(
            _close(a[k], b[k]) for a, b in zip(first, second, strict=True) for k in keys
        )
        paper_differ = any(
            not _close(a[k], b[k])
            for a, b in zip(first, second, strict=True)
            for k in ("paper_min", "paper_max")
        )
        below = [r for r in first if r["contact_ratio"] < 2.0]
        above = [r for r in first if r["contact_ratio"] > 2.0]
        levels_below = all(
            _close(r["rect_min"], p.k_min) and _close(r["rect_max"], p.k_max) for r in below
        )
        levels_above = all(
            _close(r["rect_min"], p.k_min + dk) and _close(r["rect_max"], p.k_min + 2 * dk)
            for r in above
        )
        df = [r["dynamic_factor"] for r in self.transient if r["contact_ratio"] > 2.0]
        median = self.checks["dynamic_factor_above_2"]
        step = self.checks["jump_ratio_above_2"]
        return {
            "n_support": sum(v["supports_near_2"] for v in self.verdicts),
            "n_verdicts": len(self.verdicts),
            "model_tables_frequency_free": model_same,
            "paper_tables_differ": paper_differ,
            "levels_below_2": levels_below and bool(below),
            "levels_above_2": levels_above and bool(above),
            "mean_increasing": bool(self.checks["mean_stiffness_increasing"]),
            "harmonics_vanish_at_2": self.checks["harmonics_at_eps_2_max_over_dk"] < VANISHED,
            "dynamic_factor_spread_above_2": (max(df) - min(df)) / median if df else 0.0,
            "dynamic_factor_is_step": abs(median / step - 1.0) < STEP_MATCH,
        }

    def _summary_md(self, c: dict[str, Any]) -> str:
        ck = self.checks
        lines = [
            f"- Of the {c['n_verdicts']} (preset, frequency, metric) combinations of the "
            f"paper's sweep, {c['n_support']} have their minimum at a contact ratio within "
            f"{NEAR_TWO} of 2 (1.9456, 2.0056 or 2.0656). Per metric below."
        ]
        if c["model_tables_frequency_free"] and c["paper_tables_differ"]:
            lines.append(
                '- The paper\'s Tables 2-3 ("minimum and maximum tooth stiffness") are not '
                "outputs of its own eqs. 17-18: the model's stiffness extremes are the same "
                f"at {MESH_FREQUENCIES[0]:g} and {MESH_FREQUENCIES[1]:g} Hz, while the "
                "paper's tables differ between them."
            )
        else:
            lines.append(
                "- The model's stiffness extremes and the paper's Tables 2-3 "
                + ("both " if not c["model_tables_frequency_free"] else "neither ")
                + "change with the mesh frequency."
            )
        grows = "grows" if c["mean_increasing"] else "does not grow monotonically"
        vanish = (
            "every stiffness harmonic vanishes at eps = 2"
            if c["harmonics_vanish_at_2"]
            else "the stiffness harmonics do not vanish at eps = 2"
        )
        lines.append(
            "- With k_max and k_min held fixed (the paper's assumption), the mean stiffness "
            f"{grows} with the contact ratio and {vanish} (largest of 50: "
            f"{ck['harmonics_at_eps_2_max_over_dk']:.1e} of dk)."
        )
        df = (
            f"- The dynamic factor above eps = 2 is {ck['dynamic_factor_above_2']:.3f} "
            f"(median; the runs there spread by {c['dynamic_factor_spread_above_2']:.1%})"
        )
        if c["dynamic_factor_is_step"]:
            df += (
                ": the force step of the rectangular wave under a held deflection, "
                "(k_min + 2 dk) / (k_min + dk) = "
                f"{ck['jump_ratio_above_2']:.4f} (below 2, likewise k_max / k_min = "
                f"{ck['jump_ratio_below_2']:.3f}). That step belongs to the idealised wave "
                "(docs/paper-study.md): the dynamic factor's verdict is no evidence either way."
            )
        else:
            df += (
                f", not the rectangular wave's force step {ck['jump_ratio_above_2']:.4f}: it "
                "measures the vibration."
            )
        lines.append(df)
        return "\n".join(lines)

    def _extremes_md(self, c: dict[str, Any]) -> str:
        p = self.params
        dk = p.k_max - p.k_min
        text = (
            'The paper reads these tables as "contact ratio close to 2 gives the highest '
            'tooth stiffness". '
        )
        if c["levels_below_2"] and c["levels_above_2"]:
            text += (
                "In this run the rectangular wave spans k_min..k_max "
                f"({p.k_min:.4g}..{p.k_max:.4g} N/m) at every contact ratio below 2 and "
                f"k_min + dk..k_min + 2 dk ({p.k_min + dk:.4g}..{p.k_min + 2 * dk:.4g} N/m) "
                "at every one above: the extremes are set by k_min, k_max and the number of "
                "pairs in contact, and the jump at 2 is the third pair, not an optimum."
            )
        else:
            text += "In this run the rectangular extremes change within a side of eps = 2."
        return text

    # ------------------------------------------------------------------ tables
    def _stiffness_tables_md(self) -> str:
        parts = []
        for number, f in zip((2, 3), MESH_FREQUENCIES, strict=True):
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
                for r in self.tables[f]
            ]
            header = ["CR", "rect min", "rect max", "Fourier min", "Fourier max"]
            header += ["paper min", "paper max", "diff min", "diff max"]
            parts.append(f"### Table {number} analogue, {f:g} Hz (N/m)\n")
            parts.append(md_table(header, rows) + "\n")
            parts.append(f"![Fig. {number + 3} analogue](fig{number + 3}_stiffness_{f:g}Hz.png)\n")
        return "\n".join(parts)

    def _dynamic_tables_md(self) -> str:
        parts = []
        header = ["CR"] + [f"{METRICS[k][0]} [{METRICS[k][1]}]" for k in METRICS]
        for name in PRESETS:
            for f in MESH_FREQUENCIES:
                sel = [
                    r for r in self.transient if r["preset"] == name and r["mesh_frequency"] == f
                ]
                rows = [
                    [f"{r['contact_ratio']:.4f}"] + [_fmt(r[k] * METRICS[k][2]) for k in METRICS]
                    for r in sel
                ]
                parts.append(f"### {name}, {f:g} Hz\n")
                parts.append(md_table(header, rows) + "\n")
        return "\n".join(parts)

    def _verdict_table_md(self) -> str:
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
            for v in self.verdicts
        ]
        header = ["preset", "f_mesh [Hz]", "metric", "minimised at CR"]
        header += ["within 0.5% of the minimum", "maximised at CR"]
        header += ["supports 'CR close to 2 is best'"]
        return md_table(header, rows)

    def _fine_md(self) -> tuple[str, str]:
        e, f = self.grid_eps, self.grid_f
        intro = (
            f"{len(e)} contact ratios from {min(e):g} to {max(e):g} and {len(f)} mesh "
            f"frequencies from {min(f):g} to {max(f):g} Hz, on the periodic steady-state "
            "orbit (found from the exact one-period map, so no transient and no settle "
            "time), balanced load. Dashed lines: mesh frequencies at which a harmonic i f_m "
            "meets the natural frequency f_n of the time-averaged model (the mesh mode, "
            f"f_n = {self.natural_frequency:.0f} Hz at eps = {e[0]:g})."
        )
        rows = [
            [
                f"{b['mesh_frequency']:g}",
                METRICS[b["metric"]][0],
                f"{b['best_contact_ratio']:.4f}",
                _fmt(b["best_value"] * METRICS[b["metric"]][2]),
                f"{b['worst_contact_ratio']:.4f}",
            ]
            for b in self.fine_best
        ]
        header = ["f_mesh [Hz]", "metric", "minimised at CR", "minimum", "maximised at CR"]
        return intro, md_table(header, rows)

    def _checks_md(self) -> str:
        ck = self.checks
        increasing = "yes" if ck["mean_stiffness_increasing"] else "NO"
        return "\n".join(
            [
                "- Harmonics of the rectangular stiffness at eps = 2: largest of 50 is "
                f"{ck['harmonics_at_eps_2_max_over_dk']:.1e} of dk (they vanish at integer "
                "eps).",
                f"- Mean stiffness grows with the contact ratio over the sweep: {increasing} "
                f"({ck['mean_stiffness'][0]:.4g} to {ck['mean_stiffness'][-1]:.4g} N/m).",
                "- Exact propagation against scipy BDF (rtol 1e-8), 0.02 s, eps = 1.6456, "
                f"570 Hz: largest difference {ck['exact_vs_bdf_max_rel_error']:.1e} of "
                "peak-to-peak on y1, DTE and mesh force.",
                "- Energy balance (input work = stored + dissipated - injected at switches), "
                f"undeformed start: residual {ck['energy_residual_rel']:.1e} of the largest "
                "term.",
                "- The paper's 1 s protocol against the periodic steady state, balanced load, "
                f"18 points: largest relative gap {ck['periodic_vs_1s_max_rel_gap']:.1e} on "
                "y1 RMS, DTE peak-to-peak and dynamic factor.",
            ]
        )

    # ------------------------------------------------------------------ the report
    def render(self) -> str:
        """The report's markdown: the template filled with the tables and statements."""
        c = self.conclusions()
        fine_intro, fine_table = self._fine_md()
        geometry = md_table(
            ["CR", "addendum coefficient or why not"],
            [[f"{float(k):.4f}", v] for k, v in self.checks["geometry"].items()],
        )
        return template("report.md").substitute(
            summary=self._summary_md(c),
            duration=f"{self.duration:g}",
            n_harmonics=DEFAULT_N_HARMONICS,
            table_2_errata=", ".join(f"{v:.3g}" for v in TABLE_2_ERRATA.values()),
            stiffness_tables=self._stiffness_tables_md(),
            extremes_reading=self._extremes_md(c),
            dynamic_tables=self._dynamic_tables_md(),
            verdict_table=self._verdict_table_md(),
            metric_figures="\n".join(f"![{fig}]({fig})\n" for fig in self.metric_figs),
            fine_sweep_intro=fine_intro,
            fine_table=fine_table,
            geometric=self.geometric_md,
            checks=self._checks_md(),
            geometry_table=geometry,
        )
