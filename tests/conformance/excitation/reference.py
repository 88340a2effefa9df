"""Conformance reference of the excitation FMU with its default parameters (docs/excitation.md):
y = u + e, e from the independent numpy implementation tests/reference/excitation_numpy.py."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs, snap_noise
from tests.reference import excitation_numpy


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    del params  # the excitation has no robot parameters
    u = held_inputs(inputs, times)["u"]
    e = excitation_numpy.excitation(excitation_numpy.DEFAULTS, times)
    return {"time": times, "y": snap_noise(u + e), "e": e}
