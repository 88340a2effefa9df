"""The test FMUs of "other tools" are valid FMI 2.0 FMUs: fmpy validates their model descriptions
and its own master runs them, so the orchestrator tests rest on FMUs that behave as FMUs do."""

from __future__ import annotations

import pytest
from fmpy import read_model_description, simulate_fmu

from tests.conftest import TEST_FMU_DIR

NAMES = ["gain", "integrator", "counter", "toggle", "sampler", "discarder", "stopper", "failer"]


@pytest.mark.parametrize("name", NAMES)
def test_model_description_is_valid(name: str) -> None:
    md = read_model_description(str(TEST_FMU_DIR / f"{name}.fmu"), validate=True)
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == name


def test_fmpy_runs_the_integrator_and_the_counter() -> None:
    r = simulate_fmu(str(TEST_FMU_DIR / "integrator.fmu"), stop_time=0.5, output_interval=0.1,
                     start_values={"x0": 1.0, "u": 2.0})
    assert r["x"].tolist() == pytest.approx([1.0, 1.2, 1.4, 1.6, 1.8, 2.0])
    r = simulate_fmu(str(TEST_FMU_DIR / "counter.fmu"), stop_time=0.5, output_interval=0.1,
                     start_values={"increment": 3})
    assert r["count"].tolist() == [0, 3, 6, 9, 12, 15]


def test_fmpy_stops_where_the_stopper_ends_the_simulation() -> None:
    r = simulate_fmu(str(TEST_FMU_DIR / "stopper.fmu"), stop_time=1.0, output_interval=0.1,
                     start_values={"t_stop": 0.45})
    assert r["time"][-1] == pytest.approx(0.45)


def test_fmpy_sees_the_failure() -> None:
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_fmu(str(TEST_FMU_DIR / "failer.fmu"), stop_time=1.0, output_interval=0.1,
                     start_values={"t_fail": 0.45})
