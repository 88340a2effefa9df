"""Write the NN ZMP plant's example weights file, fmus/zmp_plant/resources/zmp_example.weights:

    python -m tests.reference.make_example_weights [-o PATH]

An EXAMPLE until the identification issue trains a network on data from the virtual robot: a
4-8-1 NARX network (tanh hidden layer, linear output) fitted to a linear teacher with the
network's own regressors, sampled at T = 0.02 s (docs/zmp_plant.md):

    zmp(k) = a zmp(k-1) - (1 - a) G (M(k)/4 + M(k-1)/2 + M(k-2)/4),   a = exp(-T/tau)

G = 0.23 m/rad is the height of the centre of mass above the ankles (robots/dany.toml standing at
hip_height 0.33 m): a roll M sways the upright torso by hip_height sin M to -y (docs/gait.md), so
the static ZMP moves by about -G M. tau = 0.06 s lags it like the servos and the structure; the
moving average over M(k..k-2) stands for the servos' transport delay. The fit is Levenberg-Marquardt
on one-step-ahead (series-parallel) pairs from a seeded random excitation; numpy only,
deterministic: rerunning reproduces the committed file."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tests.reference import narx_numpy

Array = NDArray[np.float64]
ROOT = Path(__file__).resolve().parents[2]
OUTPUT = ROOT / "fmus" / "zmp_plant" / "resources" / "zmp_example.weights"

T = 0.02  # s, the sample time of the balance loop
G = 0.23  # m/rad, static gain -G of zmp over M: the height of the centre of mass
TAU = 0.06  # s, the lag of the ZMP behind the sway
A = float(np.exp(-T / TAU))
TAPS = (0.25, 0.5, 0.25)  # weights of M(k), M(k-1), M(k-2)
M_RANGE = 0.25  # rad, the training range of M: |M| <= M_RANGE
ZMP_RANGE = G * M_RANGE  # m, the teacher's zmp range for that M range
HIDDEN = 8
SEED = 4
ITERATIONS = 200
DECAY = 1e-9  # weight decay per sample, in scaled units


def teacher(m: Array, m_init: float = 0.0, zmp_init: float = 0.0) -> Array:
    """The linear teacher, zmp(k) for k = 1..len(m) with m[k-1] = M(k)."""
    history = np.concatenate([[m_init, m_init], m])
    out = np.empty(len(m))
    zmp = zmp_init
    for k in range(len(m)):
        drive = TAPS[0] * history[k + 2] + TAPS[1] * history[k + 1] + TAPS[2] * history[k]
        zmp = A * zmp - (1 - A) * G * drive
        out[k] = zmp
    return out


def excitation(rng: np.random.Generator, n: int) -> Array:
    """Random levels held for 1-40 samples, then smoothed random walks: steps and slow sways."""
    levels: list[float] = []
    while len(levels) < n // 2:
        levels += [rng.uniform(-M_RANGE, M_RANGE)] * int(rng.integers(1, 41))
    walk = np.cumsum(rng.normal(0.0, 0.02, n - n // 2))
    walk = np.convolve(walk, np.ones(5) / 5, mode="same")
    walk = M_RANGE * np.tanh(walk / M_RANGE)
    return np.concatenate([levels[: n // 2], walk])


def regressors(m: Array, zmp: Array) -> Array:
    """Rows (M(k), M(k-1), M(k-2), zmp(k-1)) for k = 2..n-1 of the sequences (0-based); targets zmp[2:]."""
    return np.column_stack([m[2:], m[1:-1], m[:-2], zmp[1:-1]])


def unpack(theta: Array) -> tuple[Array, Array, Array, float]:
    n1 = HIDDEN * 4
    w1 = theta[:n1].reshape(HIDDEN, 4)
    b1 = theta[n1:n1 + HIDDEN]
    w2 = theta[n1 + HIDDEN:n1 + 2 * HIDDEN]
    return w1, b1, w2, float(theta[-1])


def net_and_jacobian(theta: Array, x: Array) -> tuple[Array, Array]:
    """The network's scaled output for the scaled regressor rows x, and its Jacobian in theta."""
    w1, b1, w2, b2 = unpack(theta)
    h = np.tanh(x @ w1.T + b1)
    y = h @ w2 + b2
    dh = (1 - h**2) * w2  # d y / d (hidden pre-activation)
    jac = np.column_stack([(dh[:, :, None] * x[:, None, :]).reshape(len(x), -1), dh, h, np.ones(len(x))])
    return y, jac


def residuals(theta: Array, x: Array, y: Array) -> tuple[Array, Array]:
    """The fit residuals and the weight decay sqrt(DECAY) theta (keeps every neuron out of saturation)."""
    out, jac = net_and_jacobian(theta, x)
    decay = np.sqrt(DECAY * len(x))
    return np.concatenate([out - y, decay * theta]), np.vstack([jac, decay * np.eye(len(theta))])


def levenberg_marquardt(theta: Array, x: Array, y: Array) -> Array:
    mu = 1e-2
    residual, jac = residuals(theta, x, y)
    cost = float(residual @ residual)
    for _ in range(ITERATIONS):
        jtj, jtr = jac.T @ jac, jac.T @ residual
        while mu < 1e10:
            trial = theta - np.linalg.solve(jtj + mu * np.diag(np.diag(jtj)), jtr)
            trial_residual, trial_jac = residuals(trial, x, y)
            trial_cost = float(trial_residual @ trial_residual)
            if trial_cost < cost:
                theta, residual, jac, cost, mu = trial, trial_residual, trial_jac, trial_cost, max(mu / 10, 1e-12)
                break
            mu *= 10
    return theta


def scale(values: Array, lo: float, hi: float) -> Array:
    return (values - lo) * (2.0 / (hi - lo)) - 1.0


def fit() -> Array:
    rng = np.random.default_rng(SEED)
    m = excitation(rng, 3000)
    zmp = teacher(m)
    x = regressors(m, zmp)
    lo = np.array([-M_RANGE] * 3 + [-ZMP_RANGE])
    x_scaled = (x - lo) * (2.0 / (-2 * lo)) - 1.0
    y_scaled = scale(zmp[2:], -ZMP_RANGE, ZMP_RANGE)
    theta = np.concatenate([rng.normal(0.0, 0.5, HIDDEN * 4), rng.normal(0.0, 0.5, HIDDEN),
                            rng.normal(0.0, 0.5, HIDDEN), [0.0]])
    return levenberg_marquardt(theta, x_scaled, y_scaled)


def numbers(values: Array) -> str:
    return " ".join(repr(float(v)) for v in values)


def text(theta: Array) -> str:
    w1, b1, w2, b2 = unpack(theta)
    rows = "\n".join("  " + numbers(row) for row in w1)
    return f"""\
# NN ZMP plant: EXAMPLE NARX weights (docs/zmp_plant.md), written by
#   python -m tests.reference.make_example_weights
# Do not edit: rerun the script. It imitates the linear teacher
#   zmp(k) = a zmp(k-1) - (1 - a) G (M(k)/4 + M(k-1)/2 + M(k-2)/4)
# with G = {G} m/rad, tau = {TAU} s, a = exp(-T/tau), T = {T} s, for |M| <= {M_RANGE} rad.
format = dany-narx
version = 1
description = Example 4-{HIDDEN}-1 NARX network, not identified from robot data: fitted (Levenberg-Marquardt,
  seed {SEED}) to a linear teacher, zmp(k) = a zmp(k-1) - (1-a) G (M(k)/4 + M(k-1)/2 + M(k-2)/4) with
  G = {G} m/rad, a = exp(-T/{TAU} s), trained for |M| <= {M_RANGE} rad. Replace it with the network the
  identification issue trains on the virtual robot's data.
sample_time = {T}  # s
regressors = M(k) M(k-1) M(k-2) zmp(k-1)
layers = 4 {HIDDEN} 1
# mapminmax ranges: M(k), M(k-1), M(k-2) in rad, zmp(k-1) in m; the output zmp(k) in m
input.min = {numbers(np.array([-M_RANGE] * 3 + [-ZMP_RANGE]))}
input.max = {numbers(np.array([M_RANGE] * 3 + [ZMP_RANGE]))}
output.min = {-ZMP_RANGE!r}
output.max = {ZMP_RANGE!r}

layer.1.activation = tanh
layer.1.weights =
{rows}
layer.1.biases = {numbers(b1)}

layer.2.activation = linear
layer.2.weights = {numbers(w2)}
layer.2.biases = {b2!r}
"""


def report(path: Path) -> str:
    """How well the written network imitates the teacher, on a fresh excitation (closed loop)."""
    net = narx_numpy.read_weights(path)
    m = excitation(np.random.default_rng(SEED + 1), 2000)
    error = narx_numpy.simulate(net, m) - teacher(m)
    step = narx_numpy.simulate(net, np.full(200, 0.1))
    return (f"closed-loop error on a fresh excitation: rms {np.sqrt(np.mean(error**2)) * 1e3:.3f} mm, "
            f"max {np.max(np.abs(error)) * 1e3:.3f} mm; zmp after 4 s of M = 0.1 rad: {step[-1] * 1e3:.3f} mm "
            f"(teacher {-G * 0.1 * 1e3:.3f} mm)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=OUTPUT)
    args = parser.parse_args(argv)
    args.output.write_text(text(fit()), encoding="utf-8")
    print(f"wrote {args.output}; {report(args.output)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
