"""spurgear reproduce: sections, tables, stated physics, determinism, atomic output."""

import csv
import json

import numpy as np
import pytest

from gear_env import GearboxParams, mesh_stiffness_model
from gear_env.cli import main
from gear_env.study.paper import CONTACT_RATIOS, TABLE_2, TABLE_3
from gear_env.study.paper_runs import natural_frequencies, stiffness_table
from gear_env.study.report import FINE_CONTACT_RATIOS, FINE_MESH_FREQUENCIES, reproduce

SMALL = dict(
    duration=0.05,
    fine_contact_ratios=[1.6456, 1.8, 2.0, 2.1256],
    fine_mesh_frequencies=[400.0, 570.0, 833.0],
    geometric_points=4,
)

SECTIONS = [
    "## Summary",
    "## Setup",
    "## Fig. 2 and Fig. 3 analogues",
    "## Fig. 4 analogue",
    "## Tables 2 and 3 analogues",
    "### Table 2 analogue, 570 Hz",
    "### Table 3 analogue, 833 Hz",
    "## What the paper should have measured",
    "### Verdict per metric",
    "## Finer sweep and speed sweep",
    "## With stiffness from the geometry",
    "## Physics checks (computed in this run)",
    "## The paper's errata, as applied here",
]


@pytest.fixture(scope="session")
def run(build_once):
    """The small report, built once per test session (xdist workers share it; read only)."""
    return build_once("report_run", lambda out: reproduce(out, jobs=2, quiet=True, **SMALL))


def _rows(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_report_has_every_section_and_figure(run):
    text = (run / "report.md").read_text()
    for heading in SECTIONS:
        assert heading in text, heading
    for fig in (
        "fig2_y1_time",
        "fig3_y1_psd",
        "fig4_stiffness_time",
        "fig5_stiffness_570Hz",
        "fig6_stiffness_833Hz",
        "fig_heatmap_dynamic_factor",
        "fig_fine_sweep",
        "metric_dynamic_factor",
        "metric_y1_rms",
        "metric_y1_h5",
        "geometric_stiffness",
        "geometric_dynamics",
        "geometric_faults",
    ):
        assert f"({fig}.png)" in text, fig
        assert (run / f"{fig}.png").stat().st_size > 5_000, fig
    assert "9.95e+09" in text  # the Table 2 erratum is named


def test_tables_carry_the_seeds_numbers_and_closed_forms(run):
    p = GearboxParams.paper()
    for f, table in ((570, TABLE_2), (833, TABLE_3)):
        rows = _rows(run / f"stiffness_{f}Hz.csv")
        assert [float(r["contact_ratio"]) for r in rows] == list(CONTACT_RATIOS)
        for r in rows:
            eps = float(r["contact_ratio"])
            assert (float(r["paper_min"]), float(r["paper_max"])) == table[eps]
            lo, hi = (p.k_min, p.k_max) if eps < 2 else (p.k_max, 2 * p.k_max - p.k_min)
            assert float(r["rect_min"]) == pytest.approx(lo, rel=1e-12)
            assert float(r["rect_max"]) == pytest.approx(hi, rel=1e-12)
            assert float(r["mean"]) == pytest.approx(p.k_min + (eps - 1) * (p.k_max - p.k_min))
            # Gibbs: where both zones are resolved, the truncated series overshoots.
            if 0.1 < eps % 1 < 0.9:
                assert float(r["fourier_max"]) > float(r["rect_max"])
                assert float(r["fourier_min"]) < float(r["rect_min"])
            d = (float(r["paper_max"]) - float(r["fourier_max"])) / float(r["fourier_max"])
            assert float(r["rel_diff_max"]) == pytest.approx(d)


def test_stiffness_table_does_not_depend_on_frequency():
    p = GearboxParams.paper()
    a = stiffness_table(p, CONTACT_RATIOS, 570.0)
    b = stiffness_table(p, CONTACT_RATIOS, 833.0)
    for ra, rb in zip(a, b, strict=True):
        for key in ("rect_min", "rect_max", "fourier_min", "fourier_max", "mean"):
            assert ra[key] == rb[key]


def test_stated_physics_checks_hold(run):
    summary = json.loads((run / "summary.json").read_text())
    checks = summary["checks"]
    assert checks["harmonics_at_eps_2_max_over_dk"] < 1e-12
    assert checks["mean_stiffness_increasing"] is True
    assert np.all(np.diff(checks["mean_stiffness"]) > 0)
    assert checks["exact_vs_bdf_max_rel_error"] < 1e-6
    assert checks["energy_residual_rel"] < 1e-6
    assert checks["periodic_vs_1s_max_rel_gap"] < 1e-6
    p = GearboxParams.paper()
    dk = p.k_max - p.k_min
    assert checks["jump_ratio_above_2"] == pytest.approx((p.k_min + 2 * dk) / (p.k_min + dk))
    assert checks["jump_ratio_below_2"] == pytest.approx(p.k_max / p.k_min)
    text = (run / "report.md").read_text()
    assert "they vanish at integer eps" in text
    assert "Mean stiffness grows with the contact ratio over the sweep: yes" in text


def test_verdicts_cover_every_metric_and_agree_with_the_numbers(run):
    metrics = _rows(run / "metrics.csv")
    verdicts = _rows(run / "verdicts.csv")
    assert len(metrics) == 2 * 2 * 9 and len(verdicts) == 2 * 2 * 9
    for v in verdicts:
        sel = [
            m
            for m in metrics
            if m["preset"] == v["preset"] and m["mesh_frequency"] == v["mesh_frequency"]
        ]
        best = min(sel, key=lambda m: float(m[v["metric"]]))
        assert best["contact_ratio"] == v["best_contact_ratio"]
        near = abs(float(v["best_contact_ratio"]) - 2) < 0.07
        assert v["supports_near_2"] == str(near)


def test_fine_sweep_grid_and_natural_frequencies(run):
    rows = _rows(run / "fine_sweep.csv")
    assert len(rows) == 4 * 3
    # The dynamic factor is 1 at integer eps: constant stiffness, no excitation.
    at2 = [float(r["dynamic_factor"]) for r in rows if float(r["contact_ratio"]) == 2.0]
    np.testing.assert_allclose(at2, 1.0, atol=1e-9)
    fn = natural_frequencies(GearboxParams.paper().balanced(), 1.6456)
    assert fn.size == 1 and 3000 < fn[0] < 4500
    # The defaults meet the issue: >= 100 contact ratios, 200..2000 Hz.
    assert len(FINE_CONTACT_RATIOS) >= 100
    assert min(FINE_MESH_FREQUENCIES) == 200 and max(FINE_MESH_FREQUENCIES) == 2000


def test_reruns_are_identical_to_the_last_digit(run, tmp_path):
    again = reproduce(tmp_path / "again", jobs=1, quiet=True, **SMALL)
    for path in sorted(run.iterdir()):
        assert (again / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.e2e
@pytest.mark.xdist_group("ray")
def test_reproduce_on_ray_is_byte_identical(run, ray_instance, tmp_path):
    on_ray = reproduce(tmp_path / "ray", quiet=True, executor="ray", **SMALL)
    assert sorted(p.name for p in on_ray.iterdir()) == sorted(p.name for p in run.iterdir())
    for path in sorted(run.iterdir()):
        assert (on_ray / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.slow  # three small reproduce runs; tests/test_reliability.py covers the rules fast
def test_existing_output_is_refused_or_replaced_whole(run, tmp_path, capsys):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(FileExistsError):
        reproduce(out, quiet=True, **SMALL)
    assert (out / "old.txt").exists()
    args = ["reproduce", "--out", str(out), "--duration", "0.05", "--quiet"]
    assert main(args) == 2
    assert "exists" in capsys.readouterr().err
    # --force replaces only a completed run of this command, never a user's folder.
    with pytest.raises(FileExistsError, match="not a completed `spurgear reproduce` run"):
        reproduce(out, quiet=True, force=True, **SMALL)
    assert (out / "old.txt").read_text() == "old"
    (out / "old.txt").unlink()
    out.rmdir()
    reproduce(out, quiet=True, **SMALL)
    (out / "extra.txt").write_text("written into a completed run")
    reproduce(out, quiet=True, force=True, **SMALL)
    assert not (out / "extra.txt").exists() and (out / "report.md").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="duration must be positive"):
        reproduce(tmp_path / "x", duration=0.0)
    with pytest.raises(ValueError, match="jobs must be at least 1"):
        reproduce(tmp_path / "x", jobs=0)
    with pytest.raises(ValueError, match="must include the paper's frequencies"):
        reproduce(tmp_path / "x", fine_mesh_frequencies=[500.0])
    assert not (tmp_path / "x").exists()


def test_harmonics_of_the_rectangular_wave_vanish_at_integer_contact_ratio():
    p = GearboxParams.paper()
    for eps in (1.0, 2.0, 3.0):
        k = mesh_stiffness_model(p, eps)
        assert k.harmonic_amplitudes(30).max() < 1e-12 * k.delta_k


def test_geometric_section_is_consistent(run):
    summary = json.loads((run / "summary.json").read_text())["geometric"]
    # The generated teeth stop where the pinion's undercut meets its active flank; the
    # radial flank of the old model at tip interference.
    assert summary["unreachable_seed_contact_ratios"] == [2.0056, 2.0656, 2.1256]
    assert summary["reachable_contact_ratio"] == pytest.approx(1.9516, abs=1e-4)
    assert summary["tip_interference_contact_ratio"] == pytest.approx(2.0567, abs=1e-4)
    for name, n_reachable in (("geometric_stiffness", 6), ("geometric_stiffness_radial", 7)):
        stiffness = _rows(run / f"{name}.csv")
        eps = [float(r["contact_ratio"]) for r in stiffness]
        # 4 sweep points (from the geometry's own 1.645626) and the paper's reachable ones.
        assert len(eps) == 4 + n_reachable and eps == sorted(eps)
        means = [float(r["k_mean"]) for r in stiffness]
        pair_max = [float(r["pair_k_max"]) for r in stiffness]
        # Longer teeth: every single pair softer ...
        assert np.all(np.diff(pair_max) < 0)
        if name == "geometric_stiffness":
            # ... but the mean of the generated teeth stays within 1.5 % (more pairs).
            assert np.all(np.abs(np.array(means) / means[0] - 1.0) < 0.015)
        else:
            # ... and with the radial flank the mean falls.
            assert np.all(np.diff(means) < 0)
        for r in stiffness:
            assert float(r["k_min"]) < float(r["k_mean"]) < float(r["k_max"])
            assert float(r["dedendum_coefficient"]) == pytest.approx(
                float(r["addendum_coefficient"]) + 0.25
            )
    iso = summary["iso_6336"]
    generated, radial = iso["rows"]
    assert generated["mean"] == pytest.approx(3.010e8, rel=1e-3)
    assert radial["mean"] == pytest.approx(2.484e8, rel=1e-3)  # the old model, unchanged
    assert generated["mean_ratio"] == pytest.approx(generated["mean"] / iso["iso_mesh"])
    assert generated["single_level"] < generated["mean"] < generated["double_level"]
    stiffness = _rows(run / "geometric_stiffness.csv")
    eps = [float(r["contact_ratio"]) for r in stiffness]
    sweep = _rows(run / "geometric_sweep.csv")
    assert len(sweep) == 2 * len(eps)
    faults = summary["faults"]
    assert faults["healthy"]["upper"] < 1e-9 and faults["healthy"]["lower"] < 1e-9
    for name in ("2 mm root crack", "2 x 4 mm spall"):
        assert faults[name]["upper"] > 1e-3 and faults[name]["lower"] > 1e-3
        assert faults[name]["k_min"] < faults["healthy"]["k_min"]
    for m in summary["extremes"]:
        sel = [
            float(r[m["metric"]])
            for r in sweep
            if float(r["mesh_frequency"]) == m["mesh_frequency"]
        ]
        assert m["best_value"] == pytest.approx(min(sel), rel=1e-12)


def _summary(**changes):
    """A StudySummary of the paper's stiffness tables with made-up dynamics."""
    from gear_env.study.paper_runs import preset
    from gear_env.study.report_summary import StudySummary

    params = preset("paper")
    tables = {f: stiffness_table(params, CONTACT_RATIOS, f) for f in (570.0, 833.0)}
    k_lo = mesh_stiffness_model(params, 2.5).levels
    checks = {
        "dynamic_factor_above_2": float(k_lo[0] / k_lo[1]),
        "jump_ratio_above_2": float(k_lo[0] / k_lo[1]),
        "jump_ratio_below_2": params.k_max / params.k_min,
        "harmonics_at_eps_2_max_over_dk": 0.0,
        "mean_stiffness_increasing": True,
        "mean_stiffness": [1.0, 2.0],
        "exact_vs_bdf_max_rel_error": 1e-9,
        "energy_residual_rel": 1e-9,
        "periodic_vs_1s_max_rel_gap": 1e-3,
        "geometry": {"1.6456": "h_a = 1.0000"},
    }
    transient = [
        {"preset": "balanced", "mesh_frequency": 570.0, "contact_ratio": e, "dynamic_factor": 1.4}
        for e in CONTACT_RATIOS
    ]
    fields = dict(
        params=params,
        duration=1.0,
        transient=transient,
        tables=tables,
        verdicts=[{"supports_near_2": True}, {"supports_near_2": False}],
        fine_best=[],
        checks=checks,
        metric_figs=[],
        natural_frequency=3700.0,
        grid_eps=[1.6456, 2.0],
        grid_f=[570.0, 833.0],
    )
    fields.update(changes)
    return StudySummary(**fields)


def test_the_summary_states_what_the_numbers_say():
    c = _summary().conclusions()
    assert c["n_support"] == 1 and c["n_verdicts"] == 2
    assert c["model_tables_frequency_free"] and c["paper_tables_differ"]
    assert c["levels_below_2"] and c["levels_above_2"]
    assert c["harmonics_vanish_at_2"] and c["dynamic_factor_is_step"]
    # other numbers, other statements
    base = _summary()
    shifted = {570.0: base.tables[570.0], 833.0: [dict(r) for r in base.tables[833.0]]}
    shifted[833.0][0]["rect_max"] *= 1.01
    other = _summary(
        tables=shifted,
        checks={**base.checks, "dynamic_factor_above_2": 2.5, "mean_stiffness_increasing": False},
    )
    c = other.conclusions()
    assert not c["model_tables_frequency_free"] and not c["dynamic_factor_is_step"]
    text = other._summary_md(c)
    assert "are not outputs of its own eqs. 17-18" not in text
    assert "does not grow monotonically" in text and "it measures the vibration" in text
    assert "are not outputs of its own eqs. 17-18" in base._summary_md(base.conclusions())
    # the template is package data, filled without a placeholder left
    rendered = _summary(transient=[], verdicts=[]).render()
    assert "$" not in rendered and rendered.startswith("# The paper's contact-ratio study")
