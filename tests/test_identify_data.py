"""The identification data pipeline (orchestrator/identify, docs/identification.md).

Facts from outside the code under test: series generated here from a known ARX system and written
as a `dany run` result CSV (quoted header, `time` first, 17-digit numbers); regressor rows and
mapminmax values computed by hand from MATLAB's documented formula and its documentation's example;
the numpy NARX of tests/reference/narx_numpy.py (its own reader of the weights format and forward
pass, written from docs/zmp_plant.md); MATLAB's divideblock / dividerand counting rules; the
error messages as documented in docs/identification.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator.errors import DanyError
from orchestrator.identify.arx import Arx, nrmse
from orchestrator.identify.data import REGRESSORS, MapMinMax, load_series, regressors, split, weights_ranges
from tests.reference import narx_numpy

T = 0.02  # s, the balance loop's sample time
A, B0, B1, B2, C = 0.8, -0.02, -0.03, -0.01, 0.002  # the known system: zmp(k) = a zmp(k-1) + b0 M(k) + ... + c


def prbs_like(n: int, seed: int = 1, level: float = 0.1) -> np.ndarray:
    """Levels +-level (and 0) held for 1..10 samples, from a seeded generator."""
    rng = np.random.Generator(np.random.PCG64(seed))
    values: list[float] = []
    while len(values) < n:
        values += [float(rng.choice([-level, 0.0, level]))] * int(rng.integers(1, 11))
    return np.array(values[:n])


def known_arx(m: np.ndarray, zmp0: float = 0.004, zmp1: float = 0.003) -> np.ndarray:
    zmp = np.empty(len(m))
    zmp[0], zmp[1] = zmp0, zmp1
    for k in range(2, len(m)):
        zmp[k] = A * zmp[k - 1] + B0 * m[k] + B1 * m[k - 1] + B2 * m[k - 2] + C
    return zmp


def write_result(path: Path, names: list[str], columns: list[np.ndarray]) -> Path:
    """A result CSV as `dany run` writes it: quoted header starting with "time", round-trip numbers."""
    lines = [",".join(f'"{n}"' for n in names)]
    lines += [",".join(repr(float(v)) for v in row) for row in zip(*columns, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def uniform_csv(path: Path, n: int = 30, step: float = T) -> Path:
    """A small valid result CSV with columns time, fuzzy.M, robot.zmp_ctrl.y."""
    k = np.arange(n)
    return write_result(path, ["time", "fuzzy.M", "robot.zmp_ctrl.y"], [k * step, np.sin(k), np.cos(k)])


def error_of(path: Path, *args: object, **kwargs: object) -> str:
    with pytest.raises(DanyError) as err:
        load_series(path, *args, **kwargs)  # type: ignore[arg-type]
    message = str(err.value)
    assert "\n" not in message
    return message


# --- the known ARX system, end to end ----------------------------------------------------------------


def test_arx_recovers_a_known_system_from_a_result_csv(tmp_path: Path) -> None:
    n = 400
    m = prbs_like(n)
    zmp = known_arx(m)
    csv = write_result(tmp_path / "run.csv", ["time", "gait.phase", "gait.balance.M", "robot.zmp_ctrl.y"],
                       [np.arange(n) * T, np.arange(n) % 7, m, zmp])
    series = load_series(csv, "gait.balance.M", "robot.zmp_ctrl.y")
    assert series.sample_time == pytest.approx(T, rel=1e-12) and series.decimation == 1
    np.testing.assert_array_equal(series.m, m)
    np.testing.assert_array_equal(series.zmp, zmp)

    x, y = regressors(series.m, series.zmp)
    parts = split(len(y))
    model = Arx.fit(x[parts.train], y[parts.train])
    np.testing.assert_allclose(model.coefficients, [B0, B1, B2, A], rtol=0, atol=1e-9)
    assert model.intercept == pytest.approx(C, abs=1e-9)

    np.testing.assert_allclose(model.predict_one_step(x[parts.test]), y[parts.test], rtol=0, atol=1e-9)
    free_run = model.simulate(series.m, series.zmp[1])
    np.testing.assert_allclose(free_run, zmp[2:], rtol=0, atol=1e-9)
    assert nrmse(zmp[2:], free_run) < 1e-9


def test_nrmse_by_hand() -> None:
    # rmse = sqrt((0 + 0 + 0 + 1) / 4) = 0.5, range of the measured = 3
    assert nrmse([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 4.0]) == pytest.approx(0.5 / 3.0, rel=1e-15)
    with pytest.raises(DanyError, match=r"^NRMSE: the measured series is constant"):
        nrmse([1.0, 1.0], [1.0, 2.0])


def test_arx_needs_an_exciting_input() -> None:
    x, y = regressors(np.full(50, 0.1), np.linspace(0.0, 1.0, 50))
    with pytest.raises(DanyError, match=r"^ARX fit: the training regressors \(with the intercept\) have rank"):
        Arx.fit(x, y)


# --- regressors ---------------------------------------------------------------------------------------


def test_regressor_rows_by_hand() -> None:
    m = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]  # M(0) .. M(5)
    zmp = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]  # zmp(0) .. zmp(5)
    x, y = regressors(m, zmp)
    # rows k = 2..5: [M(k), M(k-1), M(k-2), zmp(k-1)] -> zmp(k)
    np.testing.assert_array_equal(x, [[3, 2, 1, 20], [4, 3, 2, 30], [5, 4, 3, 40], [6, 5, 4, 50]])
    np.testing.assert_array_equal(y, [30, 40, 50, 60])
    assert REGRESSORS == ("M(k)", "M(k-1)", "M(k-2)", "zmp(k-1)")  # the weights file's `regressors`


def test_regressors_need_three_samples() -> None:
    with pytest.raises(DanyError, match=r"^regressors: 2 samples, need at least 3"):
        regressors([1.0, 2.0], [1.0, 2.0])


# --- mapminmax ----------------------------------------------------------------------------------------


def test_mapminmax_matches_the_matlab_documentation_example() -> None:
    # MATLAB's example rows x1 = [1 2 4] and [3 2 2] (features; here columns), x2 = [5 2 3] and [6 7 3];
    # y = (ymax - ymin)*(x - xmin)/(xmax - xmin) + ymin with [ymin, ymax] = [-1, 1]
    x1 = np.array([[1.0, 3.0], [2.0, 2.0], [4.0, 2.0]])
    scaling = MapMinMax.fit(x1)
    np.testing.assert_array_equal(scaling.xmin, [1.0, 2.0])
    np.testing.assert_array_equal(scaling.xmax, [4.0, 3.0])
    np.testing.assert_allclose(scaling.apply(x1), [[-1, 1], [-1 / 3, -1], [1, -1]], rtol=0, atol=1e-15)
    x2 = np.array([[5.0, 6.0], [2.0, 7.0], [3.0, 3.0]])
    np.testing.assert_allclose(scaling.apply(x2), [[5 / 3, 7], [-1 / 3, 9], [1 / 3, 1]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(scaling.reverse(scaling.apply(x2)), x2, rtol=0, atol=1e-15)


def test_mapminmax_other_range_and_one_feature() -> None:
    scaling = MapMinMax.fit([1.0, 2.0, 4.0], ymin=0.0, ymax=1.0)  # 1*(x - 1)/3 + 0
    np.testing.assert_allclose(scaling.apply([1.0, 2.0, 4.0]), [0.0, 1 / 3, 1.0], rtol=0, atol=1e-16)
    assert scaling.apply([1.0, 2.0, 4.0]).shape == (3,)


def test_mapminmax_round_trip() -> None:
    rng = np.random.Generator(np.random.PCG64(3))
    x = rng.normal(0.0, [0.1, 0.1, 0.1, 0.03], size=(200, 4))
    scaling = MapMinMax.fit(x, REGRESSORS)
    scaled = scaling.apply(x)
    np.testing.assert_allclose(scaled.min(axis=0), -1.0, atol=1e-15)
    np.testing.assert_allclose(scaled.max(axis=0), 1.0, atol=1e-15)
    np.testing.assert_allclose(scaling.reverse(scaled), x, rtol=0, atol=1e-16)


def test_mapminmax_rejects_a_constant_regressor() -> None:
    x = np.column_stack([np.linspace(-0.1, 0.1, 5)] * 3 + [np.zeros(5)])
    with pytest.raises(DanyError) as err:
        MapMinMax.fit(x, REGRESSORS)
    assert str(err.value) == ("mapminmax: zmp(k-1) is constant (0.0) in the training data: it cannot be scaled, "
                              "and the dany-narx weights file requires max > min")


def weights_file(path: Path, inputs: MapMinMax, output: MapMinMax, layers: list[tuple[str, np.ndarray, np.ndarray]],
                 sample_time: float = T) -> Path:
    sizes = [4] + [len(b) for _, _, b in layers]
    text = ("format = dany-narx\nversion = 1\ndescription = test network\n"
            f"sample_time = {sample_time!r}\nregressors = M(k) M(k-1) M(k-2) zmp(k-1)\n"
            f"layers = {' '.join(map(str, sizes))}\n" + weights_ranges(inputs, output))
    for i, (activation, w, b) in enumerate(layers, start=1):
        rows = "\n".join("  " + " ".join(repr(float(v)) for v in row) for row in np.atleast_2d(w))
        text += (f"layer.{i}.activation = {activation}\nlayer.{i}.weights =\n{rows}\n"
                 f"layer.{i}.biases = {' '.join(repr(float(v)) for v in b)}\n")
    return write_text(path, text)


def test_mapminmax_settings_are_the_weights_files_ranges(tmp_path: Path) -> None:
    """A 4-3-1 tanh network written with these settings: the numpy NARX reading the file computes
    what MapMinMax.apply -> layers -> MapMinMax.reverse computes."""
    rng = np.random.Generator(np.random.PCG64(5))
    x = rng.uniform([-0.2, -0.2, -0.2, -0.05], [0.25, 0.25, 0.25, 0.04], size=(50, 4))
    inputs, output = MapMinMax.fit(x, REGRESSORS), MapMinMax.fit(rng.uniform(-0.05, 0.04, 50), ("zmp(k)",))
    w1, b1, w2, b2 = rng.normal(size=(3, 4)), rng.normal(size=3), rng.normal(size=(1, 3)), rng.normal(size=1)
    net = narx_numpy.read_weights(weights_file(tmp_path / "t.weights", inputs, output,
                                               [("tanh", w1, b1), ("linear", w2, b2)]))
    np.testing.assert_array_equal(net.input_min, inputs.xmin)  # 17 digits round-trip
    np.testing.assert_array_equal(net.input_max, inputs.xmax)
    for row in x[:10]:
        ours = output.reverse(w2 @ np.tanh(w1 @ inputs.apply(row) + b1) + b2)[0]
        assert narx_numpy.forward(net, row) == pytest.approx(ours, rel=1e-14, abs=1e-17)


def test_the_arx_baseline_as_a_linear_network_runs_the_same_free_run(tmp_path: Path) -> None:
    """The ARX model rewritten as a linear 4-1 network in scaled units (W = g_out c / g_in,
    b = g_out (sum(c / g_in) + c . xmin + intercept - output.min) - 1) and run closed loop by the
    numpy NARX: the same free run as Arx.simulate, so the index convention is the plant's."""
    m = prbs_like(300, seed=2)
    m[0] = m[1]  # the NARX starts with M(k-1) = M(k-2) = M_init
    zmp = known_arx(m)
    x, y = regressors(m, zmp)
    model = Arx.fit(x, y)
    inputs, output = MapMinMax.fit(x, REGRESSORS), MapMinMax.fit(y, ("zmp(k)",))
    c, g_in, g_out = model.coefficients, inputs.gain, output.gain[0]
    w = g_out * c / g_in
    b = g_out * (np.sum(c / g_in) + c @ inputs.xmin + model.intercept - output.xmin[0]) - 1.0
    net = narx_numpy.read_weights(weights_file(tmp_path / "arx.weights", inputs, output,
                                               [("linear", w.reshape(1, 4), np.array([b]))]))
    network = narx_numpy.simulate(net, m[2:], m_init=float(m[1]), zmp_init=float(zmp[1]))
    np.testing.assert_allclose(network, model.simulate(m, zmp[1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(network, zmp[2:], rtol=0, atol=1e-9)


# --- split --------------------------------------------------------------------------------------------


def test_split_blocks_are_contiguous_in_time_order() -> None:
    parts = split(100)
    np.testing.assert_array_equal(parts.train, np.arange(0, 70))
    np.testing.assert_array_equal(parts.validation, np.arange(70, 85))
    np.testing.assert_array_equal(parts.test, np.arange(85, 100))


@pytest.mark.parametrize(("n", "mode", "sizes"), [
    (100, "blocks", (70, 15, 15)), (100, "random", (70, 15, 15)),
    (20, "blocks", (14, 3, 3)),  # 0.15*20 = 3 exactly, despite the float ratios
    (10, "blocks", (8, 1, 1)),  # divideblock: floor(1.5) = 1
    (10, "random", (6, 2, 2)),  # dividerand: round(1.5) = 2
    (101, "random", (71, 15, 15)),
])
def test_split_sizes(n: int, mode: str, sizes: tuple[int, int, int]) -> None:
    parts = split(n, mode=mode)  # type: ignore[arg-type]
    assert tuple(len(p) for p in parts) == sizes
    np.testing.assert_array_equal(np.sort(np.concatenate(parts)), np.arange(n))  # disjoint, complete


def test_split_random_is_deterministic_and_seeded() -> None:
    first, again, other = split(200, mode="random"), split(200, mode="random"), split(200, mode="random", seed=1)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first.validation, other.validation)
    assert all(np.all(np.diff(p) > 0) for p in first)  # sorted, like dividerand's
    assert not np.array_equal(first.train, np.arange(140))  # interleaved, not a block
    permutation = np.random.Generator(np.random.PCG64(0)).permutation(200)
    np.testing.assert_array_equal(first.train, np.sort(permutation[:140]))


def test_split_other_ratios_and_errors() -> None:
    assert tuple(len(p) for p in split(10, ratios=(8.0, 1.0, 1.0))) == (8, 1, 1)  # normalised by their sum
    with pytest.raises(DanyError, match=r"^split: unknown mode 'interleaved' \(known: blocks, random\)$"):
        split(10, mode="interleaved")  # type: ignore[arg-type]
    with pytest.raises(DanyError, match=r"^split: ratios must be three numbers >= 0"):
        split(10, ratios=(0.7, -0.15, 0.45))


# --- load_series: resampling --------------------------------------------------------------------------


def held_1ms_csv(path: Path, samples: int = 30) -> tuple[Path, np.ndarray, np.ndarray]:
    """A 1 ms record in which M is held over 20 ms (20 rows), the zmp changing every row."""
    rows = 20 * samples
    held = prbs_like(samples, seed=7)
    m = np.repeat(held, 20)
    zmp = np.cumsum(m) * 1e-3
    write_result(path, ["time", "fuzzy.M", "robot.zmp_ctrl.y"], [np.arange(rows) * 0.001, m, zmp])
    return path, held, zmp


def test_resampling_by_an_integer_factor(tmp_path: Path) -> None:
    path, held, zmp = held_1ms_csv(tmp_path / "fine.csv")
    series = load_series(path, "fuzzy.M", "robot.zmp_ctrl.y", sample_time=0.02)
    assert series.decimation == 20 and series.sample_time == 0.02
    np.testing.assert_allclose(series.time, np.arange(30) * 0.02, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(series.m, held)  # the row at t0 + k Ts, no interpolation
    np.testing.assert_array_equal(series.zmp, zmp[::20])
    assert load_series(path, "fuzzy.M", "robot.zmp_ctrl.y", sample_time=0.001).decimation == 1


def test_resampling_by_a_non_integer_factor_is_an_error(tmp_path: Path) -> None:
    path = uniform_csv(tmp_path / "r.csv", n=100, step=0.01)
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y", sample_time=0.015) == (
        f"{path}: sample_time 0.015 s is not an integer multiple of the file's time step 0.01 s (ratio 1.5): "
        "resampling takes the rows at t0 + k*sample_time, and does not interpolate (M is a sampled, held signal)")
    assert "(ratio 0.5)" in error_of(path, "fuzzy.M", "robot.zmp_ctrl.y", sample_time=0.005)


# --- load_series: one message per bad-file class ------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.csv"
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == f"{path}: result CSV not found"


def test_empty_file(tmp_path: Path) -> None:
    path = write_text(tmp_path / "e.csv", "\n\n")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: the file is empty, expected a result CSV of `dany run`")


def test_not_a_result_csv(tmp_path: Path) -> None:
    path = write_text(tmp_path / "s.toml", "[simulation]\nstop = 1.0\n")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 1: not a result CSV of `dany run`: expected a header whose first column is 'time', "
        "found '[simulation]'")


def test_not_text(tmp_path: Path) -> None:
    path = tmp_path / "b.csv"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == f"{path}: not a CSV file (not UTF-8 text)"


def test_header_only(tmp_path: Path) -> None:
    path = write_text(tmp_path / "h.csv", '"time","fuzzy.M","robot.zmp_ctrl.y"\n')
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == f"{path}: no data rows after the header"


def test_missing_column_suggests_the_closest(tmp_path: Path) -> None:
    path = uniform_csv(tmp_path / "c.csv")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.z") == (
        f"{path}: line 1: no column 'robot.zmp_ctrl.z' (did you mean 'robot.zmp_ctrl.y'?)")
    assert error_of(path, "M", "robot.zmp_ctrl.y") == f"{path}: line 1: no column 'M'"


def corrupt(path: Path, line: int, column: int, cell: str) -> Path:
    """Replace one cell (line counted from 1 with the header, column from 0)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    cells = lines[line - 1].split(",")
    cells[column] = cell
    lines[line - 1] = ",".join(cells)
    return write_text(path, "\n".join(lines) + "\n")


def test_non_numeric_cell(tmp_path: Path) -> None:
    path = corrupt(uniform_csv(tmp_path / "n.csv"), line=5, column=1, cell="0.1rad")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 5, column 'fuzzy.M': '0.1rad' is not a number")


@pytest.mark.parametrize("cell", ["nan", "inf", "-inf"])
def test_not_finite(tmp_path: Path, cell: str) -> None:
    path = corrupt(uniform_csv(tmp_path / "f.csv"), line=7, column=2, cell=cell)
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 7, column 'robot.zmp_ctrl.y': {cell} is not a finite number")


def test_wrong_number_of_values(tmp_path: Path) -> None:
    path = uniform_csv(tmp_path / "w.csv")
    write_text(path, path.read_text(encoding="utf-8") + "0.6,1\n")
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 32: expected 3 values (one per header column), got 2")


def test_non_monotonic_time(tmp_path: Path) -> None:
    path = corrupt(uniform_csv(tmp_path / "t.csv"), line=4, column=0, cell="0.02")  # rows at 0, 0.02, 0.02
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 4: time 0.02 s is not after the previous time 0.02 s (line 3): the time must increase")


def test_non_uniform_time(tmp_path: Path) -> None:
    path = corrupt(uniform_csv(tmp_path / "u.csv"), line=6, column=0, cell="0.081")  # 0.06 -> 0.081
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: line 6: time step 0.021 s (from 0.06 s) differs from the first step 0.02 s: "
        "the time must be uniform (relative tolerance 1e-06); a cut-short last step or a variable step "
        "cannot be identified")


def test_too_few_samples(tmp_path: Path) -> None:
    path = uniform_csv(tmp_path / "s.csv", n=21)
    assert error_of(path, "fuzzy.M", "robot.zmp_ctrl.y") == (
        f"{path}: 21 samples at the sample time 0.02 s are too few: the regressors need 2 for the lags "
        "(M(k-1), M(k-2)) and at least 20 rows (k = 2 .. N-1), so at least 22 samples")
    assert len(load_series(uniform_csv(tmp_path / "ok.csv", n=22), "fuzzy.M", "robot.zmp_ctrl.y").m) == 22


def test_too_few_samples_after_resampling(tmp_path: Path) -> None:
    path, _, _ = held_1ms_csv(tmp_path / "fine.csv", samples=21)
    assert "21 samples at the sample time 0.02 s are too few" in error_of(
        path, "fuzzy.M", "robot.zmp_ctrl.y", sample_time=0.02)
