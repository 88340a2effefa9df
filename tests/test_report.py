"""Scenario reports: figures computed from the recorded rows, printed in the run summary.
Expected values are derived by hand from the gain pair's Gauss-Seidel sequence
(a.y = 1, 2, 3, 4, 5 and b.y = 2, 4, 6, 8, 10 at t = 0 .. 0.4 s, see test_master)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.report import CHATTER_WINDOW, Reports, ReportSpec, ResolvedReport, centred_mean, chatter_rms
from tests.cosim_helpers import run_scenario, write_scenario

PAIR = """
[simulation]
stop = 0.4
step = 0.1
[fmus.a]
path = "@TEST_FMUS@/gain.fmu"
parameters = { k = 0.5, b = 1.0 }
[fmus.b]
path = "@TEST_FMUS@/gain.fmu"
parameters = { k = 2.0 }
[[connections]]
from = "a.y"
to = "b.u"
[[connections]]
from = "b.y"
to = "a.u"
[record]
signals = ["a.y"]
"""


def report(label: str, metric: str, signals: list[str], after: float | None = None) -> str:
    text = f'\n[[report]]\nlabel = "{label}"\nmetric = "{metric}"\nsignals = {signals!r}\n'.replace("'", '"')
    return text + (f"after = {after}\n" if after is not None else "")


@pytest.mark.parametrize(
    ("metric", "signals", "after", "expected"),
    [
        ("max", ["b.y"], None, "10"),
        ("min", ["a.y"], None, "1"),
        ("mean", ["a.y"], None, "3"),
        ("mean", ["a.y"], 0.2, "4"),  # rows at 0.2, 0.3, 0.4 s
        ("max_abs_difference", ["b.y", "a.y"], None, "5"),
        ("max_distance", ["a.*", "b.*"], None, "5.83095"),  # |(u, y)_a - (u, y)_b| at 0.4 s: |(8-5, 5-10)|
        ("fraction_true", ["a.y"], None, "100.00%"),
    ],
)
def test_report_values(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    metric: str,
    signals: list[str],
    after: float | None,
    expected: str,
) -> None:
    run = run_scenario(write_scenario(tmp_path, PAIR + report("figure", metric, signals, after)), capsys=capsys)
    assert run.code == 0, run.stderr
    assert f"  figure: {expected} ({metric})\n" in run.stdout
    # the report's signals are recorded even when [record] does not list them
    assert set(signals[0].replace("*", "y").split()) <= set(run.result().names)


def test_report_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cases = [
        (report("x", "maximum", ["a.y"]), "report[0].metric: unknown metric 'maximum' (did you mean 'max'?)"),
        (report("x", "max", ["a.y", "b.y"]), "report[0].signals: max takes 1 signal name"),
        (report("x", "max", ["a.q"]), "report[0].signals: 'a.q' matches no signal"),
        (report("x", "max", ["a.k"]), "report[0].signals: 'a.k' matches no signal"),  # a parameter
        (report("x", "max_distance", ["a.*", "b.y"]), "give two signals, or two patterns with one '*' each"),
    ]
    for text, message in cases:
        run = run_scenario(write_scenario(tmp_path, PAIR + text), capsys=capsys)
        assert run.code == 2
        assert message in run.stderr and "Traceback" not in run.stderr


# --- chatter_rms: the RMS of a signal minus its centred moving mean ---------------------------

STEP = 0.001


def noisy_signal(n: int) -> np.ndarray:
    """A slow sine (0.5 Hz) plus white noise (fixed seed): the noise is the chatter."""
    t = STEP * np.arange(n)
    return 0.1 * np.sin(2 * np.pi * 0.5 * t) + np.random.default_rng(3).normal(0, 0.002, n)


def numpy_chatter(x: np.ndarray, samples: int) -> float:
    """With uniform samples: x minus the mean of the `samples` (odd) around each point, RMS over the
    points whose window of samples * STEP seconds lies inside the rows: a 51 ms window reaches
    25.5 ms either side, so the first and the last centre of np.convolve's 'valid' part drop out."""
    half = samples // 2
    mean = np.convolve(x, np.ones(samples) / samples, mode="valid")
    return float(np.sqrt(np.mean((x[half + 1:len(x) - half - 1] - mean[1:-1]) ** 2)))


def table_scenario(tmp_path: Path, values: np.ndarray, reports: str) -> Path:
    """The gain FMU (y = u) driven by a table with one row per 1 ms step."""
    rows = "\n".join(f"{STEP * i:.3f},{float(v)!r}" for i, v in enumerate(values))
    (tmp_path / "u.csv").write_text("time,a.u\n" + rows + "\n")
    stop = STEP * (len(values) - 1)
    return write_scenario(tmp_path, f"""
[simulation]
stop = {stop:.3f}
step = {STEP}
[fmus.a]
path = "@TEST_FMUS@/gain.fmu"
parameters = {{ k = 1.0, b = 0.0 }}
[[inputs]]
csv = "u.csv"
[record]
signals = ["a.y"]
""" + reports)


@pytest.mark.parametrize("after", [None, 0.5])
def test_chatter_rms_in_a_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str], after: float | None) -> None:
    x = noisy_signal(1201)
    run = run_scenario(table_scenario(tmp_path, x, report("chatter", "chatter_rms", ["a.y"], after)), capsys=capsys)
    assert run.code == 0, run.stderr
    y = np.array(run.result()["a.y"])
    np.testing.assert_allclose(y, x, rtol=0, atol=1e-15)  # the table's rows, one per step
    rows = y if after is None else y[round(after / STEP):]
    shown = re.search(r"  chatter: ([0-9.e+-]+) \(chatter_rms\)\n", run.stdout)
    assert shown, run.stdout
    # the default window is 0.051 s: 51 samples of 1 ms, centred
    assert float(shown.group(1)) == pytest.approx(numpy_chatter(rows, 51), rel=1e-5)
    assert float(shown.group(1)) == pytest.approx(0.002, rel=0.1)  # the noise's sigma: the sine is slow


def test_chatter_rms_of_a_sine_is_its_moving_mean_attenuation() -> None:
    """A 25 Hz sine sampled at 1 ms: the 51-sample mean of sin(w (t + j h)), j = -25..25, is
    sin(w t) D with D = sin(51 w h / 2) / (51 sin(w h / 2)), so the residual is a sine of amplitude
    (1 - D) and its RMS over whole periods (40 samples each) is (1 - D) / sqrt(2). (The centres
    whose 51 ms window lies inside the rows: all but 26 samples at either end.)"""
    w, n = 2 * np.pi * 25, 52 + 40 * 30
    t = STEP * np.arange(n)
    d = np.sin(51 * w * STEP / 2) / (51 * np.sin(w * STEP / 2))
    assert chatter_rms(t, np.sin(w * t), CHATTER_WINDOW) == pytest.approx((1 - d) / np.sqrt(2), rel=1e-12)
    # a slow signal has next to none: a straight line none at all
    assert chatter_rms(t, 3.0 + 2.0 * t, CHATTER_WINDOW) == pytest.approx(0.0, abs=1e-12)


def test_chatter_rms_on_irregular_times_and_pooled_signals() -> None:
    """Irregular sample times, two signals, a 30 ms window: the metric against a brute-force loop
    over every sample's window."""
    rng = np.random.default_rng(8)
    t = np.cumsum(rng.uniform(0.5e-3, 2e-3, 800))
    x = np.column_stack([np.sin(40 * t) + rng.normal(0, 0.01, len(t)), rng.normal(0, 1, len(t))])
    window = 0.03
    residuals = []
    for i, ti in enumerate(t):
        if ti - window / 2 < t[0] or ti + window / 2 > t[-1]:
            continue  # the window is not whole
        inside = np.abs(t - ti) <= window / 2
        residuals.extend(x[i] - x[inside].mean(axis=0))
    expected = np.sqrt(np.mean(np.square(residuals)))
    assert chatter_rms(t, x, window) == pytest.approx(expected, rel=1e-12)
    # the samples count once per signal: pooling two signals is the RMS of both RMS values
    a, b = chatter_rms(t, x[:, 0], window), chatter_rms(t, x[:, 1], window)
    assert chatter_rms(t, x, window) == pytest.approx(np.sqrt((a**2 + b**2) / 2), rel=1e-12)


def test_centred_mean_against_a_brute_force_loop() -> None:
    """Irregular times, two columns: every row's mean over |t_j - t_i| <= window / 2, the ends over
    the samples there are, and which rows have their whole window."""
    rng = np.random.default_rng(9)
    t = np.cumsum(rng.uniform(0.5e-3, 2e-3, 300))
    x = np.column_stack([np.cos(30 * t), rng.normal(0, 1, len(t))])
    window = 0.02
    mean, full = centred_mean(t, x, window)
    for i, ti in enumerate(t):
        inside = np.abs(t - ti) <= window / 2
        np.testing.assert_allclose(mean[i], x[inside].mean(axis=0), rtol=0, atol=1e-12)
        assert full[i] == (ti - window / 2 >= t[0] and ti + window / 2 <= t[-1])
    assert centred_mean(np.zeros(0), np.zeros(0), window)[1].size == 0


def test_chatter_rms_edge_cases() -> None:
    t = STEP * np.arange(40)  # 39 ms: no whole 51 ms window
    assert np.isnan(chatter_rms(t, np.ones(40), CHATTER_WINDOW))
    assert np.isnan(chatter_rms(np.array([]), np.array([]), CHATTER_WINDOW))
    with pytest.raises(ValueError, match="window must be > 0"):
        chatter_rms(t, np.ones(40), 0.0)
    # a report's window other than the default (set where the ReportSpec is made)
    spec = ReportSpec("c", "chatter_rms", ("x",), -np.inf, "report[0]", window=0.011)
    reports = Reports([ResolvedReport(spec, ["x"], [])], ["x"])
    x = noisy_signal(300)
    half = len(x) // 2  # rows arrive in blocks; the windows span the blocks' boundary
    reports.update(np.column_stack([STEP * np.arange(half), x[:half]]))
    reports.update(np.column_stack([STEP * np.arange(half, len(x)), x[half:]]))
    assert reports.values()[0] == pytest.approx(numpy_chatter(x, 11), rel=1e-12)
