"""The excitation FMU (docs/excitation.md): y = u + e(t), e a PRBS or a multisine for identification.

Facts from outside the code under test: the properties every maximal-length sequence has (period
2^n - 1, one more 1 than 0 per period, the two-valued circular autocorrelation N, -1; Golomb's
postulates), the primitivity of the XAPP052 tap polynomials over GF(2), computed here from the
definition; the line spectrum of a multisine sampled over whole periods (numpy's FFT); and the
independent numpy implementation tests/reference/excitation_numpy.py."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Error, fmi2OK

from tests.conftest import FMU_DIR
from tests.cosim_helpers import run_scenario, write_scenario
from tests.fmu_fixtures import freed_instances, unzip_fmu
from tests.reference import excitation_numpy as ref
from tests.test_fmi_adapter import Messages, make_callbacks, status_of

FMU = FMU_DIR / "excitation.fmu"
A = 0.05  # rad, the amplitude of most tests


class Excitation:
    """An instance of the excitation FMU with a recording logger and variables by name."""

    def __init__(self, unzipped: str, description: Any) -> None:
        self.variables = {v.name: v for v in description.modelVariables}
        self.messages = Messages()
        self.callbacks = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier="excitation",
                             instanceName="excite")
        self.fmu.instantiate(callbacks=self.callbacks)
        self.time = 0.0
        self.vr_e, self.vr_y, self.vr_u = (self.variables[n].valueReference for n in ("e", "y", "u"))

    def set(self, **values: float) -> None:
        for name, value in values.items():
            v = self.variables[name]
            if v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])

    def get(self, name: str) -> float:
        v = self.variables[name]
        if v.type == "Integer":
            return float(self.fmu.getInteger([v.valueReference])[0])
        return float(self.fmu.getReal([v.valueReference])[0])

    def enter(self, **params: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**params)

    def start(self, **params: float) -> None:
        self.enter(**params)
        self.fmu.exitInitializationMode()

    def run(self, h: float, steps: int, u: Callable[[float], float] | None = None) -> dict[str, np.ndarray]:
        """The outputs at t = 0 (after initialisation) and after each of `steps` steps of h; u(t)
        is set at the start of the step from t (held over it)."""
        t0 = self.time
        times, es, ys = [t0], [], []
        e, y = self.fmu.getReal([self.vr_e, self.vr_y])
        es.append(e)
        ys.append(y)
        for k in range(steps):
            t = t0 + k * h
            if u is not None:
                self.fmu.setReal([self.vr_u], [u(t)])
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            e, y = self.fmu.getReal([self.vr_e, self.vr_y])
            times.append(t0 + (k + 1) * h)
            es.append(e)
            ys.append(y)
        self.time = t0 + steps * h
        return {"time": np.array(times), "e": np.array(es), "y": np.array(ys)}


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> str:
    return unzip_fmu(FMU, tmp_path_factory)


@pytest.fixture(scope="module")
def description(unzipped: str) -> Any:
    return read_model_description(unzipped)


@pytest.fixture
def new(unzipped: str, description: Any) -> Iterator[Callable[[], Excitation]]:
    yield from freed_instances(lambda: Excitation(unzipped, description))


def simulate(new: Callable[[], Excitation], h: float, steps: int, u: Callable[[float], float] | None = None,
             **params: float) -> dict[str, np.ndarray]:
    x = new()
    x.start(**params)
    return x.run(h, steps, u)


def prbs_sequence(new: Callable[[], Excitation], bits: int, **params: float) -> np.ndarray:
    """The PRBS as +-1, one value per bit, sampled at the middle of each bit (two steps a bit)."""
    x = new()
    x.start(kind=1, amplitude=A, **params)
    bit_time = x.get("bit_time")
    out = x.run(bit_time / 2, 2 * bits)["e"]
    first, second = out[0:-1:2], out[1::2]  # the start of each bit and its middle
    np.testing.assert_array_equal(first, second)
    return second / A


# ---------------------------------------------------------------- the PRBS

def test_xapp052_taps_are_primitive_polynomials() -> None:
    """x^n + sum x^t + 1 is primitive over GF(2) iff x has order exactly 2^n - 1 modulo it: x^N = 1
    and x^(N/q) != 1 for every prime q dividing N (so the LFSR's period is maximal)."""
    def mulmod(a: int, b: int, poly: int, n: int) -> int:
        r = 0
        while b:
            if b & 1:
                r ^= a
            b >>= 1
            a <<= 1
            if a >> n & 1:
                a ^= poly
        return r

    def x_power(e: int, poly: int, n: int) -> int:
        r, a = 1, 2
        while e:
            if e & 1:
                r = mulmod(r, a, poly, n)
            a = mulmod(a, a, poly, n)
            e >>= 1
        return r

    def prime_factors(m: int) -> set[int]:
        found, d = set(), 2
        while d * d <= m:
            while m % d == 0:
                found.add(d)
                m //= d
            d += 1
        return found | ({m} if m > 1 else set())

    for n, taps in ref.XAPP052_TAPS.items():
        poly = 1 + sum(1 << t for t in taps)
        assert taps[0] == n
        length = 2**n - 1
        assert x_power(length, poly, n) == 1, n
        assert all(x_power(length // q, poly, n) != 1 for q in prime_factors(length)), n


@pytest.mark.parametrize("order", [3, 4, 5, 7, 10])
def test_prbs_is_an_m_sequence(new: Callable[[], Excitation], order: int) -> None:
    """Period 2^n - 1 (and no shorter), one more +1 than -1 per period, the circular
    autocorrelation N at lag 0 and -1 at every other lag, values exactly +-amplitude."""
    length = 2**order - 1
    seq = prbs_sequence(new, 2 * length, f_min=9.99, f_max=10, prbs_order=order)
    assert set(np.unique(seq)) == {-1.0, 1.0}
    np.testing.assert_array_equal(seq[:length], seq[length:])
    assert all(not np.array_equal(np.roll(seq[:length], d), seq[:length]) for d in range(1, length))
    period = seq[:length]
    assert np.sum(period == 1) == 2 ** (order - 1) and np.sum(period == -1) == 2 ** (order - 1) - 1
    autocorrelation = np.array([period @ np.roll(period, lag) for lag in range(length)])
    assert autocorrelation[0] == length
    np.testing.assert_array_equal(autocorrelation[1:], -1)


def test_longer_sequence_period(new: Callable[[], Excitation]) -> None:
    order = 13
    length = 2**order - 1
    seq = prbs_sequence(new, length + 64, f_min=9.99, f_max=10, prbs_order=order)
    np.testing.assert_array_equal(seq[:64], seq[length:])
    assert np.sum(seq[:length]) == 1


@pytest.mark.parametrize("order", range(3, 32))
def test_prbs_bits_match_the_numpy_recurrence(new: Callable[[], Excitation], order: int) -> None:
    for seed in (1, 12345, -7):
        x = new()
        x.start(kind=1, amplitude=A, f_min=9.99, f_max=10, prbs_order=order, seed=seed)
        bit_time = x.get("bit_time")
        e = x.run(bit_time, 3 * order + 20)["e"]
        want = ref.prbs_bits(order, seed, len(e))
        np.testing.assert_array_equal(e, np.where(want == 1, A, -A), err_msg=f"n={order} seed={seed}")


def test_prbs_band_rule(new: Callable[[], Excitation]) -> None:
    """T_b = 1/(2.5 f_max); the smallest n with (2^n - 1) T_b >= 1/f_min: 0.2..10 Hz gives
    T_b = 40 ms, N >= 125 bits, n = 7 (127 bits, 5.08 s)."""
    x = new()
    x.start(f_min=0.2, f_max=10)
    assert x.get("bit_time") == pytest.approx(0.04, rel=1e-15)
    assert x.get("order") == 7 and x.get("sequence_length") == 127
    assert x.get("signal_period") == pytest.approx(5.08, rel=1e-15)
    for f_min, f_max, n in [(1, 10, 5), (0.1, 10, 8), (0.01, 20, 13), (0.5, 2, 4)]:
        x = new()
        x.start(f_min=f_min, f_max=f_max)
        assert x.get("order") == n == ref.prbs_order(f_min, f_max), (f_min, f_max)
        assert (2**n - 1) * x.get("bit_time") >= 1 / f_min > (2 ** (n - 1) - 1) * x.get("bit_time")


def test_prbs_spectrum_is_flat_within_3_db_up_to_f_max(new: Callable[[], Excitation]) -> None:
    """The line spectrum of a +-a m-sequence over one period: equal lines at k / (N T_b) under
    the envelope sinc^2(f T_b) (Godfrey 1993), here -2.4 dB at f_max = 0.4 / T_b."""
    out = simulate(new, 0.004, 127 * 10, f_min=0.2, f_max=10, amplitude=A)  # T_b = 10 steps
    e = out["e"][1:]
    power = np.abs(np.fft.rfft(e)) ** 2
    f = np.fft.rfftfreq(len(e), 0.004)
    band = (f > 0) & (f <= 10 + 1e-9)
    lines = power[band]
    assert lines.min() / lines.max() > 10 ** (-3 / 10)
    assert f[band][0] == pytest.approx(1 / 5.08) and f[band][0] <= 0.2


def test_same_seed_same_signal_other_seed_other(new: Callable[[], Excitation]) -> None:
    for kind in (1, 2):
        a = simulate(new, 0.01, 300, kind=kind, amplitude=A, seed=3)["e"]
        b = simulate(new, 0.01, 300, kind=kind, amplitude=A, seed=3)["e"]
        c = simulate(new, 0.01, 300, kind=kind, amplitude=A, seed=4)["e"]
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, c)


# ---------------------------------------------------------------- the multisine

MULTISINE = {"kind": 2, "amplitude": A, "f_min": 0.5, "f_max": 5.0, "seed": 42}


def test_multisine_spectrum_and_peak(new: Callable[[], Excitation]) -> None:
    """Over one whole period T = 1/f_min = 2 s the FFT has lines only at the harmonics 1..10 (0.5
    to 5 Hz), all of the same amplitude; max |e| never exceeds the amplitude and reaches it within
    the sampling bound 1 - (pi f_max h)^2 / 2."""
    h = 0.001
    out = simulate(new, h, 2000, **MULTISINE)
    e = out["e"][:-1]  # t = 0 .. T - h: one period
    spectrum = np.abs(np.fft.rfft(e)) / len(e) * 2  # the amplitude of each cosine
    f = np.fft.rfftfreq(len(e), h)
    inside = (f >= 0.5 - 1e-9) & (f <= 5 + 1e-9)
    assert np.count_nonzero(inside) == 10
    c = new()
    c.start(**MULTISINE)
    assert c.get("components") == 10 and c.get("signal_period") == pytest.approx(2.0)
    np.testing.assert_allclose(spectrum[inside], c.get("component_amplitude"), rtol=1e-10)
    assert spectrum[~inside].max() < 1e-12 * A
    peak = np.abs(out["e"]).max()
    assert peak <= A * (1 + 1e-12)
    assert peak >= A * (1 - 0.5 * (np.pi * 5 * h) ** 2)


def test_multisine_peak_is_the_exact_maximum(new: Callable[[], Excitation]) -> None:
    """The scale matches the reference's FFT + minimiser peak, and a dense evaluation of the
    reference sum never exceeds it."""
    for params in (MULTISINE, {**MULTISINE, "f_min": 0.1, "f_max": 20.0, "seed": 7},
                   {**MULTISINE, "period": 10.0, "f_min": 1.0, "f_max": 3.0, "seed": -3}):
        x = new()
        x.start(**params)
        T, harmonics = ref.multisine_harmonics(params["f_min"], params["f_max"], params.get("period", 0.0))
        phases = ref.multisine_phases(int(params["seed"]), len(harmonics))
        peak = ref.multisine_peak(harmonics, phases)
        assert x.get("components") == len(harmonics)
        assert x.get("signal_period") == pytest.approx(T)
        assert x.get("component_amplitude") == pytest.approx(A / peak, rel=1e-12)
        dense = np.abs(ref.unit_sum(harmonics, phases, np.linspace(0, 1, 200_001))).max()
        assert dense <= peak * (1 + 1e-14)


def test_multisine_matches_the_numpy_reference(new: Callable[[], Excitation]) -> None:
    params = {**MULTISINE, "f_min": 0.2, "f_max": 8.0, "start": 0.3, "stop": 7.5}
    out = simulate(new, 0.005, 2000, **params)
    np.testing.assert_allclose(out["e"], ref.excitation(params, out["time"]), rtol=0, atol=1e-13)


def test_prbs_matches_the_numpy_reference(new: Callable[[], Excitation]) -> None:
    params = {"kind": 1, "amplitude": A, "f_min": 0.05, "f_max": 4.0, "seed": 99, "start": 1.0, "stop": 30.0}
    out = simulate(new, 0.02, 2000, **params)
    np.testing.assert_array_equal(out["e"], ref.excitation(params, out["time"]))


# ---------------------------------------------------------------- time, feedthrough, switches

@pytest.mark.parametrize("kind", [1, 2])
def test_any_step_size_gives_the_same_samples(new: Callable[[], Excitation], kind: int) -> None:
    """e is a function of t only: at the common times 0, 0.04, 0.08, ... steps of 1, 4, 10 and 40 ms
    give the same values (no accumulated phase): the PRBS exactly, the multisine up to the rounding
    of t itself (k * 0.001 and k' * 0.04 differ by an ulp of t, times de/dt of a few rad/s)."""
    params = {"kind": kind, "amplitude": A, "f_min": 0.2, "f_max": 10.0, "start": 0.12}
    runs = {h: simulate(new, h, round(12 / h), **params)["e"] for h in (0.001, 0.004, 0.01, 0.04)}
    coarse = runs[0.04]
    for h, e in runs.items():
        np.testing.assert_allclose(e[:: round(0.04 / h)], coarse, rtol=0, atol=0 if kind == 1 else 2e-14,
                                   err_msg=str(h))


def test_y_is_u_plus_e(new: Callable[[], Excitation]) -> None:
    def u(t: float) -> float:
        return 0.01 * math.sin(3 * t)

    for kind in (1, 2):
        out = simulate(new, 0.01, 500, u, kind=kind, amplitude=A)
        held = np.array([0.0] + [u(k * 0.01) for k in range(500)])  # u over the step ending at t
        np.testing.assert_array_equal(out["y"], held + out["e"])


def test_outputs_in_initialization_mode(new: Callable[[], Excitation]) -> None:
    """Before fmi2ExitInitializationMode the outputs preview e(0) and y = u + e(0)."""
    x = new()
    x.enter(kind=1, amplitude=A, seed=5)
    x.set(u=0.003)
    e0, y0 = x.get("e"), x.get("y")
    assert abs(e0) == A and y0 == 0.003 + e0
    assert x.get("order") == 7
    x.fmu.exitInitializationMode()
    assert (x.get("e"), x.get("y")) == (e0, y0)
    assert e0 == ref.excitation({"amplitude": A, "seed": 5}, np.array([0.0]))[0]


def test_start_stop_enabled(new: Callable[[], Excitation]) -> None:
    h = 0.01
    for kind in (1, 2):
        base = {"kind": kind, "amplitude": A}
        free = simulate(new, h, 1000, **base)["e"]
        out = simulate(new, h, 1000, start=2.0, stop=7.0, **base)
        t, e = out["time"], out["e"]
        assert np.all(e[t < 2 - 1e-9] == 0) and np.all(e[t >= 7 - 1e-9] == 0)
        on = (t >= 2 - 1e-9) & (t < 7 - 1e-9)
        # The time origin is start (up to the rounding of t - start for the multisine).
        np.testing.assert_allclose(e[on], free[: np.count_nonzero(on)], rtol=0, atol=0 if kind == 1 else 2e-14)
        assert np.all(e[on] != 0)
        off = simulate(new, h, 200, lambda t: 0.02, enabled=False, **base)
        assert np.all(off["e"] == 0) and np.all(off["y"][1:] == 0.02)
        never = simulate(new, h, 200, stop=-1.0, **base)["e"]
        assert np.all(never != 0)


def test_fmu_state_roundtrip(new: Callable[[], Excitation]) -> None:
    """A saved state replays the same signal (the LFSR cache is part of the state)."""
    x = new()
    x.start(kind=1, amplitude=A)
    x.run(0.01, 100)
    state = x.fmu.getFMUstate()
    after = x.run(0.01, 50)["e"]
    x.fmu.setFMUstate(state)
    x.time = 1.0
    again = x.run(0.01, 50)["e"]
    np.testing.assert_array_equal(after[1:], again[1:])
    x.fmu.freeFMUstate(state)


# ---------------------------------------------------------------- bad parameters

@pytest.mark.parametrize(("params", "message"), [
    ({"f_min": 10.0, "f_max": 10.0}, "f_max = 10 Hz is infeasible: it must be > f_min = 10 Hz"),
    ({"f_min": 12.0}, "f_max = 10 Hz is infeasible: it must be > f_min = 12 Hz"),
    ({"f_min": 0.0}, "f_min = 0 Hz is infeasible: it must be > 0"),
    ({"amplitude": -0.1}, "amplitude = -0.1 rad is infeasible: it must be >= 0"),
    ({"kind": 3}, "kind = 3 is infeasible: it must be 1 (PRBS) or 2 (multisine)"),
    ({"start": 5.0, "stop": 4.0}, "stop = 4 s is infeasible: it must be > start = 5 s (or <= 0: never)"),
    ({"prbs_order": 6}, "prbs_order = 6 is infeasible: its period (2^6 - 1) T_b = 2.52 s does not reach"
                        " 1/f_min = 5 s; it must be >= 7 (or 0: automatic)"),
    ({"prbs_order": 40}, "prbs_order = 40 is infeasible: it must be 0 (automatic) or in [3, 31]"),
    ({"f_min": 1e-9}, "f_min = 1e-09 Hz is infeasible: the longest PRBS (order 31"),
    ({"kind": 2, "period": 0.09}, "period = 0.09 s is infeasible: no harmonic k/period lies in [f_min, f_max]"
                                  " = [0.2, 10] Hz; it must be >= 1/(f_max - f_min) = 0.1020408163 s"),
    ({"kind": 2, "f_min": 0.001}, "f_min = 0.001 Hz is infeasible: the highest harmonic f_max * period = 10000"
                                  " exceeds 2000; it must be f_min >= f_max/2000 = 0.005 Hz"),
    ({"kind": 2, "period": 1000.0}, "period = 1000 s is infeasible: the highest harmonic f_max * period = 10000"
                                    " exceeds 2000; it must be period <= 2000/f_max = 200 s"),
    ({"kind": 2, "period": -1.0}, "period = -1 s is infeasible: it must be >= 0 (0: 1/f_min)"),
])
def test_bad_parameters_fail_initialization_with_a_message(new: Callable[[], Excitation], params: dict[str, float],
                                                           message: str) -> None:
    x = new()
    x.enter(**params)
    assert status_of(x.fmu.exitInitializationMode) == fmi2Error
    assert any(message in m for m in x.messages.errors()), x.messages.text()


@pytest.mark.parametrize(("params", "h", "message"), [
    ({"f_max": 10.0}, 0.05, "f_max = 10 Hz is above what the communication step h = 0.05 s can represent: the PRBS"
                            " bit time T_b = 1/(2.5 f_max) = 0.04 s must be >= h, so f_max <= 1/(2.5 h) = 8 Hz"),
    ({"kind": 2, "f_max": 10.0}, 0.05, "f_max = 10 Hz is above what the communication step h = 0.05 s can represent:"
                                       " the highest component 10 Hz must be below the Nyquist frequency"
                                       " 1/(2 h) = 10 Hz"),
])
def test_a_step_too_long_for_the_band_fails(new: Callable[[], Excitation], params: dict[str, float], h: float,
                                             message: str) -> None:
    x = new()
    x.start(**params)
    assert status_of(x.fmu.doStep, 0.0, h) == fmi2Error
    assert any(message in m for m in x.messages.errors()), x.messages.text()
    y = new()
    y.start(**params)
    assert status_of(y.fmu.doStep, 0.0, h / 2) == fmi2OK


# ---------------------------------------------------------------- in a scenario

def test_in_a_scenario_between_a_source_and_its_sink(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """excite.y = u + e at 20 ms (decimation 20 of 1 ms), u from a constant; --set picks the kind."""
    scenario = write_scenario(tmp_path, f"""
        [simulation]
        stop = 6.0
        step = 0.001

        [fmus.excite]
        path = "{FMU.as_posix()}"
        decimation = 20
        parameters = {{ amplitude = 0.01, f_min = 0.5, f_max = 5.0, seed = 2, start = 1.0 }}

        [[inputs]]
        to = "excite.u"
        value = 0.003

        [record]
        signals = ["excite.y", "excite.e"]
        """)
    for kind in (1, 2):
        run = run_scenario(scenario, "--set", f"excite.kind={kind}", capsys=capsys)
        assert run.code == 0, run.stdout + run.stderr
        result = run.result()
        t, e, y = (np.array(result[n]) for n in ("time", "excite.e", "excite.y"))
        np.testing.assert_allclose(y, 0.003 + e, rtol=0, atol=1e-15)
        samples = np.floor(t / 0.02 + 1e-9) * 0.02  # the outputs hold between the FMU's steps
        want = ref.excitation({"kind": kind, "amplitude": 0.01, "f_min": 0.5, "f_max": 5.0, "seed": 2, "start": 1.0},
                              samples)
        np.testing.assert_allclose(e, want, rtol=0, atol=1e-13)
        assert np.all(e[t < 1 - 1e-9] == 0) and np.abs(e).max() > 0.009
