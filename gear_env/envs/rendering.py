"""Frames of the two tasks, drawn on a private Agg canvas (no pyplot state, no backend switch).

A frame is drawn in two parts: the static part (axes, labels, limits fixed for the
episode, the open-loop reference) once per episode, and the moving lines and text on
top of a saved copy of it each frame (blitting), so a frame costs a few milliseconds
(``benchmarks/bench_render.py`` prints the rate against ``render_fps``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DesignFrame", "TorqueFrame"]

#: Frame size, pixels (width, height).
FRAME_SIZE = (640, 480)
_DPI = 80


def _canvas() -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(FRAME_SIZE[0] / _DPI, FRAME_SIZE[1] / _DPI), dpi=_DPI)
    return fig, FigureCanvasAgg(fig)


def _pixels(canvas: Any) -> NDArray[np.uint8]:
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


class TorqueFrame:
    """y1 with its open-loop reference, the torque correction and k over 4 mesh periods.

    Parameters
    ----------
    spm : int
        Control periods per mesh period.
    y1_reference : ndarray, shape (n_phases,)
        Open-loop y1 - static on the periodic orbit at each control phase, m.
    stiffness : ndarray, shape (n_phases,)
        k at each control phase, N/m.
    max_torque : float
        N m of action 1 (the torque axis is +-max_torque).
    title : str
        The operating point, for the title.
    """

    def __init__(
        self,
        spm: int,
        y1_reference: NDArray[np.float64],
        stiffness: NDArray[np.float64],
        max_torque: float,
        title: str,
    ):
        self.window = 4 * spm
        self.spm = spm
        self.reference = np.asarray(y1_reference) * 1e9
        self.stiffness = np.asarray(stiffness) / 1e8
        self.fig, self.canvas = _canvas()
        ax1, ax2, ax3 = self.fig.subplots(3, 1, sharex=True)
        self.fig.subplots_adjust(left=0.12, right=0.97, top=0.9, bottom=0.1, hspace=0.15)
        x = np.arange(-self.window + 1, 1) / spm
        self.x = x
        amp = max(float(np.abs(self.reference).max()), 1e-3)
        ax1.set_ylim(-1.6 * amp, 1.6 * amp)  # fixed for the episode: a video does not jump
        ax2.set_ylim(-1.1 * max_torque, 1.1 * max_torque)
        k_lo, k_hi = float(self.stiffness.min()), float(self.stiffness.max())
        pad = 0.1 * max(k_hi - k_lo, 1e-3 * k_hi)
        ax3.set_ylim(k_lo - pad, k_hi + pad)
        ax3.set_xlim(x[0], x[-1])
        ax1.set_ylabel("y1 - static [nm]")
        ax2.set_ylabel("torque corr. [N m]")
        ax3.set_ylabel("k [1e8 N/m]")
        ax3.set_xlabel("mesh periods before now")
        ax2.axhline(0.0, color="0.8", lw=0.8)
        self.fig.suptitle(title, fontsize=10)
        (self.ref_line,) = ax1.plot(
            x,
            np.full_like(x, np.nan),
            "--",
            color="0.55",
            lw=1.2,
            label="open loop",
            animated=True,
        )
        (self.y1_line,) = ax1.plot(
            x, np.full_like(x, np.nan), color="C0", lw=1.5, label="controlled", animated=True
        )
        ax1.legend(loc="upper left", fontsize=8, ncol=2)
        (self.torque_line,) = ax2.step(
            x, np.full_like(x, np.nan), where="post", color="C3", lw=1.2, animated=True
        )
        (self.k_line,) = ax3.step(
            x, np.full_like(x, np.nan), where="post", color="C2", lw=1.2, animated=True
        )
        self.text = ax1.text(
            0.99,
            0.95,
            "",
            transform=ax1.transAxes,
            ha="right",
            va="top",
            fontsize=9,
            family="monospace",
            animated=True,
        )
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(
        self,
        phases: Sequence[int],
        y1: Sequence[float],
        torque: Sequence[float],
        step: int,
        reward: float,
        episode_return: float,
    ) -> NDArray[np.uint8]:
        """The frame after ``step`` steps; ``phases``, ``y1`` (m) and ``torque`` (N m) are
        the recorded steps, oldest first (at most 4 mesh periods), ending now."""
        n = self.window
        m = min(len(y1), n)
        j_now = phases[-1] if len(phases) else 0
        # Phases of the whole window, ending at the current one (the reference runs back
        # before the first step too: the open-loop orbit the episode started on).
        window_phases = (j_now - np.arange(n - 1, -1, -1)) % self.reference.size
        self.ref_line.set_ydata(self.reference[window_phases])
        self.k_line.set_ydata(self.stiffness[window_phases])
        y = np.full(n, np.nan)
        t = np.full(n, np.nan)
        if m:
            y[n - m :] = np.asarray(y1)[-m:] * 1e9
            t[n - m :] = np.asarray(torque)[-m:]
        self.y1_line.set_ydata(y)
        self.torque_line.set_ydata(t)
        self.text.set_text(f"step {step:5d}  reward {reward:9.3f}  return {episode_return:10.2f}")
        self.canvas.restore_region(self.background)
        for artist in (self.ref_line, self.y1_line, self.torque_line, self.k_line, self.text):
            self.fig.draw_artist(artist)
        return _pixels(self.canvas)


class DesignFrame:
    """The designs at the operating point: each one's reward, the chosen and the best."""

    def __init__(self, contact_ratios: Sequence[float]):
        self.contact_ratios = list(contact_ratios)
        self.fig, self.canvas = _canvas()
        self.ax = self.fig.subplots()
        self.fig.subplots_adjust(left=0.12, right=0.97, top=0.88, bottom=0.12)

    def draw(
        self,
        rewards: Sequence[float] | None,
        chosen: int | None,
        title: str,
        step: int,
    ) -> NDArray[np.uint8]:
        """The frame: one bar per design (y1 RMS relative to eps = 1.6456, lower is
        better), the chosen one in red, the best one outlined; ``rewards`` None before
        the first choice."""
        ax = self.ax
        ax.clear()
        labels = [f"{c:.4f}" for c in self.contact_ratios]
        if rewards is None:
            values = np.zeros(len(labels))
        else:
            values = -np.asarray(rewards)
        colors = ["C0"] * len(labels)
        if chosen is not None:
            colors[chosen] = "C3"
        bars = ax.bar(labels, values, color=colors)
        if rewards is not None:
            best = int(np.argmax(rewards))
            bars[best].set_edgecolor("k")
            bars[best].set_linewidth(2.0)
        ax.set_ylim(0.0, max(1.2, float(values.max()) * 1.1 if values.size else 1.2))
        ax.axhline(1.0, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel("design contact ratio (red: chosen, outlined: best)")
        ax.set_ylabel("y1 RMS / y1 RMS at eps = 1.6456")
        ax.tick_params(axis="x", labelsize=8)
        self.fig.suptitle(f"{title}   step {step}", fontsize=10)
        self.canvas.draw()
        return _pixels(self.canvas)
