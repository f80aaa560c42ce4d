"""The design task: pick the contact ratio for the operating point
(``SpurGearContactRatio-v0`` and the design ids of :mod:`gear_env.envs.registration`); the
arguments are :class:`~gear_env.envs.config.DesignConfig`'s, the manual is
docs/environment.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gear_env.envs.config import DesignConfig
from gear_env.envs.core import REFERENCE_CONTACT_RATIO, SpurGearTask
from gear_env.envs.plant import OperatingPoint, Plant
from gear_env.envs.spaces import BoundedBox
from gear_env.model.geometry import check_contact_ratio
from gear_env.model.paper import CONTACT_RATIOS
from gear_env.stiffness.registry import is_geometric
from gear_env.support.validation import InputError

__all__ = ["BRUTE_FORCE_POINTS", "CONTINUOUS_HIGH", "CONTINUOUS_LOW", "DesignTask"]

#: Default range of the continuous design space: an addendum coefficient of 0.70 at the
#: low end (equal addenda, the paper's pair); the high end is cut at the geometry's tip
#: interference with the stiffness from the geometry.
CONTINUOUS_LOW, CONTINUOUS_HIGH = 1.2, 2.05
#: Designs of the fine grid the continuous space's brute force evaluates.
BRUTE_FORCE_POINTS = 86


class DesignTask(SpurGearTask):
    """Choose the design contact ratio for each operating point (``SpurGearContactRatio-v0``).

    Built from a :class:`~gear_env.envs.config.DesignConfig` and overrides. The spaces, the
    reward and every argument: docs/environment.md and
    :class:`~gear_env.envs.config.DesignConfig`; :meth:`brute_force` gives the best choice.
    """

    action_mode = "contact_ratio"
    config_type = DesignConfig
    refused_options = ("contact_ratio", "phase")
    options_inside_ranges = True

    def _init_task(self, config: DesignConfig) -> None:
        self.design_space = config.design_space
        self.loss_weight = config.loss_weight
        if self.design_space == "grid":
            self.contact_ratios = self._design_grid(config.contact_ratios)
            return
        bounds = config.design_bounds
        if bounds is None:
            bounds = (CONTINUOUS_LOW, CONTINUOUS_HIGH)
            if is_geometric(self.mesh):
                from gear_env.stiffness.potential_energy import reachable_contact_ratio

                reach = reachable_contact_ratio(self.base_params, self.mesh)
                bounds = (bounds[0], min(bounds[1], reach - 1e-3))
        lo, hi = (check_contact_ratio(self.base_params, b, "design_bounds") for b in bounds)
        if not lo < hi:
            raise InputError(f"design_bounds must be (low, high) with low < high, got {bounds!r}")
        self.design_bounds = (lo, hi)
        # the fine grid of the brute-force regret (and of the design frame)
        self.contact_ratios = tuple(float(c) for c in np.linspace(lo, hi, BRUTE_FORCE_POINTS))

    def _design_grid(self, contact_ratios: tuple[float, ...] | None) -> tuple[float, ...]:
        """The designs of the grid space (default the paper's, those the geometry reaches)."""
        if contact_ratios is not None:
            return contact_ratios
        if not is_geometric(self.mesh):
            return CONTACT_RATIOS
        from gear_env.stiffness.potential_energy import reachable_contact_ratio

        limit = reachable_contact_ratio(self.base_params, self.mesh)
        grid = tuple(c for c in CONTACT_RATIOS if c < limit)
        if len(grid) < 2:
            raise InputError(
                f"the geometry with mesh={self.mesh!r} reaches fewer than 2 of the paper's "
                f"contact ratios (interference from {limit:.4f}): pass contact_ratios"
            )
        return grid

    def _asked_contact_ratios(self) -> dict[str, list[float]]:
        return {"contact_ratios": list(self.contact_ratios)}

    def _init_spaces(self, reference: Plant) -> None:
        if self.design_space == "continuous":
            self.action_space = BoundedBox(-1.0, 1.0, (1,), np.float32)
        else:
            self.action_space = spaces.Discrete(len(self.contact_ratios))
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def design_of(self, action: Any) -> tuple[float, int | None]:
        """The contact ratio an action chooses, and its grid index (None if continuous).

        Continuous: eps = low + (a + 1) / 2 (high - low), a clipped to [-1, 1] (counted).
        """
        a = np.asarray(action)
        if self.design_space == "continuous":
            if a.shape not in ((), (1,)) or not np.issubdtype(a.dtype, np.floating):
                raise InputError(f"action must be one number in [-1, 1], got {action!r}")
            value = float(a.reshape(()))
            if not math.isfinite(value):
                raise InputError(f"action must be finite, got {value!r}")
            if not -1.0 <= value <= 1.0:
                value = min(max(value, -1.0), 1.0)
                self._n_clipped += 1
            lo, hi = self.design_bounds
            return lo + 0.5 * (value + 1.0) * (hi - lo), None
        if a.shape not in ((), (1,)) or not np.issubdtype(a.dtype, np.integer):
            raise InputError(f"action must be an integer index, got {action!r}")
        index = int(a.reshape(()))
        if not 0 <= index < len(self.contact_ratios):
            raise InputError(f"action must be in [0, {len(self.contact_ratios)}), got {index}")
        return self.contact_ratios[index], index

    def _reset(
        self, seed: int | None, options: Mapping[str, Any] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        options = self.check_reset(seed, options)
        gym.Env.reset(self, seed=seed)
        self._n_clipped = 0
        self._point = self._draw_point(options | {"contact_ratio": REFERENCE_CONTACT_RATIO})
        self._shown: tuple[OperatingPoint, int | None, list[float] | None] | None = None
        self._steps = 0
        return self._observe_point(), self._info()

    def _observe_point(self) -> NDArray[np.float32]:
        out = np.zeros(2, dtype=np.float32)
        for i, key in enumerate(("mesh_frequency", "load_torque")):
            rng = self.ranges[key]
            if rng is not None and rng[1] > rng[0]:
                value = getattr(self._point, key)
                out[i] = 2.0 * (value - rng[0]) / (rng[1] - rng[0]) - 1.0
        return out

    def design_vibration(self, point: OperatingPoint) -> float:
        """Steady-state y1 RMS (m) of a design: ``point.contact_ratio`` at its frequency/load."""
        return self._plant(point).y1_rms()

    def design_loss(self, point: OperatingPoint) -> float:
        """Mean sliding power lost in the mesh by the design ``point.contact_ratio`` at its
        frequency and load, over the reference design's at the nominal point.

        The loss is mu H_V M1 omega_1 (:func:`gear_env.model.mesh_losses.tooth_loss_factor`
        of the teeth with that contact ratio; a constant friction coefficient mu, which
        the ratio cancels), so the ratio grows with the speed and the load.
        """
        from gear_env.model.mesh_losses import tooth_loss_factor

        def power(p: OperatingPoint) -> float:
            teeth = self._teeth(p.contact_ratio)
            return tooth_loss_factor(teeth) * p.load_torque * p.mesh_frequency

        nominal = OperatingPoint(
            self.nominal.mesh_frequency, self.nominal.load_torque, REFERENCE_CONTACT_RATIO
        )
        return power(point) / power(nominal)

    def _teeth(self, contact_ratio: float) -> Any:
        """The teeth a contact ratio means (the params' own within 1e-4, else equal addenda)."""
        from gear_env.model.geometry import CONTACT_RATIO_TOLERANCE, equal_addenda
        from gear_env.model.geometry import contact_ratio as contact_ratio_of

        base = self.base_params
        if abs(contact_ratio - contact_ratio_of(base)) <= CONTACT_RATIO_TOLERANCE:
            return base
        return equal_addenda(base, contact_ratio)

    def design_reward(self, point: OperatingPoint) -> tuple[float, dict[str, float]]:
        """The reward of the design ``point.contact_ratio`` at ``point`` and its parts:
        -y1 RMS / the reference design's, minus ``loss_weight`` x :meth:`design_loss`."""
        vib = self.design_vibration(point)
        ref = self.design_vibration(
            OperatingPoint(point.mesh_frequency, point.load_torque, REFERENCE_CONTACT_RATIO)
        )
        parts = {"y1_rms": vib, "y1_rms_reference": ref}
        reward = -vib / ref
        if self.loss_weight > 0.0:
            loss = self.design_loss(point)
            parts["mesh_loss_ratio"] = loss
            reward -= self.loss_weight * loss
        return reward, parts

    def action_masks(self) -> NDArray[np.bool_]:
        """Which designs are feasible at the current operating point (sb3-contrib's
        ``MaskablePPO`` reads this method).

        A design is feasible when its open-loop periodic orbit keeps the teeth in contact
        (the mesh force k (delta + mu delta') stays positive at every control instant):
        where it would not, the linear model has no meaning. If no design is feasible,
        all are allowed (a mask must leave at least one action).
        """
        if self.design_space != "grid":
            raise InputError("action_masks applies to design_space='grid' (a Discrete action)")
        point = self._point
        mask = np.empty(len(self.contact_ratios), dtype=bool)
        for i, eps in enumerate(self.contact_ratios):
            p = self._plant(OperatingPoint(point.mesh_frequency, point.load_torque, eps))
            force = (p.orbit @ p.force_row) * p.stiffness
            mask[i] = bool(force.min() > 0.0)
        if not mask.any():
            mask[:] = True
        return mask

    def brute_force(self, point: OperatingPoint | None = None) -> dict[str, Any]:
        """Evaluate every contact ratio of the grid at an operating point (default current).

        Returns
        -------
        dict
            ``rewards`` (one per action), ``best_action``, ``best_reward``.
        """
        point = self._point if point is None else point
        rewards = [
            self.design_reward(OperatingPoint(point.mesh_frequency, point.load_torque, c))[0]
            for c in self.contact_ratios
        ]
        best = int(np.argmax(rewards))
        return {"rewards": rewards, "best_action": best, "best_reward": rewards[best]}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        eps, index = self.design_of(action)
        point = self._point
        reward, parts = self.design_reward(
            OperatingPoint(point.mesh_frequency, point.load_torque, eps)
        )
        info = self._info(contact_ratio=eps, **parts)
        if self.render_mode is not None:  # what the frame shows: this point's choices
            if index is None:  # continuous: the nearest design of the fine grid
                index = int(np.argmin(np.abs(np.asarray(self.contact_ratios) - eps)))
            self._shown = (point, index, self.brute_force(point)["rewards"])
            self._steps += 1
        self._point = self._draw_point({"contact_ratio": REFERENCE_CONTACT_RATIO})
        return self._observe_point(), float(reward), False, False, info

    def _frame(self) -> NDArray[np.uint8]:
        from gear_env.envs.rendering import DesignFrame

        if self._figure is None:
            self._figure = DesignFrame(self.contact_ratios)
        shown = getattr(self, "_shown", None)
        if shown is None:  # before the first choice: the point to choose for
            return self._figure.draw(None, None, self._title(), self._steps)
        point, chosen, rewards = shown
        title = (
            f"{point.mesh_frequency:g} Hz, {point.load_torque:.3g} N m: chose eps = "
            f"{self.contact_ratios[chosen]:.4f}, reward {rewards[chosen]:.3f}"
        )
        return self._figure.draw(rewards, chosen, title, self._steps)
