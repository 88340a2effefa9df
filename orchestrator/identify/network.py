"""The NARX network of the NN ZMP plant in torch (docs/identification.md, docs/zmp_plant.md): 4 regressors
[M(k), M(k-1), M(k-2), zmp(k-1)] (scaled to [-1, 1] by mapminmax) -> N tanh neurons -> 1 linear neuron
zmp(k) (scaled). float64 on the CPU; the weights are one flat vector w, differentiable by autograd.

The order of w is MATLAB's getwb order (the toolbox's nn.wb_indices, 2012 and later: per layer the bias,
then the input weights, then the layer weights, each matrix column by column):

    w = [ b1 (N) ; IW (N x 4, column-major: the N weights of M(k), then of M(k-1), M(k-2), zmp(k-1)) ;
          b2 (1) ; LW (1 x N) ]

(narxnet's IW{1,1} (N x 3, delays 0:2 of M) and IW{1,2} (N x 1, zmp(k-1)) side by side are IW here).

torch is imported here only (never by orchestrator.identify itself, `dany run` or `dany node`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from orchestrator.errors import DanyError
from orchestrator.identify.data import REGRESSORS, MapMinMax

Tensor = torch.Tensor
DTYPE = torch.float64
INPUTS = len(REGRESSORS)

# tansig's active input range (tansig('active') = [-2 2]), which initnw maps the Nguyen-Widrow net inputs onto.
TANSIG_ACTIVE = (-2.0, 2.0)


def as_tensor(values: ArrayLike | Tensor) -> Tensor:
    """float64 CPU tensor of the values (a copy only when needed)."""
    return torch.as_tensor(values, dtype=DTYPE, device="cpu")


@dataclass(frozen=True)
class Layers:
    """The unpacked weights: w1 (N x 4), b1 (N), w2 (N: the one output neuron's row), b2 (scalar tensor)."""

    w1: Tensor
    b1: Tensor
    w2: Tensor
    b2: Tensor


@dataclass(frozen=True)
class Narx:
    """The 4-N-1 NARX network: tanh hidden layer of `hidden` neurons, linear output."""

    hidden: int = 10

    def __post_init__(self) -> None:
        if isinstance(self.hidden, bool) or not isinstance(self.hidden, int) or self.hidden < 1:
            raise DanyError(f"NARX network: the number of hidden neurons must be an integer >= 1, not {self.hidden!r}")

    @property
    def size(self) -> int:
        """The number of weights and biases, N*(4 + 1) + N + 1."""
        return self.hidden * (INPUTS + 1) + self.hidden + 1

    @property
    def layers(self) -> tuple[int, int, int]:
        return (INPUTS, self.hidden, 1)

    # --- the flat vector -------------------------------------------------------------------------

    def unpack(self, w: Tensor) -> Layers:
        """The layers of the flat vector w (views, so differentiable), MATLAB's getwb order."""
        n = self.hidden
        if w.shape != (self.size,):
            raise DanyError(f"NARX network 4-{n}-1: expected {self.size} weights, got shape {tuple(w.shape)}")
        b1 = w[:n]
        w1 = w[n:n + n * INPUTS].reshape(INPUTS, n).T  # column-major, as MATLAB's IW(:)
        b2 = w[n + n * INPUTS]
        w2 = w[n + n * INPUTS + 1:]
        return Layers(w1, b1, w2, b2)

    def pack(self, w1: ArrayLike | Tensor, b1: ArrayLike | Tensor, w2: ArrayLike | Tensor,
             b2: float | Tensor) -> Tensor:
        """The flat vector of the layers (w1: N x 4, b1: N, w2: N, b2: scalar)."""
        w1, b1, w2, b2 = as_tensor(w1), as_tensor(b1), as_tensor(w2).reshape(-1), as_tensor(b2).reshape(1)
        if w1.shape != (self.hidden, INPUTS) or b1.shape != (self.hidden,) or w2.shape != (self.hidden,):
            raise DanyError(f"NARX network 4-{self.hidden}-1: wrong layer shapes {tuple(w1.shape)}, "
                            f"{tuple(b1.shape)}, {tuple(w2.shape)}")
        return torch.cat([b1, w1.T.reshape(-1), b2, w2])

    # --- the network -----------------------------------------------------------------------------

    def forward(self, w: Tensor, x_scaled: Tensor) -> Tensor:
        """Series-parallel (batched) pass: scaled regressor rows (n x 4) -> scaled zmp(k) (n)."""
        p = self.unpack(w)
        hidden = torch.tanh(x_scaled @ p.w1.T + p.b1)
        return hidden @ p.w2 + p.b2

    def simulate(self, w: Tensor, m: ArrayLike, inputs: MapMinMax, output: MapMinMax, zmp_init: float = 0.0,
                 m_init: float | tuple[float, float] = 0.0) -> NDArray[np.float64]:
        """Parallel (free-run) simulation as the plant FMU computes it: zmp(k) for each M(k) of m, feeding
        back its own zmp(k-1), unscaled in and out through the mapminmax settings. The delay states start at
        M(k-1), M(k-2) = m_init (one value for both, the FMU's M_init, or the pair) and zmp(k-1) = zmp_init.

        To free-run along a recorded series (as Arx.simulate), pass m[2:], zmp_init = zmp[1] and
        m_init = (m[1], m[0]): the result is zmp(2 .. N-1), aligned with data.regressors' targets."""
        m = np.asarray(m, dtype=float)
        if m.ndim != 1:
            raise DanyError(f"NARX simulate: M must be a series, got shape {m.shape}")
        m1, m2 = (float(m_init), float(m_init)) if np.isscalar(m_init) else (float(v) for v in m_init)
        p = self.unpack(as_tensor(w).detach())
        gain_in, xmin_in = as_tensor(inputs.gain), as_tensor(inputs.xmin)
        gain_out, xmin_out = float(output.gain[0]), float(output.xmin[0])
        out = np.empty(len(m))
        zmp = float(zmp_init)
        for k, mk in enumerate(m):
            x = torch.tensor([mk, m1, m2, zmp], dtype=DTYPE)
            a0 = (x - xmin_in) * gain_in + inputs.ymin  # mapminmax, the FMU's arithmetic
            scaled = float(torch.tanh(p.w1 @ a0 + p.b1) @ p.w2 + p.b2)
            zmp = (scaled - output.ymin) / gain_out + xmin_out  # the reverse mapminmax
            m1, m2 = float(mk), m1
            out[k] = zmp
        return out

    # --- initialisation --------------------------------------------------------------------------

    def initnw(self, seed: int) -> Tensor:
        """Nguyen-Widrow initial weights, as MATLAB's initnw (see initnw_hidden); the linear output layer by
        rands (uniform in [-1, 1]), as initnw falls back to for purelin. Deterministic for a seed."""
        generator = torch.Generator(device="cpu").manual_seed(int(seed))
        w1, b1 = initnw_hidden(self.hidden, INPUTS, generator)
        w2 = rands((self.hidden,), generator)
        b2 = rands((1,), generator)
        return self.pack(w1, b1, w2, b2)


def rands(shape: tuple[int, ...], generator: torch.Generator) -> Tensor:
    """MATLAB's rands: uniform random values in [-1, 1] (2*rand - 1)."""
    return 2.0 * torch.rand(shape, generator=generator, dtype=DTYPE) - 1.0


def initnw_hidden(neurons: int, inputs: int, generator: torch.Generator) -> tuple[Tensor, Tensor]:
    """MATLAB initnw's calcnw for a tansig layer whose inputs range over [-1, 1] (mapminmax'ed):

        wMag = 0.7 * S^(1/R)                       (Nguyen & Widrow 1990)
        W    = wMag * normr(rands(S, R))           (each row a random direction of length wMag)
        b    = wMag * linspace(-1, 1, S)' .* sign(W(:, 1))      (b = 0 when S = 1)
        W, b = 2 W, 2 b                            (net inputs [-1, 1] -> tansig's active range [-2, 2])

    The input conversion from the ranges [-1, 1] to [-1, 1] is the identity."""
    magnitude = 0.7 * neurons ** (1.0 / inputs)
    directions = rands((neurons, inputs), generator)
    directions = directions / torch.linalg.vector_norm(directions, dim=1, keepdim=True)
    w = magnitude * directions
    if neurons == 1:
        b = torch.zeros(1, dtype=DTYPE)
    else:
        b = magnitude * torch.linspace(-1.0, 1.0, neurons, dtype=DTYPE) * torch.sign(w[:, 0])
    half_width = 0.5 * (TANSIG_ACTIVE[1] - TANSIG_ACTIVE[0])
    centre = 0.5 * (TANSIG_ACTIVE[1] + TANSIG_ACTIVE[0])
    return half_width * w, half_width * b + centre


def nguyen_widrow_magnitude(neurons: int, inputs: int = INPUTS) -> float:
    """The length of each hidden neuron's weight row after initnw: 2 * 0.7 * S^(1/R) (tansig's [-2, 2])."""
    return 0.5 * (TANSIG_ACTIVE[1] - TANSIG_ACTIVE[0]) * 0.7 * neurons ** (1.0 / inputs)


def scaled_pairs(x: ArrayLike, y: ArrayLike, inputs: MapMinMax, output: MapMinMax) -> tuple[Tensor, Tensor]:
    """The regressor rows and targets (data.regressors) scaled by the mapminmax settings, as tensors."""
    return as_tensor(inputs.apply(x)), as_tensor(output.apply(np.asarray(y, dtype=float)).reshape(-1))

