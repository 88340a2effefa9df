"""Error paths of the generic FMI 2.0 adapter (fmus/common), exercised through the kinematics FMU
with fmpy's FMU2Slave and a logger that records every message: each misuse must return the
right status AND explain itself through the logger, and nothing may crash the importer."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2Error,
    fmi2False,
    fmi2LastSuccessfulTime,
    fmi2ModelExchange,
    fmi2OK,
    fmi2Terminated,
    fmi2True,
)

from tests.conftest import FMU_DIR
from tests.fmu_fixtures import unzip_fmu
from tests.reference import dh_numpy

KINEMATICS = FMU_DIR / "kinematics.fmu"


class Messages(list[tuple[int, str, str]]):
    """(status, category, message) of every logger call."""

    def text(self) -> str:
        return "\n".join(m for _, _, m in self)

    def errors(self) -> list[str]:
        return [m for s, c, m in self if s == fmi2Error and c == "logStatusError"]


class Slave:
    """An FMU2Slave of the kinematics FMU with a recording logger and value references by name."""

    def __init__(self, unzipped: str, guid: str, vrs: dict[str, int], logging_on: bool = False) -> None:
        self.messages = Messages()
        self.vr = vrs
        self.callbacks = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=guid, unzipDirectory=unzipped, modelIdentifier="kinematics", instanceName="k")
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def initialize(self, **params: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in params.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, values: dict[str, float]) -> None:
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))


def make_callbacks(messages: Messages) -> fmi2CallbackFunctions:
    def logger(_env: Any, _name: bytes, status: int, category: bytes, message: bytes) -> None:
        messages.append((status, category.decode(), message.decode()))

    from fmpy import calloc, free

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = None
    return callbacks


def status_of(call: Callable[..., Any], *args: Any) -> int:
    """The fmi2Status of an fmpy call (fmpy raises for any status but OK)."""
    try:
        call(*args)
    except FMICallException as e:
        return int(e.status)
    return fmi2OK


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> str:
    return unzip_fmu(KINEMATICS, tmp_path_factory)


@pytest.fixture(scope="module")
def description(unzipped: str) -> Any:
    return read_model_description(unzipped)


@pytest.fixture
def new_slave(unzipped: str, description: Any) -> Iterator[Callable[..., Slave]]:
    vrs = {v.name: v.valueReference for v in description.modelVariables}
    made: list[Slave] = []

    def make(logging_on: bool = False) -> Slave:
        made.append(Slave(unzipped, description.guid, vrs, logging_on))
        return made[-1]

    yield make
    for s in made:
        s.fmu.freeInstance()


def raw_library(unzipped: str) -> ctypes.CDLL:
    return ctypes.CDLL(str(Path(unzipped) / "binaries" / "linux64" / "kinematics.so"))


def test_wrong_guid_is_rejected_with_a_message(unzipped: str, description: Any) -> None:
    messages = Messages()
    fmu = FMU2Slave(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=unzipped,
        modelIdentifier="kinematics",
        instanceName="k",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=make_callbacks(messages))
    assert len(messages.errors()) == 1
    assert "wrong GUID {00000000-0000-0000-0000-000000000000}" in messages.errors()[0]
    assert f"expected {description.guid}" in messages.errors()[0]
    fmu.freeLibrary()


def test_model_exchange_and_missing_callbacks_are_rejected(unzipped: str, description: Any) -> None:
    lib = raw_library(unzipped)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    messages = Messages()
    callbacks = make_callbacks(messages)
    guid = description.guid.encode()
    component = lib.fmi2Instantiate(b"k", fmi2ModelExchange, guid, None, ctypes.byref(callbacks), 0, 0)
    assert component is None
    assert "Co-Simulation only" in messages.errors()[0]
    assert lib.fmi2Instantiate(b"k", 1, guid, None, None, 0, 0) is None  # no callbacks: no crash
    assert lib.fmi2Instantiate(b"", 1, guid, None, ctypes.byref(callbacks), 0, 0) is None
    assert "instance name" in messages.errors()[-1]


def test_null_instance_is_safe(unzipped: str) -> None:
    lib = raw_library(unzipped)
    lib.fmi2FreeInstance(None)
    assert lib.fmi2DoStep(None, ctypes.c_double(0), ctypes.c_double(0.1), 1) == fmi2Error
    assert lib.fmi2Terminate(None) == fmi2Error
    assert lib.fmi2GetReal(None, None, ctypes.c_size_t(0), None) == fmi2Error


def test_calls_out_of_order_fail_with_a_message(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2Error
    assert "fmi2DoStep: illegal call sequence: not allowed in state instantiated" in s.messages.errors()[-1]
    # the instance is now in its error state: only reset (or free) gets it going again
    assert status_of(s.fmu.enterInitializationMode) == fmi2Error
    assert "not allowed in state error" in s.messages.errors()[-1]
    s.fmu.reset()
    s.initialize()
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert "fmi2ExitInitializationMode: illegal call sequence" in s.messages.errors()[-1]


def test_get_before_initialization_fails(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    assert status_of(s.get, "left.foot.z") == fmi2Error
    assert "fmi2GetReal: illegal call sequence: not allowed in state instantiated" in s.messages.errors()[-1]


def test_fixed_parameter_cannot_be_set_after_initialization(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.initialize()
    assert status_of(s.set, {"robot.waist.mass": 1.0}) == fmi2Error
    assert "fmi2SetReal: the fixed parameter 'robot.waist.mass' (vr " in s.messages.errors()[-1]
    assert "cannot be set in state stepComplete" in s.messages.errors()[-1]


def test_outputs_cannot_be_set(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.fmu.enterInitializationMode()
    assert status_of(s.set, {"com.z": 0.0}) == fmi2Error
    assert "'com.z'" in s.messages.errors()[-1] and "only parameters and inputs can" in s.messages.errors()[-1]


def test_unknown_value_reference_and_wrong_type(new_slave: Callable[..., Slave], description: Any) -> None:
    s = new_slave()
    s.initialize()
    n = len(description.modelVariables)
    assert status_of(s.fmu.getReal, [n + 7]) == fmi2Error
    assert f"fmi2GetReal: unknown value reference {n + 7} (this FMU has {n} variables)" in s.messages.errors()[-1]
    s.fmu.reset()
    s.initialize()
    assert status_of(s.fmu.getInteger, [s.vr["left.knee"]]) == fmi2Error
    assert "is the Real variable 'left.knee', not a Integer" in s.messages.errors()[-1]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_rejected(new_slave: Callable[..., Slave], value: float) -> None:
    s = new_slave()
    s.initialize()
    assert status_of(s.set, {"left.hip_pitch": 0.2, "left.knee": value}) == fmi2Error
    assert f"the value of 'left.knee' (vr {s.vr['left.knee']}) is {value}" in s.messages.errors()[-1]
    assert "must be finite" in s.messages.errors()[-1]
    # nothing was written (all values are checked before any is set); gets still work in error
    assert s.get("left.hip_pitch", "left.knee") == [0.0, 0.0]


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("robot.left.thigh.mass", -0.1, "robot.left.thigh.mass = -0.1: a mass must be >= 0 kg"),
        ("robot.right.knee.min", 0.5, "robot.right.knee.min = 0.5: must be below robot.right.knee.max"),
        ("robot.left.dh[2].a", -0.11, "robot.left.dh[2].a = -0.11: a DH link length must be >= 0 m"),
        ("robot.hip_offset", 0.0, "robot.hip_offset = 0: must be > 0 m"),
    ],
)
def test_infeasible_parameter_fails_initialization(
    new_slave: Callable[..., Slave], name: str, value: float, text: str
) -> None:
    s = new_slave()
    s.fmu.enterInitializationMode()
    s.set({name: value})
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert "infeasible parameter " + text in s.messages.errors()[0]
    assert "the model rejected its parameters" in s.messages.errors()[-1]
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2Error


def test_a_robot_without_mass_is_named_at_initialisation(new_slave: Callable[..., Slave],
                                                         robot_params: dict[str, float]) -> None:
    """Every mass 0: the CoM outputs read 0 in initialization mode (no NaN failing the read), and
    fmi2ExitInitializationMode names the total mass."""
    s = new_slave()
    s.fmu.enterInitializationMode()
    s.set({name: 0.0 for name in robot_params if name.endswith(".mass")})
    assert s.get("com.x", "com.y", "com.z") == [0.0, 0.0, 0.0]
    assert s.messages.errors() == []
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert "infeasible parameter robot.waist.mass = 0" in s.messages.errors()[0]
    assert "the total mass must be > 0 kg" in s.messages.errors()[0]


def test_outputs_follow_the_inputs_just_set(new_slave: Callable[..., Slave], robot_params: dict[str, float]) -> None:
    """Direct feedthrough: a get right after a set sees the new inputs, without a doStep."""
    s = new_slave()
    s.initialize()
    q = np.array([0.1, 0.5, -0.9, 0.4, -0.1])
    s.set({f"right.{j}": float(v) for j, v in zip(dh_numpy.JOINTS, q, strict=True)})
    pose = dh_numpy.foot_pose(robot_params, "right", q)
    got = s.get("right.foot.x", "right.foot.y", "right.foot.z", "right.foot.R[2,3]")
    np.testing.assert_allclose(got, [*pose[:3, 3], pose[1, 2]], atol=1e-12)


def test_instances_are_independent(new_slave: Callable[..., Slave]) -> None:
    a, b = new_slave(), new_slave()
    a.initialize()
    b.initialize(**{"robot.hip_offset": 0.1})
    a.set({"left.knee": -1.0})
    assert a.get("left.foot.y") != b.get("left.foot.y")
    assert b.get("left.foot.y", "left.knee") == [0.1, 0.0]


def test_get_after_reset_gives_the_start_state(new_slave: Callable[..., Slave], robot_params: dict[str, float]) -> None:
    s = new_slave()
    s.initialize(**{"robot.hip_offset": 0.08})
    s.set({"left.knee": -1.0})
    s.fmu.doStep(0.0, 0.01)
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    # back to the start values: q = 0 and the default robot
    straight = dh_numpy.foot_pose(robot_params, "left", np.zeros(5))
    np.testing.assert_allclose(s.get("left.foot.x", "left.foot.y", "left.foot.z"), straight[:3, 3], atol=1e-12)
    assert s.get("robot.hip_offset") == [robot_params["robot.hip_offset"]]
    s.fmu.exitInitializationMode()
    s.fmu.doStep(0.0, 0.01)


def test_step_arguments_are_checked(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.initialize()
    assert status_of(s.fmu.doStep, 0.0, 0.0) == fmi2Error
    assert "communication step size must be > 0" in s.messages.errors()[-1]
    s.fmu.reset()
    s.initialize()
    assert status_of(s.fmu.doStep, 0.5, 0.01) == fmi2Error
    assert "communication point 0.5 does not match the FMU time 0" in s.messages.errors()[-1]


def test_status_queries(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.initialize()
    s.fmu.doStep(0.0, 0.25)
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.25
    assert s.fmu.getBooleanStatus(fmi2Terminated) == fmi2False
    assert status_of(s.fmu.getStatus, 0) == fmi2Discard  # fmi2DoStepStatus: no asynchronous steps


def test_fmu_state_round_trip(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.initialize()
    s.set({"left.knee": -0.5})
    saved = s.fmu.getFMUstate()
    z = s.get("left.foot.z")
    s.set({"left.knee": -1.5})
    s.fmu.doStep(0.0, 0.1)
    assert s.get("left.foot.z") != z
    s.fmu.setFMUstate(saved)
    assert s.get("left.foot.z", "left.knee") == [z[0], -0.5]
    s.fmu.doStep(0.0, 0.1)  # the time was restored too
    assert status_of(s.fmu.serializeFMUstate, saved) == fmi2Error
    assert "fmi2SerializedFMUstateSize: not supported (canSerializeFMUstate = false)" in s.messages.errors()[-1]
    s.fmu.freeFMUstate(saved)


def test_unsupported_functions_fail_with_a_message(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.initialize()
    assert status_of(s.fmu.getDirectionalDerivative, [5], [0], [1.0]) == fmi2Error
    assert "fmi2GetDirectionalDerivative: not supported" in s.messages.errors()[-1]


def test_debug_logging_categories(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    assert s.messages == []  # logging off: no trace
    s.fmu.setDebugLogging(fmi2True, ["logAll"])
    s.fmu.setupExperiment(startTime=0.0)
    assert (fmi2OK, "logAll", "fmi2SetupExperiment") in s.messages
    s.fmu.setDebugLogging(fmi2False, [])  # every category off, errors included
    count = len(s.messages)
    assert status_of(s.fmu.doStep, 0.0, 0.1) == fmi2Error
    assert len(s.messages) == count
    s.fmu.reset()
    s.fmu.setDebugLogging(fmi2True, ["logStatusError"])
    assert status_of(s.fmu.setDebugLogging, fmi2True, ["logEverything"]) == fmi2Error
    assert "unknown log category 'logEverything'" in s.messages.errors()[-1]


def test_errors_are_logged_with_logging_off(new_slave: Callable[..., Slave]) -> None:
    s = new_slave(logging_on=False)
    assert status_of(s.fmu.terminate) == fmi2Error
    assert s.messages.errors() == ["fmi2Terminate: illegal call sequence: not allowed in state instantiated"]


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs binutils' nm")
def test_only_fmi2_functions_are_exported(unzipped: str) -> None:
    so = Path(unzipped) / "binaries" / "linux64" / "kinematics.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    symbols = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert symbols and all(sym.startswith("fmi2") for sym in symbols), symbols
    assert len(symbols) == 34
