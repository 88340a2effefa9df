"""scenarios/identify_record.toml: the balance walk with a PRBS added to M records data for
identification (docs/identification.md), readable by the identification data pipeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT
from tests.cosim_helpers import dany, read_result

AMPLITUDE = 0.01  # rad, as the scenario sets it


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("identify")
    proc = dany("run", ROOT / "scenarios" / "identify_record.toml", "-o", out)
    assert proc.returncode == 0, proc.stderr
    return out / "identify_record.csv"


def test_the_excitation_is_a_prbs_added_to_m(recorded: Path) -> None:
    r = read_result(recorded)
    t = np.array(r.time)
    assert np.diff(t) == pytest.approx(0.02)  # recorded at the controller's sample time
    e = np.array(r["excite.e"])
    on = (t >= 0.5) & (t < 40.5)
    assert set(np.round(e[on] / AMPLITUDE, 12)) == {-1.0, 1.0}
    assert np.all(e[~on] == 0)
    assert np.array(r["excite.y"]) == pytest.approx(np.array(r["excite.u"]) + e, abs=1e-15)
    # the gait receives the excited command one 1 ms tick later: at the 20 ms rows, the previous row's
    m, y = np.array(r["gait.balance.M"]), np.array(r["excite.y"])
    assert m[1:] == pytest.approx(y[:-1], abs=1e-15)


def test_the_data_identify_a_model_of_the_zmp(recorded: Path) -> None:
    """The pipeline reads the recording; a linear ARX model fitted on the first 70 % follows the
    held-out last 15 % in free run (the excitation makes the data informative: without it the
    regressors would be nearly collinear)."""
    from orchestrator.identify.arx import Arx, nrmse
    from orchestrator.identify.data import load_series, regressors, split

    series = load_series(recorded, "gait.balance.M", "robot.zmp_ctrl.y")
    assert series.sample_time == pytest.approx(0.02)
    x, y = regressors(series.m, series.zmp)
    parts = split(len(y))
    model = Arx.fit(x[parts.train], y[parts.train])
    b0, b1, b2, a = model.coefficients
    assert 0 < a < 1  # a stable first-order pole
    gain = (b0 + b1 + b2) / (1 - a)
    assert gain < 0  # a positive M sways the torso to the right (docs/gait.md): the lateral ZMP goes to -y
    assert nrmse(y[parts.test], model.predict_one_step(x[parts.test])) < 0.05
