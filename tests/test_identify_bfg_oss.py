"""srchbac, trainbfg and trainoss (docs/identification.md). Facts from outside the code under test: functions
with known minima (a quadratic, whose quadratic interpolation is exact; a cubic, whose cubic interpolation is
exact), the Armijo condition, the BFGS secant condition H_new s = y, the one-step secant direction computed by
hand and as the inverse of the BFGS update of the identity, and systems generated with a known structure."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from orchestrator.identify.network import Narx  # noqa: E402
from orchestrator.identify.srchbac import NORMAL, SearchParams, cubic_step, srchbac  # noqa: E402
from orchestrator.identify.trainbfg import (  # noqa: E402
    NO_MINIMUM,
    PRECISION_PROBLEMS,
    BfgOptions,
    bfgs_epoch,
    bfgs_start,
    bfgs_update,
    solve_direction,
    trainbfg,
)
from orchestrator.identify.training import (  # noqa: E402
    GOAL_MET,
    MAX_EPOCH,
    MAX_TIME,
    MIN_GRADIENT,
    VALIDATION_STOP,
    Part,
    TrainData,
    mse,
)
from orchestrator.identify.trainlm import LmOptions, trainlm  # noqa: E402
from orchestrator.identify.trainoss import OssOptions, oss_direction, trainoss  # noqa: E402
from tests.identify_problems import Problem, held_levels, linear_arx, nonlinear  # noqa: E402

Tensor = torch.Tensor
Function = Callable[[Tensor], Tensor]


def vector(*values: float) -> Tensor:
    return torch.tensor(values, dtype=torch.float64)


def closures(f: Function) -> tuple[Callable[[Tensor], float], Callable[[Tensor], Tensor]]:
    def loss(w: Tensor) -> float:
        return float(f(w))

    def gradient(w: Tensor) -> Tensor:
        w = w.detach().clone().requires_grad_(True)
        (g,) = torch.autograd.grad(f(w), w)
        return g

    return loss, gradient


def search(f: Function, w: Tensor, d: Tensor, ch_perf: float = 0.0):  # -> SearchResult
    loss, gradient = closures(f)
    g = gradient(w)
    return srchbac(loss, gradient, w, d, g, loss(w), float(g @ d), ch_perf, 0.01, 0.0005)


def without_validation(problem: Problem) -> TrainData:
    train = problem.data.train
    empty = Part(train.x[:0], train.y[:0])
    return TrainData(train, empty, problem.data.test)


@pytest.fixture(scope="module")
def linear_problem() -> Problem:
    m = held_levels(np.random.default_rng(5), 600, 0.2)
    return Problem(m, linear_arx(m))


@pytest.fixture(scope="module")
def noisy_problem() -> Problem:
    rng = np.random.default_rng(0)
    m = held_levels(rng, 300, 0.2)
    return Problem(m, nonlinear(m) + rng.normal(0.0, 0.003, len(m)))


@pytest.fixture(scope="module")
def nonlinear_problem() -> Problem:
    m = held_levels(np.random.default_rng(3), 400, 0.2)
    return Problem(m, nonlinear(m))


# -- srchbac ------------------------------------------------------------------------------------------------------

def test_the_first_backtrack_on_a_quadratic_lands_on_its_minimum() -> None:
    """f = 10 + (w - 0.3)^2 from 0 along d = 1: the unit step fails the alpha condition, and the quadratic
    through f(0), f'(0), f(1) is f itself, so its minimum 0.3 is the step (one evaluation per stage)."""
    result = search(lambda w: 10 + (w[0] - 0.3) ** 2, vector(0.0), vector(1.0))
    assert result.step == pytest.approx(0.3, abs=1e-15) and result.perf == pytest.approx(10.0, abs=1e-15)
    assert result.evaluations == (1, 1) and result.retcode == NORMAL
    assert result.delta == result.step and result.tol == pytest.approx(result.step / 20, rel=1e-15)


def test_the_cubic_interpolation_lands_on_a_cubics_minimum() -> None:
    """f(l) = 5 - l + 10 l^2 + 100 l^3 (f'(l) = 0 at l = 1/30): the unit step and the quadratic step fail, the
    cubic through f(0), f'(0) and those two is f, so the third trial is the minimum."""
    result = search(lambda w: 5 - w[0] + 10 * w[0] ** 2 + 100 * w[0] ** 3, vector(0.0), vector(1.0))
    assert result.evaluations == (1, 2)
    assert result.step == pytest.approx(1 / 30, rel=1e-12)
    c = lambda x: 2 - 3 * x + 0.5 * x ** 2 + 4 * x ** 3  # noqa: E731
    assert cubic_step(2.0, -3.0, 0.7, c(0.7), 1.3, c(1.3)) == pytest.approx(
        (-1 + math.sqrt(1 + 144)) / 24, rel=1e-12)  # c'(x) = -3 + x + 12 x^2 = 0


@pytest.mark.parametrize("f, d", [
    (lambda w: 100 + (w[0] - 2.0) ** 2, 1.0),
    (lambda w: 100 + 40 * (w[0] - 0.01) ** 2, -1.0),
    (lambda w: 100 + w[0] ** 4 - 3 * w[0], 3.0),
    (lambda w: 100 + torch.cos(3 * w[0]) + 0.1 * w[0] ** 2, 0.5),
    (lambda w: 100 + (w[0] - 50.0) ** 2, 1.0),  # far minimum: the step is doubled
    (lambda w: 100 + torch.exp(4 * w[0]) - 8 * w[0], 1.0),
])
def test_the_returned_step_satisfies_the_armijo_condition(f: Function, d: float) -> None:
    """f(w + a d) <= f(w) + alpha a g'd with alpha = 0.001 and a > 0 (the offset 100 keeps the bound above 0,
    where srchbac's alternative 'any decrease' condition cannot apply)."""
    w, direction = vector(0.1), vector(d)
    loss, gradient = closures(f)
    slope = float(gradient(w) @ direction)
    assert slope < 0
    result = search(f, w, direction)
    assert result.step > 0
    assert loss(w + result.step * direction) <= loss(w) + 0.001 * result.step * slope
    assert result.perf == loss(w + result.step * direction)
    torch.testing.assert_close(result.gradient, gradient(w + result.step * direction), rtol=0, atol=0)


def test_a_far_minimum_is_reached_by_doubling_the_step() -> None:
    result = search(lambda w: 100 + (w[0] - 50.0) ** 2, vector(0.0), vector(1.0))
    assert 2 < result.step <= 100 and result.evaluations[0] > 1


def test_a_nan_performance_is_no_change() -> None:
    result = search(lambda w: torch.log(1 - w[0]) + 5 - 2 * w[0], vector(0.0), vector(3.0))  # log(-2) = NaN
    assert result.step == 0 and result.perf == 5.0 and result.delta == 0.01 and result.tol == 0.0005


def test_the_default_parameters_are_matlabs() -> None:
    p = SearchParams()
    assert (p.alpha, p.beta, p.delta, p.low_lim, p.up_lim, p.max_step, p.min_step, p.scale_tol) == (
        0.001, 0.1, 0.01, 0.1, 0.5, 100, 1e-6, 20)
    assert BfgOptions().min_grad == 1e-6 and OssOptions().min_grad == 1e-10
    assert (BfgOptions().epochs, BfgOptions().max_fail, BfgOptions().goal) == (1000, 6, 0)


# -- the BFGS and OSS directions -------------------------------------------------------------------------------------

G_OLD, G, STEP = vector(1.0, 2.0), vector(0.2, 0.1), vector(-0.5, -1.0)  # s = 0.5 * d_old, d_old = -g_old


def test_the_bfgs_update_satisfies_the_secant_condition() -> None:
    """H = I, g_old = (1, 2), d_old = -g_old, s = d_old / 2, g = (0.2, 0.1): y = (-0.8, -1.9), g_old'd_old = -5,
    y's = 2.3, and H_new = I - g_old g_old'/5 + y y'/2.3 by hand; H_new s = y."""
    h = bfgs_update(torch.eye(2, dtype=torch.float64), G_OLD, -G_OLD, G, STEP)
    by_hand = torch.tensor([[1 - 1 / 5 + 0.64 / 2.3, -2 / 5 + 1.52 / 2.3],
                            [-2 / 5 + 1.52 / 2.3, 1 - 4 / 5 + 3.61 / 2.3]], dtype=torch.float64)
    torch.testing.assert_close(h, by_hand, rtol=1e-14, atol=1e-15)
    torch.testing.assert_close(h @ STEP, G - G_OLD, rtol=1e-14, atol=1e-15)
    # the textbook form H - H s s'H / s'Hs + y y'/y's with H = I
    textbook = torch.eye(2, dtype=torch.float64) - torch.outer(STEP, STEP) / float(STEP @ STEP) \
        + torch.outer(G - G_OLD, G - G_OLD) / float((G - G_OLD) @ STEP)
    torch.testing.assert_close(h, textbook, rtol=1e-14, atol=1e-15)


def test_the_oss_direction_by_hand_and_as_bfgs_from_the_identity() -> None:
    """Bc = s'g / s'y = -0.2 / 2.3, Ac = -(1 + y'y / s'y) Bc + y'g / s'y = (1 + 4.25/2.3)(0.2/2.3) - 0.35/2.3;
    d = -g + Ac s + Bc y; it is -H_new \\ g with H_new the BFGS update of H = I."""
    d = oss_direction(G, G_OLD, STEP, epoch=1)
    bc = -0.2 / 2.3
    ac = (1 + 4.25 / 2.3) * 0.2 / 2.3 - 0.35 / 2.3
    by_hand = vector(-0.2 + ac * -0.5 + bc * -0.8, -0.1 + ac * -1.0 + bc * -1.9)
    torch.testing.assert_close(d, by_hand, rtol=1e-14, atol=1e-15)
    h = bfgs_update(torch.eye(2, dtype=torch.float64), G_OLD, -G_OLD, G, STEP)
    torch.testing.assert_close(d, -torch.linalg.solve(h, G), rtol=1e-12, atol=1e-15)
    assert torch.equal(oss_direction(G, G_OLD, STEP, epoch=2), -G)  # every n = 2 epochs: restart


def test_bfgs_minimises_a_convex_quadratic() -> None:
    """f = 1/2 w'Aw - b'w in 6 dimensions (A SPD, condition 50): with srchbac (not an exact line search, so not
    the n-step termination) BFGS reaches the minimum A^-1 b to 1e-6 within 2n = 12 epochs. (Closer is not
    resolvable: a search on values of f sees no decrease below |w - w*| ~ sqrt(eps |f| / lambda_min) ~ 1e-8.)"""
    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    a = torch.as_tensor(q @ np.diag(np.linspace(1, 50, 6)) @ q.T)
    b = torch.as_tensor(rng.normal(size=6))
    loss, gradient = closures(lambda w: 0.5 * w @ a @ w - b @ w)
    options = BfgOptions()
    state = bfgs_start(torch.zeros(6, dtype=torch.float64), loss, gradient, options)
    minimum = torch.linalg.solve(a, b)
    for epoch in range(1, 13):
        bfgs_epoch(state, loss, gradient, options, epoch)
        if float(torch.linalg.vector_norm(state.w - minimum)) < 1e-6:
            break
    assert float(torch.linalg.vector_norm(state.w - minimum)) < 1e-6 and epoch <= 12


def test_a_singular_hessian_approximation_is_a_precision_problem() -> None:
    d = solve_direction(torch.zeros(2, 2, dtype=torch.float64), G)
    assert not bool(torch.all(torch.isfinite(d)))
    assert PRECISION_PROBLEMS == "Precision problems in matrix inversion."


# -- the trainers on the network ---------------------------------------------------------------------------------

TRAINERS = [(trainbfg, BfgOptions), (trainoss, OssOptions)]


def test_bfgs_and_oss_fit_a_linear_arx_system(linear_problem: Problem) -> None:
    """The 4-10-1 tanh net represents the linear system only in the limit of small hidden weights, so the MSE on
    the scaled target (0.40 at the start) keeps falling: after 400 epochs BFGS is below 1e-5 (a superlinear
    method; trainlm reaches 1e-10) and OSS, a memoryless method closer to conjugate gradients, below 5e-4
    (NRMSE about 1 % of the scaled range). Without validation data: the noiseless data have nothing to overfit."""
    net, data = Narx(10), without_validation(linear_problem)
    bfg = trainbfg(net, net.initnw(0), data, BfgOptions(epochs=400))
    oss = trainoss(net, net.initnw(0), data, OssOptions(epochs=400))
    assert bfg.history.train[0] > 0.3
    assert bfg.history.train[-1] < 1e-5 and mse(net, bfg.weights, data.test) < 1e-4
    assert oss.history.train[-1] < 5e-4 and mse(net, oss.weights, data.test) < 2e-3
    for result in (bfg, oss):
        assert result.stop_reason == MAX_EPOCH and len(result.history.train) == 401
        train = result.history.train
        assert all(b <= a for a, b in zip(train, train[1:], strict=False))  # never uphill


def test_lm_and_bfgs_beat_rprop_at_equal_epochs(nonlinear_problem: Problem) -> None:
    """The issue's ranking on a small nonlinear problem (4-5-1, noiseless, 100 epochs, three seeds): trainlm
    and trainbfg reach a lower training MSE than trainrp (Rprop uses only the signs of the gradient)."""
    trainrp_module = pytest.importorskip("orchestrator.identify.trainrp", reason="awaits trainrp")
    net, data = Narx(5), without_validation(nonlinear_problem)
    for seed in range(3):
        w0 = net.initnw(seed)
        rp = trainrp_module.trainrp(net, w0, data, trainrp_module.RpOptions(epochs=100)).history.train[-1]
        lm = trainlm(net, w0, data, LmOptions(epochs=100)).history.train[-1]
        bfg = trainbfg(net, w0, data, BfgOptions(epochs=100)).history.train[-1]
        assert lm < rp and bfg < rp, (seed, lm, bfg, rp)


def test_the_gradient_is_the_one_trainlm_checks(linear_problem: Problem) -> None:
    net = Narx(5)
    w = net.initnw(1)
    lm = trainlm(net, w, linear_problem.data, LmOptions(epochs=0)).history.extra["gradient"][0]
    for trainer, options in TRAINERS:
        assert trainer(net, w, linear_problem.data, options(epochs=0)).history.extra["gradient"][0] == \
            pytest.approx(lm, rel=1e-12)


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_the_common_stops(trainer: Callable, options: type, linear_problem: Problem) -> None:
    net, data = Narx(6), without_validation(linear_problem)
    goal = trainer(net, net.initnw(0), data, options(goal=1e-3))
    assert goal.stop_reason == GOAL_MET and goal.history.train[-1] <= 1e-3 < min(goal.history.train[:-1])
    epochs = trainer(net, net.initnw(0), data, options(epochs=5))
    assert epochs.stop_reason == MAX_EPOCH and epochs.epochs == 5
    timed = trainer(net, net.initnw(0), data, options(time=0.0))
    assert timed.stop_reason == MAX_TIME and timed.epochs == 0
    gradient = trainer(net, net.initnw(0), data, options(min_grad=1e-2))
    gradients = gradient.history.extra["gradient"]
    assert gradient.stop_reason == MIN_GRADIENT and gradients[-1] <= 1e-2 < min(gradients[:-1])


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_early_stopping_returns_the_best_validation_weights(trainer: Callable, options: type,
                                                             noisy_problem: Problem) -> None:
    net, data = Narx(20), noisy_problem.data
    result = trainer(net, net.initnw(1), data, options())
    assert result.stop_reason == VALIDATION_STOP
    validation = result.history.validation
    assert result.epochs == result.best_epoch + 6
    assert mse(net, result.weights, data.validation) == min(validation) == validation[result.best_epoch]
    assert result.history.train[-1] < result.history.train[result.best_epoch]


def test_bfgs_stops_after_four_zero_steps() -> None:
    """A constant target the 4-1-1 net fits to rounding: the line search finds no lower MSE four epochs in a row
    (after epoch 1) before the MSE reaches exactly 0 or the gradient 0."""
    x = torch.linspace(-1, 1, 80, dtype=torch.float64).reshape(20, 4)
    y = torch.full((20,), 0.3, dtype=torch.float64)
    empty = Part(x[:0], y[:0])
    result = trainbfg(Narx(1), Narx(1).initnw(2), TrainData(Part(x, y), empty, empty), BfgOptions(min_grad=0))
    assert result.stop_reason == NO_MINIMUM
    assert result.history.extra["a"][-4:] == [0.0] * 4 and result.history.extra["resets"][-1] == 4
    assert result.history.train[-1] < 1e-20


@pytest.mark.parametrize("trainer, options", TRAINERS)
def test_same_seed_same_result(trainer: Callable, options: type, noisy_problem: Problem) -> None:
    net = Narx(8)
    first = trainer(net, net.initnw(4), noisy_problem.data, options(epochs=30))
    second = trainer(net, net.initnw(4), noisy_problem.data, options(epochs=30))
    assert torch.equal(first.weights, second.weights)
    assert first.history.train == second.history.train and first.stop_reason == second.stop_reason
