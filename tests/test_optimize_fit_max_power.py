"""scripts/fit_max_power.py on an analytic speed-for-power trade with a closed-form answer."""

from __future__ import annotations


import numpy as np
import pytest

from tests.conftest import load_script

from fin_designer.errors import StudyError
from fin_designer.optimize.testproblems import POWER_SCALE_W, power_law



@pytest.fixture(scope="module")
def script():
    return load_script("scripts/fit_max_power.py")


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


def test_defaults_are_the_scale_of_the_shipped_fit(script):
    """Issue 30: the defaults (60 x 40 x 2) fitted 4.32 mW; they are now the shipped fit's
    100 x 100 x 4, seed 1, and the script's doc says why that no longer gives 2.66 mW."""
    args = script.parser().parse_args([])
    assert (args.population, args.generations, args.replicates, args.seed) == (100, 100, 4, 1)
    assert "2.66 mW" in script.__doc__ and "2.66 mW" in script.SHIPPED_FIT


def test_output_names_the_profile_limit_beside_the_fit(script, in_tmp_root, capsys):
    code = script.main(["--population", "30", "--generations", "25", "--replicates", "1", "--workers", "1",
                        "--evaluator", "fin_designer.optimize.testproblems:power_law", "--no-calibration"])
    assert code == 0
    out = capsys.readouterr().out.splitlines()
    fitted = float(out[-2].split("MAX_POWER = ")[1].split(" mW")[0])
    last = out[-1]
    assert last.startswith("the robot profile profiles/robot-14cm.toml has max_power_W = 2.66 mW (")
    assert f"{(fitted / 2.66 - 1) * 100:+.1f} % from this fit" in last
    assert "fitted on 2026-12-15" in last
