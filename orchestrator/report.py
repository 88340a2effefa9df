"""Scenario reports: figures of merit computed from the recorded rows as they are written, and
printed in the run's summary ("the ZMP stays inside the support polygon 99.7 % of the time",
"the servo feet follow their targets within 1.2 mm").

    [[report]]
    label = "servo foot tracking, left [m]"
    metric = "max_distance"
    signals = ["kinematics.left.foot.*", "gait.target.left.*"]   # one '*' each: paired components
    after = 0.5                                                    # optional: ignore earlier rows

Metrics: max, min, max_abs, mean, fraction_true (one signal or pattern: the share of rows
where it is non-zero, over every match); max_abs_difference, max_distance (two signals or
two patterns with one '*' each, paired by what the '*' matches on both sides, a join: the largest
component-wise difference, or the largest Euclidean distance between the two vectors) and nrmse
(a model's signal against a reference: RMSE of the difference over the reference's range, max -
min, over the rows reported); fraction_between (three signals x, lower, upper: the share of rows
with lower <= x <= upper); chatter_rms (one signal or pattern: the RMS of the signal minus its
centred moving mean over `window` seconds, default 0.051 s, i.e. its content faster than the
window; the samples whose whole window lies inside the rows reported count, pooled over every
match)."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from orchestrator.errors import DanyError

ONE_SIGNAL = ("max", "min", "max_abs", "mean", "fraction_true", "chatter_rms")
TWO_SIGNALS = ("max_abs_difference", "max_distance", "nrmse")
THREE_SIGNALS = ("fraction_between",)
METRICS = ONE_SIGNAL + TWO_SIGNALS + THREE_SIGNALS
FRACTIONS = ("fraction_true", "fraction_between")
CHATTER_WINDOW = 0.051  # s: chatter_rms's default window (51 samples of 1 ms, centred)
TIME_TOLERANCE = 1e-9  # s: a sample at exactly half a window from the centre is inside it


@dataclass(frozen=True)
class ReportSpec:
    label: str
    metric: str
    signals: tuple[str, ...]
    after: float
    key: str  # "report[i]"
    window: float = CHATTER_WINDOW  # s: chatter_rms's centred moving-mean window, > 0


@dataclass
class ResolvedReport:
    spec: ReportSpec
    a: list[str]  # variable names (fmu.var); for two-signal metrics paired with b
    b: list[str]
    c: list[str] = field(default_factory=list)  # fraction_between: a between b and c


ErrorFactory = Callable[[str, str], DanyError]


def resolve(specs: Sequence[ReportSpec], names: Sequence[str], error: ErrorFactory) -> list[ResolvedReport]:
    """Match each report's signals against the variables that can be recorded."""
    resolved = []
    for spec in specs:
        if spec.metric in ONE_SIGNAL:
            a = _matches(spec.signals[0], names, spec.key, error)
            resolved.append(ResolvedReport(spec, [n for n, _ in a], []))
            continue
        if spec.metric in THREE_SIGNALS:
            if any("*" in s for s in spec.signals):
                raise error(f"{spec.key}.signals", f"{spec.metric} takes three signal names (no patterns)")
            x, lo, hi = ([_matches(s, names, spec.key, error)[0][0]] for s in spec.signals)
            resolved.append(ResolvedReport(spec, x, lo, hi))
            continue
        left, right = spec.signals
        if left.count("*") != right.count("*") or left.count("*") > 1:
            raise error(f"{spec.key}.signals", "give two signals, or two patterns with one '*' each")
        a = _matches(left, names, spec.key, error)
        if "*" not in left:
            b = _matches(right, names, spec.key, error)
            resolved.append(ResolvedReport(spec, [a[0][0]], [b[0][0]]))
            continue
        # Paired by what the '*' matches on both sides (a join): foot.x with target.x, and so on.
        known = set(names)
        pairs = [(n, b) for n, part in a if (b := right.replace("*", part)) in known]
        if not pairs:
            raise error(f"{spec.key}.signals", f"no signal matching '{left}' has a counterpart matching '{right}'")
        resolved.append(ResolvedReport(spec, [a for a, _ in pairs], [b for _, b in pairs]))
    return resolved


def _matches(pattern: str, names: Sequence[str], key: str, error: ErrorFactory) -> list[tuple[str, str]]:
    regex = re.compile(re.escape(pattern).replace(r"\*", "(.+)"))
    found = [(n, m.group(1) if m.groups() else "") for n in names if (m := regex.fullmatch(n))]
    if not found:
        raise error(f"{key}.signals", f"'{pattern}' matches no signal (an input, output or local variable)")
    return found


class Reports:
    """Accumulates every report over the row blocks it is given (time in column 0)."""

    def __init__(self, reports: list[ResolvedReport], columns: Sequence[str]) -> None:
        index = {name: i + 1 for i, name in enumerate(columns)}
        self.reports = reports
        self._a = [np.array([index[n] for n in r.a]) for r in reports]
        self._b = [np.array([index[n] for n in r.b], dtype=int) for r in reports]
        self._c = [np.array([index[n] for n in r.c], dtype=int) for r in reports]
        self._value = [np.nan] * len(reports)
        self._count = [0] * len(reports)
        self._sum = [0.0] * len(reports)
        self._range = [(np.inf, -np.inf)] * len(reports)  # nrmse: the reference's min and max
        # chatter_rms needs every row's neighbours on both sides: its rows are kept until values().
        self._blocks: list[list[np.ndarray]] = [[] for _ in reports]

    def update(self, rows: np.ndarray) -> None:
        for i, r in enumerate(self.reports):
            block = rows[rows[:, 0] >= r.spec.after - 1e-12]
            if not len(block):
                continue
            a = block[:, self._a[i]]
            metric = r.spec.metric
            if metric == "chatter_rms":
                self._blocks[i].append(np.column_stack([block[:, 0], a]))
                continue
            if metric in ("mean", "fraction_true", "fraction_between", "nrmse"):
                if metric == "fraction_true":
                    values = a != 0
                elif metric == "fraction_between":
                    values = (block[:, self._b[i]] <= a) & (a <= block[:, self._c[i]])
                elif metric == "nrmse":
                    reference = block[:, self._b[i]]
                    values = (a - reference) ** 2
                    lo, hi = self._range[i]
                    self._range[i] = (min(lo, float(reference.min())), max(hi, float(reference.max())))
                else:
                    values = a
                self._sum[i] += float(values.sum())
                self._count[i] += values.size
                continue
            if metric == "max_distance":
                value = float(np.sqrt(((a - block[:, self._b[i]]) ** 2).sum(axis=1)).max())
            elif metric == "max_abs_difference":
                value = float(np.abs(a - block[:, self._b[i]]).max())
            elif metric == "max_abs":
                value = float(np.abs(a).max())
            else:
                value = float(a.max() if metric == "max" else a.min())
            old = self._value[i]
            better = min if metric == "min" else max
            self._value[i] = value if np.isnan(old) else better(old, value)

    def values(self) -> list[float]:
        out = []
        for i, r in enumerate(self.reports):
            if r.spec.metric == "chatter_rms":
                blocks = self._blocks[i]
                rows = np.concatenate(blocks) if blocks else np.empty((0, 1 + len(r.a)))
                out.append(chatter_rms(rows[:, 0], rows[:, 1:], r.spec.window))
            elif r.spec.metric == "nrmse":
                lo, hi = self._range[i]
                rms = np.sqrt(self._sum[i] / self._count[i]) if self._count[i] else float("nan")
                out.append(float(rms / (hi - lo)) if hi > lo else float("nan"))
            elif r.spec.metric in ("mean", *FRACTIONS):
                out.append(self._sum[i] / self._count[i] if self._count[i] else float("nan"))
            else:
                out.append(self._value[i])
        return out

    def lines(self) -> list[str]:
        text = []
        for r, value in zip(self.reports, self.values(), strict=True):
            shown = f"{value:.2%}" if r.spec.metric in (*FRACTIONS, "nrmse") else f"{value:.6g}"
            text.append(f"{r.spec.label}: {shown} ({r.spec.metric})")
        return text


def centred_mean(time: np.ndarray, values: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray]:
    """The centred moving mean of each column of `values` (rows at `time`, non-decreasing): at t_i
    the mean of the samples with |t_j - t_i| <= window / 2, and which rows have their whole window
    inside [time[0], time[-1]] (near the ends the mean is over fewer samples)."""
    if not window > 0:
        raise ValueError(f"the moving mean's window must be > 0 s, got {window:g}")
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if not len(time):
        return values.copy(), np.zeros(0, dtype=bool)
    values = values.reshape(len(time), -1)
    half = window / 2
    lo = np.searchsorted(time, time - half - TIME_TOLERANCE, side="left")
    hi = np.searchsorted(time, time + half + TIME_TOLERANCE, side="right")
    full = (time - half >= time[0] - TIME_TOLERANCE) & (time + half <= time[-1] + TIME_TOLERANCE)
    offset = values.mean(axis=0)
    sums = np.vstack([np.zeros((1, values.shape[1])), np.cumsum(values - offset, axis=0)])  # less rounding
    return (sums[hi] - sums[lo]) / (hi - lo)[:, None] + offset, full


def chatter_rms(time: np.ndarray, values: np.ndarray, window: float) -> float:
    """RMS of each column of `values` minus its centred moving mean (centred_mean), pooled over the
    columns; only the samples whose whole window lies inside [time[0], time[-1]] count (NaN when
    none does). Time is non-decreasing."""
    mean, full = centred_mean(time, values, window)
    if not full.any():
        return float("nan")
    return float(np.sqrt(np.mean((np.asarray(values, dtype=float).reshape(mean.shape) - mean)[full] ** 2)))
