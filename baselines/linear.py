"""The time-averaged gearbox as a python-control state-space system, and its modes.

Built from the same :class:`gear_env.GearboxModel` matrices as the simulator: the mesh
stiffness is replaced by its mean k_m (the linear time-invariant "averaged" model).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from gear_env.model.gearbox import (
    DOF_NAMES,
    N_DOF,
    STATE_NAMES,
    TH_B,
    TH_M,
    GearboxModel,
    is_oscillatory,
)
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import mesh_stiffness_model
from gear_env.support.validation import InputError

__all__ = ["INPUTS", "OUTPUTS", "ModalAnalysis", "averaged_system", "modal_analysis"]

#: Inputs of the averaged model: torque deviations (N m) and a stiffness variation (N/m).
INPUTS = ("motor_torque", "load_torque", "stiffness_variation")
#: Outputs of the averaged model, deviations from the static state.
OUTPUTS = ("y1", "y2", "dte", "mesh_force", "motor_speed", "load_speed")


def averaged_system(
    params: GearboxParams, contact_ratio: float, mean_stiffness: float | None = None
) -> control.StateSpace:
    """The mean-stiffness model about the static state, as a ``control.ss`` system.

    States: :data:`gear_env.model.gearbox.STATE_NAMES` (deviations from the static state).
    Inputs: motor torque correction and load torque deviation (N m; the load torque
    resists), and ``stiffness_variation`` dk(t) (N/m): the mesh excitation linearised
    about the static deflection delta_s, a generalised force -e dk delta_s.
    Outputs: y1, y2 (m), DTE (m), dynamic mesh force k_m (delta + mu delta') (N), motor
    and load speed deviations (rad/s).

    Parameters
    ----------
    params : GearboxParams
    contact_ratio : float
        Sets the mean stiffness k_m = k_min + (eps - 1) dk of the rectangular wave.
    mean_stiffness : float, optional
        k_m of another mesh model (N/m), for example the potential-energy stiffness of
        the geometry; overrides the rectangular wave's.
    """
    model = GearboxModel(params)
    if mean_stiffness is None:
        k_m = mesh_stiffness_model(params, contact_ratio).mean
    else:
        k_m = float(mean_stiffness)
        if not (np.isfinite(k_m) and k_m > 0):
            raise InputError(f"mean_stiffness must be a positive finite number, got {k_m!r}")
    a = model.state_matrix(k_m)
    delta_s = model.mesh_deflection(model.static_state(k_m))
    minv = np.diag(1.0 / np.diag(model.mass_matrix))
    b = np.zeros((2 * N_DOF, 3))
    b[:, :2] = model.input_matrix
    b[N_DOF:, 2] = -minv @ model.mesh_vector * delta_s
    e = model.mesh_vector
    mu = params.mesh_damping_factor
    c = np.zeros((len(OUTPUTS), 2 * N_DOF))
    c[0, 0] = 1.0
    c[1, 1] = 1.0
    c[2, :N_DOF] = e
    c[3, :N_DOF], c[3, N_DOF:] = k_m * e, mu * k_m * e
    c[4, N_DOF + TH_M] = 1.0
    c[5, N_DOF + TH_B] = 1.0
    d = np.zeros((len(OUTPUTS), 3))
    d[3, 2] = delta_s  # the force dk delta_s passes straight to the mesh force
    return control.ss(
        a,
        b,
        c,
        d,
        states=list(STATE_NAMES),
        inputs=list(INPUTS),
        outputs=list(OUTPUTS),
        name="gearbox_averaged",
    )


@dataclass(frozen=True)
class ModalAnalysis:
    """Modes of the averaged model.

    Attributes
    ----------
    natural_frequency : ndarray
        Undamped natural frequencies |lambda| / 2 pi, Hz (``control.damp``), one per
        pole, sorted; a complex pair appears twice, as in ``control.damp``.
    damping_ratio : ndarray
        -Re(lambda) / |lambda|.
    poles : ndarray
        Eigenvalues of A, 1/s.
    shapes : ndarray, shape (6, n)
        Position part of each eigenvector, normalised to unit largest entry.
    kind : list of str
        ``"rigid-body"`` (the train turning as a whole), ``"oscillatory"`` or
        ``"overdamped"`` per pole.
    masses : ndarray, shape (6,)
        Diagonal of M (kg, kg m^2), to weigh the shapes by kinetic energy.
    """

    natural_frequency: NDArray[np.float64]
    damping_ratio: NDArray[np.float64]
    poles: NDArray[np.complex128]
    shapes: NDArray[np.complex128]
    kind: list[str]
    masses: NDArray[np.float64]

    def table(self) -> list[dict[str, object]]:
        """One row per mode (complex pairs once): frequency, damping, kind, dominant DOF."""
        rows = []
        for i, lam in enumerate(self.poles):
            if lam.imag < 0:
                continue
            # Dominant DOF by modal kinetic energy (metres and radians do not compare).
            energy = np.abs(self.shapes[:, i]) ** 2 * self.masses
            rows.append(
                {
                    "natural_frequency_hz": float(self.natural_frequency[i]),
                    "damped_frequency_hz": float(abs(lam.imag) / (2 * np.pi)),
                    "damping_ratio": float(self.damping_ratio[i]),
                    "pole": complex(lam),
                    "kind": self.kind[i],
                    "dominant_dof": DOF_NAMES[int(np.argmax(energy))],
                }
            )
        return rows

    def plot_shapes(self, ax=None):
        """Bar plot of the oscillatory and rigid-body mode shapes; returns the axis."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        picks = [
            i for i, k in enumerate(self.kind) if k != "overdamped" and self.poles[i].imag >= 0
        ]
        width = 0.8 / max(len(picks), 1)
        x = np.arange(N_DOF)
        for n, i in enumerate(picks):
            label = f"{self.kind[i]}, {self.natural_frequency[i]:.0f} Hz"
            ax.bar(x + n * width, np.real(self.shapes[:, i]), width, label=label)
        ax.set_xticks(x + 0.4 - width / 2, DOF_NAMES)
        ax.set_ylabel("mode shape (real part, unit peak) [-]")
        ax.legend()
        return ax


def modal_analysis(params: GearboxParams, contact_ratio: float) -> ModalAnalysis:
    """Poles, natural frequencies, damping ratios and shapes of the averaged model.

    The rigid-body mode (the train turning as a whole: a double zero pole, or a zero and
    a real pole with load damping) is identified by its shape being the rigid rotation
    r, not reported as a vibration mode.
    """
    sys = averaged_system(params, contact_ratio)
    wn, zeta, poles = control.damp(sys, doprint=False)
    lam, vec = np.linalg.eig(sys.A)
    # Pair control.damp's poles with eigenvectors.
    order = [int(np.argmin(np.abs(lam - p))) for p in poles]
    shapes = vec[:N_DOF, order]
    peak = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    shapes = shapes / np.where(peak == 0, 1.0, peak)
    r = GearboxModel(params).rigid_body_mode
    r = r / np.abs(r).max()
    kind = []
    for i, p in enumerate(poles):
        # By shape: the double zero of the rigid rotation splits numerically into a
        # tiny real or complex pair, so its poles cannot tell it apart.
        if np.abs(np.abs(shapes[:, i]) - np.abs(r)).max() < 0.05:
            kind.append("rigid-body")
        elif is_oscillatory(p):
            kind.append("oscillatory")
        else:
            kind.append("overdamped")
    return ModalAnalysis(
        natural_frequency=np.asarray(wn) / (2 * np.pi),
        damping_ratio=np.asarray(zeta),
        poles=np.asarray(poles),
        shapes=shapes,
        kind=kind,
        masses=np.diag(GearboxModel(params).mass_matrix).copy(),
    )
