"""The paper's design question answered: the best split of the total output 2 among the shoulder, elbow and
bi-articular actuators of the arm of Table 1, over the sweep of Figs. 7-9 (theta1 = 30 deg, theta2 over (0, pi)).

The test prints the table of optimum splits (run ``pytest -s`` to see it) for fourteen objectives: MFE, DME and IME,
paper ellipsoid (c_comp = sqrt(2); the conventional arm uses 1) and exact polytope, mean and worst case of w_m, plus
the mean w_v of the MFE ellipsoid and polytope, with case 1, case 2 and the conventional arm evaluated alongside.
"""

from __future__ import annotations

import numpy as np
import pytest

from manipulability.paper import PAPER_C_COMP, PAPER_PAYLOAD_MASS, case1, case2, paper_arm, paper_sweep
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value
from optimize.objectives import Objective


def _objectives():
    out = []
    for meas in ("MFE", "DME", "IME"):
        mp = PAPER_PAYLOAD_MASS if meas == "IME" else None
        for rep in ("ellipsoid", "polytope"):
            for agg in ("mean", "min"):
                out.append(Objective(meas, "w_m", rep, agg, c_comp=PAPER_C_COMP if rep == "ellipsoid" else 1.0,
                                     payload_mass=mp))
    out.append(Objective("MFE", "w_v", "ellipsoid", "mean", c_comp=PAPER_C_COMP))
    out.append(Objective("MFE", "w_v", "polytope", "mean"))
    return out


@pytest.fixture(scope="module")
def table():
    arm = paper_arm()
    q = paper_sweep()  # 179 postures
    data = arm.posture_data(q)
    space = DesignSpace(case2(), budget=2.0)
    rows = []
    for obj in _objectives():
        res = optimize_design(arm, space, q, obj, starts=4, evaluate=False)
        c1 = objective_value(obj, arm, data, case1())
        c2 = res.start_value
        rows.append((obj, res, c1, c2))
    return rows


def test_prints_table_of_optimum_splits(table):
    head = (f"{'objective':32s} {'shoulder':>8s} {'elbow':>8s} {'biart':>8s} {'optimum':>10s} {'case 1':>10s} "
            f"{'case 2':>10s} {'conv.':>10s} {'opt/conv':>8s}  certificate")
    lines = [head, "-" * len(head)]
    for obj, res, c1, c2 in table:
        r = res.half_range
        lines.append(f"{obj.label:32s} {r[0]:8.4f} {r[1]:8.4f} {r[2]:8.4f} {res.value:10.5g} {c1:10.5g} {c2:10.5g} "
                     f"{res.conventional_value:10.5g} {res.improvement_over_conventional:8.3f}  {res.certificate}")
    print("\nOptimal split of a total output of 2 (theta1 = 30 deg, theta2 swept, 179 postures)\n" + "\n".join(lines))
    assert len(table) >= 6
    for obj, res, c1, c2 in table:
        # both paper cases are feasible designs: the optimum is at least as good as either
        assert res.value >= max(c1, c2) * (1 - 1e-7), obj.label
        np.testing.assert_allclose(res.half_range.sum(), 2.0, rtol=1e-9)
        kind = "local" if obj.index == "w_v" else "global"
        assert res.certificate.kind == kind, obj.label


def test_mfe_ellipsoid_wv_optimum_is_case1_at_154x(table):
    (obj, res, c1, _), = [t for t in table if t[0].label == "MFE ellipsoid w_v mean"]
    np.testing.assert_allclose(res.half_range, [2 / 3] * 3, atol=1e-5)
    np.testing.assert_allclose(res.value, c1, rtol=1e-8)
    assert round(res.improvement_over_conventional, 2) == 1.54


def test_bi_articular_split_beats_the_conventional_arm_on_force(table):
    for obj, res, _, _ in table:
        if obj.measure == "MFE":
            assert res.improvement_over_conventional > 1.0, obj.label
