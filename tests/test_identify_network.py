"""The torch NARX network, the shared training pieces, trainlm and the weights-file export
(docs/identification.md). Facts from outside the code under test: the numpy NARX of
tests/reference/narx_numpy.py (its own reader and forward pass), the plant FMU, Nguyen-Widrow's formula as
MATLAB's initnw writes it, and systems generated here with a known structure."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from orchestrator.identify.data import regressors  # noqa: E402
from orchestrator.identify.export import write_weights  # noqa: E402
from orchestrator.identify.network import Narx, nguyen_widrow_magnitude  # noqa: E402
from orchestrator.identify.training import (  # noqa: E402
    GOAL_MET,
    MAX_MU,
    MIN_GRADIENT,
    VALIDATION_STOP,
    EarlyStopping,
    mse,
)
from orchestrator.identify.trainlm import LmOptions, trainlm  # noqa: E402
from tests.fmu_fixtures import freed_instances  # noqa: E402
from tests.identify_problems import Problem, held_levels, linear_arx, nonlinear  # noqa: E402
from tests.reference import narx_numpy  # noqa: E402


@pytest.fixture(scope="module")
def linear_problem() -> Problem:
    m = held_levels(np.random.default_rng(5), 600, 0.2)
    return Problem(m, linear_arx(m))


@pytest.fixture(scope="module")
def noisy_problem() -> Problem:
    rng = np.random.default_rng(0)
    m = held_levels(rng, 300, 0.2)
    return Problem(m, nonlinear(m) + rng.normal(0.0, 0.003, len(m)))


# -- the network ----------------------------------------------------------------------------------------------------

def test_the_weight_vector_is_in_matlab_getwb_order() -> None:
    """b1, IW column by column, b2, LW (MATLAB's getwb since 2012)."""
    net = Narx(3)
    w = torch.arange(net.size, dtype=torch.float64)
    p = net.unpack(w)
    assert net.size == 3 * 5 + 3 + 1
    assert p.b1.tolist() == [0, 1, 2]
    assert p.w1[:, 0].tolist() == [3, 4, 5] and p.w1[0].tolist() == [3, 6, 9, 12]  # column-major
    assert float(p.b2) == 15 and p.w2.tolist() == [16, 17, 18]
    assert torch.equal(net.pack(p.w1, p.b1, p.w2, p.b2), w)


@pytest.mark.parametrize("hidden", [1, 4, 10, 25])
def test_initnw_follows_nguyen_widrow_as_matlab_writes_it(hidden: int) -> None:
    """Each hidden row has length 2 * 0.7 * N^(1/4) (tansig's active range [-2, 2]), the biases are that
    length times linspace(-1, 1, N) with the sign of the row's first weight (0 for one neuron), and the
    linear output layer is uniform in [-1, 1] (rands)."""
    net = Narx(hidden)
    p = net.unpack(net.initnw(seed=3))
    magnitude = 2 * 0.7 * hidden ** 0.25
    assert nguyen_widrow_magnitude(hidden) == pytest.approx(magnitude, rel=1e-15)
    np.testing.assert_allclose(torch.linalg.vector_norm(p.w1, dim=1).numpy(), magnitude, rtol=1e-14)
    expected_b1 = (magnitude * np.linspace(-1, 1, hidden) * np.sign(p.w1[:, 0].numpy()) if hidden > 1
                   else np.zeros(1))
    np.testing.assert_allclose(p.b1.numpy(), expected_b1, rtol=1e-14, atol=1e-15)
    assert torch.all(p.w2.abs() <= 1) and abs(float(p.b2)) <= 1


def test_initnw_is_deterministic_per_seed() -> None:
    net = Narx(10)
    assert torch.equal(net.initnw(7), net.initnw(7))
    assert not torch.equal(net.initnw(7), net.initnw(8))


def test_forward_equals_the_numpy_narx(tmp_path: Path, linear_problem: Problem) -> None:
    """Series-parallel: reverse(forward(apply(x))) of the torch net equals narx_numpy's pass through the file."""
    net, p = Narx(6), linear_problem
    w = net.initnw(2)
    path = write_weights(tmp_path / "n.weights", net, w, p.inputs, p.output, 0.02, "test network")
    reference = narx_numpy.read_weights(path)
    x, _ = regressors(p.m, p.zmp)
    scaled = net.forward(w, torch.as_tensor(p.inputs.apply(x)))
    got = p.output.reverse(scaled.numpy())
    expected = np.array([narx_numpy.forward(reference, row) for row in x])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)


def test_forward_is_differentiable_in_the_weights(linear_problem: Problem) -> None:
    net = Narx(4)
    w = net.initnw(0).requires_grad_()
    loss = torch.mean((net.forward(w, linear_problem.data.train.x) - linear_problem.data.train.y) ** 2)
    (gradient,) = torch.autograd.grad(loss, w)
    assert gradient.shape == w.shape and torch.all(torch.isfinite(gradient)) and float(gradient.abs().max()) > 0


# -- early stopping -----------------------------------------------------------------------------------------------

def test_the_tracker_counts_rises_resets_on_improvement_and_ignores_ties() -> None:
    w = torch.zeros(3, dtype=torch.float64)
    tracker = EarlyStopping(w, perf=1.0, vperf=1.0)
    for epoch, vperf in enumerate([0.5, 0.6, 0.7, 0.5, 0.4, 0.9]):
        tracker.update(w + epoch + 1, 1.0, vperf, epoch)
        if epoch == 3:
            assert tracker.val_fail == 2  # equal to the best: unchanged
    assert tracker.val_fail == 1 and tracker.best_epoch == 5 and tracker.best_vperf == 0.4
    assert torch.equal(tracker.best_weights, w + 5)


# -- trainlm --------------------------------------------------------------------------------------------------------

def test_trainlm_fits_a_linear_arx_system_to_the_goal(linear_problem: Problem) -> None:
    """A tanh net represents a linear map only in the limit of small hidden weights (the error of tanh's
    cubic term), so "exact" is an MSE on the scaled target that keeps falling: trainlm reaches 1e-10."""
    net, data = Narx(10), linear_problem.data
    result = trainlm(net, net.initnw(0), data, LmOptions(goal=1e-10))
    assert result.stop_reason == GOAL_MET
    assert result.history.train[-1] <= 1e-10
    assert mse(net, result.weights, data.train) < 1e-8 and mse(net, result.weights, data.test) < 1e-8
    assert len(result.history.train) == result.epochs + 1


def test_trainlm_stops_at_the_minimum_gradient(linear_problem: Problem) -> None:
    net = Narx(10)
    result = trainlm(net, net.initnw(0), linear_problem.data, LmOptions(min_grad=1e-4))
    assert result.stop_reason == MIN_GRADIENT
    gradients = result.history.extra["gradient"]
    assert gradients[-1] <= 1e-4 < min(gradients[:-1])


def test_trainlm_gradient_is_the_mse_gradient_norm(linear_problem: Problem) -> None:
    """MATLAB's gradient = 2*norm(J'e)/N: the norm of d mse / dw, which autograd gives independently."""
    net, train = Narx(5), linear_problem.data.train
    w = net.initnw(1)
    result = trainlm(net, w, linear_problem.data, LmOptions(epochs=0))
    w = w.clone().requires_grad_()
    (gradient,) = torch.autograd.grad(torch.mean((net.forward(w, train.x) - train.y) ** 2), w)
    assert result.history.extra["gradient"][0] == pytest.approx(float(torch.linalg.vector_norm(gradient)), rel=1e-12)


def test_trainlm_stops_when_mu_reaches_mu_max(linear_problem: Problem) -> None:
    net = Narx(4)
    result = trainlm(net, net.initnw(0), linear_problem.data, LmOptions(mu=1e-3, mu_max=1e-3))
    assert result.stop_reason == MAX_MU and result.epochs == 0


def test_early_stopping_returns_the_best_validation_weights(noisy_problem: Problem) -> None:
    net, data = Narx(20), noisy_problem.data
    result = trainlm(net, net.initnw(1), data)
    assert result.stop_reason == VALIDATION_STOP
    validation = result.history.validation
    assert result.epochs == result.best_epoch + 6  # max_fail rises after the best
    assert mse(net, result.weights, data.validation) == min(validation) == validation[result.best_epoch]
    assert result.history.train[-1] < result.history.train[result.best_epoch]  # it went on fitting the noise


def test_same_seed_same_result(noisy_problem: Problem) -> None:
    net = Narx(8)
    first = trainlm(net, net.initnw(4), noisy_problem.data, LmOptions(epochs=40))
    second = trainlm(net, net.initnw(4), noisy_problem.data, LmOptions(epochs=40))
    assert torch.equal(first.weights, second.weights)
    assert first.history.train == second.history.train and first.stop_reason == second.stop_reason


# -- the exported file in the plant FMU ---------------------------------------------------------------------------

@pytest.fixture
def new_slave(tmp_path: Path) -> Iterator[Callable[[], object]]:
    from tests.test_zmp_plant import Slave

    count = itertools.count()
    yield from freed_instances(lambda: Slave(tmp_path / f"fmu{next(count)}"))


def test_the_fmu_runs_the_exported_network_as_simulate(tmp_path: Path, noisy_problem: Problem,
                                                      new_slave: Callable[[], object]) -> None:
    """The trained network written as a dany-narx file, loaded by the plant FMU through weights_file, at the
    file's sample time (10 ms here, not the FMU's default 20 ms): its zmp over 1,000 samples equals the torch
    network's parallel simulation to 1e-9."""
    from fmpy.fmi2 import fmi2OK

    net, p = Narx(8), noisy_problem
    result = trainlm(net, net.initnw(2), p.data, LmOptions(epochs=30))
    path = write_weights(tmp_path / "trained.weights", net, result.weights, p.inputs, p.output, 0.01,
                         f"4-8-1 test network, trainlm, {result.stop_reason}\nsecond line # not a comment")
    lo, hi = float(p.inputs.xmin[:3].max()), float(p.inputs.xmax[:3].min())
    m = np.clip(held_levels(np.random.default_rng(9), 1000, 0.2), lo, hi)  # inside the trained range
    plant = new_slave()
    assert plant.start(path, M_init=0.01, zmp_init=-0.002) == fmi2OK, plant.messages.text()
    got = plant.run(m, h=0.01)
    expected = net.simulate(result.weights, m, p.inputs, p.output, zmp_init=-0.002, m_init=0.01)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    assert np.ptp(expected) > 0.01  # the sequence moves the output
    assert narx_numpy.read_weights(path).sample_time == 0.01


def test_simulate_along_a_series_lines_up_with_the_regressors(linear_problem: Problem) -> None:
    """simulate(m[2:], zmp[1], m_init=(m[1], m[0])) free-runs zmp(2 .. N-1); its first sample is the
    series-parallel prediction of row 0."""
    net, p = Narx(5), linear_problem
    w = net.initnw(0)
    free = net.simulate(w, p.m[2:], p.inputs, p.output, zmp_init=p.zmp[1], m_init=(p.m[1], p.m[0]))
    x, _ = regressors(p.m, p.zmp)
    first = p.output.reverse(net.forward(w, torch.as_tensor(p.inputs.apply(x[:1]))).numpy())
    assert len(free) == len(p.m) - 2 and free[0] == pytest.approx(float(first[0]), abs=1e-15)


def test_torch_is_not_imported_by_the_package_or_the_cli() -> None:
    import subprocess
    import sys

    code = ("import sys, orchestrator.identify, orchestrator.identify.data, orchestrator.identify.arx, "
            "orchestrator.cli; assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
