"""Energy balance of a simulation: a conservation check of the model and the propagator.

For M q'' + C(t) q' + K(t) q = f with constant f (deviation coordinates),
E = 1/2 q'^T M q' + 1/2 q^T K(t) q obeys

    E(t) - E(0) = W(t) - D(t) + J(t),

with the input work W = f^T (q(t) - q(0)) (exact for constant torques), the dissipated
energy D = int q'^T C q' dt and the energy the stiffness jumps inject,
J = sum over switches of 1/2 (k+ - k-) delta^2 (the mesh spring changes under a held
deflection). Each term is computed independently from the states: E and W at the
samples, D by Gauss-Legendre quadrature inside every constant-stiffness piece (states
at the nodes from the exact maps), J from the deflection at each breakpoint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import NDArray

from gear_env.dynamics.propagation import period_maps, zoh_map
from gear_env.dynamics.simulation import Simulation
from gear_env.model.gearbox import N_DOF
from gear_env.support.blas import single_thread
from gear_env.support.validation import InputError

__all__ = ["EnergyBalance", "energy_balance"]


@dataclass(frozen=True)
class EnergyBalance:
    """Terms of the energy balance at the samples of a simulation, J.

    Attributes
    ----------
    t : ndarray
        Sample times, s.
    stored : ndarray
        E(t): kinetic plus potential energy of the deviation motion (mesh spring with
        the stiffness just after t).
    input_work : ndarray
        W(t) = f^T (q(t) - q(0)).
    dissipated : ndarray
        D(t), cumulative.
    switching : ndarray
        J(t), cumulative energy injected by stiffness jumps at or before t.
    """

    t: NDArray[np.float64]
    stored: NDArray[np.float64]
    input_work: NDArray[np.float64]
    dissipated: NDArray[np.float64]
    switching: NDArray[np.float64]

    @property
    def residual(self) -> NDArray[np.float64]:
        """E(t) - E(0) - W(t) + D(t) - J(t); zero for an exact solution, J."""
        return self.stored - self.stored[0] - self.input_work + self.dissipated - self.switching

    @property
    def scale(self) -> float:
        """Largest magnitude among the terms, J (to judge the residual against)."""
        terms = (self.stored - self.stored[0], self.input_work, self.dissipated, self.switching)
        return float(max(np.abs(x).max() for x in terms))


def energy_balance(sim: Simulation, n_nodes: int = 12) -> EnergyBalance:
    """Energy balance of a ``method="exact"`` simulation.

    Parameters
    ----------
    sim : Simulation
        Result of :func:`gear_env.simulate` with ``method="exact"`` (the balance uses
        the same piecewise-constant stiffness that was simulated).
    n_nodes : int
        Gauss-Legendre nodes per constant-stiffness piece for the dissipation.

    Returns
    -------
    EnergyBalance
    """
    if sim.method != "exact":
        raise InputError(f"energy_balance needs a method='exact' simulation, got {sim.method!r}")
    with single_thread():
        return _energy_balance(sim, n_nodes)


def _energy_balance(sim: Simulation, n_nodes: int) -> EnergyBalance:
    model = sim.model
    maps = period_maps(
        model,
        sim.mesh,
        sim.mesh_frequency,
        sim.samples_per_mesh,
        sim.solver_options.get("substeps", 1),
    )
    spm = maps.samples_per_period  # the maps' cycle: one period of the mesh model
    u = model.nominal_input
    force = model.force_matrix @ u
    b = model.input_matrix
    x = sim.states
    n_int = x.shape[0] - 1
    j_of = np.arange(n_int) % spm
    xi, w = leggauss(n_nodes)

    node_maps: dict[tuple[float, int], list[tuple[NDArray[np.float64], NDArray[np.float64]]]] = {}
    dissipated = np.zeros(n_int)
    jumps = np.zeros(n_int)  # energy injected inside (t_n, t_n+1]
    first_level = np.empty(spm)
    for j in range(spm):
        pieces = np.flatnonzero(maps.piece_sample == j)
        first_level[j] = maps.levels[pieces[0]]
    for j in range(spm):
        rows = np.flatnonzero(j_of == j)
        if rows.size == 0:
            continue
        xs = x[rows]  # state at each piece start, advanced piece by piece
        for i in np.flatnonzero(maps.piece_sample == j):
            k = maps.levels[i]
            h = (maps.breaks[i + 1] - maps.breaks[i]) / sim.mesh_frequency
            # Pieces of equal stiffness and length share their node maps (as in
            # period_maps, keyed on 1e-12 of a period).
            key = (float(k), round((maps.breaks[i + 1] - maps.breaks[i]) * 1e12))
            if key not in node_maps:
                a = model.state_matrix(k)
                node_maps[key] = [zoh_map(a, b, node) for node in 0.5 * h * (1.0 + xi)]
            for (phi, gamma), weight in zip(node_maps[key], 0.5 * h * w, strict=True):
                dissipated[rows] += weight * model.dissipation_rate(xs @ phi.T + gamma @ u, k)
            xs = xs @ maps.piece_state[i].T + maps.piece_input[i] @ u
            # Jump at the end of the piece, into the next piece (next interval's first).
            nxt = maps.levels[i + 1] if i + 1 < maps.levels.size else maps.levels[0]
            jumps[rows] += 0.5 * (nxt - k) * model.mesh_deflection(xs) ** 2
    k_after = first_level[np.arange(x.shape[0]) % spm]
    zero = np.zeros(1)
    return EnergyBalance(
        t=sim.t,
        stored=model.energy(x, k_after),
        input_work=(x[:, :N_DOF] - x[0, :N_DOF]) @ force,
        dissipated=np.concatenate([zero, np.cumsum(dissipated)]),
        switching=np.concatenate([zero, np.cumsum(jumps)]),
    )
