"""Independent numpy model of the NN ZMP plant, written from docs/zmp_plant.md: a reader of the
NARX weights file (format version 1) and the closed-loop (parallel) forward simulation
    zmp(k) = net(M(k), M(k-1), M(k-2), zmp(k-1))
with MATLAB's mapminmax scaling to [-1, 1]. It shares no code with the C++ core. The reader checks
only what the tests need (it is not the validator: that is the C++ core's, tested through the FMU)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass
class Narx:
    description: str
    sample_time: float
    sizes: list[int]
    weights: list[Array]  # layer i: sizes[i+1] x sizes[i]
    biases: list[Array]
    activations: list[str]
    input_min: Array
    input_max: Array
    output_min: float
    output_max: float


def read_fields(text: str) -> dict[str, list[str]]:
    """key -> the non-empty text of each of its lines ("key = ..." and its indented continuations)."""
    fields: dict[str, list[str]] = {}
    key = ""
    for raw in text.splitlines():
        if not raw.strip() or raw.strip().startswith("#"):
            continue
        if raw[0] in " \t":
            part = raw.strip()
        else:
            key, part = (s.strip() for s in raw.split("=", 1))
            fields[key] = []
        if key != "description":
            part = part.split("#", 1)[0].strip()
        if part:
            fields[key].append(part)
    return fields


def read_weights(path: Path) -> Narx:
    f = read_fields(path.read_text(encoding="utf-8"))
    assert f["format"] == ["dany-narx"] and f["version"] == ["1"], "not a version 1 dany-narx file"
    assert f["regressors"] == ["M(k) M(k-1) M(k-2) zmp(k-1)"]

    def numbers(key: str) -> Array:
        return np.array([float(x) for line in f[key] for x in line.split()])

    sizes = [int(x) for x in f["layers"][0].split()]
    layers = range(1, len(sizes))
    return Narx(
        description="\n".join(f["description"]),
        sample_time=float(f["sample_time"][0]),
        sizes=sizes,
        weights=[np.array([[float(x) for x in row.split()] for row in f[f"layer.{i}.weights"]]) for i in layers],
        biases=[numbers(f"layer.{i}.biases") for i in layers],
        activations=[f[f"layer.{i}.activation"][0] for i in layers],
        input_min=numbers("input.min"),
        input_max=numbers("input.max"),
        output_min=float(numbers("output.min")[0]),
        output_max=float(numbers("output.max")[0]),
    )


def forward(net: Narx, regressors: Array) -> float:
    """One pass of the network: the unscaled regressors (M(k), M(k-1), M(k-2), zmp(k-1)) -> zmp(k)."""
    gain_in = 2.0 / (net.input_max - net.input_min)
    a = (regressors - net.input_min) * gain_in - 1.0  # mapminmax to [-1, 1]
    for w, b, activation in zip(net.weights, net.biases, net.activations, strict=True):
        a = w @ a + b
        if activation == "tanh":
            a = np.tanh(a)
    gain_out = 2.0 / (net.output_max - net.output_min)
    return float((a[0] + 1.0) / gain_out + net.output_min)  # the reverse mapminmax


def simulate(net: Narx, m: Array, m_init: float = 0.0, zmp_init: float = 0.0) -> Array:
    """zmp(k) for k = 1..len(m), m[k-1] being M(k); M(k-1) = M(k-2) = m_init and zmp(0) = zmp_init."""
    m1 = m2 = m_init
    zmp = zmp_init
    out = np.empty(len(m))
    for k, mk in enumerate(m):
        zmp = forward(net, np.array([mk, m1, m2, zmp]))
        m1, m2 = float(mk), m1
        out[k] = zmp
    return out
