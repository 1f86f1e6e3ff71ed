"""The optimal face of a worst-case exact-set problem: how far each limit may move at no loss.

Reference: the objective evaluated by the library (``objective_value``) on a fine grid of the budget plane, written
here, and the definition of the ranges (the designs within 1e-6 of the certified optimum)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from manipulability import Actuation, PlanarArm
from optimize import DesignSpace, Objective, optimize_design
from optimize.evaluate import objective_value
from optimize.optimal_face import optimal_ranges
from optimize.problem import design_problem

ARM = PlanarArm([0.30, 0.28], [2.5, 1.8], gravity=9.81)
A = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
BOUNDS = {"shoulder": (4.0, 25.0), "elbow": (3.0, 20.0), "cable": (0.0, 20.0)}
GRID = np.meshgrid(np.linspace(-20, 100, 7), np.linspace(20, 130, 6), indexing="ij")
Q = np.deg2rad(np.column_stack([GRID[0].ravel(), GRID[1].ravel()]))
WORST = Objective("MFE", "w_m", "polytope", "min")


def _space():
    act = Actuation(A, np.array([12.0, 8.0, 10.0]), names=["shoulder", "elbow", "cable"])
    return act, DesignSpace(act, budget=30.0, limit_bounds=BOUNDS)


def test_the_ranges_of_a_flat_worst_case_optimum_match_a_grid_of_the_budget_plane():
    """An exoskeleton arm under gravity: the elbow sits on its lower bound, and the shoulder and the bi-articular
    actuator trade over a whole segment at the same worst-case force (a helper found 14.5 to 19.5 N m by hand)."""
    act, space = _space()
    res = optimize_design(ARM, space, Q, WORST, evaluate=False)
    assert res.certificate.kind == "global"
    ranges = optimal_ranges(design_problem(ARM, space, Q, WORST), res.value)
    data = ARM.posture_data(Q)
    best, on_face = res.value, []
    for s in np.linspace(4.0, 25.0, 211):
        for e in (3.0, 3.5):
            c = 30.0 - s - e
            if 0.0 <= c <= 20.0:
                v = objective_value(WORST, ARM, data, act.with_limits(np.array([s, e, c])))
                assert v <= best * (1 + 1e-9)  # the certified optimum is the best of the grid
                if v >= best * (1 - 1e-6):
                    on_face.append((s, e, c))
    face = np.array(on_face)
    assert face[:, 0].max() - face[:, 0].min() > 4.0  # the case this test is about: a wide face
    for j in range(3):  # every grid design on the face lies in the ranges, and the ranges reach the grid's ends
        assert ranges[j, 0] - 1e-6 <= face[:, j].min() and face[:, j].max() <= ranges[j, 1] + 1e-6
        assert ranges[j, 1] - ranges[j, 0] <= face[:, j].max() - face[:, j].min() + 2 * 0.1 + 1e-6  # a step each end
    for j, end in ((0, 0), (0, 1), (2, 0), (2, 1)):  # each end of a range is itself on the face
        s = ranges[j, end] if j == 0 else 30.0 - 3.0 - ranges[j, end]
        v = objective_value(WORST, ARM, data, act.with_limits(np.array([s, 3.0, 27.0 - s])))
        assert v >= best * (1 - 1e-5)  # within the face's 1e-6, the elbow put back on its bound


@pytest.mark.parametrize("objective", [Objective("MFE", "w_m", "polytope", "mean"), Objective("MFE", "w_m"),
                                       Objective("MFE", "w_v", "polytope", "min")])
def test_other_objectives_have_no_ranges(objective):
    _, space = _space()
    assert optimal_ranges(design_problem(ARM, space, Q, objective), 1.0) is None


def _flat_study(tmp_path):
    from optimize.study.loader import load_study

    study = {"name": "flat", "arm": {"type": "planar", "lengths": [0.30, 0.28], "masses": [2.5, 1.8], "gravity": 9.81},
             "actuators": [{"name": n, "joints": j, "limit": {"value": v, "bounds": list(BOUNDS[n])}} for n, j, v in
                           (("shoulder", {"joint1": 1}, 12), ("elbow", {"joint2": 1}, 8),
                            ("cable", {"joint1": 1, "joint2": 1}, 10))],
             "postures": {"type": "grid", "axes": {"joint1": {"start": -20, "stop": 100, "num": 7},
                                                   "joint2": {"start": 20, "stop": 130, "num": 6}}},
             "evaluate": {"measures": ["MFE"], "representations": ["polytope"]},
             "optimize": [{"name": "worst", "budget": 30, "objective": {"measure": "MFE", "index": "w_m",
                                                                       "representation": "polytope",
                                                                       "aggregate": "min"}}]}
    path = tmp_path / "flat.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    return load_study(path)


def test_a_problem_too_large_to_check_says_so_instead_of_nothing(tmp_path, monkeypatch):
    """A muscle arm's worst case has millions of candidate facet rows, beyond the check; no line read as 'unique'.
    The cap is lowered here so that the paper-sized study stands for it: 42 postures x 2 x C(3, 1) = 252 rows."""
    from optimize.study import runner
    from optimize.study.report import render

    monkeypatch.setattr(runner, "MAX_ROWS", 100)
    out = render(runner.run_study(_flat_study(tmp_path)))
    import json

    doc = json.loads(out.files["results.json"])
    assert "252 candidate facet rows" in doc["problems"][0]["optimal_ranges"]["unchecked"]
    report = out.files["report.md"].decode()
    assert "Other optima: whether other splits reach the same value was not checked" in report
    assert "Not the only optimum" not in report


def test_the_recommendation_names_the_free_ranges(tmp_path):
    from optimize.study.report import render
    from optimize.study.runner import run_study

    out = render(run_study(_flat_study(tmp_path)))
    import json

    doc = json.loads(out.files["results.json"])
    got = doc["problems"][0]["optimal_ranges"]
    _, space = _space()
    want = optimal_ranges(design_problem(ARM, space, Q, WORST), doc["problems"][0]["result"]["value"])
    np.testing.assert_allclose([got[a] for a in ("shoulder", "elbow", "cable")], want, rtol=1e-6, atol=1e-6)
    report = out.files["report.md"].decode()
    assert f"shoulder from ±{got['shoulder'][0]:.4g} to ±{got['shoulder'][1]:.4g} N m" in report
    assert "Not the only optimum" in report and "elbow from" not in report  # the elbow is held on its bound
