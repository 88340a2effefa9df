"""Conformance reference of the fuzzy FMU, and the independent Mamdani implementation that
tests/test_fuzzy.py compares the C++ core with. Written in numpy from the definitions in the issue
and docs/fuzzy.md, never from the FCL file or the C++ code:

- the sets: seven on [-1, 1] with peaks at k/3, triangles of half-width 1/3, shoulders at the ends;
- the rule base: MacVicar-Whelan's diagonal table, du index = clip(e index + de index, -3, 3);
- Mamdani inference, and the exact centroid of the piecewise-linear aggregated set. Here it is
  found by building each activated set as its own polyline, adding every crossing of every pair
  of them (or of their bounded sum with 1) as a further vertex, and integrating the resulting
  polyline, whose pieces are then linear, with the trapezoid formulas (the C++ instead walks the
  line pieces between common breakpoints). The sampled centroid is the midpoint rule on N points;
- the incremental PD: e, de, scaling and clipping, dU = Gdu du, M = clamp(M + dU).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs

NAMES = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
PEAKS = tuple((k - 3) / 3 for k in range(7))

# The FMU's default parameters (docs/fuzzy.md).
DEFAULTS: dict[str, float] = {"Ge": 20.0, "Gde": 5.0, "Gdu": -0.015, "M_min": -0.4, "M_max": 0.4, "M0": 0.0,
                              "enabled": 1.0, "defuzz_resolution": 0.0}

Points = tuple[NDArray[np.float64], NDArray[np.float64]]  # a piecewise-linear set, held outside
Condition = tuple  # ("is", input, term) | ("not", c) | ("and", a, b) | ("or", a, b)


def seven_sets() -> list[Points]:
    third = 1 / 3
    sets = [(np.array([-1.0, -2 * third]), np.array([1.0, 0.0]))]
    for c in PEAKS[1:-1]:
        sets.append((np.array([c - third, c, c + third]), np.array([0.0, 1.0, 0.0])))
    sets.append((np.array([2 * third, 1.0]), np.array([0.0, 1.0])))
    return sets


def mac_vicar_whelan() -> list[tuple[Condition, int]]:
    """The 49 rules: (e IS i AND de IS j) -> du IS clip(i + j) (indices 0..6 for NB..PB)."""
    return [(("and", ("is", "e", i), ("is", "de", j)), int(np.clip(i + j - 6, -3, 3)) + 3)
            for i in range(7) for j in range(7)]


@dataclass
class MamdaniSystem:
    inputs: dict[str, list[Points]]
    output: list[Points]
    lo: float
    hi: float
    rules: list[tuple[Condition, int]]
    and_op: str = "min"   # min | prod | bdif
    or_op: str = "max"    # max | asum | bsum
    act: str = "min"      # min | prod
    accu: str = "max"     # max | bsum
    default: float = 0.0
    clip_inputs: dict[str, tuple[float, float]] = field(default_factory=dict)


def default_system() -> MamdaniSystem:
    return MamdaniSystem({"e": seven_sets(), "de": seven_sets()}, seven_sets(), -1.0, 1.0, mac_vicar_whelan())


def _t_norm(op: str, a: float, b: float) -> float:
    return {"min": min(a, b), "prod": a * b, "bdif": max(0.0, a + b - 1)}[op]


def _s_norm(op: str, a: float, b: float) -> float:
    return {"max": max(a, b), "asum": a + b - a * b, "bsum": min(1.0, a + b)}[op]


def truth(system: MamdaniSystem, c: Condition, degrees: dict[str, list[float]]) -> float:
    kind = c[0]
    if kind == "is":
        return degrees[c[1]][c[2]]
    if kind == "not":
        return 1 - truth(system, c[1], degrees)
    a, b = truth(system, c[1], degrees), truth(system, c[2], degrees)
    return _t_norm(system.and_op, a, b) if kind == "and" else _s_norm(system.or_op, a, b)


def firing(system: MamdaniSystem, values: dict[str, float]) -> list[tuple[int, float]]:
    """(output term, strength) of every rule."""
    degrees = {}
    for name, sets in system.inputs.items():
        x = values[name]
        if name in system.clip_inputs:
            x = float(np.clip(x, *system.clip_inputs[name]))
        degrees[name] = [float(np.interp(x, xs, ys)) for xs, ys in sets]
    return [(term, truth(system, cond, degrees)) for cond, term in system.rules]


def _contributions(system: MamdaniSystem, fired: list[tuple[int, float]]) -> list[tuple[Points, float]]:
    """The activated sets: one per output term (ACCU MAX: its strongest rule) or per rule (BSUM)."""
    if system.accu == "max":
        best: dict[int, float] = {}
        for term, w in fired:
            best[term] = max(best.get(term, 0.0), w)
        return [(system.output[t], w) for t, w in sorted(best.items()) if w > 0]
    return [(system.output[t], w) for t, w in fired if w > 0]


def _activated_polyline(points: Points, w: float, act: str, lo: float, hi: float) -> Points:
    xs, ys = points
    grid = [lo, hi, *xs[(xs > lo) & (xs < hi)]]
    if act == "min":
        d = ys - w
        k = np.flatnonzero(d[:-1] * d[1:] < 0)
        grid += list(xs[k] + d[k] / (d[k] - d[k + 1]) * (xs[k + 1] - xs[k]))
    g = np.unique(np.clip(grid, lo, hi))
    mu = np.interp(g, xs, ys)
    return g, (np.minimum(w, mu) if act == "min" else w * mu)


def _crossings(g: NDArray[np.float64], d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Where the piecewise-linear d (values at g) changes sign inside a piece."""
    k = np.flatnonzero(d[:-1] * d[1:] < 0)
    return g[k] + d[k] / (d[k] - d[k + 1]) * (g[k + 1] - g[k])


def _aggregate(lines: list[Points], accu: str, x: NDArray[np.float64]) -> NDArray[np.float64]:
    values = np.array([np.interp(x, g, v) for g, v in lines])
    return values.max(axis=0) if accu == "max" else np.minimum(1.0, values.sum(axis=0))


def exact_centroid(system: MamdaniSystem, fired: list[tuple[int, float]]) -> float:
    contributions = _contributions(system, fired)
    if not contributions:
        return system.default
    lines = [_activated_polyline(p, w, system.act, system.lo, system.hi) for p, w in contributions]
    vertices = [np.concatenate([g for g, _ in lines])]
    if system.accu == "max":
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                g = np.union1d(lines[i][0], lines[j][0])
                vertices.append(_crossings(g, np.interp(g, *lines[i]) - np.interp(g, *lines[j])))
    else:
        g = np.unique(vertices[0])
        vertices.append(_crossings(g, np.array([np.interp(g, *line) for line in lines]).sum(axis=0) - 1))
    x = np.unique(np.concatenate(vertices))
    f = _aggregate(lines, system.accu, x)
    u, v, p, q = x[:-1], x[1:], f[:-1], f[1:]
    area = float(np.sum((v - u) * (p + q) / 2))
    moment = float(np.sum((v - u) * (u * (2 * p + q) + v * (p + 2 * q)) / 6))
    return moment / area if area > 0 else system.default


def sampled_centroid(system: MamdaniSystem, fired: list[tuple[int, float]], n: int) -> float:
    """The midpoint rule on n points of [lo, hi]."""
    contributions = _contributions(system, fired)
    x = system.lo + (np.arange(n) + 0.5) * (system.hi - system.lo) / n
    if not contributions:
        return system.default
    values = []
    for (xs, ys), w in contributions:
        mu = np.interp(x, xs, ys)
        values.append(np.minimum(w, mu) if system.act == "min" else w * mu)
    stacked = np.array(values)
    f = stacked.max(axis=0) if system.accu == "max" else np.minimum(1.0, stacked.sum(axis=0))
    return float(np.sum(x * f) / np.sum(f)) if np.sum(f) > 0 else system.default


def infer(system: MamdaniSystem, values: dict[str, float], resolution: int = 0) -> float:
    fired = firing(system, values)
    return exact_centroid(system, fired) if resolution == 0 else sampled_centroid(system, fired, resolution)


def simulate_pd(zmp_ref: Sequence[float], zmp: Sequence[float], params: dict[str, float] | None = None,
                system: MamdaniSystem | None = None) -> dict[str, NDArray[np.float64]]:
    """The controller over samples 0..n-1: sample 0 is the start (M0, de = dU = 0, and e(0) is the
    error before the first step), sample k >= 1 one controller step with the k-th inputs."""
    p = {**DEFAULTS, **(params or {})}
    system = system or default_system()
    n = len(zmp_ref)
    out = {name: np.zeros(n) for name in ("e", "de", "dU", "M", "e_n", "de_n", "du")}
    e_prev = float(zmp_ref[0]) - float(zmp[0])
    m = p["M0"]
    out["e"][0], out["M"][0] = e_prev, m
    for k in range(1, n):
        e = float(zmp_ref[k]) - float(zmp[k])
        de = e - e_prev
        e_prev = e
        e_n = min(1.0, max(-1.0, p["Ge"] * e))
        de_n = min(1.0, max(-1.0, p["Gde"] * de))
        du = infer(system, {"e": e_n, "de": de_n}, int(p["defuzz_resolution"])) if p["enabled"] else 0.0
        du_scaled = p["Gdu"] * du
        if p["enabled"]:
            m = min(p["M_max"], max(p["M_min"], m + du_scaled))
        for name, value in (("e", e), ("de", de), ("dU", du_scaled), ("M", m), ("e_n", e_n), ("de_n", de_n),
                            ("du", du)):
            out[name][k] = value
    return out


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    """The FMU with its default parameters (params, the robot's, do not concern it)."""
    held = held_inputs(inputs, times)
    run = simulate_pd(held["zmp_ref"], held["zmp"])
    return {"time": times, "M": run["M"], "e": run["e"], "de": run["de"], "dU": run["dU"]}
