"""The pendulum FMU (thesis section 4.3.1) and the kinematics FMU's support outputs that feed it.

Facts from outside the code under test: eq. 3.23 in the thesis's own implicit form and eq. 3.24 as
printed, analytic trajectories and the leading error terms of the backward differences, the
angular momentum balance worked by hand, the static tipping rule (the foot tips exactly when the
hip is beyond the sole's edge), and the numpy DH chain (tests/reference/dh_numpy.py)."""

from __future__ import annotations

import ctypes
import math
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Error, fmi2OK, fmi2Warning

from tests.conftest import FMU_DIR
from tests.cosim_helpers import dany, read_result, write_scenario
from tests.reference import dh_numpy
from tests.test_fmi_adapter import Messages, make_callbacks, status_of

PENDULUM = FMU_DIR / "pendulum.fmu"
KINEMATICS = FMU_DIR / "kinematics.fmu"
G = 9.81
REAL_OUTPUTS = ("theta", "L", "theta_dot", "theta_ddot", "L_dot", "v", "edge_front", "edge_rear",
                "tau_toe_max", "tau_heel_min",
                "tau_toe_max_approx", "tau_heel_min_approx", "tau_required", "margin")
BOOL_OUTPUTS = ("tipping", "lift_off", "singular")


class Slave:
    """An FMU2Slave with a recording logger and variables by name."""

    def __init__(self, fmu: Path, folder: Path) -> None:
        unzipped = extract(str(fmu), unzipdir=str(folder))
        md = read_model_description(unzipped)
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages = Messages()
        self.callbacks = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="test")
        self.fmu.instantiate(callbacks=self.callbacks)
        self.fmu.setDebugLogging(True, ["logStatusWarning"])  # warnings are off by default
        self.time = 0.0

    def vr(self, name: str) -> list[int]:
        return [self.variables[name].valueReference]

    def set(self, **values: float) -> None:
        for name, value in values.items():
            name = name.replace("__", ".")
            if self.variables[name].type == "Integer":
                self.fmu.setInteger(self.vr(name), [int(value)])
            else:
                self.fmu.setReal(self.vr(name), [value])

    def start(self, params: dict[str, float] | None = None, **inputs: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.set(**inputs)
        self.fmu.exitInitializationMode()

    def step(self, h: float, **inputs: float) -> None:
        """Set the inputs for the step ending at time + h, then take it."""
        self.set(**inputs)
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def raw_step(self, h: float) -> int:
        """fmi2DoStep's status (fmpy does not report an fmi2Warning)."""
        do_step = ctypes.CDLL(self.fmu.dll._name).fmi2DoStep  # the loaded library, own function object
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        status = do_step(self.fmu.component, self.time, h, 1)
        self.time += h
        return int(status)

    def get(self, name: str) -> float:
        if self.variables[name].type == "Boolean":
            return float(self.fmu.getBoolean(self.vr(name))[0])
        return self.fmu.getReal(self.vr(name))[0]

    def outputs(self) -> dict[str, float]:
        return {name: self.get(name) for name in REAL_OUTPUTS + BOOL_OUTPUTS}

    def warnings(self) -> list[str]:
        return [m for s, c, m in self.messages if s == fmi2Warning]


@pytest.fixture
def new_slave(tmp_path: Path) -> Iterator[Callable[[Path], Slave]]:
    made: list[Slave] = []

    def make(fmu: Path = PENDULUM) -> Slave:
        if not fmu.exists():
            pytest.fail(f"{fmu} is missing: run `make build` first")
        made.append(Slave(fmu, tmp_path / f"fmu{len(made)}"))
        return made[-1]

    yield make
    for s in made:
        s.fmu.freeInstance()


def total_mass(robot_params: dict[str, float]) -> float:
    return sum(value for name, value in robot_params.items() if name.endswith(".mass"))


def leg_vector(theta: float, length: float) -> dict[str, float]:
    """The pendulum inputs of a leg at theta from the vertical (positive: hip ahead)."""
    return {"ankle_to_hip__x": length * math.sin(theta), "ankle_to_hip__z": length * math.cos(theta)}


def drive(slave: Slave, theta: Callable[[float], float], length: Callable[[float], float], times: np.ndarray,
          params: dict[str, float] | None = None) -> list[dict[str, float]]:
    """The outputs after initialisation at times[0] and after each step to times[1:]."""
    slave.start(params, **leg_vector(theta(times[0]), length(times[0])))
    rows = [slave.outputs()]
    for t0, t1 in zip(times[:-1], times[1:], strict=True):
        slave.step(t1 - t0, **leg_vector(theta(t1), length(t1)))
        rows.append(slave.outputs())
    return rows


# --- eq. 3.23 and 3.24 --------------------------------------------------------------------------

def eq_3_23(m: float, g: float, length: float, theta: float, v: float, x: float) -> float:
    """tau = m (g + (tau/(L m) - g sin th) sin th - v^2/L cos th) x, linear in tau: tau = a + b tau."""
    a = m * x * (g - g * math.sin(theta) ** 2 - v**2 / length * math.cos(theta))
    b = x * math.sin(theta) / length
    return a / (1 - b)


def eq_3_24(m: float, g: float, length: float, theta: float, x: float) -> float:
    return m * g * x * (1 - math.sin(theta) ** 2) / (1 - math.sin(theta) / length * x)


def test_torque_limits_are_eq_3_23_and_3_24(new_slave: Callable[..., Slave], robot_params: dict[str, float]) -> None:
    m, x_toe, x_heel = total_mass(robot_params), robot_params["robot.foot.toe"], robot_params["robot.foot.heel"]
    times = np.linspace(0.0, 1.0, 101)
    # A sway with a varying leg length; the fast part reaches v^2 > g L cos(theta) (lift-off).
    rows = drive(new_slave(), lambda t: 0.15 * math.sin(2 * math.pi * t) + 8 * max(0.0, t - 0.9),
                 lambda t: 0.28 + 0.01 * math.cos(3 * t), times)
    lifted = 0
    for row in rows:
        theta, length, v = row["theta"], row["L"], row["v"]
        expected = {
            "tau_toe_max": eq_3_23(m, G, length, theta, v, x_toe),
            "tau_heel_min": eq_3_23(m, G, length, theta, v, -x_heel),
            "tau_toe_max_approx": eq_3_24(m, G, length, theta, x_toe),
            "tau_heel_min_approx": eq_3_24(m, G, length, theta, -x_heel),
        }
        for name, value in expected.items():
            assert row[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
        # the thesis's implicit form holds for the FMU's own torque
        tau = row["tau_toe_max"]
        rhs = m * (G + (tau / (length * m) - G * math.sin(theta)) * math.sin(theta)
                   - v**2 / length * math.cos(theta)) * x_toe
        assert tau == pytest.approx(rhs, rel=1e-12, abs=1e-15)
        assert row["v"] == pytest.approx(length * row["theta_dot"], rel=1e-15)
        lifted += row["lift_off"] == 1.0
    assert 0 < lifted < len(rows), "the trajectory covers both regimes"


def test_theta_and_length_follow_the_sign_convention(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.start(ankle_to_hip__x=0.03, ankle_to_hip__z=0.28)  # hip ahead of the ankle
    assert s.get("theta") == pytest.approx(math.atan2(0.03, 0.28), rel=1e-15)
    assert s.get("theta") > 0
    assert s.get("L") == pytest.approx(math.hypot(0.03, 0.28), rel=1e-15)
    s.step(0.01, ankle_to_hip__x=-0.02, ankle_to_hip__z=0.28)  # hip behind: negative, moving backward
    assert s.get("theta") < 0 and s.get("theta_dot") < 0


# --- backward differences --------------------------------------------------------------------------

def sine_errors(new_slave: Callable[..., Slave], n: int, t_end: float = 0.3) -> tuple[float, float, float]:
    """theta = A sin(w t), L = L0 + B sin(w t): errors of theta_dot, theta_ddot, L_dot at t_end
    with n steps, divided by the leading error terms -h^2 f'''/3 and -11 h^2 f''''/12."""
    a, w, l0, b = 0.2, 2 * math.pi, 0.28, 0.01
    times = np.linspace(0.0, t_end, n + 1)
    row = drive(new_slave(), lambda t: a * math.sin(w * t), lambda t: l0 + b * math.sin(w * t), times)[-1]
    h, t = t_end / n, t_end
    exact = {"theta_dot": a * w * math.cos(w * t), "theta_ddot": -a * w**2 * math.sin(w * t),
             "L_dot": b * w * math.cos(w * t)}
    leading = {"theta_dot": -h**2 / 3 * (-a * w**3 * math.cos(w * t)),
               "theta_ddot": -11 / 12 * h**2 * (a * w**4 * math.sin(w * t)),
               "L_dot": -h**2 / 3 * (-b * w**3 * math.cos(w * t))}
    return tuple((row[k] - exact[k]) / leading[k] for k in ("theta_dot", "theta_ddot", "L_dot"))  # type: ignore[return-value]


def test_derivatives_converge_with_second_order(new_slave: Callable[..., Slave]) -> None:
    ratios = [sine_errors(new_slave, n) for n in (60, 120, 240, 480)]
    # error / (C h^2) -> 1: second order with the documented constants
    for name, ratio in zip(("theta_dot", "theta_ddot", "L_dot"), ratios[-1], strict=True):
        assert ratio == pytest.approx(1.0, abs=0.02), name
    for coarse, fine in zip(ratios[:-1], ratios[1:], strict=True):
        for c, f in zip(coarse, fine, strict=True):
            assert abs(f - 1) < abs(c - 1) + 1e-3, "the ratio approaches 1 as h halves"


@pytest.mark.parametrize("uniform", [True, False], ids=["constant step", "variable step"])
def test_differences_are_exact_for_low_degree_polynomials(new_slave: Callable[..., Slave], uniform: bool) -> None:
    """The 3-point first and the 3/4-point second derivatives on the actual step sizes are exact
    for quadratics and cubics (once enough samples exist); the start-up is at rest."""
    rng = np.random.default_rng(7)
    steps = np.full(12, 0.01) if uniform else rng.uniform(0.004, 0.02, 12)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    c0, c1, c2, c3 = 0.05, 0.3, -0.8, 1.5
    quadratic = drive(new_slave(), lambda t: c0 + c1 * t + c2 * t**2, lambda t: 0.28 + 0.02 * t, times)
    cubic = drive(new_slave(), lambda t: c0 + c1 * t + c2 * t**2 + c3 * t**3, lambda t: 0.28, times)

    assert quadratic[0]["theta_dot"] == 0 and quadratic[0]["theta_ddot"] == 0 and quadratic[0]["L_dot"] == 0
    theta = [c0 + c1 * t + c2 * t**2 for t in times]
    assert quadratic[1]["theta_dot"] == pytest.approx((theta[1] - theta[0]) / steps[0], rel=1e-9)
    assert quadratic[1]["theta_ddot"] == 0
    for k in range(2, len(times)):
        t = times[k]
        assert quadratic[k]["theta_dot"] == pytest.approx(c1 + 2 * c2 * t, rel=1e-8), k
        assert quadratic[k]["theta_ddot"] == pytest.approx(2 * c2, rel=1e-7), k
        assert quadratic[k]["L_dot"] == pytest.approx(0.02, rel=1e-8), k
    for k in range(3, len(times)):
        assert cubic[k]["theta_ddot"] == pytest.approx(2 * c2 + 6 * c3 * times[k], rel=1e-6), k
    # the 3-point second derivative is only first order on a cubic: the start-up differs
    assert cubic[2]["theta_ddot"] != pytest.approx(2 * c2 + 6 * c3 * times[2], rel=1e-6)


def test_acceleration_filter_is_a_first_order_lag_on_theta_ddot(new_slave: Callable[..., Slave]) -> None:
    """On a quadratic the raw second difference is 0, 0, then exactly 2 c2 from the third sample on;
    a first-order lag of time constant tau over steps h then gives, after the j-th step (j >= 2),
    2 c2 (1 - (1 - alpha)^(j - 1)) with alpha = 1 - exp(-h / tau). The torques use that value."""
    h, tau, c2, length = 0.001, 0.05, -0.8, 0.28
    times = np.arange(0, 0.2 + h / 2, h)
    rows = drive(new_slave(), lambda t: 0.05 + c2 * t**2, lambda t: length, times, {"acceleration_filter": tau})
    alpha = 1 - math.exp(-h / tau)
    assert rows[0]["theta_ddot"] == 0 and rows[1]["theta_ddot"] == 0
    for j in range(2, len(times)):
        assert rows[j]["theta_ddot"] == pytest.approx(2 * c2 * (1 - (1 - alpha) ** (j - 1)), rel=1e-7), j
    last = rows[-1]
    m, g = 1.5, 9.81
    assert last["tau_required"] == pytest.approx(
        m * (g * length * math.sin(last["theta"]) - length**2 * last["theta_ddot"]), rel=1e-9)


def test_crossing_theta_pi_is_not_a_jump(new_slave: Callable[..., Slave]) -> None:
    """The hip swinging through straight below the ankle (theta = pi): theta stays in (-pi, pi],
    theta_dot is the constant rate, not a 2 pi / h spike."""
    rate, times = 2.0, np.linspace(0.0, 0.2, 21)
    rows = drive(new_slave(), lambda t: math.pi - 0.2 + rate * t, lambda t: 0.3, times)
    assert any(r["theta"] < 0 for r in rows) and all(-math.pi < r["theta"] <= math.pi for r in rows)
    for row in rows[2:]:
        assert row["theta_dot"] == pytest.approx(rate, rel=1e-9)
        assert abs(row["theta_ddot"]) < 1e-6


def test_a_support_change_starts_a_new_pendulum(new_slave: Callable[..., Slave]) -> None:
    """At touch-down the pivot moves to the other ankle and the input jumps to the other leg's
    vector: the differences restart from that sample (at rest), so the jump is no spike."""
    w, h = 0.5, 0.01
    s = new_slave()
    s.start(support_leg=1, **leg_vector(0.1, 0.28))
    for k in range(1, 4):
        s.step(h, **leg_vector(0.1 + w * k * h, 0.28))
    assert s.get("theta_dot") == pytest.approx(w, rel=1e-9)
    s.step(h, support_leg=2, **leg_vector(-0.1, 0.27))  # the other leg, behind the hip
    restarted = s.outputs()
    assert (restarted["theta_dot"], restarted["theta_ddot"], restarted["L_dot"]) == (0, 0, 0)
    assert restarted["theta"] == pytest.approx(-0.1, rel=1e-12)
    s.step(h, support_leg=2, **leg_vector(-0.1 + w * h, 0.27))
    assert s.get("theta_dot") == pytest.approx(w, rel=1e-9) and s.get("theta_ddot") == 0

    same_leg = new_slave()  # without the support change the jump is differentiated
    same_leg.start(**leg_vector(0.1, 0.28))
    same_leg.step(h, **leg_vector(-0.1, 0.27))
    assert abs(same_leg.get("theta_dot")) > 10


def test_bad_support_leg_on_the_pendulum_is_an_error(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.start()
    s.set(support_leg=0)
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2Error
    assert "support_leg = 0 is invalid: it must be 1 (left) or 2 (right)" in s.messages.errors()


# --- tau_required, margin and tipping --------------------------------------------------------------

def test_tau_required_by_hand(new_slave: Callable[..., Slave], robot_params: dict[str, float]) -> None:
    m, times = total_mass(robot_params), np.linspace(0.0, 0.1, 11)
    # Standing still, leaning 0.1 rad with L = 0.3 m: the ankle holds the weight's moment.
    still = drive(new_slave(), lambda t: 0.1, lambda t: 0.3, times)[-1]
    assert still["tau_required"] == pytest.approx(m * 9.81 * 0.3 * math.sin(0.1), rel=1e-12)

    # Constant angular acceleration alpha = 4 rad/s^2, L fixed: tau = m g L sin(theta) - m L^2 alpha.
    alpha = 4.0
    accel = drive(new_slave(), lambda t: 0.05 + 0.5 * alpha * t**2, lambda t: 0.3, times)[-1]
    theta = 0.05 + 0.5 * alpha * 0.1**2
    assert accel["tau_required"] == pytest.approx(m * (9.81 * 0.3 * math.sin(theta) - 0.09 * alpha), rel=1e-9)

    # A telescoping leg at constant rate: theta = w t, L = L0 + c t. The angular momentum
    # m L^2 w changes by 2 m L c w per second, which the ankle must supply on top of gravity's moment.
    w, c = 0.5, 0.2
    tele = drive(new_slave(), lambda t: w * t, lambda t: 0.25 + c * t, times)[-1]
    length = 0.25 + c * 0.1
    assert tele["L_dot"] == pytest.approx(c, rel=1e-9)
    expected = m * (9.81 * length * math.sin(w * 0.1) - 2 * length * c * w)
    assert tele["tau_required"] == pytest.approx(expected, rel=1e-9)


def test_static_tipping_is_the_hip_beyond_the_sole(new_slave: Callable[..., Slave],
                                                   robot_params: dict[str, float]) -> None:
    """Standing still, the centre of pressure is under the hip: the foot tips exactly when the hip
    is further forward than the toe (or back than the heel), whatever the leg length."""
    x_toe, x_heel = robot_params["robot.foot.toe"], robot_params["robot.foot.heel"]
    length = 0.28
    for hip_x, tips in ((x_toe - 1e-4, False), (x_toe + 1e-4, True), (-x_heel + 1e-4, False),
                        (-x_heel - 1e-4, True), (0.0, False)):
        s = new_slave()
        s.start(ankle_to_hip__x=hip_x, ankle_to_hip__z=math.sqrt(length**2 - hip_x**2))
        out = s.outputs()
        assert out["tipping"] == float(tips), hip_x
        assert (out["margin"] < 0) == tips
        assert out["margin"] == pytest.approx(min(out["tau_toe_max"] - out["tau_required"],
                                                  out["tau_required"] - out["tau_heel_min"]), rel=1e-12)
        assert out["lift_off"] == 0 and out["singular"] == 0
    # on the edge: margin 0
    s = new_slave()
    s.start(ankle_to_hip__x=x_toe, ankle_to_hip__z=math.sqrt(length**2 - x_toe**2))
    assert s.get("margin") == pytest.approx(0.0, abs=1e-12)


# --- double support ------------------------------------------------------------------------------

@pytest.mark.parametrize("other", [-0.04, 0.04, 0.01, 0.0])
def test_double_support_limits_span_both_soles(new_slave: Callable[..., Slave], robot_params: dict[str, float],
                                               other: float) -> None:
    """In double support (phase 0) the centre of pressure may lie under either sole: from the
    pivot ankle, the support reaches from the rear-most heel to the front-most toe of two soles
    whose ankles are `other` apart (each sole x_toe ahead of and x_heel behind its ankle). Standing
    still the foot tips exactly when the hip is beyond that extent; in single support the same
    pose is judged on the pivot's sole alone."""
    x_toe, x_heel = robot_params["robot.foot.toe"], robot_params["robot.foot.heel"]
    front = max(x_toe, other + x_toe)  # by hand: the leading sole's toe
    rear = max(x_heel, x_heel - other)  # the trailing sole's heel
    length = 0.28
    for hip_x in (front - 1e-4, front + 1e-4, -rear + 1e-4, -rear - 1e-4, x_toe + 1e-4, -x_heel - 1e-4):
        for phase in (0, 1, 2):
            s = new_slave()
            s.start(phase=phase, ankle_to_other_ankle__x=other, ankle_to_hip__x=hip_x,
                    ankle_to_hip__z=math.sqrt(length**2 - hip_x**2))
            out = s.outputs()
            edges = (front, rear) if phase == 0 else (x_toe, x_heel)
            assert (out["edge_front"], out["edge_rear"]) == pytest.approx(edges, abs=1e-15)
            assert out["tipping"] == float(not -edges[1] <= hip_x <= edges[0]), (hip_x, phase)


def test_double_support_torques_are_eq_3_23_at_the_edges_of_both_soles(new_slave: Callable[..., Slave],
                                                                       robot_params: dict[str, float]) -> None:
    """A sway in double support with the other ankle moving from 5 cm behind to 5 cm ahead: the limits
    are the thesis's eq. 3.23 (implicit form) and eq. 3.24 at the edges of the two soles, sample by sample."""
    m, x_toe, x_heel = total_mass(robot_params), robot_params["robot.foot.toe"], robot_params["robot.foot.heel"]
    s = new_slave()
    times = np.linspace(0.0, 1.0, 101)
    other = lambda t: -0.05 + 0.1 * t  # noqa: E731
    theta = lambda t: 0.15 * math.sin(2 * math.pi * t)  # noqa: E731
    s.start(phase=0, ankle_to_other_ankle__x=other(0.0), **leg_vector(theta(0.0), 0.28))
    widened = 0
    for t0, t1 in zip(times[:-1], times[1:], strict=True):
        s.step(t1 - t0, ankle_to_other_ankle__x=other(t1), **leg_vector(theta(t1), 0.28))
        out = s.outputs()
        front, rear = max(x_toe, other(t1) + x_toe), max(x_heel, x_heel - other(t1))
        th, length, v = out["theta"], out["L"], out["v"]
        assert out["tau_toe_max"] == pytest.approx(eq_3_23(m, G, length, th, v, front), rel=1e-12)
        assert out["tau_heel_min"] == pytest.approx(eq_3_23(m, G, length, th, v, -rear), rel=1e-12)
        assert out["tau_toe_max_approx"] == pytest.approx(eq_3_24(m, G, length, th, front), rel=1e-12)
        assert out["tau_heel_min_approx"] == pytest.approx(eq_3_24(m, G, length, th, -rear), rel=1e-12)
        widened += (front > x_toe) + (rear > x_heel)
    assert widened == 99, "every sample widens one edge but t = 0.5 s, with the ankles side by side"


@pytest.mark.parametrize("bad", [3, -1])
def test_bad_phase_is_an_error(new_slave: Callable[..., Slave], bad: int) -> None:
    text = f"phase = {bad} is invalid: it must be 0 (double support), 1 (left) or 2 (right support)"
    s = new_slave()
    s.start()
    s.set(phase=bad)
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2Error
    assert text in s.messages.errors()
    s = new_slave()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(phase=bad)
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert text in s.messages.errors()


# --- singular cases --------------------------------------------------------------------------------

def all_finite(out: dict[str, float]) -> bool:
    return all(math.isfinite(v) for v in out.values())


def test_lift_off_is_reported_once_and_tips(new_slave: Callable[..., Slave], robot_params: dict[str, float]) -> None:
    s = new_slave()
    times = np.linspace(0.0, 0.1, 11)
    # 10 rad/s with L = 0.28 m: v^2 = 7.8 m2/s2 > g L cos(theta) ~ 2.7 m2/s2
    rows = drive(s, lambda t: 0.05 + 10 * t, lambda t: 0.28, times)
    late = rows[-1]
    assert late["v"] ** 2 > 9.81 * late["L"] * math.cos(late["theta"])
    assert late["lift_off"] == 1 and late["tipping"] == 1 and late["margin"] < 0
    assert late["tau_toe_max"] < 0 < late["tau_heel_min"], "no normal force: the limits cross"
    assert all(all_finite(r) for r in rows)
    lift_warnings = [w for w in s.warnings() if "lift-off" in w]
    assert len(lift_warnings) == 1 and "v^2" in lift_warnings[0]


def test_hip_within_the_sole_reach_is_singular(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.start(ankle_to_hip__x=0.0, ankle_to_hip__z=0.28)
    # L = 0.04 m, sin(theta) = 0.9: L - x_toe sin(theta) < 0
    s.set(ankle_to_hip__x=0.036, ankle_to_hip__z=0.0175)
    assert s.raw_step(0.01) == fmi2Warning
    out = s.outputs()
    assert out["singular"] == 1 and out["tipping"] == 1 and out["tau_toe_max"] == 0 and out["tau_toe_max_approx"] == 0
    assert out["tau_heel_min"] != 0, "the heel edge is still regular"
    assert all_finite(out)
    singular = [w for w in s.warnings() if "singular" in w]
    assert len(singular) == 1 and "toe" in singular[0]
    assert s.raw_step(0.01) == fmi2OK
    assert len([w for w in s.warnings() if "singular" in w]) == 1, "logged once"


def test_zero_length_leg_gives_finite_outputs(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.start(ankle_to_hip__x=0.0, ankle_to_hip__z=0.0)
    out = s.outputs()
    assert all_finite(out) and out["singular"] == 1 and out["tipping"] == 1
    s.step(0.001, ankle_to_hip__x=0.0, ankle_to_hip__z=0.28)
    s.step(0.001, ankle_to_hip__x=0.0, ankle_to_hip__z=0.0)
    assert all_finite(s.outputs())


def test_an_input_whose_torques_overflow_is_an_error_naming_the_output(new_slave: Callable[..., Slave]) -> None:
    """A hip 1e154 m from the ankle: L = hypot(x, z) is finite (5e154 m), but the torques carry x·L
    and L², beyond the largest double: fmi2Error naming the output, never an inf passed on."""
    s = new_slave()
    s.start(ankle_to_hip__x=0.0, ankle_to_hip__z=0.28)
    s.set(ankle_to_hip__x=3e154, ankle_to_hip__z=4e154)
    assert s.raw_step(0.001) == fmi2Error
    errors = [m for status, _, m in s.messages if status == fmi2Error]
    assert any(re.search(r"output '(tau_\w+|margin)' is [-+]?inf", m) for m in errors), errors
    assert s.get("L") == pytest.approx(5e154, rel=1e-15)  # the 3-4-5 triangle, no overflow of x² + z²


# --- parameters ------------------------------------------------------------------------------------

def test_parameter_defaults_come_from_the_default_robot(tmp_path: Path, robot_params: dict[str, float]) -> None:
    md = read_model_description(str(PENDULUM))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert start["m"] == pytest.approx(total_mass(robot_params), rel=1e-15)
    assert start["x_toe"] == robot_params["robot.foot.toe"]
    assert start["x_heel"] == robot_params["robot.foot.heel"]
    assert start["g"] == 9.81
    reach = sum(robot_params[f"robot.left.dh[{i}].a"] for i in (1, 2, 3))
    assert start["ankle_to_hip.x"] == 0 and start["ankle_to_hip.z"] == pytest.approx(reach, rel=1e-15)
    assert start["support_leg"] == 1
    assert start["phase"] == 1 and start["ankle_to_other_ankle.x"] == 0, "single support unless connected"
    assert {u.variable.name for u in md.outputs} == set(REAL_OUTPUTS + BOOL_OUTPUTS)
    assert all(u.dependencies == [] for u in md.outputs), "no direct feedthrough"


@pytest.mark.parametrize(("name", "value", "text"), [
    ("m", 0.0, "m = 0 kg is infeasible: must be > 0"),
    ("g", -9.81, "g = -9.81 m/s2 is infeasible: must be > 0"),
    ("x_toe", -0.01, "x_toe = -0.01 m is infeasible: must be >= 0"),
    ("x_heel", -0.02, "x_heel = -0.02 m is infeasible: must be >= 0"),
    ("acceleration_filter", -0.1, "acceleration_filter = -0.1 s is infeasible: must be >= 0 (0: off)"),
])
def test_infeasible_parameter_is_an_error(new_slave: Callable[..., Slave], name: str, value: float, text: str) -> None:
    s = new_slave()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(**{name: value})
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert text in s.messages.errors()


def test_a_sole_without_length_is_an_error(new_slave: Callable[..., Slave]) -> None:
    s = new_slave()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(x_toe=0.0, x_heel=0.0)
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert any("x_toe + x_heel = 0 m is infeasible" in e for e in s.messages.errors())


# --- the kinematics FMU's support outputs ----------------------------------------------------------

def random_pose(rng: np.random.Generator, robot_params: dict[str, float], leg: str) -> np.ndarray:
    lo = np.array([robot_params[f"robot.{leg}.{j}.min"] for j in dh_numpy.JOINTS])
    hi = np.array([robot_params[f"robot.{leg}.{j}.max"] for j in dh_numpy.JOINTS])
    return rng.uniform(lo, hi)


@pytest.mark.parametrize(("support_leg", "leg"), [(1, "left"), (2, "right")])
def test_support_outputs_match_the_numpy_chain(new_slave: Callable[..., Slave], robot_params: dict[str, float],
                                               support_leg: int, leg: str) -> None:
    s = new_slave(KINEMATICS)
    s.start(support_leg=support_leg)
    rng = np.random.default_rng(support_leg)
    for _ in range(50):
        q = {side: random_pose(rng, robot_params, side) for side in ("left", "right")}
        s.step(0.01, **{f"{side}__{j}": q[side][i] for side in q for i, j in enumerate(dh_numpy.JOINTS)})
        ankle = dh_numpy.leg_frames(robot_params, leg, q[leg])[3][:3, 3]  # DH frame 3 origin
        assert s.get("support.ankle_to_hip.x") == pytest.approx(-ankle[0], abs=1e-12)
        assert s.get("support.ankle_to_hip.z") == pytest.approx(-ankle[2], abs=1e-12)
        other = dh_numpy.leg_frames(robot_params, "right" if leg == "left" else "left",
                                    q["right" if leg == "left" else "left"])[3][:3, 3]
        assert s.get("support.ankle_to_other_ankle.x") == pytest.approx(other[0] - ankle[0], abs=1e-12)
    assert s.get("support.ankle_to_hip.z") > 0, "the hip is above the ankle"


def test_support_outputs_depend_on_the_support_leg_and_three_joints_per_leg() -> None:
    md = read_model_description(str(KINEMATICS))
    for name in ("support.ankle_to_hip.x", "support.ankle_to_hip.z", "support.ankle_to_other_ankle.x"):
        output = next(u for u in md.outputs if u.variable.name == name)
        assert output.variable.unit == "m"
        assert sorted(d.name for d in output.dependencies) == sorted(
            ["support_leg"] + [f"{leg}.{j}" for leg in ("left", "right") for j in ("hip_roll", "hip_pitch", "knee")])
    support = next(v for v in md.modelVariables if v.name == "support_leg")
    assert (support.type, support.causality, int(support.start)) == ("Integer", "input", 1)


@pytest.mark.parametrize("bad", [0, 3, -1])
def test_bad_support_leg_is_an_error(new_slave: Callable[..., Slave], bad: int) -> None:
    text = f"support_leg = {bad} is invalid: it must be 1 (left) or 2 (right)"
    # after initialisation: the step fails
    s = new_slave(KINEMATICS)
    s.start()
    s.set(support_leg=bad)
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2Error
    assert text in s.messages.errors()
    # a get after the set fails too: no silent default
    s = new_slave(KINEMATICS)
    s.start()
    s.set(support_leg=bad)
    assert status_of(s.fmu.getReal, s.vr("support.ankle_to_hip.x")) == fmi2Error
    assert any(text in e for e in s.messages.errors())
    # at initialisation
    s = new_slave(KINEMATICS)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(support_leg=bad)
    assert status_of(s.fmu.exitInitializationMode) == fmi2Error
    assert text in s.messages.errors()


def test_good_support_leg_steps_cleanly(new_slave: Callable[..., Slave]) -> None:
    s = new_slave(KINEMATICS)
    s.start(support_leg=2)
    assert status_of(s.fmu.doStep, 0.0, 0.01) == fmi2OK
    assert s.messages.errors() == []


# --- kinematics -> pendulum in the orchestrator ----------------------------------------------------

CHAIN = """
[simulation]
stop = 0.5
step = 0.01

[fmus.kinematics]
path = "{kinematics}"

[fmus.pendulum]
path = "{pendulum}"

[[connections]]
from = "kinematics.support.ankle_to_hip.x"
to = "pendulum.ankle_to_hip.x"

[[connections]]
from = "kinematics.support.ankle_to_hip.z"
to = "pendulum.ankle_to_hip.z"

[[inputs]]
csv = "joints.csv"

[[inputs]]
to = "kinematics.support_leg"
value = {support_leg}
"""


def chain_scenario(folder: Path, support_leg: int) -> Path:
    """The left leg pitching forward at the hip more than it bends at the knee, with a flat sole:
    the ankle moves ahead of the hip."""
    rows = ["time,kinematics.left.hip_pitch,kinematics.left.knee,kinematics.left.ankle_pitch,kinematics.right.knee"]
    for t in np.linspace(0.0, 0.5, 11):
        bend = 0.6 * t
        rows.append(f"{t},{bend},{-1.5 * bend},{0.5 * bend},{-bend}")
    (folder / "joints.csv").write_text("\n".join(rows) + "\n")
    return write_scenario(folder, CHAIN.format(kinematics=KINEMATICS.as_posix(), pendulum=PENDULUM.as_posix(),
                                               support_leg=support_leg))


def test_pendulum_samples_the_kinematics_of_the_same_time(tmp_path: Path) -> None:
    """Gauss-Seidel steps the kinematics first: the pendulum's row at t is the support vector at t."""
    run = dany("run", chain_scenario(tmp_path, 1), "-o", tmp_path)
    assert run.returncode == 0, run.stderr
    result = read_result(tmp_path / "scenario.csv")
    x, z = np.array(result["kinematics.support.ankle_to_hip.x"]), np.array(result["kinematics.support.ankle_to_hip.z"])
    np.testing.assert_allclose(result["pendulum.theta"], np.arctan2(x, z), rtol=0, atol=1e-15)
    np.testing.assert_allclose(result["pendulum.L"], np.hypot(x, z), rtol=0, atol=1e-15)
    assert min(result["pendulum.theta"]) < -0.01, "the hip is behind the ankle: theta < 0"


def test_orchestrator_reports_a_bad_support_leg(tmp_path: Path) -> None:
    run = dany("run", chain_scenario(tmp_path, 3), "-o", tmp_path)
    assert run.returncode == 3
    assert "support_leg = 3 is invalid: it must be 1 (left) or 2 (right)" in run.stderr
    assert "kinematics" in run.stderr

