"""What a test rig measures: shaft encoders and a bearing accelerometer, with their errors.

The sensor observation of the torque task (``observation="sensors"``) replaces the full
state by five measurements taken at each control instant:

===  ================  ================================================================
 0   motor_angle       motor-shaft encoder angle less the nominal rotation and the
                       static preload's angle, rad
 1   motor_speed       its backward difference over the control period less the
                       nominal speed, rad/s
 2   load_angle        load-shaft encoder, as entry 0
 3   load_speed        as entry 1
 4   pinion_accel      lateral acceleration y1'' of the pinion bearing, mean over
                       the control period, m/s^2
===  ================  ================================================================

each divided by a fixed scale (:func:`sensor_scales`). The errors, in physical units:

- **Encoders.** The absolute shaft angle (the nominal rotation plus the deviation) plus
  white noise of ``encoder_noise`` rad rms, then quantised to ``encoder_counts`` per
  revolution. Defaults from Kollmorgen's SFD feedback device data (kollmorgen.com,
  "SFD Feedback", 2013): resolution 2^24 counts per revolution, electrical noise below
  2^-17 revolution rms (4.8e-5 rad). The speed is the difference of two quantised noisy
  angles, as a drive computes it; its noise is about sqrt(2) 4.8e-5 / h (1.2 rad/s at
  570 Hz), which is why the encoders see the speed loop, not the mesh vibration.
- **Accelerometer.** The mean of y1'' over the control period (an integrating front
  end; a sample of y1'' itself would alias the jumps of the mesh force at the
  stiffness switches into the low mesh harmonics) plus white noise of
  ``accelerometer_noise`` m/s^2 rms: the broadband resolution of a general-purpose ICP
  accelerometer, PCB Piezotronics model 352C33 (data sheet: 0.00015 g rms from 1 Hz to
  10 kHz, 1.5e-3 m/s^2).
- **Delay.** The observation of a step is the measurement of ``delay`` control periods
  before (a transport or filtering delay), the first one repeated at reset. The speeds
  of the first measurement, which has no previous angle, are 0.

The noise is drawn from the environment's ``np_random`` in blocks of
:data:`NOISE_BLOCK` steps of standard normals (scaled when used), so that the vector
environment draws exactly what N single environments draw. The vector environment with
``threads`` > 1 draws each env's next block ahead, in other threads, while the current
one is used (:meth:`SensorState.draw_ahead`); a block drawn ahead of an episode's end is
undone (the generator's state put back), so the numbers do not change.
"""

from __future__ import annotations

import math
import os
import weakref
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gear_env.model.gearbox import N_DOF, N_STATE, TH_B, TH_M, Y1
from gear_env.support.validation import InputError, integer, mapping, real_number

__all__ = [
    "NOISE_BLOCK",
    "NOISE_TILE",
    "N_SENSORS",
    "SENSOR_NAMES",
    "SensorState",
    "Sensors",
    "sensor_rows",
    "sensor_scales",
]

#: The measurements, in the observation's order.
SENSOR_NAMES = ("motor_angle", "motor_speed", "load_angle", "load_speed", "pinion_accel")
N_SENSORS = len(SENSOR_NAMES)
#: Steps of noise drawn at a time.
NOISE_BLOCK = 1024
#: Steps of an env's block stored together (a tile): a step of all envs reads one tile.
NOISE_TILE = 32
#: Fewest envs a thread of a refill draws for (below, one thread draws them all).
MIN_SHARE = 32
#: Rows of the raw measurements in the fused maps: the two angles and the acceleration.
N_RAW = 3

_G = 9.80665


@dataclass(frozen=True)
class Sensors:
    """The sensors' errors (see the module docstring for the sources of the defaults).

    Parameters
    ----------
    encoder_counts : int
        Counts per revolution of both encoders (0: no quantisation).
    encoder_noise : float
        Encoder angle noise, rad rms.
    accelerometer_noise : float
        Accelerometer noise, m/s^2 rms.
    delay : int
        Control periods between a measurement and its observation.
    """

    encoder_counts: int = 2**24
    encoder_noise: float = 2.0 * math.pi * 2.0**-17
    accelerometer_noise: float = 0.00015 * _G
    delay: int = 0

    def __post_init__(self) -> None:
        integer("sensors encoder_counts", self.encoder_counts, low=0)
        for name in ("encoder_noise", "accelerometer_noise"):
            object.__setattr__(
                self, name, real_number(f"sensors {name}", getattr(self, name), low=0.0)
            )
        integer("sensors delay", self.delay, low=0, high=64)

    @classmethod
    def from_value(cls, value: Sensors | dict[str, Any] | None) -> Sensors:
        if value is None:
            return cls()
        if isinstance(value, Sensors):
            return value
        fields = dict(mapping("sensors", value))
        known = ("encoder_counts", "encoder_noise", "accelerometer_noise", "delay")
        unknown = set(fields) - set(known)
        if unknown:
            raise InputError(
                f"unknown sensors field(s): {', '.join(sorted(unknown))}; known: "
                + ", ".join(known)
            )
        return cls(**fields)

    @property
    def quantum(self) -> float:
        """Encoder angle step, rad (0 without quantisation)."""
        return 0.0 if self.encoder_counts == 0 else 2.0 * math.pi / self.encoder_counts

    def describe(self) -> dict[str, Any]:
        return {
            "encoder_counts": self.encoder_counts,
            "encoder_noise": self.encoder_noise,
            "accelerometer_noise": self.accelerometer_noise,
            "delay": self.delay,
        }


def sensor_rows(plant: Any, n_state: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rows of the raw measurements on the states after and before a step, (3, n_state) each.

    The measurement after a step is ``after @ X' - before @ X``: the motor and load angles
    (the state's deviations from the nominal rotation) of X', and the mean of y1'' over
    the control period, (y1'(X') - y1'(X)) / h: the accelerometer's integrating front end,
    which, unlike a sample of y1'' itself, does not alias the acceleration's jumps at
    the stiffness switches into the low mesh harmonics.
    """
    h = 1.0 / (plant.point.mesh_frequency * plant.samples_per_mesh)
    after = np.zeros((N_RAW, n_state))
    before = np.zeros((N_RAW, n_state))
    after[0, TH_M] = 1.0
    after[1, TH_B] = 1.0
    after[2, N_DOF + Y1] = 1.0 / h
    before[2, N_DOF + Y1] = 1.0 / h
    return after, before


def sensor_scales(reference: Any, state_scales: NDArray[np.float64]) -> NDArray[np.float64]:
    """Scales of the five measurements: the angle and speed scales of the full-state
    observation (a full-scale torque's twist, max_torque / k_c, and its motor speed) and
    the peak open-loop acceleration of the reference orbit."""
    after, before = sensor_rows(reference, N_STATE)
    orbit = reference.orbit
    accel = orbit @ after[2] - np.roll(orbit, 1, axis=0) @ before[2]
    peak = float(np.abs(accel).max())
    return np.array([state_scales[3], state_scales[10], state_scales[3], state_scales[10], peak])


class SensorState:
    """The sensors of a batch of environments: noise blocks, last angles, delay lines.

    The single environment is a batch of one; the vector environment holds all of its
    environments in one instance, so both apply exactly the same arithmetic.
    """

    def __init__(
        self, sensors: Sensors, n: int, scales: NDArray[np.float64], banks: int = 1
    ) -> None:
        self.sensors = sensors
        self.scales = scales
        # Standard normals (a step scales its row by the channels' rms, _sigma), stored as
        # (bank, tile, env, step within the tile, channel): a step of all envs reads one
        # tile (at 1024 envs 0.8 MB), and a refill writes each env's block in pieces of
        # 0.8 kB (an env-major store made every step miss on 1024 pages, a step-major one
        # made a refill write 1024 pieces of 24 bytes per env). Env i reads bank
        # _bank[i]; with two banks the other one receives its next block, drawn ahead.
        if banks not in (1, 2):
            raise ValueError(f"banks must be 1 or 2, got {banks!r}")
        self._noise = np.zeros((banks, NOISE_BLOCK // NOISE_TILE, n, NOISE_TILE, 3))
        self._bank = np.zeros(n, dtype=np.int64)
        self._sigma = np.array(
            [sensors.encoder_noise, sensors.encoder_noise, sensors.accelerometer_noise]
        )
        self._used = np.full(n, NOISE_BLOCK)  # steps of each env's block already used
        self._last = np.zeros((n, 2))  # the previous measured angles (deviations)
        # the delay line, a ring: slot _head holds the newest measurement (every slot of a
        # reset env holds its first one, so the ring's position does not matter there)
        self._line = np.zeros((n, sensors.delay + 1, N_SENSORS))
        self._head = 0
        self._speed = np.zeros((n, 2))  # nominal motor and load speeds, rad/s
        self._h = np.zeros(n)  # control period, s
        self._t = np.zeros(n, dtype=np.int64)  # steps since reset
        # Drawing ahead (draw_ahead): the job drawing env i's next block into its other
        # bank, and the generator with its state before that draw (to undo it); a kept
        # state means a block drawn ahead, ready once the job is done.
        self._ahead: Ahead | None = None
        self._job: list[Future[None] | None] = [None] * n
        self._saved: list[tuple[np.random.Generator, dict[str, Any]] | None] = [None] * n
        self._queued: list[tuple[int, np.random.Generator]] = []
        self.n_undone = 0  # blocks drawn ahead and undone (an episode ended first)

    def draw_ahead(
        self, pool: Callable[[], ThreadPoolExecutor], workers: int, max_steps: int
    ) -> None:
        """Draw each env's next noise block ahead, in ``workers`` threads of ``pool()``.

        Needs two banks. A block is drawn ahead when the env's current one is installed
        (at a reset or a refill) and its episode, truncated at ``max_steps``, will use it
        up; the refill that needs it then only switches banks. An env whose episode ends
        first (a termination, a reset by the caller) gets its generator's state back
        (:meth:`settle`, before its reset draws), so each generator gives the same numbers
        in the same order as in a single environment. Each generator is drawn by one
        thread at a time: a block is drawn ahead only after the previous one is in use.
        """
        if self._noise.shape[0] != 2:
            raise ValueError("drawing ahead needs a SensorState with banks=2")
        self._ahead = Ahead(pool, integer("workers", workers, low=1), max_steps)
        _DRAWING_AHEAD.add(self)

    def _draw(self, i: int, rng: np.random.Generator) -> None:
        self._draw_many([i], [rng])

    def _draw_many(self, envs: Sequence[int], rngs: Sequence[np.random.Generator]) -> None:
        """Draw a block into each env's current bank, now, in this thread."""
        self._draw_next([(i, g, int(self._bank[i])) for i, g in zip(envs, rngs, strict=True)])
        self._used[list(envs)] = 0

    def _draw_next(self, items: Sequence[tuple[int, np.random.Generator, int]]) -> None:
        """Draw a block for env ``i`` from ``rng`` into bank ``bank``, for each item (also a
        worker thread's job of drawing ahead, whose states :meth:`flush` took).

        The blocks of :data:`MIN_SHARE` envs are drawn into one buffer and stored with one
        copy per bank: each numpy call releases the GIL and each return to Python waits
        for it, so a worker holds it as little and asks for it as seldom as it can.
        """
        tiles = NOISE_BLOCK // NOISE_TILE
        blocks = np.empty((min(MIN_SHARE, len(items)), NOISE_BLOCK, 3))
        for start in range(0, len(items), MIN_SHARE):
            chunk = items[start : start + MIN_SHARE]
            for k, (_, rng, _) in enumerate(chunk):
                rng.standard_normal(out=blocks[k])  # a C-contiguous block
            stored = blocks[: len(chunk)].reshape(len(chunk), tiles, NOISE_TILE, 3)
            envs = np.array([i for i, _, _ in chunk])
            banks = np.array([bank for _, _, bank in chunk])
            for bank in (0, 1):
                mine = banks == bank
                if mine.any():
                    self._noise[bank][:, envs[mine]] = stored[mine].swapaxes(0, 1)

    def refill(self, rng: Callable[[int], np.random.Generator]) -> None:
        """Give every env that has used its block up a new one.

        ``rng(i)`` is env i's generator. A block drawn ahead is switched in; the others are
        drawn now. With :meth:`draw_ahead`, the refilled envs' next blocks are queued.
        """
        envs = np.flatnonzero(self._used >= NOISE_BLOCK)
        now = []
        for i in envs.tolist():
            job = self._job[i]
            if job is not None:
                job.result()  # a worker's error is raised here
                self._job[i] = None
            if self._saved[i] is not None:
                self._saved[i] = None
                self._bank[i] ^= 1
                self._used[i] = 0
            else:
                now.append(i)
        self._draw_many(now, [rng(i) for i in now])  # asked for here, in env order
        if self._ahead is not None:
            self.queue(envs, rng)

    def queue(self, envs: Any, rng: Callable[[int], np.random.Generator]) -> None:
        """Queue the next blocks of ``envs``, whose current ones were just installed, for
        drawing ahead (those whose episodes will use them; :meth:`flush` starts them)."""
        ahead = self._ahead
        if ahead is None:
            return
        # The next refill of env i is in step t + 1 + (NOISE_BLOCK - used) of its episode.
        envs = np.asarray(envs, dtype=np.int64)
        due = self._t[envs] + 1 + (NOISE_BLOCK - self._used[envs])
        self._queued += [(i, rng(i)) for i in envs[due <= ahead.max_steps].tolist()]

    def flush(self) -> None:
        """Start drawing the queued blocks, shared among the workers."""
        ahead = self._ahead
        if ahead is None or not self._queued:
            return
        items = [(i, g, 1 - int(self._bank[i])) for i, g in self._queued]
        self._queued = []
        shares = ahead.workers if len(items) >= ahead.workers * MIN_SHARE else 1
        cut = np.linspace(0, len(items), shares + 1).astype(int)
        pool = ahead.pool()
        for a, b in pairwise(cut):
            part = items[a:b]
            # the states to undo the draws with: taken before the worker draws, and kept
            # only once the job exists (a refill switches banks where a state is kept)
            states = [(g, g.bit_generator.state) for _, g, _ in part]
            job = pool.submit(self._draw_next, part)
            for (i, _, _), saved in zip(part, states, strict=True):
                self._saved[i] = saved
                self._job[i] = job

    def settle(self, i: int) -> None:
        """Before env i's generator draws elsewhere (its reset): undo its block drawn ahead."""
        self._queued = [item for item in self._queued if item[0] != i]
        job = self._job[i]
        if job is not None:
            job.result()
            self._job[i] = None
        saved = self._saved[i]
        if saved is not None:
            rng, state = saved
            rng.bit_generator.state = state
            self._saved[i] = None
            self.n_undone += 1

    def wait(self) -> None:
        """Wait until every block being drawn ahead is drawn."""
        for job in set(self._job) - {None}:
            job.result()

    def _angles(self, rows: NDArray[np.int64] | None, raw: Any, noise: Any) -> Any:
        """Measured angle deviations of the encoders: absolute, noisy, quantised, less nominal.

        ``rows``: the envs of ``raw`` (None: all of them, in order).
        """
        if rows is None:
            nominal = self._speed * (self._t * self._h)[:, None]
        else:
            nominal = self._speed[rows] * (self._t[rows] * self._h[rows])[:, None]
        q = self.sensors.quantum
        absolute = nominal + raw
        absolute += noise
        if q > 0.0:
            absolute /= q
            np.round(absolute, out=absolute)
            absolute *= q
        absolute -= nominal
        return absolute

    def reset(
        self,
        i: int,
        raw: NDArray[np.float64],
        rng: np.random.Generator,
        speeds: tuple[float, float],
        control_period: float,
    ) -> NDArray[np.float64]:
        """Start env ``i`` from its raw measurement (angles, y1''); returns its observation."""
        self._speed[i] = speeds
        self._h[i] = control_period
        self._t[i] = 0
        self._draw(i, rng)
        rows = np.array([i])
        noise = self._noise[self._bank[i], 0, i, 0] * self._sigma
        self._used[i] = 1
        angles = self._angles(rows, raw[None, :2], noise[None, :2])[0]
        self._last[i] = angles
        meas = np.array([angles[0], 0.0, angles[1], 0.0, raw[2] + noise[2]]) / self.scales
        self._line[i] = meas
        return meas

    def step(
        self, raw: NDArray[np.float64], rng: Callable[[int], np.random.Generator]
    ) -> NDArray[np.float64]:
        """Measure every env after a step (raw: (n, 3)); returns the observed (n, 5).

        ``rng(i)`` is env i's generator, asked for only when its noise block is used up.
        """
        self.refill(rng)
        used = self._used
        tile, row = np.divmod(used, NOISE_TILE)
        noise = self._noise[self._bank, tile, np.arange(raw.shape[0]), row] * self._sigma
        used += 1
        self._t += 1
        angles = self._angles(None, raw[:, :2], noise[:, :2])
        meas = np.empty((raw.shape[0], N_SENSORS))
        meas[:, 0:4:2] = angles
        np.subtract(angles, self._last, out=meas[:, 1:4:2])
        meas[:, 1:4:2] /= self._h[:, None]
        self._last = angles
        np.add(raw[:, 2], noise[:, 2], out=meas[:, 4])
        meas /= self.scales
        if self.sensors.delay == 0:
            return meas
        size = self._line.shape[1]
        self._head = (self._head + 1) % size
        self._line[:, self._head] = meas
        return self._line[:, (self._head + 1) % size].copy()  # the oldest

    def kernel_buffers(self) -> tuple[Any, ...]:
        """The arrays the compiled vector step reads and writes in place, in its order:
        noise, bank, sigma, used, speed, h, t, last, the quantum, scales, line, head."""
        return (
            self._noise,
            self._bank,
            self._sigma,
            self._used,
            self._speed,
            self._h,
            self._t,
            self._last,
            self.sensors.quantum,
            self.scales,
            self._line,
            self._head,
        )

    def used(self, i: int) -> int:
        """Steps of env ``i``'s noise block already used."""
        return int(self._used[i])

    def load(self, i: int, other: SensorState) -> None:
        """Copy the state of a one-env instance into env ``i`` (after that env's reset)."""
        self._noise[self._bank[i], :, i] = other._noise[other._bank[0], :, 0]
        for name in ("_used", "_last", "_line", "_speed", "_h", "_t"):
            getattr(self, name)[i] = getattr(other, name)[0]


@dataclass(frozen=True)
class Ahead:
    """How a :class:`SensorState` draws ahead: ``pool()`` (its threads), how many of them
    share a job, and the episodes' truncation length."""

    pool: Callable[[], ThreadPoolExecutor]
    workers: int
    max_steps: int


#: The sensor states that draw ahead: before a fork, their jobs are waited for, so that a
#: forked child holds no block half drawn (its parent's threads do not run in it).
_DRAWING_AHEAD: weakref.WeakSet[SensorState] = weakref.WeakSet()


def _settle_all() -> None:
    for state in list(_DRAWING_AHEAD):
        state.wait()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_settle_all)
