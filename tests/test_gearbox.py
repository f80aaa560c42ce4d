"""The 6-DOF model: symmetry, the rigid-body mode, static closed forms, eqs. 1-16."""

import numpy as np
import pytest

from gear_env import GearboxModel

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

K_TEST = [5.677e8, 8.0e8, 1.0368e9]


@pytest.mark.parametrize("k", K_TEST)
def test_matrices_are_symmetric_and_positive(balanced, k):
    m = GearboxModel(balanced)
    for mat in (m.mass_matrix, m.stiffness_matrix(k), m.damping_matrix(k)):
        np.testing.assert_array_equal(mat, mat.T)
        assert np.all(np.linalg.eigvalsh(mat) > -1e-6 * np.abs(mat).max())


def test_rigid_body_mode_is_the_null_space(balanced):
    m = GearboxModel(balanced)
    r = m.rigid_body_mode
    for k in K_TEST:
        np.testing.assert_allclose(m.stiffness_matrix(k) @ r, 0, atol=1e-9 * k)
        np.testing.assert_allclose(m.damping_matrix(k) @ r, 0, atol=1e-9)
        # Exactly one zero eigenvalue of K: no other mechanism.
        w = np.linalg.eigvalsh(m.stiffness_matrix(k))
        assert np.sum(np.abs(w) < 1e-6) == 1


def _equations_1_to_16(p, k, x, u):
    """Accelerations from the paper's eqs. 1-16 written out, eq. 2 with its sign fixed."""
    y1, y2, thm, th1, th2, thb, dy1, dy2, dthm, dth1, dth2, dthb = x
    m1, m2 = u
    rb1, rb2 = p.base_radius_pinion, p.base_radius_gear
    ct = p.mesh_damping_factor * k
    fk = k * (rb1 * th1 - rb2 * th2 - y1 + y2)  # eq. 7
    fc = ct * (rb1 * dth1 - rb2 * dth2 - dy1 + dy2)  # eq. 8
    fu, fuc = p.bearing_stiffness * y1, p.bearing_damping * dy1  # eqs. 9-10
    fl, flc = p.bearing_stiffness * y2, p.bearing_damping * dy2  # eqs. 11-12
    mpk, mpc = p.coupling_stiffness * (thm - th1), p.coupling_damping * (dthm - dth1)
    mgk, mgc = p.coupling_stiffness * (th2 - thb), p.coupling_damping * (dth2 - dthb)
    return np.array(
        [
            (fk + fc - fu - fuc) / p.pinion_mass,  # eq. 1
            (-(fk + fc) - fl - flc) / p.gear_mass,  # eq. 2, sign fixed
            (m1 - mpk - mpc) / p.motor_inertia,  # eq. 5
            (mpk + mpc - rb1 * (fk + fc)) / p.pinion_inertia,  # eq. 3
            (rb2 * (fk + fc) - mgk - mgc) / p.gear_inertia,  # eq. 4
            (-m2 + mgk + mgc) / p.load_inertia,  # eq. 6
        ]
    )


def test_state_space_reproduces_equations_1_to_16(paper):
    m = GearboxModel(paper)
    rng = np.random.default_rng(0)
    scale = np.array([1e-6, 1e-6, 1e-4, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-1, 1e-1, 1e-1, 1e-1])
    for k in K_TEST:
        for _ in range(5):
            x = rng.standard_normal(12) * scale
            u = rng.uniform(1, 50, 2)
            xdot = m.state_matrix(k) @ x + m.input_matrix @ u
            np.testing.assert_allclose(xdot[:6], x[6:], rtol=1e-15)
            expected = _equations_1_to_16(paper, k, x, u)
            np.testing.assert_allclose(
                xdot[6:], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max()
            )


def test_static_preload_matches_closed_forms(balanced):
    p, m = balanced, GearboxModel(balanced)
    k = 8.0e8
    x = m.static_state(k)
    w = p.motor_torque / p.base_radius_pinion  # transmitted load, N
    y1, y2, thm, th1, th2, thb = x[:6]
    assert y1 == pytest.approx(w / p.bearing_stiffness, rel=1e-10)
    assert y2 == pytest.approx(-w / p.bearing_stiffness, rel=1e-10)
    assert m.mesh_deflection(x) == pytest.approx(w / k, rel=1e-9)
    assert thm - th1 == pytest.approx(p.motor_torque / p.coupling_stiffness, rel=1e-10)
    assert th2 - thb == pytest.approx(p.load_torque / p.coupling_stiffness, rel=1e-10)
    assert m.mesh_force(x, k) == pytest.approx(w, rel=1e-9)
    np.testing.assert_array_equal(x[6:], 0.0)
    # Gauge: no rigid rotation in the preload.
    assert m.rigid_body_mode @ m.mass_matrix @ x[:6] == pytest.approx(0.0, abs=1e-18)
    # It is an equilibrium: A x + B u = 0.
    xdot = m.state_matrix(k) @ x + m.input_matrix @ m.nominal_input
    np.testing.assert_allclose(xdot, 0.0, atol=1e-9)
    assert m.rigid_body_acceleration == pytest.approx(0.0, abs=1e-9)


def test_unbalanced_train_accelerates_rigidly(paper):
    p, m = paper, GearboxModel(paper)
    ratio = p.base_radius_pinion / p.base_radius_gear
    j_eq = p.motor_inertia + p.pinion_inertia + (p.gear_inertia + p.load_inertia) * ratio**2
    a = (p.motor_torque - p.load_torque * ratio) / j_eq
    assert m.rigid_body_acceleration == pytest.approx(a, rel=1e-12)
    assert a == pytest.approx(-1350.5, abs=0.1)
    # The nominal 30 Hz input would stop in about 0.14 s.
    assert 2 * np.pi * 30 / -a == pytest.approx(0.1396, abs=1e-3)
    x = m.static_state(8e8)
    xdot = m.state_matrix(8e8) @ x + m.input_matrix @ m.nominal_input
    np.testing.assert_allclose(xdot[:6], 0.0)
    np.testing.assert_allclose(xdot[6:], a * m.rigid_body_mode, rtol=1e-9, atol=1e-6)


def test_energy_of_state(balanced):
    m = GearboxModel(balanced)
    x = np.zeros(12)
    x[6] = 2.0  # pinion lateral speed, m/s
    assert m.energy(x, 8e8) == pytest.approx(0.5 * balanced.pinion_mass * 4.0)
    x = np.zeros(12)
    x[0] = 1e-6
    assert m.energy(x, 8e8) == pytest.approx(0.5 * (balanced.bearing_stiffness + 8e8) * 1e-12)


def test_state_matrix_is_affine_in_the_stiffness(paper):
    m = GearboxModel(paper)
    a0, a1 = m.state_matrix_parts
    for k in K_TEST:
        np.testing.assert_array_equal(m.state_matrix(k), a0 + k * a1)
    # A1 carries the mesh damping exactly: mu e e^T / m on the pinion's lateral entry.
    assert a1[6, 6] == pytest.approx(-paper.mesh_damping_factor / paper.pinion_mass, rel=1e-15)


def test_energy_and_dissipation_equal_their_quadratic_forms(paper):
    m = GearboxModel(paper)
    rng = np.random.default_rng(1)
    for k in K_TEST:
        x = rng.standard_normal(12) * 1e-3
        q, v = x[:6], x[6:]
        e = 0.5 * v @ m.mass_matrix @ v + 0.5 * q @ m.stiffness_matrix(k) @ q
        assert m.energy(x, k) == pytest.approx(e, rel=1e-10)
        assert m.dissipation_rate(x, k) == pytest.approx(v @ m.damping_matrix(k) @ v, rel=1e-10)


def test_load_damping_settles_the_train_at_a_speed(paper):
    p = paper.replace(load_damping=2.0)
    m = GearboxModel(p)
    ratio = p.base_radius_pinion / p.base_radius_gear
    w = (p.motor_torque - p.load_torque * ratio) / (2.0 * ratio**2)
    assert m.rigid_body_speed == pytest.approx(w, rel=1e-12)
    assert m.rigid_body_acceleration == 0.0
    x = m.static_state(8e8)
    np.testing.assert_allclose(x[6:], w * m.rigid_body_mode, rtol=1e-12)
    # A steady motion: accelerations vanish, positions drift at the speed deviation.
    xdot = m.state_matrix(8e8) @ x + m.input_matrix @ m.nominal_input
    np.testing.assert_allclose(xdot[6:], 0.0, atol=1e-4)  # terms ~1e10: rounding
    np.testing.assert_allclose(xdot[:6], w * m.rigid_body_mode, rtol=1e-12)
    assert m.dissipation_rate(x, 8e8) == pytest.approx(2.0 * (w * ratio) ** 2, rel=1e-9)


def test_load_damping_is_validated(paper):
    with pytest.raises(ValueError, match="load_damping must be non-negative"):
        paper.replace(load_damping=-1.0)
    assert paper.replace(load_damping=0.0) == paper
