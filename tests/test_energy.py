"""Energy balance: input work = stored + dissipated - injected by stiffness jumps."""

import numpy as np
import pytest

from gear_env import simulate
from gear_env.dynamics.energy import energy_balance

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

# Residual bound, relative to the largest term. The four terms are computed separately
# from the states; 12-node Gauss quadrature makes the dissipation exact to ~1e-12, so
# the residual measures the state error of the propagator (~1e-8 of the dynamic
# amplitude, as against Radau). 1e-6 leaves a 10x margin over the worst case seen.
TOL = 1e-6


@pytest.mark.parametrize("eps", [1.6456, 1.5, 2.0656])
@pytest.mark.parametrize("start", ["static", "undeformed"])
@pytest.mark.parametrize("preset", ["paper", "balanced"])
def test_energy_balance_closes(request, preset, start, eps):
    p = request.getfixturevalue(preset)
    x0 = "static" if start == "static" else np.zeros(12)
    sim = simulate(p, contact_ratio=eps, duration=0.03, initial_state=x0)
    eb = energy_balance(sim)
    assert np.abs(eb.residual).max() < TOL * eb.scale
    # Every term is alive: the check is not trivially zero.
    assert eb.dissipated[-1] > 0.0
    assert eb.switching[-1] != 0.0
    assert np.all(np.diff(eb.dissipated) >= 0)


def test_energy_balance_with_a_smooth_stiffness(balanced):
    sim = simulate(
        balanced, contact_ratio=1.7, mesh="fourier", n_harmonics=5, duration=0.01, substeps=4
    )
    eb = energy_balance(sim, n_nodes=6)
    assert np.abs(eb.residual).max() < TOL * eb.scale


def test_energy_balance_with_the_geometric_stiffness_and_a_cracked_tooth(balanced):
    # Conservation over a pinion revolution and more (19 mesh periods of the faulted
    # model, 0.04 s), from an undeformed start: every stiffness step is accounted for.
    from gear_env.stiffness.faults import RootCrack

    sim = simulate(
        balanced,
        mesh="potential_energy",
        fault=RootCrack(2e-3),
        duration=0.04,
        substeps=2,
        initial_state=np.zeros(12),
    )
    assert sim.mesh.period == 19
    eb = energy_balance(sim, n_nodes=6)
    assert np.abs(eb.residual).max() < TOL * eb.scale
    assert eb.switching[-1] != 0.0 and eb.dissipated[-1] > 0.0


def test_constant_stiffness_injects_nothing(balanced):
    sim = simulate(balanced, contact_ratio=2.0, duration=0.01, initial_state=np.zeros(12))
    eb = energy_balance(sim)
    np.testing.assert_array_equal(eb.switching, 0.0)
    assert np.abs(eb.residual).max() < TOL * eb.scale


def test_a_wrong_model_breaks_the_balance(balanced, monkeypatch):
    # The paper's eq. 2 as printed (m2 y2'' = +(Fk + Fc) - ...) makes the mesh coupling
    # non-symmetric; the energy balance must catch it.
    from gear_env.model.gearbox import GearboxModel

    sim = simulate(balanced, contact_ratio=1.6456, duration=0.01, initial_state=np.zeros(12))
    good = energy_balance(sim)
    parts = GearboxModel(balanced).state_matrix_parts
    a0, a1 = parts[0].copy(), parts[1].copy()
    a1[7] *= -1.0  # y2 acceleration row of the mesh part: the printed sign
    from gear_env.dynamics import propagation

    propagation.period_maps.cache_clear()
    monkeypatch.setattr(GearboxModel, "state_matrix", lambda self, k: a0 + k * a1)
    bad = energy_balance(
        simulate(balanced, contact_ratio=1.6456, duration=0.01, initial_state=np.zeros(12))
    )
    propagation.period_maps.cache_clear()
    assert np.abs(good.residual).max() < TOL * good.scale
    assert np.abs(bad.residual).max() > 1e3 * TOL * bad.scale


def test_energy_balance_needs_the_exact_method(balanced):
    sim = simulate(balanced, contact_ratio=1.6456, duration=0.002, method="radau")
    with pytest.raises(ValueError, match="method='exact'"):
        energy_balance(sim)
