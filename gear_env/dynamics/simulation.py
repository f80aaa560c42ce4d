"""Time simulation of the gearbox: :func:`simulate` and its :class:`Simulation` result."""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.signal import welch

from gear_env.dynamics.contact import (
    BACK,
    GAP,
    ContactLaw,
    ContactProblem,
    contact_force,
    contact_periodic_state,
    piece_te,
    propagate_contact,
    solve_contact_scipy,
)
from gear_env.dynamics.propagation import period_maps, periodic_state, propagate
from gear_env.model.gearbox import N_DOF, N_STATE, STATE_NAMES, GearboxModel
from gear_env.model.geometry import contact_ratio as geometric_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.stiffness.base import MeshStiffness
from gear_env.stiffness.faults import ToothFault
from gear_env.stiffness.registry import (
    DEFAULT_N_HARMONICS,
    FourierMeshStiffness,
    mesh_stiffness_model,
)
from gear_env.stiffness.transmission_error import TransmissionError
from gear_env.stiffness.transmission_error import transmission_error as as_transmission_error
from gear_env.support.atomic import atomic_directory
from gear_env.support.blas import single_thread
from gear_env.support.memory import check_memory
from gear_env.support.plotting import pyplot
from gear_env.support.validation import InputError, integer, positive_number

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["METHODS", "SIGNALS", "Simulation", "simulate"]

Method = Literal["exact", "bdf", "radau", "lsoda"]
METHODS: tuple[str, ...] = ("exact", "bdf", "radau", "lsoda")
_SCIPY_METHODS = {"bdf": "BDF", "radau": "Radau", "lsoda": "LSODA"}
#: Signals a :class:`Simulation` knows by name, with their units.
SIGNALS = {
    "y1": "m",
    "y2": "m",
    "dte": "m",
    "mesh_force": "N",
    "mesh_stiffness": "N/m",
}


@dataclass(frozen=True, eq=False)
class Simulation:
    """Result of :func:`simulate`: signals, metrics, spectra, plots and saving.

    Attributes
    ----------
    params : GearboxParams
    mesh : MeshStiffness
        The mesh-stiffness model simulated.
    mesh_frequency : float
        Hz.
    samples_per_mesh : int
    method : str
    t : ndarray, shape (n,)
        Sample times, s.
    elastic_states : ndarray, shape (n, 12)
        States minus the rigid rotation of an unbalanced train,
        :meth:`GearboxModel.rigid_body_motion` (equal to :attr:`states` for balanced
        torques). The signals are computed from these, free of the rounding a large
        rigid rotation would bring.
    settle_time : float
        Start of the window :meth:`metrics` and :meth:`psd` treat as steady state, s.
    contact : ContactLaw, optional
        Backlash and static transmission error (:mod:`gear_env.dynamics.contact`); None
        for the linear mesh.
    regimes : ndarray of int8, shape (n,), optional
        Contact regime at each sample (0 drive, 1 gap, 2 back), with ``contact``.
    event_times, event_regimes : ndarray, optional
        Instants (s) and (from, to) regimes of the contact switches, with ``contact``.
    """

    params: GearboxParams
    mesh: MeshStiffness
    mesh_frequency: float
    samples_per_mesh: int
    method: str
    t: NDArray[np.float64]
    elastic_states: NDArray[np.float64]
    settle_time: float
    solver_options: dict[str, Any] = field(default_factory=dict)
    contact: ContactLaw | None = None
    regimes: NDArray[np.int8] | None = None
    event_times: NDArray[np.float64] | None = None
    event_regimes: NDArray[np.int8] | None = None

    # ------------------------------------------------------------------ signals
    @cached_property
    def model(self) -> GearboxModel:
        """The gearbox model that produced the states."""
        return GearboxModel(self.params)

    @cached_property
    def states(self) -> NDArray[np.float64]:
        """States, shape (n, 12), in the order of :data:`gear_env.model.gearbox.STATE_NAMES`.

        Deviations from the nominal rotation at constant speed (m, rad, m/s, rad/s),
        including the rigid rotation of an unbalanced train.
        """
        if not np.any(self.model.rigid_body_forcing()):
            return self.elastic_states
        return self.elastic_states + self.model.rigid_body_motion(self.t)

    @property
    def contact_ratio(self) -> float:
        """Contact ratio of the simulated mesh."""
        return self.mesh.contact_ratio

    @property
    def y1(self) -> NDArray[np.float64]:
        """Pinion lateral displacement y1, m."""
        return self.elastic_states[:, 0]

    @property
    def y2(self) -> NDArray[np.float64]:
        """Gear lateral displacement y2, m."""
        return self.elastic_states[:, 1]

    @cached_property
    def mesh_stiffness(self) -> NDArray[np.float64]:
        """k(t) at the samples (right-continuous at jumps), N/m."""
        return self.mesh.at_time(self.t, self.mesh_frequency)

    @cached_property
    def dte(self) -> NDArray[np.float64]:
        """Mesh deflection delta(t) = Rb1 th1 - Rb2 th2 - y1 + y2 (dynamic TE), m."""
        return self.model.mesh_deflection(self.elastic_states)

    @cached_property
    def transmission_error(self) -> NDArray[np.float64]:
        """Static transmission error e(t) at the samples, m (zeros without one)."""
        if self.contact is None:
            return np.zeros(self.t.size)
        return self.contact.te(self.t * self.mesh_frequency)

    @cached_property
    def mesh_force(self) -> NDArray[np.float64]:
        """Dynamic mesh force, N: k delta + mu k delta' for the linear mesh, else the
        contact law (zero in the gap; :mod:`gear_env.dynamics.contact`)."""
        if self.contact is None:
            return self.model.mesh_force(self.elastic_states, self.mesh_stiffness)
        te, te_rate = piece_te(self.contact, self.t * self.mesh_frequency, self.mesh_frequency)
        force = contact_force(
            self.contact,
            self.dte,
            self.model.mesh_deflection_rate(self.elastic_states),
            te,
            te_rate,
            self.mesh_stiffness,
            self.params.mesh_damping_factor,
        )
        return np.where(self.regimes == GAP, 0.0, force)

    def contact_summary(self) -> dict[str, float]:
        """Over the steady-state window: ``impacts_per_mesh`` (entries from the gap into
        contact per mesh period), ``gap_fraction`` and ``back_fraction`` (share of time in the gap
        and in back-side contact), from the exact event instants. All zero for a run
        that never separates; needs ``contact``."""
        if self.contact is None:
            raise InputError("a linear-mesh run has no contact events")
        mask = self.steady
        first = int(np.flatnonzero(mask)[0])
        # The window: its samples' intervals, a whole number of periods of the mesh model.
        t0 = float(self.t[first])
        t1 = t0 + int(mask.sum()) / (self.mesh_frequency * self.samples_per_mesh)
        inside = (self.event_times >= t0) & (self.event_times < t1)
        times = np.concatenate([[t0], self.event_times[inside], [t1]])
        # The regime on each stretch: the one at t0, then after each event.
        start = int(self.regimes[first])
        after = self.event_regimes[inside, 1].astype(int)
        regimes = np.concatenate([[start], after])
        spans = np.diff(times)
        total = t1 - t0
        periods = total * self.mesh_frequency
        entries = np.count_nonzero(self.event_regimes[inside, 0] == GAP)
        return {
            "impacts_per_mesh": float(entries / periods),
            "gap_fraction": float(spans[regimes == GAP].sum() / total),
            "back_fraction": float(spans[regimes == BACK].sum() / total),
        }

    @cached_property
    def static_mesh_force(self) -> float:
        """Mesh force of the quasi-static state with the mean stiffness, N.

        M1 / Rb1 for balanced torques; for unbalanced ones it includes the inertia load
        of the uniformly accelerating train.
        """
        x_s = self.model.static_state(self.mesh.mean)
        return float(self.model.mesh_force(x_s, self.mesh.mean))

    def signal(self, name: str) -> NDArray[np.float64]:
        """A signal by name: one of :data:`SIGNALS` or a state name."""
        if name in SIGNALS:
            return getattr(self, name)
        if name in STATE_NAMES:
            return self.states[:, STATE_NAMES.index(name)]
        known = ", ".join([*SIGNALS, *STATE_NAMES])
        raise InputError(f"unknown signal {name!r}; known: {known}")

    @property
    def steady(self) -> NDArray[np.bool_]:
        """Mask of the steady-state window: a whole number of periods of the mesh model.

        (Mesh periods; pinion revolutions with a faulted pinion tooth.)
        """
        spm = self.samples_per_mesh
        first = math.ceil(self.settle_time * self.mesh_frequency * spm - 1e-9)
        n = self.t.size - first
        n -= n % (spm * self.mesh.period)
        if n == 0:
            raise InputError(
                f"the steady-state window (from {self.settle_time} s) holds no whole period "
                f"of the mesh model ({self.mesh.period} mesh periods); run longer"
            )
        mask = np.zeros(self.t.size, dtype=bool)
        mask[first : first + n] = True
        return mask

    # ------------------------------------------------------------------ analysis
    def psd(
        self, name: str = "y1", nperseg: int | None = None, steady_state: bool = True
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Power spectral density of a signal (mean removed) by :func:`scipy.signal.welch`.

        Parameters
        ----------
        name : str
            Signal name (see :meth:`signal`).
        nperseg : int, optional
            Welch segment length; default 16 periods of the mesh model (resolution
            f_mesh / 16, or f_shaft / 16 with a faulted tooth), at most the whole window.
        steady_state : bool
            Use only the steady-state window.

        Returns
        -------
        frequency : ndarray
            Hz.
        density : ndarray
            unit^2 / Hz.
        """
        x = self.signal(name)
        if steady_state:
            x = x[self.steady]
        fs = self.mesh_frequency * self.samples_per_mesh
        if nperseg is None:
            nperseg = min(16 * self.samples_per_mesh * self.mesh.period, x.size)
        return welch(x, fs=fs, nperseg=nperseg, detrend="constant")

    def harmonic_amplitudes(self, name: str = "y1", n: int = 5) -> NDArray[np.float64]:
        """Amplitudes of mesh harmonics 1..n of a signal over the steady-state window.

        The window holds a whole number of mesh periods, so the DFT bins fall exactly on
        the harmonics: amplitude_h = 2 |sum x e^(-2 pi i h f_m t)| / N.
        """
        return self.amplitude_at(np.arange(1, n + 1) * self.mesh_frequency, name)

    def amplitude_at(self, frequency: ArrayLike, name: str = "y1") -> NDArray[np.float64]:
        """Amplitude of a signal's line(s) at ``frequency`` (Hz) over the steady window.

        2 |sum x e^(-2 pi i f t)| / N of the signal minus its mean: exact for lines whose
        frequency is a multiple of 1 / (window length), for example the shaft-rate
        sidebands f_mesh +- f_shaft of a faulted tooth (the window holds whole pinion
        revolutions) or the mesh harmonics.
        """
        x = self.signal(name)[self.steady]
        t = self.t[self.steady]
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
        phase = np.exp(-2j * np.pi * np.outer(f, t))
        return 2.0 * np.abs(phase @ (x - x.mean())) / x.size

    def metrics(self, n_harmonics: int = 5) -> dict[str, float]:
        """Steady-state figures of the run.

        Returns
        -------
        dict
            ``y1_rms``, ``y1_ptp`` (m): RMS and peak-to-peak of the dynamic part of y1
            (y1 minus its mean over the window); the same for ``y2``, ``dte`` (m) and
            ``mesh_force`` (N); ``y1_mean``, ``dte_mean`` (m), ``mesh_force_mean`` (N);
            ``dynamic_factor``: max mesh force / static mesh force;
            ``static_mesh_force`` (N); ``y1_h1`` .. ``y1_h{n}`` (m): amplitudes of y1 at
            the mesh harmonics; ``contact_ratio``, ``mesh_frequency`` (Hz),
            ``settle_time`` (s).
        """
        mask = self.steady
        out: dict[str, float] = {
            "contact_ratio": float(self.contact_ratio),
            "mesh_frequency": float(self.mesh_frequency),
            "settle_time": float(self.settle_time),
        }
        for name in ("y1", "y2", "dte", "mesh_force"):
            x = self.signal(name)[mask]
            dyn = x - x.mean()
            out[f"{name}_mean"] = float(x.mean())
            out[f"{name}_rms"] = float(np.sqrt(np.mean(dyn**2)))
            out[f"{name}_ptp"] = float(np.ptp(x))
        out["static_mesh_force"] = self.static_mesh_force
        out["dynamic_factor"] = float(self.mesh_force[mask].max() / self.static_mesh_force)
        for i, a in enumerate(self.harmonic_amplitudes("y1", n_harmonics), start=1):
            out[f"y1_h{i}"] = float(a)
        return out

    # ------------------------------------------------------------------ plots
    def plot(self, names: tuple[str, ...] = ("y1",), ax: Axes | None = None) -> Axes:
        """Plot signals against time (ms) on one axis; returns the axis."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        for name in names:
            unit = SIGNALS.get(name, "m or rad" if name in STATE_NAMES[:N_DOF] else "m/s or rad/s")
            ax.plot(self.t * 1e3, self.signal(name), label=f"{name} [{unit}]")
        ax.set_xlabel("time [ms]")
        ax.set_ylabel(", ".join(f"{n} [{SIGNALS.get(n, '')}]" for n in names))
        ax.set_title(
            f"eps = {self.contact_ratio:.4f}, f_mesh = {self.mesh_frequency:g} Hz ({self.method})"
        )
        ax.legend()
        return ax

    def plot_psd(self, name: str = "y1", n_harmonics: int = 5, ax: Axes | None = None) -> Axes:
        """Plot the PSD of a signal on a log scale, mesh harmonics marked; returns the axis."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        f, p = self.psd(name)
        ax.semilogy(f, p)
        for h in range(1, n_harmonics + 1):
            ax.axvline(h * self.mesh_frequency, color="grey", lw=0.6, ls="--")
        ax.set_xlim(0, (n_harmonics + 1) * self.mesh_frequency)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"PSD of {name} [{SIGNALS.get(name, 'unit')}^2/Hz]")
        return ax

    # ------------------------------------------------------------------ saving
    def save(
        self, directory: str | os.PathLike[str], overwrite: bool = False, plot: bool = False
    ) -> Path:
        """Write ``signals.npz``, ``metrics.json`` and ``params.toml`` into ``directory``.

        The directory is written atomically (a temporary sibling, then a rename). An
        existing directory is refused unless ``overwrite`` is true, in which case it is
        replaced as a whole. With ``plot``, also ``y1.png`` (y1 against time and its PSD).

        Returns
        -------
        Path
            The directory written.
        """
        target = Path(directory)
        with atomic_directory(target, replace=overwrite, command="simulate") as tmp:
            np.savez_compressed(
                tmp / "signals.npz",
                t=self.t,
                states=self.states,
                state_names=np.array(STATE_NAMES),
                mesh_stiffness=self.mesh_stiffness,
                dte=self.dte,
                mesh_force=self.mesh_force,
            )
            info = {
                "metrics": self.metrics(),
                "mesh": self.mesh.describe(),
                "mesh_frequency": self.mesh_frequency,
                "samples_per_mesh": self.samples_per_mesh,
                "method": self.method,
                "solver_options": self.solver_options,
            }
            (tmp / "metrics.json").write_text(json.dumps(info, indent=2) + "\n")
            self.params.save(tmp / "params.toml")
            if plot:
                self._save_plot(tmp / "y1.png")
        return target

    def _save_plot(self, path: Path) -> None:
        plt = pyplot()
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
        self.plot(("y1",), ax=ax1)
        self.plot_psd("y1", ax=ax2)
        fig.savefig(path, dpi=120)
        plt.close(fig)


def simulate(
    params: GearboxParams,
    contact_ratio: float | None = None,
    mesh_frequency: float | None = None,
    *,
    duration: float = 1.0,
    samples_per_mesh: int = 64,
    mesh: str | MeshStiffness = "rectangular",
    n_harmonics: int = DEFAULT_N_HARMONICS,
    fault: ToothFault | None = None,
    method: Method = "exact",
    initial_state: Literal["static", "periodic"] | ArrayLike = "static",
    settle_time: float | None = None,
    substeps: int | None = None,
    rtol: float = 1e-10,
    atol: float | ArrayLike | None = None,
    backlash: float = 0.0,
    transmission_error: TransmissionError | ArrayLike | None = None,
) -> Simulation:
    """Simulate the gearbox under constant nominal torques.

    Parameters
    ----------
    params : GearboxParams
        The gearbox (for example ``GearboxParams.paper().balanced()``).
    contact_ratio : float, optional
        eps >= 1 of the mesh-stiffness model; default the geometry's
        (:func:`gear_env.contact_ratio`). The paper varies eps with k_min, k_max fixed.
    mesh_frequency : float, optional
        Hz; default ``params.mesh_frequency``.
    duration : float
        Simulated time, s; samples at t = j / (f_mesh samples_per_mesh) up to duration.
    samples_per_mesh : int
        Samples per mesh period.
    mesh : str or MeshStiffness
        A name of :func:`gear_env.stiffness.registry.mesh_names` (built in:
        ``"rectangular"``, ``"fourier"``, ``"potential_energy"``) or a model object (its
        own eps is then used). ``"potential_energy"`` computes k from the teeth that
        have ``contact_ratio``: the params' own when it is None or within 1e-4 of
        theirs, else equal addenda (:mod:`gear_env.stiffness.potential_energy`).
    n_harmonics : int
        Harmonics of the Fourier model.
    fault : RootCrack or Spall, optional
        A fault of pinion tooth 0 (``mesh="potential_energy"`` only); k then repeats
        every pinion revolution.
    method : {"exact", "bdf", "radau", "lsoda"}
        ``"exact"``: piecewise-LTI matrix exponentials, split at every switching
        instant (exact for a piecewise-constant k; for a smooth k each of ``substeps``
        sub-intervals per sample carries the mean stiffness over it). The others: scipy
        ``solve_ivp`` restarted at every switching instant.
    initial_state : "static", "periodic" or array_like of shape (12,)
        ``"static"``: quasi-static preload under the nominal torques with the mean mesh
        stiffness and nominal speeds (:meth:`GearboxModel.static_state`), the paper's
        start. ``"periodic"``: on the periodic steady-state orbit
        (:func:`gear_env.dynamics.propagation.periodic_state`), so the run has no transient.
    settle_time : float, optional
        Start of the steady-state window of the metrics, s; default half the duration
        for a static or given start, 0 for a periodic one.
    substeps : int, optional
        Exact method only; default the mesh model's (1 rectangular, 16 Fourier).
    rtol, atol : float
        scipy methods only. ``atol`` defaults to :func:`default_atol`: 1e-3 rtol times
        the largest static deflection of each kind (lateral, angular), and that times
        2 pi 10 kHz for the rates (see docs/model.md).
    backlash : float
        Total backlash B = 2b along the line of action, m (default 0: the linear mesh,
        whose force may turn negative). With B > 0 the teeth separate and impact
        (:mod:`gear_env.dynamics.contact`); the exact method then locates every contact
        switch, and the scipy methods stop at each with an event.
    transmission_error : TransmissionError or array_like, optional
        Static transmission error e(t) (m): a
        :class:`~gear_env.stiffness.transmission_error.TipRelief`, or samples over one
        mesh period. The load-carrying deflection is then delta - e.

    Returns
    -------
    Simulation

    Raises
    ------
    ValueError
        On any invalid argument, naming it.
    """
    if not isinstance(params, GearboxParams):
        raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
    f = positive_number(
        "mesh_frequency", params.mesh_frequency if mesh_frequency is None else mesh_frequency
    )
    duration = positive_number("duration", duration)
    integer("samples_per_mesh", samples_per_mesh, low=2)
    spm = int(samples_per_mesh)
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    model_k = _mesh_model(params, contact_ratio, mesh, n_harmonics, fault)
    model = GearboxModel(params)
    x0 = _start_state(model, model_k, initial_state)
    n_steps = math.floor(duration * f * spm + 1e-9)
    if n_steps < 1:
        raise InputError(f"duration {duration} s is shorter than one sample at {f} Hz x {spm}")
    if method != "exact" and substeps is not None:
        raise InputError("substeps applies to method='exact' only")
    sub = model_k.default_substeps if substeps is None else substeps
    integer("substeps", sub, low=1)
    check_memory(
        simulation_memory(
            n_steps + 1,
            spm * model_k.period,
            isinstance(model_k, FourierMeshStiffness),
            int(sub) if method == "exact" else 1,
        ),
        f"a run of {duration:g} s at {f:g} Hz x {spm} samples per mesh ({n_steps + 1} samples"
        + (f", {sub} substeps each)" if method == "exact" and sub > 1 else ")"),
        "shorten the duration or lower samples_per_mesh (the steady-state metrics need only "
        "a few mesh periods: initial_state='periodic')",
    )
    periodic = isinstance(initial_state, str) and initial_state == "periodic"
    if settle_time is None:
        settle = 0.0 if periodic else 0.5 * duration
    else:
        settle = float(settle_time)
    if not 0.0 <= settle < duration:
        raise InputError(f"settle_time must be in [0, duration), got {settle_time!r}")
    if method == "exact":
        check_reach(model, model_k, 1.0 / (f * spm))
    run = _Run(
        params=params,
        model=model,
        problem=ContactProblem(
            model,
            model_k,
            ContactLaw(backlash, as_transmission_error(transmission_error)),
            f,
            spm,
            int(sub),
        ),
        t=np.arange(n_steps + 1) / (f * spm),
        x0=x0,
        n_steps=n_steps,
        method=method,
        periodic=periodic,
        settle=settle,
        rtol=rtol,
        atol=atol,
    )
    if not run.problem.law.is_linear:
        return _simulate_contact(run)
    return _simulate_linear(run)


def _mesh_model(
    params: GearboxParams,
    contact_ratio: float | None,
    mesh: str | MeshStiffness,
    n_harmonics: int,
    fault: ToothFault | None,
) -> MeshStiffness:
    """The mesh-stiffness model :func:`simulate` runs on (a given object, or by name)."""
    if isinstance(mesh, MeshStiffness):
        if contact_ratio is not None and contact_ratio != mesh.contact_ratio:
            raise InputError(
                f"contact_ratio {contact_ratio!r} contradicts the mesh model's "
                f"{mesh.contact_ratio!r}; pass one of them"
            )
        if fault is not None:
            raise InputError("fault applies to a mesh given by name; the model object has its own")
        return mesh
    eps = geometric_contact_ratio(params) if contact_ratio is None else contact_ratio
    return mesh_stiffness_model(params, eps, mesh, n_harmonics, fault)  # validates eps


def _start_state(
    model: GearboxModel, mesh: MeshStiffness, initial_state: Any
) -> NDArray[np.float64]:
    """The state a run starts from: the static preload (also the start of the search for
    the periodic orbit) or the given array, checked."""
    if isinstance(initial_state, str):
        if initial_state not in ("static", "periodic"):
            raise InputError(
                f"initial_state must be 'static', 'periodic' or an array, got {initial_state!r}"
            )
        return model.static_state(mesh.mean)
    try:
        x0 = np.asarray(initial_state, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"initial_state must be 'static', 'periodic' or an array of {N_STATE} numbers, "
            f"got {initial_state!r}"
        ) from None
    if x0.shape != (N_STATE,):
        raise InputError(
            f"initial_state must be an array of shape ({N_STATE},) (the states "
            f"{', '.join(STATE_NAMES)}), got shape {x0.shape}"
        )
    if not np.all(np.isfinite(x0)):
        bad = [STATE_NAMES[i] for i in np.flatnonzero(~np.isfinite(x0))]
        raise InputError(f"initial_state must be finite; not finite: {', '.join(bad)}")
    return x0


@dataclass(frozen=True)
class _Run:
    """A checked request of :func:`simulate`: what the propagators need."""

    params: GearboxParams
    model: GearboxModel
    problem: ContactProblem  # the mesh, the contact law and the time grid
    t: NDArray[np.float64]
    x0: NDArray[np.float64]
    n_steps: int
    method: str
    periodic: bool
    settle: float
    rtol: float
    atol: float | ArrayLike | None

    def result(
        self, states: NDArray[np.float64], options: dict[str, Any], **extra: Any
    ) -> Simulation:
        """The :class:`Simulation` of the run's ``states``."""
        _check_finite(states, self.method)
        p = self.problem
        return Simulation(
            params=self.params,
            mesh=p.mesh,
            mesh_frequency=p.mesh_frequency,
            samples_per_mesh=p.samples_per_mesh,
            method=self.method,
            t=self.t,
            elastic_states=states,
            settle_time=self.settle,
            solver_options=options,
            **extra,
        )


def _simulate_linear(run: _Run) -> Simulation:
    """:func:`simulate` with the linear mesh (no backlash, no transmission error)."""
    p, model = run.problem, run.model
    f, spm, sub = p.mesh_frequency, p.samples_per_mesh, p.substeps
    u = model.nominal_input
    x0 = run.x0
    options: dict[str, Any] = {}
    with single_thread():
        if run.method == "exact" or run.periodic:
            maps = period_maps(model, p.mesh, f, spm, sub)
        if run.periodic:
            x0 = periodic_state(maps, model, u)
        # Propagate x - x_rigid(t): the rigid rotation of an unbalanced train is exact and
        # known, and left in the state it would grow as t^2 and swamp the elastic motion.
        if run.method == "exact":
            offset = model.rigid_body_motion(1.0 / (f * spm))
            states = propagate(maps, x0, run.n_steps, u, offset=offset)
            options["substeps"] = sub
    if run.method != "exact":
        rtol, atol = _tolerances(model, p.mesh, run.rtol, run.atol, options)
        method = _SCIPY_METHODS[run.method]
        states = _solve_scipy(model, p.mesh, f, run.t, x0, u, method, rtol, atol)
    return run.result(states, options)


#: The largest |eigenvalue| x sample period the exact maps are trusted at. The scaling and
#: squaring of a 12 x 12 exponential loses accuracy as the norm grows: with the masses
#: scaled down (the paper's preset at 570 Hz x 64 has 3.8e4), y1's RMS stayed within 4e-5
#: of its limit up to 5e9, was 0.7 % off at 5e11 and wrong beyond 5e13. 1e9 is a factor 5
#: below the first deviation seen and 2.6e4 above the preset.
MAX_RATE_STEP = 1e9


def check_reach(model: GearboxModel, mesh: MeshStiffness, dt: float) -> None:
    """Refuse parameters whose fastest mode the exact maps cannot resolve at step ``dt``.

    Raises
    ------
    InputError
        If the spectral radius of the state matrix at the stiffest mesh, times ``dt``,
        exceeds :data:`MAX_RATE_STEP` (too light a mass or too stiff a spring for the
        step: lower the step or use ``method="radau"``).
    """
    with np.errstate(all="ignore"):
        poles = np.linalg.eigvals(model.state_matrix(max(mesh.extremes())))
    rate = float(np.max(np.abs(poles)))
    if not math.isfinite(rate) or rate * dt > MAX_RATE_STEP:
        raise InputError(
            f"the fastest mode of these parameters ({rate:.3g} 1/s) times the sample period "
            f"({dt:.3g} s) is {rate * dt:.3g}, beyond the {MAX_RATE_STEP:.0e} the exact maps "
            "resolve (a mass near zero or a stiffness near infinity?): check the parameters"
        )


def _check_finite(states: NDArray[np.float64], method: str) -> None:
    if not np.all(np.isfinite(states)):
        raise InputError(
            f"the {method} solution is not finite: the parameters make the model diverge "
            "numerically (check masses, stiffnesses and damping)"
        )


def _tolerances(
    model: GearboxModel,
    mesh: MeshStiffness,
    rtol: Any,
    atol: float | ArrayLike | None,
    options: dict[str, Any],
) -> tuple[float, float | ArrayLike]:
    """The scipy solvers' rtol (checked) and atol (default :func:`default_atol`), recorded
    in the run's ``options``."""
    rtol = positive_number("rtol", rtol)
    if atol is None:
        atol = default_atol(model, mesh.mean, rtol)
    options.update(rtol=rtol, atol=np.broadcast_to(atol, (N_STATE,)).tolist())
    return rtol, atol


def _simulate_contact(run: _Run) -> Simulation:
    """:func:`simulate` with backlash or a transmission error (the contact law)."""
    p, model = run.problem, run.model
    u = model.nominal_input
    x0 = run.x0
    options: dict[str, Any] = {"backlash": p.law.backlash}
    with single_thread():
        if run.periodic:
            # The periodic orbit of drive-side contact; if it separates, the run starts
            # there and its transient settles (the metrics' window starts at settle).
            x0 = contact_periodic_state(p, u)
        if run.method == "exact":
            contact = propagate_contact(p, x0, run.n_steps, u)
            options["substeps"] = p.substeps
        else:
            rtol, atol = _tolerances(model, p.mesh, run.rtol, run.atol, options)
            method = _SCIPY_METHODS[run.method]
            contact = solve_contact_scipy(
                p, x0, run.n_steps, u, method=method, rtol=rtol, atol=atol
            )
    return run.result(
        contact.states,
        options,
        contact=p.law,
        regimes=contact.regimes,
        event_times=contact.event_times,
        event_regimes=contact.event_regimes,
    )


#: Bytes a sample of a simulation may take at its peak: the states, the time axis and the
#: derived signals and metrics (measured: 230 B exact, 390 B with scipy's Radau).
BYTES_PER_SAMPLE = 400
#: Bytes of the exact maps per sample of a period of the mesh model (five 12 x 12 stacks).
BYTES_PER_PERIOD_SAMPLE = 8192
#: Fixed temporaries of the Fourier series (its chunks of phases x harmonics).
FOURIER_TEMPORARIES = 2**26
#: Bytes per extra substep piece of one mesh period (its exponential, break and level;
#: measured 3.5 kB with tracemalloc at 64 x 64 pieces of the Fourier model).
BYTES_PER_SUBSTEP = 4096


def simulation_memory(
    n_samples: int, period_samples: int, fourier: bool = False, substeps: int = 1
) -> int:
    """Upper bound of the peak bytes of :func:`simulate` and the metrics of its result.

    Parameters
    ----------
    n_samples : int
        Samples of the run (duration x f_mesh x samples_per_mesh + 1).
    period_samples : int
        Samples in one period of the mesh model (samples_per_mesh, times N1 with a fault).
    fourier : bool
        The Fourier model adds its fixed temporaries.
    substeps : int
        Constant pieces per sample of a smooth stiffness: each beyond the first adds a
        piece's exponential and its breaks, :data:`BYTES_PER_SUBSTEP`.
    """
    extra = FOURIER_TEMPORARIES if fourier else 0
    pieces = period_samples * (substeps - 1) * BYTES_PER_SUBSTEP
    return n_samples * BYTES_PER_SAMPLE + period_samples * BYTES_PER_PERIOD_SAMPLE + extra + pieces


def default_atol(model: GearboxModel, k: float, rtol: float) -> NDArray[np.float64]:
    """Absolute tolerances of the scipy methods, per state.

    Positions: 1e-3 rtol times the largest static deflection of their kind (lateral, m;
    angular, rad). Velocities: that times 2 pi 10 kHz, above every vibration frequency of
    interest. Large states (the rigid rotation of an unbalanced train) are held to rtol.
    """
    q = np.abs(model.static_state(k)[:N_DOF])
    scale = np.empty(N_DOF)
    scale[:2] = q[:2].max()
    scale[2:] = q[2:].max()
    scale[scale == 0.0] = 1.0
    omega = 2.0 * np.pi * 1e4
    return rtol * 1e-3 * np.concatenate([scale, scale * omega])


def _solve_scipy(
    model: GearboxModel,
    mesh: MeshStiffness,
    f: float,
    t: NDArray[np.float64],
    x0: NDArray[np.float64],
    u: NDArray[np.float64],
    method: str,
    rtol: float,
    atol: float | ArrayLike,
) -> NDArray[np.float64]:
    """Reference solution by scipy's solve_ivp, restarted at every switching instant.

    Integrates x - x_rigid(t) (x_rigid: :meth:`GearboxModel.rigid_body_motion`), whose
    equation has the constant forcing B u - (0, r a).
    """
    b = model.input_matrix @ u - model.rigid_body_forcing(u)
    a0, a1 = model.state_matrix_parts
    duration = t[-1]
    cuts = np.concatenate([[0.0], mesh.switching_times(f, duration), [duration]])
    cuts = np.unique(cuts)
    cuts = cuts[np.concatenate([[True], np.diff(cuts) > 1e-12 / f])]
    cuts[-1] = duration
    out = np.empty((t.size, N_STATE))
    x = x0.copy()
    for t_a, t_b in itertools.pairwise(cuts):
        if mesh.piecewise_constant:
            a = model.state_matrix(float(mesh.at_time(0.5 * (t_a + t_b), f)))

            def fun(_t, y, a=a):
                return a @ y + b

            def jac(_t, _y, a=a):
                return a
        else:

            def fun(s, y):
                return (a0 + float(mesh.at_time(s, f)) * a1) @ y + b

            def jac(s, _y):
                return a0 + float(mesh.at_time(s, f)) * a1

        inside = (t >= t_a) & (t < t_b)
        sol = solve_ivp(
            fun,
            (t_a, t_b),
            x,
            method=method,
            t_eval=np.append(t[inside], t_b),
            rtol=rtol,
            atol=atol,
            jac=jac,
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp ({method}) failed on [{t_a}, {t_b}] s: {sol.message}")
        out[inside] = sol.y[:, :-1].T
        x = sol.y[:, -1]  # restart from the state at the switching instant
    out[-1] = x
    return out
