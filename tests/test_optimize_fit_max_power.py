"""scripts/fit_max_power.py on an analytic speed-for-power trade with a closed-form answer."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from fin_designer.errors import StudyError
from fin_designer.optimize.testproblems import POWER_SCALE_W, power_law

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "fit_max_power.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("fit_max_power", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_interpolates_the_running_maximum(script):
    power = np.array([3.0, 1.0, 2.0, 4.0])
    speed = np.array([0.05, 0.02, 0.04, 0.06])
    assert script.power_for_speed(power, speed, 0.03) == pytest.approx(1.5)
    assert script.power_for_speed(power, speed, 0.01) == pytest.approx(1.0)
    with pytest.raises(StudyError, match="below the target"):
        script.power_for_speed(power, speed, 0.07)


def test_recovers_the_analytic_power_for_5_8_cm_s(script, in_tmp_root):
    res = script.fit(in_tmp_root / "mp", population=30, generations=25, replicates=1, workers=1,
                     evaluate=power_law, progress=False)
    exact = POWER_SCALE_W * (0.058 / 0.1) ** 2
    assert res["max_power_W"] == pytest.approx(exact, rel=0.03)
