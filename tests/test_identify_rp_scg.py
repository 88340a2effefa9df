"""trainrp and trainscg (docs/identification.md). Facts from outside the code under test: Rprop step sequences
worked out by hand (MATLAB's trainrp update rule), the finite termination of conjugate gradients on a quadratic
(n + 1 iterations here, MATLAB restarting at the first), Møller's scale update worked out by hand on a function
of negative curvature, systems generated here with a known structure, and trainlm's gradient norm."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from orchestrator.errors import DanyError  # noqa: E402
from orchestrator.identify.data import REGRESSORS, MapMinMax, regressors, split  # noqa: E402
from orchestrator.identify.network import Narx, scaled_pairs  # noqa: E402
from orchestrator.identify.training import (  # noqa: E402
    GOAL_MET,
    MAX_EPOCH,
    MAX_TIME,
    MIN_GRADIENT,
    VALIDATION_STOP,
    TrainData,
    TrainResult,
    mse,
    mse_and_gradient,  # noqa: E402
)
from orchestrator.identify.trainlm import LmOptions, trainlm  # noqa: E402
from orchestrator.identify.trainrp import RpOptions, rprop_step, trainrp  # noqa: E402
from orchestrator.identify.trainscg import ScgOptions, ScgState, scg_iteration, trainscg  # noqa: E402
from tests.identify_problems import held_levels, linear_arx, nonlinear  # noqa: E402

Trainer = Callable[..., TrainResult]
TRAINERS = [pytest.param(trainrp, RpOptions, id="trainrp"), pytest.param(trainscg, ScgOptions, id="trainscg")]


# -- problems with a known structure (as in tests/test_identify_network.py) -------------------------------------

def problem(m: np.ndarray, zmp: np.ndarray) -> TrainData:
    x, y = regressors(m, zmp)
    parts = split(len(y))
    inputs = MapMinMax.fit(x[parts.train], REGRESSORS)
    output = MapMinMax.fit(y[parts.train], ("zmp(k)",))
    return TrainData.from_split(*scaled_pairs(x, y, inputs, output), parts)


@pytest.fixture(scope="module")
def linear_data() -> TrainData:
    m = held_levels(np.random.default_rng(5), 600, 0.2)
    return problem(m, linear_arx(m))


@pytest.fixture(scope="module")
def noisy_data() -> TrainData:
    rng = np.random.default_rng(0)
    m = held_levels(rng, 300, 0.2)
    return problem(m, nonlinear(m) + rng.normal(0.0, 0.003, len(m)))


def persistence_mse(data: TrainData) -> float:
    """The MSE of predicting zmp(k) by the measured zmp(k-1) (the 4th regressor): what a useless model gets."""
    return float(torch.mean((data.train.x[:, 3] - data.train.y) ** 2))


# -- options ------------------------------------------------------------------------------------------------------

def test_defaults_are_matlabs() -> None:
    """trainrp.m / trainscg.m get_info (toolbox 8.0 and later) and the documentation pages."""
    rp, scg = RpOptions(), ScgOptions()
    assert (rp.epochs, rp.goal, rp.min_grad, rp.max_fail, rp.time) == (1000, 0.0, 1e-5, 6, math.inf)
    assert (rp.delta0, rp.delt_inc, rp.delt_dec, rp.deltamax) == (0.07, 1.2, 0.5, 50.0)
    assert (scg.epochs, scg.goal, scg.min_grad, scg.max_fail, scg.time) == (1000, 0.0, 1e-6, 6, math.inf)
    assert (scg.sigma, scg.lambda_) == (5e-5, 5e-7)


@pytest.mark.parametrize("make", [lambda: RpOptions(delta0=0), lambda: RpOptions(delt_inc=0.9),
                                  lambda: RpOptions(delt_dec=1.5), lambda: RpOptions(deltamax=-1),
                                  lambda: ScgOptions(sigma=0), lambda: ScgOptions(lambda_=-1e-7),
                                  lambda: ScgOptions(max_fail=0)])
def test_bad_options_are_errors(make: Callable[[], object]) -> None:
    with pytest.raises(DanyError, match="train"):
        make()


# -- the Rprop rule, by hand ----------------------------------------------------------------------------------------

def run_rprop(gradient: Callable[[torch.Tensor], torch.Tensor], w: list[float], steps: int,
              options: RpOptions) -> tuple[list[list[float]], list[list[float]]]:
    """trainrp's update loop on a plain function: the weights and step sizes after each step."""
    w_t = torch.tensor(w, dtype=torch.float64)
    delta = torch.full_like(w_t, options.delta0)
    g_old = gradient(w_t)
    weights, deltas = [], []
    for _ in range(steps):
        g = gradient(w_t)
        w_t, delta = rprop_step(w_t, g, g_old, delta, options)
        g_old = g
        weights.append(w_t.tolist())
        deltas.append(delta.tolist())
    return weights, deltas


def test_rprop_steps_on_a_parabola_by_hand() -> None:
    """f = w^2 from w = 0.3 (g = 2w). The first step already grows delta0: g_old = g at epoch 0, so
    0.07*1.2 = 0.084; then 0.1008, 0.12096 while the sign holds (w passes 0 to -0.00576); the sign change halves
    it to 0.06048, and, the stored gradient not being zeroed, the next change back halves it again to 0.03024
    (iRprop-, which stores 0 after a change, would keep 0.06048); then the sign holds: 0.036288."""
    weights, deltas = run_rprop(lambda w: 2 * w, [0.3], 6, RpOptions())
    assert [d[0] for d in deltas] == pytest.approx([0.084, 0.1008, 0.12096, 0.06048, 0.03024, 0.036288], rel=1e-14)
    assert [w[0] for w in weights] == pytest.approx([0.216, 0.1152, -0.00576, 0.05472, 0.02448, -0.011808],
                                                    rel=1e-12)


def test_rprop_caps_delta_at_deltamax_and_keeps_a_zero_derivative_still() -> None:
    """f = 0.01 (a - 10)^2 + b^2 from (0, 0), deltamax 0.13: a climbs with delta 0.084, 0.1008, 0.12096, then
    0.13 (not 0.145152), 0.13; b, whose derivative is exactly 0, neither moves nor changes its delta."""
    weights, deltas = run_rprop(lambda w: torch.stack([0.02 * (w[0] - 10), 2 * w[1]]), [0.0, 0.0], 5,
                                RpOptions(deltamax=0.13))
    assert [d[0] for d in deltas] == pytest.approx([0.084, 0.1008, 0.12096, 0.13, 0.13], rel=1e-14)
    assert [w[0] for w in weights] == pytest.approx([0.084, 0.1848, 0.30576, 0.43576, 0.56576], rel=1e-12)
    assert all(w[1] == 0.0 for w in weights) and all(d[1] == 0.07 for d in deltas)


def test_trainrp_applies_the_rule_to_the_network(linear_data: TrainData) -> None:
    """trainrp's training MSE per epoch is that of the rule applied by hand to the network's gradient."""
    net, options = Narx(4), RpOptions(epochs=8)
    result = trainrp(net, net.initnw(3), linear_data, options)
    w = net.initnw(3)
    perf, g = mse_and_gradient(net, w, linear_data.train)
    delta, g_old, expected = torch.full_like(w, options.delta0), g, [perf]
    for _ in range(8):
        w, delta = rprop_step(w, g, g_old, delta, options)
        g_old = g
        perf, g = mse_and_gradient(net, w, linear_data.train)
        expected.append(perf)
    assert result.history.train == expected and result.stop_reason == MAX_EPOCH


# -- the SCG core on plain functions -------------------------------------------------------------------------------

def quadratic(n: int) -> tuple[Callable[[torch.Tensor], tuple[float, torch.Tensor]], torch.Tensor]:
    """f = w'Aw/2 - b'w with A symmetric positive definite (eigenvalues >= n), and its minimiser A^-1 b."""
    rng = np.random.default_rng(1)
    q = rng.normal(size=(n, n))
    a, b = torch.tensor(q @ q.T + n * np.eye(n)), torch.tensor(rng.normal(size=n))

    def objective(w: torch.Tensor) -> tuple[float, torch.Tensor]:
        return float(0.5 * w @ a @ w - b @ w), a @ w - b

    return objective, torch.linalg.solve(a, b)


def scg_errors(n: int, options: ScgOptions) -> list[float]:
    """The relative distance to the minimiser after each SCG iteration, from w = 0."""
    objective, minimiser = quadratic(n)
    state = ScgState.start(objective, torch.zeros(n, dtype=torch.float64), options.lambda_)
    errors = []
    for iteration in range(1, n + 2):
        assert scg_iteration(objective, state, iteration, options)
        errors.append(float(torch.linalg.vector_norm(state.w - minimiser) / torch.linalg.vector_norm(minimiser)))
    return errors


def test_scg_minimises_an_n_dimensional_quadratic_in_n_plus_1_iterations() -> None:
    """Conjugate gradients with exact line searches reach a quadratic's minimum in n steps. SCG's step is the
    exact line minimum when lambda -> 0 (delta = p'Ap from the gradient difference, exact on a quadratic), and
    MATLAB restarts (p = -g) after the first iteration too, which spends one step: n + 1 iterations. With
    lambda = 1e-12: not there after n (> 1e-7), there to rounding after n + 1 (< 1e-11). With the default
    lambda 5e-7 the scaled step is off by ~lambda/eigenvalue and the n + 1st lands within 1e-6."""
    n = 8
    exact = scg_errors(n, ScgOptions(lambda_=1e-12))
    assert exact[n - 1] > 1e-7 and exact[n] < 1e-11
    assert scg_errors(n, ScgOptions())[n] < 1e-6


def test_scg_raises_lambda_where_the_curvature_is_negative() -> None:
    """f = w^4 - w^2 at w = 0.1: f'' = 12 w^2 - 2 = -1.88 < 0. By hand (Møller, MATLAB): p = -f'(0.1) = 0.196,
    delta = f'' p^2 (+ lambda p^2) <= 0, so lambdab = 2 (lambda - delta/p^2) = 2 (5e-7 + 1.88), delta =
    -delta + lambda p^2 = 1.88 p^2, alpha = mu/delta = p^2/(1.88 p^2) = 1/1.88; the step w + alpha p lowers f
    with Delta >= 0.75, so it is taken and lambda = lambdab/4."""
    def objective(w: torch.Tensor) -> tuple[float, torch.Tensor]:
        return float(w[0] ** 4 - w[0] ** 2), 4 * w ** 3 - 2 * w

    state = ScgState.start(objective, torch.tensor([0.1], dtype=torch.float64), 5e-7)
    assert scg_iteration(objective, state, 1, ScgOptions())
    p = 0.196
    assert state.deltak == pytest.approx(1.88 * p * p, rel=1e-3)
    assert state.w.tolist() == pytest.approx([0.1 + p / 1.88], rel=1e-3)
    assert state.lambdak == pytest.approx(2 * (5e-7 + 1.88) / 4, rel=1e-3)
    assert state.lambdab == 0.0


# -- training the network ------------------------------------------------------------------------------------------

def test_trainrp_fits_a_linear_arx_system(linear_data: TrainData) -> None:
    """A tanh network represents a linear map only with small hidden weights, a long narrow valley that trainlm's
    second-order steps follow to 1e-10 but a first-order method crawls along. In 1,000 epochs Rprop gets the
    scaled MSE below 5e-4 (1.8e-4 to 4e-5 for seeds 0-2): 20 times below persistence (zmp(k) = zmp(k-1), 1e-2)
    and 500 times below the target's variance (0.25). Without validation stops, to see the whole run; the
    returned (best-validation) weights predict the test block within 2e-3, still 5 times below persistence."""
    net = Narx(10)
    result = trainrp(net, net.initnw(0), linear_data, RpOptions(goal=5e-4, max_fail=1000))
    assert result.stop_reason == GOAL_MET and result.epochs < 1000 and result.history.train[-1] <= 5e-4
    assert persistence_mse(linear_data) > 1e-2 and mse(net, result.weights, linear_data.test) < 2e-3


def test_trainscg_fits_a_linear_arx_system(linear_data: TrainData) -> None:
    """SCG gets further in its 1,000 epochs: below 1e-5 (2e-6 to 3.5e-6 for seeds 0-2), 1000 times below
    persistence; the returned weights predict the test block within 5e-5."""
    net = Narx(10)
    result = trainscg(net, net.initnw(0), linear_data, ScgOptions(goal=1e-5, max_fail=1000))
    assert result.stop_reason == GOAL_MET and result.epochs < 1000 and result.history.train[-1] <= 1e-5
    assert mse(net, result.weights, linear_data.test) < 5e-5


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_the_gradient_is_trainlms(trainer: Trainer, options: type, linear_data: TrainData) -> None:
    """The gradient norm checked against min_grad is trainlm's 2*norm(J'e)/N: min_grad means the same."""
    net, w = Narx(5), Narx(5).initnw(1)
    lm = trainlm(net, w, linear_data, LmOptions(epochs=0))
    result = trainer(net, w, linear_data, options(epochs=0))
    assert result.history.extra["gradient"][0] == pytest.approx(lm.history.extra["gradient"][0], rel=1e-12)
    assert result.history.train[0] == mse(net, w, linear_data.train)


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_maximum_epoch_and_time_stops(trainer: Trainer, options: type, linear_data: TrainData) -> None:
    net = Narx(4)
    result = trainer(net, net.initnw(0), linear_data, options(epochs=5))
    assert result.stop_reason == MAX_EPOCH and result.epochs == 5 and len(result.history.train) == 6
    result = trainer(net, net.initnw(0), linear_data, options(time=0.0))
    assert result.stop_reason == MAX_TIME and result.epochs == 0


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_minimum_gradient_stop(trainer: Trainer, options: type, linear_data: TrainData) -> None:
    net = Narx(4)
    result = trainer(net, net.initnw(0), linear_data, options(min_grad=2e-3, max_fail=1000))
    assert result.stop_reason == MIN_GRADIENT and result.epochs > 0
    gradients = result.history.extra["gradient"]
    assert gradients[-1] <= 2e-3 < min(gradients[:-1])


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_early_stopping_returns_the_best_validation_weights(trainer: Trainer, options: type,
                                                            noisy_data: TrainData) -> None:
    net = Narx(20)
    result = trainer(net, net.initnw(1), noisy_data, options())
    assert result.stop_reason == VALIDATION_STOP
    validation = result.history.validation
    assert result.epochs >= result.best_epoch + 6  # 6 rises since the best (SCG's failed steps count too)
    assert result.history.extra["val_fail"][-1] == 6
    assert mse(net, result.weights, noisy_data.validation) == min(validation) == validation[result.best_epoch]


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_same_seed_same_result(trainer: Trainer, options: type, noisy_data: TrainData) -> None:
    net = Narx(8)
    first = trainer(net, net.initnw(4), noisy_data, options(epochs=40))
    second = trainer(net, net.initnw(4), noisy_data, options(epochs=40))
    assert torch.equal(first.weights, second.weights)
    assert first.history.train == second.history.train and first.stop_reason == second.stop_reason
