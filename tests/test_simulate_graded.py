"""Graded fins in the simulator: one modulus and damping ratio per segment (docs/model.md "Graded
fins"). Joint i carries segment i's laminate: K_i = E_i d h^3 / (12 l), c_i = zeta_i 2 sqrt(K_i J_seg).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fin_designer.design import FinDesign
from fin_designer.genome import Layout
from fin_designer.errors import InputError
from fin_designer.robot import RobotProfile
from fin_designer.simulate import SwimSettings, swim, swim_batch
from fin_designer.simulate import dynamics as dy
from fin_designer.simulate import params as pa
from fin_designer.simulate.result import SCALARS

ROBOT = RobotProfile()
N = ROBOT.n_segments
REF = SwimSettings(reference_rtol=1e-6, reference_atol=1e-9)  # as tests/test_simulate_reference.py
UNIFORM = np.array([
    [0.36, 1.68, 0.098, 0.031, 1.94e9, 0.29],   # sanity-1
    [0.45, 1.0, 0.12, 0.04, 0.15e9, 0.05],      # soft and long
    [0.5, 3.0, 0.03, 0.01, 3.0e9, 0.02],        # shortest-stiffest-fast corner
    [0.5, 1.0, 0.15, 0.05, 0.1e9, 0.02],        # folds within the first beat
])


def graded(genes, moduli, dampings):
    """A graded genes row: the six genes with segment 1's E and zeta, then E_2..E_N, zeta_2..zeta_N."""
    g = np.array(genes, dtype=float)
    g[4], g[5] = moduli[0], dampings[0]
    return np.concatenate([g, moduli[1:], dampings[1:]])


def as_graded(rows):
    """Uniform rows written as graded rows whose segments are all equal."""
    rows = np.atleast_2d(rows)
    return np.hstack([rows, np.repeat(rows[:, 4:5], N - 1, axis=1), np.repeat(rows[:, 5:6], N - 1, axis=1)])


# stiff root / soft tip and the reverse, on sanity-1's planform
STIFF_ROOT = graded(UNIFORM[0], np.linspace(3.0e9, 0.6e9, N), np.linspace(0.29, 0.1, N))
SOFT_ROOT = graded(UNIFORM[0], np.linspace(0.6e9, 3.0e9, N), np.linspace(0.1, 0.29, N))


# ------------------------------------------------------------------ parameters

def test_design_params_give_each_joint_its_segments_laminate():
    rv = pa.robot_vector(ROBOT)
    p = pa.design_params(STIFF_ROOT, rv)
    assert p.shape == (dy.params_size(N),) == (dy.N_PARAMS + dy.N_J * N,)
    e = np.concatenate([[STIFF_ROOT[4]], STIFF_ROOT[6:6 + N - 1]])
    z = np.concatenate([[STIFF_ROOT[5]], STIFF_ROOT[6 + N - 1:]])
    length, height, h = STIFF_ROOT[2], STIFF_ROOT[3], ROBOT.fin_thickness_m
    seg = length / N
    k_expect = e * height * h**3 / (12.0 * seg)
    mv = 0.25 * math.pi * ROBOT.water_density_kg_m3 * height**2 * ROBOT.virtual_mass_coefficient
    mu = ROBOT.fin_density_kg_m3 * h * height
    j_seg = (mv + mu) * seg**3 / 3.0
    k = p[dy.I_KJ:dy.I_KJ + N]
    c = p[dy.I_KJ + N:dy.I_KJ + 2 * N]
    np.testing.assert_allclose(k, k_expect, rtol=1e-14)
    np.testing.assert_allclose(c, z * 2.0 * np.sqrt(k_expect * j_seg), rtol=1e-14)
    assert np.all(np.diff(k) < 0)  # stiff root, soft tip: the joints follow the segments
    assert p[dy.I_K] == k[0] and p[dy.I_C] == c[0]  # joint 1 where single-joint readers look
    # everything that is not a spring or damper is the uniform fin's
    q = pa.design_params(UNIFORM[0], rv)
    rest = np.ones(dy.N_PARAMS, dtype=bool)
    rest[[dy.I_K, dy.I_C]] = False
    np.testing.assert_array_equal(p[:dy.N_PARAMS][rest], q[:dy.N_PARAMS][rest])


def test_uniform_row_gives_the_same_floats_in_every_joint():
    rv = pa.robot_vector(ROBOT)
    for row in UNIFORM:
        p6 = pa.design_params(row, rv)
        pg = pa.design_params(as_graded(row)[0], rv)
        np.testing.assert_array_equal(p6, pg)
        assert np.all(p6[dy.I_KJ:dy.I_KJ + N] == p6[dy.I_K])
        assert np.all(p6[dy.I_KJ + N:dy.I_KJ + 2 * N] == p6[dy.I_C])


# ------------------------------------------------------------------ bit identity

# Bit for bit: both sides computed in this test, on this machine (legitimate; never against another machine's numbers)
def test_uniform_designs_as_graded_rows_swim_bitwise_the_same():
    a = swim_batch(UNIFORM, ROBOT)
    b = swim_batch(as_graded(UNIFORM), ROBOT)
    for name in SCALARS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert np.array_equal(a.failure_code, b.failure_code) and np.array_equal(a.t_end_s, b.t_end_s)
    assert not a.valid[3]  # the folding design is in the comparison


def test_uniform_design_as_graded_fin_gives_the_same_series():
    d6 = FinDesign.from_genes(UNIFORM[0])
    dg = FinDesign.from_genes(as_graded(UNIFORM[0])[0], Layout(N))
    assert dg.graded and not d6.graded
    a, b = swim(d6, ROBOT, series=True), swim(dg, ROBOT, series=True)
    for name in ("t_s", "x_m", "y_m", "psi_rad", "q_rad", "power_W", "thrust_N", "shaft_power_W"):
        assert np.array_equal(getattr(a.series, name), getattr(b.series, name)), name
    assert a.speed_m_s == b.speed_m_s and a.power_W == b.power_W


def test_graded_fin_swims_differently_from_its_root_segment():
    """The per-segment genes reach the kernel: a soft tip changes the swim (not a no-op)."""
    graded_r = swim_batch(STIFF_ROOT[None, :], ROBOT)
    root_only = swim_batch(STIFF_ROOT[None, :6], ROBOT)
    assert graded_r.valid[0] and root_only.valid[0]
    assert abs(graded_r.speed_m_s[0] - root_only.speed_m_s[0]) > 1e-3 * root_only.speed_m_s[0]


def test_batch_and_single_swim_agree_on_graded_fins():
    batch = swim_batch(np.array([STIFF_ROOT, SOFT_ROOT]), ROBOT)
    for i, row in enumerate((STIFF_ROOT, SOFT_ROOT)):
        one = swim(FinDesign.from_genes(row, Layout(N)), ROBOT)
        assert one.speed_m_s == batch.speed_m_s[i] and one.power_W == batch.power_W[i]


# ------------------------------------------------------------------ the reference path

@pytest.mark.slow
@pytest.mark.parametrize("row", [STIFF_ROOT, SOFT_ROOT], ids=["stiff-root-soft-tip", "soft-root-stiff-tip"])
def test_graded_fast_path_matches_reference(row):
    """Tolerances of tests/test_simulate_reference.py::test_fast_path_matches_reference."""
    from test_simulate_reference import assert_fast_matches_reference

    assert_fast_matches_reference(FinDesign.from_genes(row, Layout(N)), ROBOT)


# ------------------------------------------------------------------ closed form

def _static_residual(row, a_sway, q):
    """M[joint rows] @ zdot - G[joint rows] at rest with joint angles q and body acceleration
    zdot = (0, a_sway, 0, 0..0), servo at zero angle, rate and acceleration."""
    p = pa.design_params(np.asarray(row, dtype=float), pa.robot_vector(ROBOT))
    nz = 3 + N
    y = np.zeros(6 + 2 * N)
    y[3:3 + N] = q
    M, G = np.zeros((nz, nz)), np.zeros(nz)
    AF, F0, aP = np.zeros((2, nz)), np.zeros(2), np.zeros(nz)
    d = dy.constants(p, np.empty(dy.constants_size(N)))
    dy.equations(0.0, 0.0, 0.0, y, p, d, N, M.reshape(-1), G, dy.workspace(N), np.zeros(0), False, AF.reshape(-1),
                 F0, aP, False)
    zd = np.zeros(nz)
    zd[1] = a_sway
    return (M @ zd - G)[3:], G[3:], p


def _cantilever_angles(row, a_sway, k):
    """q_i = w (L - s_i)^2 / (2 K_i), w = (mu + m_v) a, s_i = (i - 1) l."""
    p = pa.design_params(np.asarray(row, dtype=float), pa.robot_vector(ROBOT))
    length = row[2]
    s = np.arange(N) * length / N
    w = (p[dy.I_MU] + p[dy.I_MV]) * a_sway
    return w * (length - s) ** 2 / (2.0 * k)


def test_static_graded_cantilever_under_uniform_sway_acceleration():
    """A fin on a body accelerating sideways at a, all speeds zero, is a cantilever under the
    distributed inertial load w = (mu + m_v) a per length: both the structural mass and the
    virtual (added) mass are moved with the fin's normal acceleration, which at q = 0 is the body's
    sway acceleration (n = -e_y along the straight fin). The moment about joint i of the load
    beyond it is w (L - s_i)^2 / 2, held by joint i's spring alone (the joints are lumped, so the
    exact discrete statics are the continuous ones sampled at the joints): K_i q_i = w (L - s_i)^2
    / 2. The tip force and the resistive and reactive velocity terms vanish at zero speed, so this
    is the whole balance to first order in q (O(q^2) relative error from the bent geometry)."""
    a = 1e-3  # m/s^2: joint angles ~1e-6 rad
    for row in (STIFF_ROOT, SOFT_ROOT):
        p = pa.design_params(row, pa.robot_vector(ROBOT))
        k = p[dy.I_KJ:dy.I_KJ + N]
        q = _cantilever_angles(row, a, k)
        assert 1e-9 < np.max(np.abs(q)) < 1e-4
        res, g, _ = _static_residual(row, a, q)
        np.testing.assert_allclose(res, 0.0, atol=1e-7 * np.max(np.abs(g)))  # measured ~1e-9
        # the same angles with every joint given joint 1's spring do not balance (discriminates)
        q_uniform = _cantilever_angles(row, a, np.full(N, k[0]))
        res_u, g_u, _ = _static_residual(row, a, q_uniform)
        assert np.max(np.abs(res_u)) > 0.05 * np.max(np.abs(g_u))  # measured 0.14 and 0.56


# ------------------------------------------------------------------ input checks

@pytest.mark.parametrize("col,value,name", [
    (6, 0.0, "modulus_2_Pa"), (7, -1e9, "modulus_3_Pa"), (9, math.inf, "modulus_5_Pa"),
    (10, -0.1, "damping_ratio_2"), (13, math.nan, "damping_ratio_5"),
])
def test_swim_batch_refuses_bad_segment_genes_naming_design_and_column(col, value, name):
    rows = np.array([STIFF_ROOT, SOFT_ROOT])
    rows[1, col] = value
    with pytest.raises(InputError, match=rf"design 1: {name} = "):
        swim_batch(rows, ROBOT)


def test_swim_batch_refuses_a_width_that_is_not_the_robots():
    with pytest.raises(InputError, match=rf"\(n_designs, 6\) or \(n_designs, {Layout(N).width}\)"):
        swim_batch(np.zeros((1, Layout(N + 1).width)) + 1.0, ROBOT)


def test_swim_refuses_a_graded_fin_with_another_number_of_segments():
    three = FinDesign.from_genes(graded(UNIFORM[0], [1e9, 0.5e9, 0.2e9], [0.1, 0.1, 0.1]), Layout(3))
    with pytest.raises(InputError, match="3 segments; the robot has 5"):
        swim(three, ROBOT)


# ------------------------------------------------------------------ CLI and tables

QUICK = ["--duration", "2", "--window", "1"]
PLANFORM = ["--amplitude", "0.36", "--frequency", "1.68", "--length", "9.8", "--height", "3.1"]
E_GPA = [1.4, 1.1, 0.8, 0.5, 0.3]
ZETA = [0.29, 0.25, 0.2, 0.15, 0.1]
GRADED_SI = [0.36, 1.68, 0.098, 0.031, 1.4e9, 0.29, 1.1e9, 0.8e9, 0.5e9, 0.3e9, 0.25, 0.2, 0.15, 0.1]
QUICK_SETTINGS = SwimSettings(duration_s=2, window_s=1)


def _csv(values):
    return ",".join(map(str, values))


def test_cli_graded_flags_swim_the_graded_fin_and_json_carries_its_genes(run_cli, in_tmp_root):
    import json

    code, out, err = run_cli("simulate", *PLANFORM, "--segment-modulus", _csv(E_GPA),
                             "--segment-damping", _csv(ZETA), *QUICK, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["design"] == pytest.approx(FinDesign.from_genes(GRADED_SI, Layout(N)).as_dict())
    assert "modulus_5_Pa" in d["design"] and "damping_ratio_5" in d["design"]
    want = swim_batch(np.array([GRADED_SI]), ROBOT, QUICK_SETTINGS)
    assert d["speed_m_s"] == want.speed_m_s[0]
    # the same fin with --modulus / --damping equal to the lists' first values
    code, out2, err = run_cli("simulate", *PLANFORM, "--modulus", "1.4", "--damping", "0.29",
                              "--segment-modulus", _csv(E_GPA), "--segment-damping", _csv(ZETA), *QUICK, "--json")
    assert code == 0, err
    assert json.loads(out2)["speed_m_s"] == d["speed_m_s"]


def test_cli_one_graded_list_leaves_the_other_quantity_uniform(run_cli, in_tmp_root):
    import json

    code, out, err = run_cli("simulate", *PLANFORM, "--segment-modulus", _csv(E_GPA), "--damping", "0.2",
                             *QUICK, "--json")
    assert code == 0, err
    design = json.loads(out)["design"]
    assert [design[f"damping_ratio_{i}"] for i in range(2, 6)] == [0.2] * 4 and design["damping_ratio"] == 0.2


@pytest.mark.parametrize("extra, needle", [
    (["--modulus", "2", "--damping", "0.29", "--segment-modulus", _csv(E_GPA)], "disagree"),
    (["--damping", "0.29", "--segment-modulus", "1,2,3"], "has 3 values; the robot has 5 segments"),
    (["--damping", "0.29", "--segment-modulus", "1,,2,3,4"], "comma-separated"),
    (["--damping", "0.29", "--segment-modulus", "1,2,-3,4,5"], "must be > 0"),
    (["--modulus", "1", "--segment-damping", "0.1,0.1,0.1,0.1,-0.1"], "must be >= 0"),
    (["--segment-modulus", _csv(E_GPA)], "missing --damping"),
])
def test_cli_bad_graded_flags_are_one_line_errors(run_cli, in_tmp_root, extra, needle):
    code, out, err = run_cli("simulate", *PLANFORM, *extra, *QUICK)
    assert code != 0 and needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_designs_table_with_graded_columns(run_cli, in_tmp_root):
    import csv

    from fin_designer.genome import Layout

    header = ["amplitude_rad", "frequency_Hz", "length_cm", "height_cm", "modulus_GPa", "damping_ratio",
              *Layout(N).columns(display=True)[6:], "label"]
    rows = [[0.36, 1.68, 9.8, 3.1, E_GPA[0], ZETA[0], *E_GPA[1:], *ZETA[1:], "graded"],
            [0.36, 1.68, 9.8, 3.1, 1.94, 0.29, *[""] * (2 * N - 2), "uniform"]]
    (in_tmp_root / "in.csv").write_text("\n".join(_csv(r) for r in [header, *rows]) + "\n")
    code, out, err = run_cli("simulate", "--designs", "in.csv", "--out", "out.csv", *QUICK)
    assert code == 0, err
    with open(in_tmp_root / "out.csv", newline="") as fh:
        got = list(csv.DictReader(fh))
    assert [r["label"] for r in got] == ["graded", "uniform"] and got[0]["modulus_5_GPa"] == "0.3"
    want = swim_batch(np.array([GRADED_SI, as_graded(UNIFORM[0])[0]]), ROBOT, QUICK_SETTINGS)
    uniform = swim_batch(UNIFORM[:1], ROBOT, QUICK_SETTINGS)
    for i, r in enumerate(got):
        np.testing.assert_equal(float(r["speed_m_s"]), want.speed_m_s[i])
    assert float(got[1]["speed_m_s"]) == uniform.speed_m_s[0]  # empty graded cells: the uniform fin


@pytest.mark.parametrize("edit, needle", [
    (lambda h, r: (h[:-1], [x[:-1] for x in r]), "missing column(s) damping_ratio_5 of a fin of 5 segments"),
    (lambda h, r: (h, [r[0][:7] + [""] + r[0][8:]]), "column 'modulus_3_GPa'"),
    (lambda h, r: (h, [r[0][:11] + [-0.1] + r[0][12:]]), "column 'damping_ratio_3'"),
])
def test_bad_graded_table_is_one_line_error(run_cli, in_tmp_root, edit, needle):
    from fin_designer.genome import Layout

    header = ["amplitude_rad", "frequency_Hz", "length_cm", "height_cm", "modulus_GPa", "damping_ratio",
              *Layout(N).columns(display=True)[6:]]
    rows = [[0.36, 1.68, 9.8, 3.1, E_GPA[0], ZETA[0], *E_GPA[1:], *ZETA[1:]]]
    header, rows = edit(header, rows)
    (in_tmp_root / "bad.csv").write_text("\n".join(_csv(r) for r in [header, *rows]) + "\n")
    code, out, err = run_cli("simulate", "--designs", "bad.csv", "--out", "out.csv", *QUICK)
    assert code != 0 and needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (in_tmp_root / "out.csv").exists()


def test_graded_table_for_another_segment_count_is_refused(run_cli, in_tmp_root):
    from fin_designer.genome import Layout

    header = ["amplitude_rad", "frequency_Hz", "length_cm", "height_cm", "modulus_GPa", "damping_ratio",
              *Layout(3).columns(display=True)[6:]]
    rows = [[0.36, 1.68, 9.8, 3.1, 1.4, 0.29, 1.0, 0.5, 0.2, 0.1]]
    (in_tmp_root / "bad.csv").write_text("\n".join(_csv(r) for r in [header, *rows]) + "\n")
    code, out, err = run_cli("simulate", "--designs", "bad.csv", "--out", "out.csv", *QUICK)
    assert code != 0 and "for 3 segments; the robot has 5" in err and len(err.strip().splitlines()) == 1
