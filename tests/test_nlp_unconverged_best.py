"""Multi-start IPOPT on the mean ellipsoid w_r of a 3-actuator arm under gravity, limits from 0: most starts head
for the edge of the design space (two limits towards 0), where the ratio keeps growing and IPOPT stops without
converging; the starts that converge find an interior local optimum 13 % worse. A verifier found 0.6160 by a grid
where the library reported 0.5369, "local". The best design found is now the best iterate the library evaluates,
said as not certified. The reference is a grid of the budget simplex with the ratio written out: the singular values
of diag(1/r) A^+ J^T (its scale, c_comp, does not change a ratio)."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation, PlanarArm
from optimize import DesignSpace, Objective, optimize_design

A = np.array([[1.0, 0.0, 0.7], [0.3, 1.0, 0.9]])
ARM = PlanarArm([0.6, 0.5], [1.2, 0.8], gravity=9.81)
Q = np.array([[0.3, 1.0], [1.0, 1.5], [-0.4, 2.0], [0.8, 0.6]])
BUDGET = 40.0


def _mean_ratio(r: np.ndarray) -> float:
    J = ARM.jacobian(Q)
    values = []
    for Jp in J:
        s = np.linalg.svd(np.diag(1 / r) @ np.linalg.pinv(A) @ Jp.T, compute_uv=False)
        values.append(s[-1] / s[0])
    return float(np.mean(values))


def test_a_start_stopped_short_of_the_edge_gives_the_best_design_said_as_not_certified():
    grid = np.linspace(0.02, 0.96, 48) * BUDGET
    reference = max(_mean_ratio(np.array([a, b, BUDGET - a - b])) for a in grid for b in grid if a + b < BUDGET * 0.98)
    space = DesignSpace(Actuation(A, np.full(3, BUDGET / 3)), budget=BUDGET)
    res = optimize_design(ARM, space, Q, Objective("MFE", "w_r", aggregate="mean", c_comp=np.sqrt(2)))
    assert abs(res.value / _mean_ratio(res.actuation.half_range) - 1) < 1e-9  # the value is the design's
    assert res.value >= reference * (1 - 1e-6), (res.value, reference)
    assert res.certificate.kind == "local" and not res.certificate.starts  # "best found, not certified"
    assert "stopped before converging" in res.certificate.note


def test_a_combined_objective_against_a_start_that_scores_0_is_refused():
    """A verifier's case: the equal split cannot hold the arm at a posture, so its worst-case force w_m is 0 and the
    combined objective (log-ratios to the start's values) was -inf for every design, reported "global"."""
    from manipulability.holding import unheld_postures
    from optimize import combine

    arm = PlanarArm([0.6, 0.5], [1.2, 0.8], gravity=9.81)
    q = np.array([[0.0, 0.3], [1.0, 1.5], [-0.4, 2.0], [0.8, 0.6], [0.2, 1.0]])
    start = Actuation(A, np.full(3, 14.0 / 3))
    assert unheld_postures(arm.posture_data(q), start).size  # the start cannot hold the arm somewhere
    objective = combine((Objective("MFE", "w_m", representation="polytope", aggregate="min"), 1.0),
                        (Objective("DME", "w_m", representation="polytope", aggregate="mean"), 1.0))
    with pytest.raises(ValueError, match="start's MFE polytope w_m min is 0") as err:
        optimize_design(arm, DesignSpace(start, budget=14.0), q, objective)
    assert "\n" not in str(err.value)
