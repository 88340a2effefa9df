"""Conformance reference of the pendulum FMU: the discrete algorithm of docs/pendulum.md in numpy,
written from the equations (thesis eq. 3.23-3.25, the angular momentum balance) and sharing no
code with the C++ core. The derivative weights come from a Vandermonde solve (the C++ uses
closed-form Lagrange weights), the angle is unwrapped with np.unwrap."""

from __future__ import annotations

from math import factorial

import numpy as np
from numpy.typing import NDArray

from tests.conformance.tables import Table, held_inputs, snap_noise

MIN_DENOMINATOR = 1e-6  # m: L - x sin(theta) below this is singular (docs/pendulum.md)


def derivative_weights(offsets: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """Weights w with sum(w * y) = the order-th derivative at offset 0 of the polynomial through
    the samples y at the given offsets (0 first, then the older ones, negative)."""
    scale = -offsets[1]
    nodes = offsets / scale
    n = len(nodes)
    vandermonde = np.vander(nodes, n, increasing=True).T  # row i: nodes**i
    rhs = np.zeros(n)
    rhs[order] = factorial(order)
    return np.linalg.solve(vandermonde, rhs) / scale**order


def backward_derivative(values: NDArray[np.float64], times: NDArray[np.float64], start: int, k: int,
                        order: int) -> float:
    """The derivative at sample k from the samples since `start` (the first sample, or the last
    support leg change). Start-up: one sample is at rest; then 2 samples (first derivative) or
    3 samples (second); then 3 samples (first) and 4 samples (second)."""
    available = k - start + 1
    needed = {1: 3, 2: 4}[order]
    count = min(available, needed)
    if count <= order:
        return 0.0
    window = slice(k - count + 1, k + 1)
    offsets = (times[window] - times[k])[::-1]
    return float(derivative_weights(offsets, order) @ values[window][::-1])


def edge_torque(m: float, g: float, theta: float, length: float, v: float, x: float, centripetal: bool) -> float:
    denominator = length - x * np.sin(theta)
    if not denominator >= MIN_DENOMINATOR:
        return 0.0
    c = np.cos(theta)
    if centripetal:  # eq. 3.23 solved for tau
        return m * x * c * (g * length * c - v * v) / denominator
    return m * g * x * (1 - np.sin(theta) ** 2) / (1 - np.sin(theta) / length * x)  # eq. 3.24/3.25


def reference(params: dict[str, float], inputs: Table, times: NDArray[np.float64]) -> Table:
    m = params["robot.waist.mass"] + sum(
        params[f"robot.{leg}.{link}.mass"]
        for leg in ("left", "right")
        for link in ("hip_bracket", "thigh", "shank", "ankle_bracket", "foot"))
    g, x_toe, x_heel = 9.81, params["robot.foot.toe"], params["robot.foot.heel"]

    held = held_inputs(inputs, times)
    x, z = held["ankle_to_hip.x"], held["ankle_to_hip.z"]
    theta = np.arctan2(x, z)
    length = np.hypot(x, z)
    continuous = np.unwrap(theta)
    support = held["support_leg"]
    double = held["phase"] == 0
    other_ankle = held["ankle_to_other_ankle.x"]

    names = ["theta", "L", "theta_dot", "theta_ddot", "L_dot", "v", "edge_front", "edge_rear", "tau_toe_max",
             "tau_heel_min",
             "tau_toe_max_approx", "tau_heel_min_approx", "tau_required", "margin", "tipping", "lift_off", "singular"]
    columns: dict[str, list[float]] = {name: [] for name in names}
    start = 0
    for k in range(len(times)):
        if support[k] != support[start]:
            start = k  # a new pendulum about the other ankle
        th, ln = float(theta[k]), float(length[k])
        th_dot = backward_derivative(continuous, times, start, k, 1)
        th_ddot = backward_derivative(continuous, times, start, k, 2)
        ln_dot = backward_derivative(length, times, start, k, 1)
        v = ln * th_dot
        # In double support the centre of pressure may lie under either sole: the support's extent
        # is the union of [ankle - x_heel, ankle + x_toe] for the two ankles, from the pivot.
        if double[k]:
            soles = np.array([[-x_heel, x_toe], [other_ankle[k] - x_heel, other_ankle[k] + x_toe]])
            front, rear = float(soles[:, 1].max()), float(-soles[:, 0].min())
        else:
            front, rear = x_toe, x_heel
        toe = edge_torque(m, g, th, ln, v, front, True)
        heel = edge_torque(m, g, th, ln, v, -rear, True)
        singular = not (ln - front * np.sin(th) >= MIN_DENOMINATOR and ln + rear * np.sin(th) >= MIN_DENOMINATOR)
        # d/dt (m L^2 theta_dot) = m g L sin(theta) - tau
        tau = m * g * ln * np.sin(th) - m * (ln**2 * th_ddot + 2 * ln * ln_dot * th_dot)
        margin = min(toe - tau, tau - heel)
        lift_off = v * v >= g * ln * np.cos(th)
        row = {
            "theta": th, "L": ln, "theta_dot": th_dot, "theta_ddot": th_ddot, "L_dot": ln_dot, "v": v,
            "edge_front": front, "edge_rear": rear, "tau_toe_max": toe, "tau_heel_min": heel,
            "tau_toe_max_approx": edge_torque(m, g, th, ln, v, front, False),
            "tau_heel_min_approx": edge_torque(m, g, th, ln, v, -rear, False),
            "tau_required": tau, "margin": margin,
            "tipping": float(margin < 0 or lift_off or singular),
            "lift_off": float(lift_off), "singular": float(singular),
        }
        for name in names:
            columns[name].append(float(row[name]))
    out: Table = {"time": times}
    out.update({name: snap_noise(np.array(values)) for name, values in columns.items()})
    return out
