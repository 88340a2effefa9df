"""The linear ARX baseline of the NN ZMP plant, on the NARX network's own regressors
(docs/identification.md):

    zmp(k) = b0*M(k) + b1*M(k-1) + b2*M(k-2) + a*zmp(k-1) + c

fitted by least squares (numpy.linalg.lstsq) with the intercept c. A network that does not beat
it on the test data has learnt nothing the linear model does not know."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrator.errors import DanyError
from orchestrator.identify.data import MAX_LAG, REGRESSORS

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Arx:
    """coefficients: (b0, b1, b2, a) of the regressors M(k), M(k-1), M(k-2), zmp(k-1); intercept: c."""

    coefficients: Array
    intercept: float

    @classmethod
    def fit(cls, x: ArrayLike, y: ArrayLike) -> Arx:
        """Least squares on the training rows x = [M(k), M(k-1), M(k-2), zmp(k-1)] and targets y = zmp(k)
        (data.regressors, restricted to the training indices)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if x.ndim != 2 or x.shape[1] != len(REGRESSORS) or y.shape != (len(x),):
            raise DanyError(f"ARX fit: expected rows of the {len(REGRESSORS)} regressors and one target per row, "
                            f"got shapes {x.shape} and {y.shape}")
        design = np.column_stack([x, np.ones(len(x))])
        unknowns = design.shape[1]
        if len(x) < unknowns:
            raise DanyError(f"ARX fit: {len(x)} training rows for {unknowns} unknowns (4 coefficients and the "
                            f"intercept)")
        theta, _, rank, _ = np.linalg.lstsq(design, y, rcond=None)
        if rank < unknowns:
            raise DanyError(f"ARX fit: the training regressors (with the intercept) have rank {rank}, not {unknowns}: "
                            f"the input M does not excite the plant enough to identify it")
        return cls(theta[:-1].copy(), float(theta[-1]))

    def predict_one_step(self, x: ArrayLike) -> Array:
        """Series-parallel (open-loop) prediction of zmp(k) from regressor rows with the measured zmp(k-1)."""
        return np.asarray(x, dtype=float) @ self.coefficients + self.intercept

    def simulate(self, m: ArrayLike, zmp0: float) -> Array:
        """Parallel (free-run) simulation: zmp(k) for k = 2 .. N-1 from M(0 .. N-1), feeding back its
        own zmp(k-1); zmp0 is the start, zmp(1) (the measured value before the first simulated sample).
        The result lines up with data.regressors' targets."""
        m = np.asarray(m, dtype=float)
        if m.ndim != 1 or len(m) < MAX_LAG + 1:
            raise DanyError(f"ARX simulate: M must be a series of at least {MAX_LAG + 1} samples, got shape {m.shape}")
        b0, b1, b2, a = (float(v) for v in self.coefficients)
        drive = b0 * m[2:] + b1 * m[1:-1] + b2 * m[:-2] + self.intercept
        out = np.empty(len(drive))
        zmp = float(zmp0)
        for i, u in enumerate(drive):
            zmp = a * zmp + u
            out[i] = zmp
        return out


def nrmse(measured: ArrayLike, simulated: ArrayLike) -> float:
    """Normalised RMSE: sqrt(mean((measured - simulated)^2)) / (max(measured) - min(measured))."""
    measured, simulated = np.asarray(measured, dtype=float), np.asarray(simulated, dtype=float)
    if measured.shape != simulated.shape or measured.ndim != 1 or len(measured) == 0:
        raise DanyError(f"NRMSE: expected two series of the same length, got shapes {measured.shape} "
                        f"and {simulated.shape}")
    span = float(measured.max() - measured.min())
    if not span > 0:
        raise DanyError("NRMSE: the measured series is constant, its range (max - min) is 0")
    return float(np.sqrt(np.mean((measured - simulated) ** 2)) / span)
