"""Identification problems with a known structure, shared by the trainer tests: a PRBS-like input
of held random levels, a linear ARX plant, a nonlinear one, and their scaled, split training data."""

from __future__ import annotations

import numpy as np

from orchestrator.identify.data import REGRESSORS, MapMinMax, regressors, split
from orchestrator.identify.network import scaled_pairs
from orchestrator.identify.training import TrainData


def held_levels(rng: np.random.Generator, n: int, amplitude: float) -> np.ndarray:
    """Random levels in [-amplitude, amplitude] held for 1-14 samples: a PRBS-like excitation."""
    levels: list[float] = []
    while len(levels) < n:
        levels += [rng.uniform(-amplitude, amplitude)] * int(rng.integers(1, 15))
    return np.array(levels[:n])


def linear_arx(m: np.ndarray) -> np.ndarray:
    """zmp(k) = 0.7 zmp(k-1) - 0.05 M(k) - 0.02 M(k-1) - 0.01 M(k-2), from rest."""
    zmp = np.zeros(len(m))
    for k in range(2, len(m)):
        zmp[k] = 0.7 * zmp[k - 1] - 0.05 * m[k] - 0.02 * m[k - 1] - 0.01 * m[k - 2]
    return zmp


def nonlinear(m: np.ndarray) -> np.ndarray:
    """The linear system plus a saturating feedback and a quadratic input term."""
    zmp = np.zeros(len(m))
    for k in range(2, len(m)):
        zmp[k] = (0.7 * zmp[k - 1] - 0.05 * m[k] - 0.02 * m[k - 1] - 0.01 * m[k - 2]
                  + 0.006 * np.tanh(20 * zmp[k - 1]) - 0.05 * m[k] ** 2)
    return zmp


class Problem:
    """A series, its regressors, the scalings fitted on the training block and the scaled, split data."""

    def __init__(self, m: np.ndarray, zmp: np.ndarray) -> None:
        self.m, self.zmp = m, zmp
        x, y = regressors(m, zmp)
        parts = split(len(y))
        self.inputs = MapMinMax.fit(x[parts.train], REGRESSORS)
        self.output = MapMinMax.fit(y[parts.train], ("zmp(k)",))
        self.data = TrainData.from_split(*scaled_pairs(x, y, self.inputs, self.output), parts)
