"""The thin-rim factor on Sainsot's foundation term (gear_env.stiffness.thin_rim) and its
FE calibration (spurgear fe-rim, published in runs/results/fe_rim)."""

import json
from pathlib import Path

import numpy as np
import pytest

from gear_env.cli import main
from gear_env.model.params import GearboxParams
from gear_env.stiffness.loaded_mesh import loaded_pair_compliance, loaded_potential_energy_mesh
from gear_env.stiffness.potential_energy import foundation_lever, tooth_profiles
from gear_env.stiffness.thin_rim import (
    MIN_RIM_RATIO,
    RIM_COEFFICIENTS,
    RIM_REFERENCE_RATIO,
    fit_rim_coefficients,
    rim_factor,
)
from gear_env.study.rim_calibration import MIN_FIT_BACKUP, fit_points
from gear_env.support.validation import InputError

PUBLISHED = Path(__file__).resolve().parents[1] / "runs" / "results" / "fe_rim" / "fe_rim.json"


@pytest.fixture(scope="module")
def published() -> dict:
    return json.loads(PUBLISHED.read_text())


def test_the_factor_is_one_on_solid_bodies_and_falls_to_zero_with_the_rim():
    x = np.linspace(0.05, 0.8, 7)
    theta = 0.0628  # the seed's gear
    assert np.array_equal(rim_factor(RIM_REFERENCE_RATIO, theta, x), np.ones(7))
    assert np.array_equal(rim_factor(5.0, theta, x), np.ones(7))
    ratios = [1.999, 1.8, 1.5, 1.3, 1.15, MIN_RIM_RATIO]
    values = np.array([rim_factor(h, theta, x) for h in ratios])
    assert np.all(np.diff(values, axis=0) < 0)  # thinner is stiffer
    assert np.all(values[0] > 0.998) and np.all(values > 0) and np.all(values < 1)
    # The hyperbola (1 + c) s / (s + c) at s = c is (1 + c) / 2 (17 teeth: c near 0.19).
    c0, c1, c2, c3 = RIM_COEFFICIENTS
    stubby = 0.1772
    c = c0 + c1 * 0.3 + c2 * stubby + c3 * 0.3 * stubby
    at = rim_factor(1.0 + c * (RIM_REFERENCE_RATIO - 1.0), stubby, [0.3])
    assert at[0] == pytest.approx((1.0 + c) / 2.0, rel=1e-12)
    with pytest.raises(InputError, match=r"below 1\.1"):
        rim_factor(1.05, theta, x)
    with pytest.raises(InputError, match="calibration spans"):
        rim_factor(1.5, 0.02, x)  # a slender tooth (about 150 teeth) on a thin body
    assert np.array_equal(rim_factor(2.5, 0.02, x), np.ones(7))  # a solid one is fine


def test_the_fit_recovers_known_coefficients():
    rng = np.random.default_rng(7)
    h = rng.uniform(1.1, 1.99, 60)
    theta = rng.uniform(0.03, 0.18, 60)
    x = rng.uniform(0.05, 0.75, 60)
    truth = (0.07, -0.06, 0.9, -0.4)
    phi = np.array([rim_factor(a, b, [c], truth)[0] for a, b, c in zip(h, theta, x, strict=True)])
    assert np.allclose(fit_rim_coefficients(h, theta, x, phi), truth, rtol=1e-8, atol=1e-10)
    with pytest.raises(InputError, match="r_f / r_bore"):
        fit_rim_coefficients(h + 1.0, theta, x, phi)


def test_the_package_coefficients_are_the_published_fit(published):
    """RIM_COEFFICIENTS are the fit of the published FE run, refitted here from its points."""
    use = [p for p in fit_points(published["points"]) if p["teeth"] in published["teeth"]]
    use = [p for p in use if p["backup_ratio"] >= MIN_FIT_BACKUP]
    cols = [[p[k] for p in use] for k in ("bore_ratio", "root_half_angle", "lever", "factor")]
    refit = fit_rim_coefficients(*cols)
    assert np.allclose(refit, published["coefficients"], rtol=1e-6, atol=1e-9)
    assert np.allclose(RIM_COEFFICIENTS, published["coefficients"], rtol=1e-9, atol=0)
    assert max(published["convergence"].values()) < 0.01


def test_the_fit_holds_on_the_held_out_teeth_and_every_accepted_point(published):
    """On every point the model accepts (backup ratio of at least 1.2) the factor is
    within 3.5 % of the FE's (3.1 % at most, on the 70- and 100-tooth bodies at
    r_f / r_bore = 1.1), and within 3 % on the held-out tooth count (1.4 %)."""
    pts = fit_points(published["points"])
    assert {p["teeth"] for p in pts} >= set(published["held_out"])
    worst = {}
    for p in pts:
        if p["backup_ratio"] < 1.2:
            continue
        model = rim_factor(p["bore_ratio"], p["root_half_angle"], [p["lever"]])[0]
        role = "held" if p["teeth"] in published["held_out"] else "fit"
        worst[role] = max(worst.get(role, 0.0), abs(model / p["factor"] - 1.0))
    assert worst["held"] < 0.03 and worst["fit"] < 0.035, worst


def test_the_loaded_model_uses_the_factor_on_thin_bodies_only():
    """Solid bodies (r_f / r_bore >= 2) keep their curve bit for bit; a thin gear rim's
    foundation term is Sainsot's times the factor, the other terms unchanged."""
    p = GearboxParams.paper()
    gear = tooth_profiles(p)[1]
    thin = p.replace(gear_bore_radius=gear.root_radius / 1.3)
    u = np.linspace(0.05, 1.6, 9)
    solid, slim = loaded_pair_compliance(p, u), loaded_pair_compliance(thin, u)
    for name in ("bending", "shear", "axial"):
        assert np.array_equal(getattr(solid, name), getattr(slim, name))
    assert np.array_equal(solid.foundation[0], slim.foundation[0])  # the pinion is solid
    ratio = slim.foundation[1] / solid.foundation[1]
    # Sainsot's term itself changes with the bore: divide it out with the 1.3 bore's own.
    from gear_env.stiffness.potential_energy import path_of_contact, tooth_compliance

    start, pitch, line = path_of_contact(thin)
    g = tooth_profiles(thin)[1]
    tau = (line - (start + u * pitch)) / g.base_radius
    e, nu, b = thin.youngs_modulus, thin.poisson_ratio, thin.face_width
    sainsot = tooth_compliance(g, tau, e, nu, b, reach="centre_line")["foundation"]
    phi = rim_factor(1.3, g.root_half_angle, foundation_lever(g, tau))
    assert np.allclose(slim.foundation[1], sainsot * phi, rtol=1e-14, atol=0)
    assert np.all(ratio < 1.0)
    assert loaded_potential_energy_mesh(thin).mean > loaded_potential_energy_mesh(p).mean * 0.9


@pytest.mark.slow
def test_fe_rim_command_on_a_small_grid(tmp_path, capsys):
    """spurgear fe-rim on two tooth counts and one held out (coarse mesh): the data, the
    fit and the table are written; a second run into the same folder is refused."""
    out = tmp_path / "rim"
    args = ["fe-rim", "--teeth", "17,28", "--held-out", "50", "--bore-ratios", "2,1.5,1.3"]
    args += ["--fe-refine", "0.5", "--out", str(out)]
    assert main(args) == 0
    data = json.loads((out / "fe_rim.json").read_text())
    assert data["teeth"] == [17, 28] and data["held_out"] == [50]
    assert "--bore-ratios 2.0,1.5,1.3" in data["command"]
    assert len(data["coefficients"]) == 4 and max(data["convergence"].values()) < 0.01
    text = (out / "fe_rim.md").read_text()
    assert "| 50 | held out |" in text and "| 28 | fit |" in text
    capsys.readouterr()
    assert main(args) == 2
    assert "fe-rim" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--teeth", "17,x"], "comma-separated tooth counts"),
        (["--teeth", "10"], "below 12"),
        (["--bore-ratios", "1.5,1.2"], "start at 2.0"),
        (["--bore-ratios", "2,1.05"], "at or above 1.1"),
        (["--teeth", "28", "--held-out", "28"], "both fitted and held out"),
    ],
)
def test_fe_rim_refuses_bad_requests_before_any_work(tmp_path, capsys, extra, message):
    pytest.importorskip("skfem")
    out = tmp_path / "rim"
    assert main(["fe-rim", *extra, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_the_published_table_is_the_published_datas(published):
    """runs/results/fe_rim/fe_rim.md is rim_lines of its fe_rim.json, line for line."""
    from gear_env.study.rim_calibration import rim_lines

    text = (PUBLISHED.parent / "fe_rim.md").read_text()
    assert text == "\n".join(rim_lines(published)) + "\n"
