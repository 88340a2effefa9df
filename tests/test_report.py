"""Scenario reports: figures computed from the recorded rows, printed in the run summary.
Expected values are derived by hand from the gain pair's Gauss-Seidel sequence
(a.y = 1, 2, 3, 4, 5 and b.y = 2, 4, 6, 8, 10 at t = 0 .. 0.4 s, see test_master)."""

from __future__ import annotations

from pathlib import Path

import pytest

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
