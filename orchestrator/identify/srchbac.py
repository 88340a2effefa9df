"""MATLAB's backtracking line search `srchbac` (Deep Learning Toolbox, srchbac.m version 7, 2012; Dennis &
Schnabel 1983, "Numerical Methods for Unconstrained Optimization and Nonlinear Equations", section 6.3.2 and
algorithm A6.3.1), the default line search of trainbfg and trainoss. docs/identification.md has the details.

Written on a loss closure (w -> perf) and its gradient (w -> d perf / dw), so that it runs on plain functions
as well as on the network's training MSE. Along the direction d from w, with f(l) = perf(w + l*d),
f0 = perf(w) and s0 = gradient(w)' d < 0 (the slope):

- the first trial is l = max(1, |2*ch_perf / s0|) (ch_perf: the change of performance of the previous step);
- the alpha condition (sufficient decrease) is f(l) <= f0 + alpha*l*s0, or, where that bound is below zero,
  any decrease f(l) < f0 (a performance is >= 0);
- while it fails, backtrack: the minimum of the quadratic through f0, s0 and f(1) at the first backtrack,
  of the cubic through f0, s0 and the last two trials afterwards, kept within [low_lim, up_lim] times the
  last l; below the minimum step the search gives up;
- where it holds but the beta condition (slope f'(l) >= beta*s0) does not, the step is doubled (first trial
  only, up to max_step) and then refined by quadratic interpolation between the last two steps;
- the step is accepted when f(l) <= f0, else the step is 0 (no change). The next search starts from delta =
  max(step, delta_0) and its tolerance is tol = delta / scale_tol."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from orchestrator.errors import DanyError
from orchestrator.identify.network import Tensor
from orchestrator.identify.training import TrainOptions

Loss = Callable[[Tensor], float]
Gradient = Callable[[Tensor], Tensor]

# retcode, MATLAB's third element of srchbac's return code
NORMAL = 0
MINIMUM_STEP = 1
MAXIMUM_STEP = 2
BETA_NOT_MET = 3
_SEARCHING = 4


@dataclass(frozen=True)
class SearchParams:
    """srchbac's parameters with MATLAB's defaults (trainbfg.m / trainoss.m get_info, toolbox 2014; the
    trainbfg and trainoss documentation pages): alpha 0.001, beta 0.1, delta 0.01, low_lim 0.1, up_lim 0.5,
    max_step 100, min_step 1e-6, scale_tol 20. (MATLAB's gama and bmax belong to srchcha / srchbre and do
    not enter srchbac.)"""

    alpha: float = 1e-3
    beta: float = 0.1
    delta: float = 0.01
    low_lim: float = 0.1
    up_lim: float = 0.5
    max_step: float = 100.0
    min_step: float = 1e-6
    scale_tol: float = 20.0

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "low_lim", "up_lim"):
            value = getattr(self, name)
            if not 0 <= value <= 1:
                raise DanyError(f"srchbac: {name} must be in [0, 1], not {value!r}")
        for name in ("delta", "max_step", "min_step", "scale_tol"):
            value = getattr(self, name)
            if not value > 0:
                raise DanyError(f"srchbac: {name} must be > 0, not {value!r}")


@dataclass(frozen=True)
class LineSearchOptions(SearchParams, TrainOptions):
    """The training parameters of a trainer that uses srchbac: TrainOptions' and SearchParams'."""

    def __post_init__(self) -> None:
        TrainOptions.__post_init__(self)
        SearchParams.__post_init__(self)


@dataclass(frozen=True)
class SearchResult:
    """step: the accepted step length a (0: no change); perf, gradient: at w + a*d; delta, tol: for the next
    search; retcode: NORMAL, MINIMUM_STEP, MAXIMUM_STEP or BETA_NOT_MET; evaluations: performance evaluations in
    the two stages (bracketing / expanding, and backtracking / refining)."""

    step: float
    perf: float
    gradient: Tensor
    delta: float
    tol: float
    retcode: int
    evaluations: tuple[int, int]


class _Line:
    """The performance and its slope along w + l*d, with the counts of evaluations."""

    def __init__(self, loss: Loss, gradient: Gradient, w: Tensor, direction: Tensor) -> None:
        self.loss, self.gradient_fn, self.w, self.d = loss, gradient, w, direction
        self.counts = [0, 0]
        self._gradient_at: tuple[float, Tensor] | None = None

    def perf(self, step: float, stage: int) -> float:
        self.counts[stage] += 1
        return float(self.loss(self.w + step * self.d))

    def gradient(self, step: float) -> Tensor:
        if self._gradient_at is None or self._gradient_at[0] != step:
            self._gradient_at = (step, self.gradient_fn(self.w + step * self.d).detach())
        return self._gradient_at[1]

    def slope(self, step: float) -> float:
        return float(self.gradient(step) @ self.d)


class _Backtracking:
    """The state of one search: the current step l and its performance, the previous ones (l_old, f_old)."""

    def __init__(self, line: _Line, perf: float, slope: float, ch_perf: float, params: SearchParams) -> None:
        self.line, self.f0, self.s0, self.p = line, perf, slope, params
        norm_d = float(torch.linalg.vector_norm(line.d))
        self.norm_d = norm_d
        self.min_lambda = min(_divide(params.min_step, norm_d), _divide(params.min_step, abs(slope)))
        self.max_lambda = _divide(params.max_step, norm_d)
        self.lam = max(1.0, abs(_divide(-2.0 * ch_perf, slope)))
        self.f = line.perf(self.lam, 0)
        self.lam_old, self.f_old = 0.0, perf  # MATLAB leaves them undefined until the first backtrack or doubling
        self.slope_b = slope
        self.retcode = _SEARCHING

    def alpha_holds(self, lam: float, f: float) -> bool:
        bound = self.p.alpha * lam * self.s0
        return f <= self.f0 + bound or (f < self.f0 and self.f0 < -bound)

    def beta_fails(self) -> bool:
        return self.slope_b < self.p.beta * self.s0

    def run(self) -> bool:
        """Search; False where MATLAB returns 'no change' at once (a NaN performance or step)."""
        first = True
        while self.retcode > BETA_NOT_MET:
            if math.isnan(self.f):
                return False
            if self.alpha_holds(self.lam, self.f):
                self.slope_b = self.line.slope(self.lam)
                self._satisfy_beta(first)
            elif self.lam < self.min_lambda:
                self.retcode = MINIMUM_STEP
            elif not self._backtrack(first):
                return False
            first = False
        return True

    def _satisfy_beta(self, first: bool) -> None:
        if not self.beta_fails():
            self.retcode = NORMAL
        else:
            if first and self.norm_d < self.p.max_step:
                self._expand()
            plain_armijo = self.f <= self.f0 + self.p.alpha * self.lam * self.s0
            if self.lam < 1 or (self.lam > 1 and not plain_armijo):
                self._refine()
            else:
                self.retcode = NORMAL  # l > 1 with the alpha condition: accept (MATLAB: also l == 1)
        if self.lam * self.norm_d > 0.99 * self.p.max_step:
            self.retcode = MAXIMUM_STEP

    def _expand(self) -> None:
        """Double the step while the alpha condition holds and the beta condition does not."""
        while self.alpha_holds(self.lam, self.f) and self.beta_fails() and self.lam < self.max_lambda:
            self.lam_old, self.f_old = self.lam, self.f
            self.lam = min(2.0 * self.lam, self.max_lambda)
            self.f = self.line.perf(self.lam, 0)
            if self.alpha_holds(self.lam, self.f):
                self.slope_b = self.line.slope(self.lam)

    def _refine(self) -> None:
        """Quadratic interpolation between the step that satisfies the alpha condition (lo, its slope) and the
        other one (hi), until the beta condition holds or the interval is below the minimum step."""
        lo, diff = min(self.lam, self.lam_old), abs(self.lam_old - self.lam)
        f_lo, f_hi = (self.f, self.f_old) if self.lam < self.lam_old else (self.f_old, self.f)
        while self.beta_fails() and diff > self.min_lambda:
            increment = -self.slope_b * diff ** 2 / (2.0 * (f_hi - (f_lo + self.slope_b * diff)))
            increment = max(increment, 0.2 * diff)
            self.lam = lo + increment
            self.f = self.line.perf(self.lam, 1)
            if not self.alpha_holds(self.lam, self.f):
                diff, f_hi = increment, self.f
            else:
                self.slope_b = self.line.slope(self.lam)
                if self.beta_fails():
                    lo, diff, f_lo = self.lam, diff - increment, self.f
        self.retcode = NORMAL
        if self.beta_fails() or f_lo < self.f:
            self.lam = lo
            self.f = self.line.perf(lo, 1)
            self.retcode = BETA_NOT_MET

    def _backtrack(self, first: bool) -> bool:
        """Reduce the step; False for a NaN step."""
        if first:
            trial = quadratic_step(self.f0, self.s0, self.f)
        else:
            trial = cubic_step(self.f0, self.s0, self.lam, self.f, self.lam_old, self.f_old)
        trial = min(trial, self.p.up_lim * self.lam)
        self.lam_old, self.f_old = self.lam, self.f
        self.lam = max(trial, self.p.low_lim * self.lam)
        self.f = self.line.perf(self.lam, 1)
        return not math.isnan(self.lam)


def _divide(a: float, b: float) -> float:
    """a / b with MATLAB's (IEEE) results for b = 0: +-inf, or NaN for 0 / 0."""
    if b != 0:
        return a / b
    return math.nan if a == 0 or math.isnan(a) else math.copysign(math.inf, a) * math.copysign(1.0, b)


def quadratic_step(f0: float, slope: float, f1: float) -> float:
    """The minimum of the quadratic q with q(0) = f0, q'(0) = slope, q(1) = f1: -slope / (2 (f1 - f0 - slope)).
    (MATLAB uses the formula of the unit trial step, whatever the first trial step was.)"""
    return -slope / (2.0 * (f1 - f0 - slope))


def cubic_step(f0: float, slope: float, lam: float, f: float, lam_old: float, f_old: float) -> float:
    """The minimum of the cubic c with c(0) = f0, c'(0) = slope, c(lam) = f, c(lam_old) = f_old (Dennis &
    Schnabel A6.3.1): c(l) = a l^3 + b l^2 + slope l + f0, minimum at (-b + sqrt(b^2 - 3 a slope)) / (3 a)."""
    r, r_old = f - f0 - slope * lam, f_old - f0 - slope * lam_old
    a = (r / lam ** 2 - r_old / lam_old ** 2) / (lam - lam_old)
    b = (-lam_old * r / lam ** 2 + lam * r_old / lam_old ** 2) / (lam - lam_old)
    if a == 0:
        return -slope / (2.0 * b)
    disc = b ** 2 - 3.0 * a * slope
    if disc < 0:  # MATLAB's sqrt would turn the step complex; it does not happen for alpha < 1/4
        return math.nan
    return (-b + math.sqrt(disc)) / (3.0 * a)


def srchbac(loss: Loss, gradient: Gradient, w: Tensor, direction: Tensor, grad_w: Tensor, perf: float,
            slope: float, ch_perf: float, delta: float, tol: float,
            params: SearchParams | None = None) -> SearchResult:
    """Search along `direction` from w (perf = loss(w), grad_w = gradient(w), slope = grad_w' direction < 0,
    ch_perf: the previous change of performance; delta, tol: the previous search's, returned unchanged where
    MATLAB returns at once on a NaN)."""
    params = params or SearchParams()
    line = _Line(loss, gradient, w, direction)
    search = _Backtracking(line, perf, slope, ch_perf, params)
    if not search.run():
        return SearchResult(0.0, perf, grad_w, delta, tol, NORMAL, (line.counts[0], line.counts[1]))
    if search.f <= perf:
        step, new_perf, new_gradient = search.lam, search.f, line.gradient(search.lam)
    else:
        step, new_perf, new_gradient = 0.0, perf, grad_w
    next_delta = max(step, params.delta)
    return SearchResult(step, new_perf, new_gradient, next_delta, next_delta / params.scale_tol, search.retcode,
                        (line.counts[0], line.counts[1]))
