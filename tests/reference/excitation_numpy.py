"""An independent numpy implementation of the excitation signals of docs/excitation.md (no code
shared with components/excitation): the PRBS from the linear recurrence its output sequence
satisfies (not a shift register), the multisine's phases from splitmix64 in Python integers and
its peak from a zero-padded inverse FFT refined by scipy's bounded scalar minimiser."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

CLOCK_PER_BAND = 2.5  # f_clock = 1 / T_b = 2.5 f_max
MIN_ORDER, MAX_ORDER = 3, 31
TIME_TOLERANCE = 1e-9  # relative: a time within 1e-9 max(1, |t|) of an edge counts as past it
PRBS, MULTISINE = 1, 2

# Xilinx XAPP052 (P. Alfke, 1996), table 3: the taps of maximal-length LFSRs, n = 3..31.
XAPP052_TAPS: dict[int, tuple[int, ...]] = {
    3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5), 10: (10, 7),
    11: (11, 9), 12: (12, 6, 4, 1), 13: (13, 4, 3, 1), 14: (14, 5, 3, 1), 15: (15, 14), 16: (16, 15, 13, 4),
    17: (17, 14), 18: (18, 11), 19: (19, 6, 2, 1), 20: (20, 17), 21: (21, 19), 22: (22, 21), 23: (23, 18),
    24: (24, 23, 22, 17), 25: (25, 22), 26: (26, 6, 2, 1), 27: (27, 5, 2, 1), 28: (28, 25), 29: (29, 27),
    30: (30, 6, 4, 1), 31: (31, 28),
}

DEFAULTS: dict[str, float] = {
    "kind": PRBS, "amplitude": 0.02, "f_min": 0.2, "f_max": 10.0, "seed": 1, "start": 0.0, "stop": 0.0,
    "enabled": True, "prbs_order": 0, "period": 0.0,
}

MASK64 = (1 << 64) - 1


def splitmix64(state: int) -> tuple[int, int]:
    """(new state, output) of splitmix64 (Steele, Lea and Flood 2014, Vigna's reference code)."""
    state = (state + 0x9E3779B97F4A7C15) & MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return state, z ^ (z >> 31)


def prbs_order(f_min: float, f_max: float) -> int:
    """The smallest n with (2^n - 1) T_b >= 1 / f_min, T_b = 1 / (2.5 f_max)."""
    for n in range(MIN_ORDER, MAX_ORDER + 1):
        if 2**n - 1 >= CLOCK_PER_BAND * f_max / f_min * (1 - 1e-12):
            return n
    raise ValueError("no PRBS order up to 31 reaches f_min")


def prbs_bits(n: int, seed: int, count: int) -> NDArray[np.int8]:
    """The first `count` bits of the m-sequence: o[m] = XOR of o[m - t] over the taps t, started
    from the register state s = (seed mod (2^n - 1)) + 1 read from its last stage: o[i] = bit
    (n - 1 - i) of s for i < n."""
    length = 2**n - 1
    state = seed % length + 1  # Python's % is never negative
    out = np.zeros(max(count, n), dtype=np.int8)
    for i in range(n):
        out[i] = (state >> (n - 1 - i)) & 1
    taps = XAPP052_TAPS[n]
    for m in range(n, count):
        v = 0
        for t in taps:
            v ^= int(out[m - t])
        out[m] = v
    return out[:count]


def multisine_harmonics(f_min: float, f_max: float, period: float) -> tuple[float, list[int]]:
    """(T, the harmonics k with k / T in [f_min, f_max]); T = period, or 1 / f_min when 0."""
    T = period if period > 0 else 1.0 / f_min
    lo = max(1, math.ceil(f_min * T - 1e-9))
    hi = math.floor(f_max * T + 1e-9)
    return T, list(range(lo, hi + 1))


def multisine_phases(seed: int, count: int) -> NDArray[np.float64]:
    """phi_k = 2 pi u_k, u_k = (splitmix64 output >> 11) / 2^53, in ascending order of k."""
    state = seed & MASK64
    phases = []
    for _ in range(count):
        state, z = splitmix64(state)
        phases.append(2 * math.pi * ((z >> 11) / 2.0**53))
    return np.array(phases)


def unit_sum(harmonics: list[int], phases: NDArray[np.float64], x: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """sum_k cos(2 pi k x + phi_k) at x = tau / T."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    k = np.asarray(harmonics, dtype=float)
    return np.cos(2 * np.pi * np.outer(x, k) + phases).sum(axis=1)


def multisine_peak(harmonics: list[int], phases: NDArray[np.float64]) -> float:
    """max over x of |unit_sum|: sampled on 2^m >= 64 k_max points by an inverse FFT, then the 16
    highest local maxima refined by a bounded minimiser on their grid neighbourhood."""
    m = 1 << max(10, math.ceil(math.log2(64 * harmonics[-1])))
    spectrum = np.zeros(m, dtype=complex)
    spectrum[np.asarray(harmonics)] = np.exp(1j * phases)
    grid = np.real(np.fft.ifft(spectrum)) * m  # sum_k cos(2 pi k j / m + phi_k)
    magnitude = np.abs(grid)
    local = np.flatnonzero((magnitude >= np.roll(magnitude, 1)) & (magnitude >= np.roll(magnitude, -1)))
    best = float(magnitude.max())
    for j in local[np.argsort(magnitude[local])[-16:]]:
        sign = 1.0 if grid[j] >= 0 else -1.0
        found = minimize_scalar(lambda x, s=sign: -s * float(unit_sum(harmonics, phases, x)[0]),
                                bounds=((j - 1) / m, (j + 1) / m), method="bounded",
                                options={"xatol": 1e-14 / m})
        best = max(best, -float(found.fun))
    return best


def excitation(params: Mapping[str, float], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """e(t) of docs/excitation.md at the given times, for the parameters (defaults: DEFAULTS)."""
    p = {**DEFAULTS, **params}
    times = np.asarray(times, dtype=float)
    e = np.zeros_like(times)
    amplitude = float(p["amplitude"])
    if not p["enabled"] or amplitude == 0:
        return e
    eps = TIME_TOLERANCE * np.maximum(1.0, np.abs(times))
    tau = times - float(p["start"])
    on = tau >= -eps
    if float(p["stop"]) > 0:
        on &= times < float(p["stop"]) - eps
    f_min, f_max, seed = float(p["f_min"]), float(p["f_max"]), int(p["seed"])
    if int(p["kind"]) == PRBS:
        n = int(p["prbs_order"]) or prbs_order(f_min, f_max)
        bit_time = 1.0 / (CLOCK_PER_BAND * f_max)
        index = np.floor((np.maximum(tau, 0.0) + eps) / bit_time).astype(np.int64) % (2**n - 1)
        bits = prbs_bits(n, seed, int(index[on].max()) + 1 if on.any() else 1)
        e[on] = np.where(bits[index[on]] == 1, amplitude, -amplitude)
        return e
    T, harmonics = multisine_harmonics(f_min, f_max, float(p["period"]))
    phases = multisine_phases(seed, len(harmonics))
    c = amplitude / multisine_peak(harmonics, phases)
    x = tau[on] / T
    e[on] = c * unit_sum(harmonics, phases, x - np.floor(x))
    return e
