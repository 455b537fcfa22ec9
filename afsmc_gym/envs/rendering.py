"""Drawing of the arm and its reference pose; matplotlib is imported only when a frame is first drawn."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled
from numpy.typing import NDArray

from afsmc_gym.dynamics import PlantParams

__all__ = ["ArmRenderer"]


class ArmRenderer:
    """Draws link 1 (length ``l1``) and link 2 (drawn ``2 lce`` long) for the state and, dashed, the reference."""

    def __init__(self, params: PlantParams, human: bool = False, size: int = 400) -> None:
        try:
            import matplotlib

            if not human:
                matplotlib.use("Agg", force=False)
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
            raise DependencyNotInstalled("matplotlib is not installed, run `pip install matplotlib`") from exc
        self.l1, self.l2 = params.l1, 2.0 * params.lce
        self.human = human
        if human:
            import matplotlib.pyplot as plt

            self._plt: Any = plt
            self.fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
        else:
            self._plt = None
            self.fig = Figure(figsize=(size / 100, size / 100), dpi=100)
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot(1, 1, 1)

    def _points(self, q1: float, q2: float) -> tuple[list[float], list[float]]:
        x1, y1 = self.l1 * np.cos(q1), self.l1 * np.sin(q1)
        x2, y2 = x1 + self.l2 * np.cos(q1 + q2), y1 + self.l2 * np.sin(q1 + q2)
        return [0.0, x1, x2], [0.0, y1, y2]

    def draw(self, state: NDArray[np.float64], reference: tuple[float, float], time: float) -> NDArray[np.uint8]:
        ax = self.ax
        ax.clear()
        reach = self.l1 + self.l2
        ax.set_xlim(-1.1 * reach, 1.1 * reach)
        ax.set_ylim(-1.1 * reach, 1.1 * reach)
        ax.set_aspect("equal")
        ax.set_title(f"t = {time:6.2f} s")
        xr, yr = self._points(reference[0], reference[1])
        ax.plot(xr, yr, "--", color="tab:gray", lw=2, label="reference")
        xs, ys = self._points(float(state[0]), float(state[2]))
        ax.plot(xs, ys, "-o", color="tab:blue", lw=4, label="arm")
        ax.legend(loc="lower left")
        self.fig.canvas.draw()
        frame = np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]
        if self.human:
            self._plt.pause(0.001)
        return frame

    def close(self) -> None:
        if self._plt is not None:
            self._plt.close(self.fig)
