"""Fitness progress and prediction over a window of generations (SCONE's ``min_progress`` stop condition).

SCONE's spot optimizer keeps the best fitness of each of the last ``window_size`` generations, fits a robust line
through them by Siegel's repeated-median regression (x = generation index), and defines

* ``progress = -slope / |trend at the window centre|`` for minimisation (a relative improvement per generation);
* ``predicted_fitness(k) = trend at generation (current + k)``, written to ``history.txt`` with k = window_size.

``min_progress`` stops a run when the progress is below it, tested from generation ``min_progress_samples`` on.
"""
from __future__ import annotations

from collections import deque

import numpy as np


def repeated_median_regression(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Siegel (1982): slope = median_i median_{j != i} (y_j - y_i) / (x_j - x_i); intercept = median_i (y_i - slope
    x_i). Returns (intercept, slope); needs at least two points with distinct x."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.size
    if n < 2 or y.size != n:
        raise ValueError("repeated median regression needs two or more (x, y) pairs")
    dx = x[None, :] - x[:, None]
    dy = y[None, :] - y[:, None]
    off = ~np.eye(n, dtype=bool)
    slopes = (dy[off] / dx[off]).reshape(n, n - 1)
    slope = float(np.median(np.median(slopes, axis=1)))
    intercept = float(np.median(y - slope * x))
    return intercept, slope


class FitnessTracker:
    """The best fitness of each of the last ``window`` generations, with SCONE's trend, progress and prediction."""

    def __init__(self, window: int, minimize: bool = True):
        self.window = max(int(window), 0)
        self.minimize = minimize
        self.history: deque[float] = deque(maxlen=self.window or None)
        self.samples = 0

    def add(self, generation_best: float) -> None:
        if self.window > 0:
            self.history.append(float(generation_best))
            self.samples += 1

    def trend(self) -> tuple[float, float]:
        """(intercept, slope) of the fitness against the generation index; (0, 0) with fewer than 2 samples."""
        if len(self.history) < 2:
            return 0.0, 0.0
        x = np.arange(self.samples - len(self.history), self.samples)
        return repeated_median_regression(x, np.array(self.history))

    def progress(self) -> float:
        """Relative improvement per generation (positive while improving); 0 with fewer than 2 samples."""
        if len(self.history) < 2:
            return 0.0
        a, b = self.trend()
        centre = a + b * (self.samples - 0.5 * len(self.history))
        imp = b / abs(centre) if centre != 0 else 0.0
        return -imp if self.minimize else imp

    def predicted(self, current_generation: int, steps_ahead: int) -> float:
        """Trend value at generation current_generation + steps_ahead; 0 with fewer than 2 samples."""
        if len(self.history) < 2:
            return 0.0
        a, b = self.trend()
        return a + b * (current_generation + steps_ahead)
