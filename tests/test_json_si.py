"""Issue 21 item 6: every command's --json is SI, with the unit in the name of every number.

Each command with --json runs on small inputs; every number in its output must sit under a key
that names an SI unit (``_m``, ``_m_s``, ``_Pa``, ``_W`` ...) or a dimensionless quantity (a
ratio, fraction, count, coefficient), directly or, for ``min``/``max``-style and name keys, through
the key that holds them. No key may carry a display unit (cm, mm, um, GPa, mW, %, deg, g).
"""

from __future__ import annotations

import json
import re

import pytest

from fin_designer.cli._common import SI_SUFFIXES

SI_UNITS = ("m", "s", "m_s", "Pa", "W", "Hz", "rad", "kg", "N", "N_m", "rad_s", "kg_m2", "kg_m3", "m2", "m3",
            "N_m_rad", "N_m_s_rad", "J", "m_s2", "rad_s2")
SI = re.compile(r"(^|_)(" + "|".join(SI_UNITS) + r")(_(p10|p90|median|mean|sd))?$")  # a statistic may follow
#: numbers without a unit: counts, ratios, fractions, coefficients, fit statistics (all checked by
#: name, so a new dimensional key without a unit fails this test)
DIMENSIONLESS = re.compile(
    r"^(n_.*|.*_count|count|.*layers|layer_range|layers|records|replicates?|cycles|trials|seed|population|"
    r"generations(_done)?|generation|id|ids|index|asked|named|front_designs|near_front_designs|front_size|"
    r"n_evaluated|n_front|workers|version|evaluations|designs|valid|feasible|"
    r".*ratio.*|.*fraction.*|damping_sd.*|.*efficiency|.*coefficient|r2.*|zeta.*|.*relative.*|relative_error|spearman|"
    r"separation|tolerance|front_distance|median_position_in_bounds|share_above_.*|violation|"
    r"window_speed_change|servo_envelope_use|cost_of_transport|reference_[ar]tol|steps_per_period|"
    r"loo_rmse|rmse|max_residual|max_relative_residual|stiffness_change|length_to_height|"
    r"strict_warnings|shells|triangles|union_pieces|spread|size|resumed_from|feasible_total|feasible_drawn|"
    r"robust_samples|robust_seed|samples|hypervolume)$")  # hypervolume: its unit, the objectives' product, is given in hypervolume_unit
GENERIC = {"min", "max", "mean", "median", "q1", "q3", "bound_low", "bound_high", "lower", "upper", "low", "high",
           "value", "std", "se", "estimate", "start", "fitted"}
DISPLAY = tuple(s for s, _, _ in SI_SUFFIXES)


def _a_name(key: str) -> bool:
    """A key that names a thing (Fin1, Agilus30, S1), not a quantity."""
    return bool(re.fullmatch(r"[A-Z][A-Za-z0-9-]*", key))


def _named_ok(key: str) -> bool:
    return bool(SI.search(key) or DIMENSIONLESS.match(key))


def problems(obj, key: str = "", parent: str = "") -> list[str]:
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k.endswith(DISPLAY) and len(k) > 3:
                out.append(f"{k}: a display unit in a --json key")
            out += problems(v, k, key)  # key: the quantity that holds this dict
    elif isinstance(obj, list):
        for v in obj:
            out += problems(v, key, parent)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        named = key if key and key not in GENERIC and not _a_name(key) else parent
        # a number is fine under its own key's unit, or (body_volumes_m3: {core: ...}) its dict's
        if not (_named_ok(named or "") or _named_ok(parent or "")):
            out.append(f"{key} (under {parent!r}) = {obj!r}: a number without a unit in its name")
    return out


def test_the_checker_catches_display_units_and_unitless_numbers():
    assert problems({"speed_m_s": 0.05, "efficiency": 0.2, "length_m": {"min": 0.1, "median_position_in_bounds": 0.5},
                     "mass_kg": {"Agilus30": 0.004}}) == []
    assert problems({"speed_cm_s": 5.0})  # a display unit
    assert problems({"length": 0.1})      # no unit
    assert problems({"objectives": {"speed": {"min": 3.5}}})  # min/max take the unit of their key


def test_print_json_converts_a_display_unit_key_to_si(capsys):
    from fin_designer.cli._common import print_json

    print_json({"t_inner_mm": 0.3, "volumes_mm3": {"A": 2.0}, "bounds_mm": [1.0, 2.0], "front_pct": 5.0,
                "label": "x_mm", "z_mm": None})
    d = json.loads(capsys.readouterr().out)
    assert d == {"t_inner_m": pytest.approx(3e-4), "volumes_m3": {"A": pytest.approx(2e-9)},
                 "bounds_m": [pytest.approx(1e-3), pytest.approx(2e-3)], "front_fraction": pytest.approx(0.05),
                 "label": "x_mm", "z_m": None}
    with pytest.raises(ValueError, match="both become 't_m'"):
        print_json({"t_mm": 1.0, "t_m": 1e-3})


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from fin_designer.optimize.runner import run_study
    from fin_designer.optimize.testproblems import zdt1

    out = tmp_path_factory.mktemp("si") / "study"
    run_study(out, population=16, generations=4, replicates=1, seed=5, workers=1, evaluate=zdt1, progress=False,
              modulus_bounds_Pa=(0.2e9, 1.4e9))
    return out


def _json(run_cli, *argv):
    code, out, err = run_cli(*argv, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert problems(d) == [], argv
    return d


def test_simulate_json_is_si(run_cli, in_tmp_root):
    d = _json(run_cli, "simulate", "--solution", "Fin2")
    assert 0.01 < d["speed_m_s"] < 0.2 and "solutions" in d
    _json(run_cli, "simulate", "--amplitude", "0.2", "--frequency", "1.2", "--length", "12", "--height", "4",
          "--modulus", "0.3", "--damping", "0.03")


def test_study_commands_json_is_si(run_cli, study, tmp_path):
    d = _json(run_cli, "front", study, "--no-figures")
    g = d["guidelines"]
    assert set(g["objectives"]) == {"speed_m_s", "efficiency"}
    assert g["length_m"]["max"] <= 0.15 + 1e-12 and g["modulus_Pa"]["min"] >= 0.2e9 * (1 - 1e-12)
    assert g["objectives"]["speed_m_s"]["max"] == pytest.approx(g["speed_m_s"]["max"])
    d = _json(run_cli, "select", study, "--count", "2", "--min-speed", "0", "--separation", "0")
    assert d["solutions"][0]["length_m"] <= 0.15
    _json(run_cli, "report", study, "--out", tmp_path / "r.html", "--no-calibration")


def test_optimize_json_is_si(run_cli, tmp_path):
    _json(run_cli, "optimize", "--out", tmp_path / "o", "--population", "4", "--generations", "1", "--replicates",
          "1", "--workers", "1", "--evaluator", "fin_designer.optimize.testproblems:zdt1")


def test_calibrate_export_validate_json_are_si(run_cli, in_tmp_root):
    d = _json(run_cli, "calibrate", "data/loadcell.csv", "--out", "c.toml")
    assert d["specimens"][0]["t_inner_m"] == pytest.approx(0.3e-3) and d["layer_pitch_m"] == pytest.approx(30e-6)
    d = _json(run_cli, "export", "--solution", "Fin2", "--no-step", "--calibration", "c.toml")
    ex = d["exports"][0]
    assert sum(ex["volumes_m3"].values()) == pytest.approx(
        ex["layup"]["total_thickness_m"] * load_area(in_tmp_root), rel=0.3)
    _json(run_cli, "validate", "data/trials.csv")


def load_area(root):
    """The planform area of Fin2 with its tab, m^2, roughly: L x d (the tab adds a little)."""
    from fin_designer.optimize.solutions import load_solutions

    d = load_solutions(root / "studies" / "paper" / "solutions.toml").get("Fin2").design
    return d.length_m * d.height_m


def test_pipeline_json_is_si(run_cli, in_tmp_root):
    d = _json(run_cli, "pipeline", "--out", "run", "--population", "8", "--generations", "2", "--replicates", "1",
              "--count", "1", "--workers", "1", "--min-speed", "0", "--no-step")
    assert d["fins"][0]["t_inner_m"] < 1.2e-3
