"""The nonlinear back end (CasADi + IPOPT): agreement with the convex back end, free alignment against a grid over
the moment-arm ratio, the paper's w_v result, derivatives against finite differences, and failures reported."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from manipulability import Actuation
from manipulability.errors import SolverError
from manipulability.paper import PAPER_C_COMP, case1, case2, conventional, paper_arm, paper_sweep
from optimize import nlp
from optimize.api import optimize_design
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value, posture_values
from optimize.nlp_terms import DesignSymbols, ellipsoid_term, polytope_term
from optimize.objectives import Objective

C2 = PAPER_C_COMP
ARM = paper_arm()
DATA = ARM.posture_data(paper_sweep(9))

SHARED = [
    Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2),
    Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2),
    Objective("DME", "w_m", "ellipsoid", "geomean", c_comp=C2),
    Objective("IME", "w_m", "ellipsoid", "min", c_comp=C2, payload_mass=0.5),
    Objective("MFE", "w_m", "polytope", "mean"),
    Objective("DME", "w_m", "polytope", "min"),
    Objective("MFE", "w_v", "mvie", "geomean"),
    Objective("MFE", "support", "polytope", "mean", direction=[1.0, 1.0], failures=True),
]


@pytest.mark.parametrize("obj", SHARED, ids=lambda o: o.label.replace(" ", "-"))
def test_nlp_reaches_convex_optimum(obj):
    space = DesignSpace(case2(), budget=2.0)
    cvx = optimize_design(ARM, space, DATA, obj, solver="convex", evaluate=False)
    ipo = optimize_design(ARM, space, DATA, obj, solver="nlp", starts=4, seed=1, evaluate=False)
    assert cvx.certificate.kind == "global" and ipo.certificate.kind == "local"
    assert ipo.solver == "IPOPT" and ipo.certificate.starts == 4 and ipo.certificate.starts_at_best >= 1
    np.testing.assert_allclose(ipo.value, cvx.value, rtol=1e-5)
    assert ipo.value <= cvx.value * (1 + 1e-7)  # a local optimum cannot beat the certified global one


def test_paper_ellipsoid_wv_optimum_is_case1():
    """Eq. (19) for the MFE: the optimal split of the total output 2 is case 1's equal split, 1.54x conventional."""
    space = DesignSpace(case2(), budget=2.0)
    obj = Objective("MFE", "w_v", "ellipsoid", "mean", c_comp=C2)
    res = optimize_design(ARM, space, paper_sweep(19), obj, starts=6)
    assert res.solver == "IPOPT"
    np.testing.assert_allclose(res.half_range, [2 / 3, 2 / 3, 2 / 3], atol=1e-5)
    # the ratio to the conventional arm is posture independent: c^2 / sqrt(det(A^+T L^-2 A^+)) = 1.5396
    Ap = np.linalg.pinv(case1().alignment)
    expected = C2**2 / np.sqrt(np.linalg.det(Ap.T @ np.diag([1.5**2] * 3) @ Ap))
    np.testing.assert_allclose(res.improvement_over_conventional, expected, rtol=1e-6)
    assert round(res.improvement_over_conventional, 2) == 1.54
    assert res.certificate.starts_at_best == 6


N_BI = np.sqrt(2.0)
ALPHA = (np.arcsin(0.2 / N_BI), np.arccos(0.2 / N_BI))  # entries in [0.2, 1.4] with norm sqrt(2)


def _ratio_design(alpha: float) -> Actuation:
    return Actuation([[1.0, 0.0, N_BI * np.cos(alpha)], [0.0, 1.0, N_BI * np.sin(alpha)]], [2 / 3] * 3)


@pytest.mark.parametrize("obj", [Objective("MFE", "w_v", "polytope", "mean"),
                                 Objective("MFE", "w_m", "polytope", "min"),
                                 Objective("MFE", "w_m", "ellipsoid", "min", c_comp=C2)],
                         ids=["smooth-polytope-wv-mean", "worst-polytope-wm-min", "worst-ellipsoid-wm-min"])
def test_free_alignment_matches_ratio_grid(obj):
    """Bi-articular column (cos a, sin a) * sqrt(2): IPOPT over the two entries with the norm held equals a grid over
    the angle refined by a bounded scalar search (1e-6 relative)."""
    space = DesignSpace(case1(), free_alignment={(0, "biarticular"): (0.2, 1.4), (1, "biarticular"): (0.2, 1.4)},
                        fixed_column_norms=["biarticular"])
    res = optimize_design(ARM, space, DATA, obj, starts=6, evaluate=False)
    A = res.actuation.alignment
    np.testing.assert_allclose(np.linalg.norm(A[:, 2]), N_BI, rtol=1e-8)
    np.testing.assert_allclose(A[:, :2], np.eye(2))  # the structure is kept
    f = lambda a: objective_value(obj, ARM, DATA, _ratio_design(a))  # noqa: E731
    grid = np.linspace(*ALPHA, 801)
    vals = np.array([f(a) for a in grid])
    i = int(np.argmax(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    ref = minimize_scalar(lambda a: -f(a), bounds=(lo, hi), method="bounded", options=dict(xatol=1e-12))
    best = max(-ref.fun, vals.max())
    assert res.value >= vals.max() - 1e-9 * abs(best)
    np.testing.assert_allclose(res.value, best, rtol=1e-6)
    alpha = np.arctan2(A[1, 2], A[0, 2])
    assert abs(alpha - (ref.x if -ref.fun >= vals.max() else grid[i])) < 1e-3


@pytest.mark.parametrize("aggregate", ["mean", "min"])
def test_failure_polytope_wv_matches_a_refined_grid(aggregate):
    """The polytope volume under single-actuator failures (non-convex: IPOPT, an epigraph over the failure variants)
    on a weighted budget equals the best point of a 40-step grid over the splits refined by Nelder-Mead, every value
    from the analysis library's failure sets."""
    from grid_reference import grid_then_refine

    space = DesignSpace(case2(), budget=2.0, budget_weights=[1.0, 1.0, 1.5])
    obj = Objective("MFE", "w_v", "polytope", aggregate, failures=True)
    res = optimize_design(ARM, space, DATA, obj, starts=6, evaluate=False)
    assert res.solver == "IPOPT" and res.certificate.starts_at_best >= 1
    vals, best = grid_then_refine(obj, ARM, DATA, space, steps=40, restarts=2)
    np.testing.assert_allclose(res.value, best, rtol=1e-6)
    assert res.value >= vals.max() * (1 - 1e-9)
    np.testing.assert_allclose(res.value, objective_value(obj, ARM, DATA, res.actuation), rtol=1e-12)


def test_isotropy_of_free_limits_needs_lower_bounds():
    """The paper ellipsoid's w_r is scale-free: on the DME it grows as the elbow and bi-articular actuators shrink
    toward zero, where IPOPT cannot converge; the error says so. With lower limit bounds the optimum is the vertex
    that gives those two their floor, the best of a grid over the bounded design set."""
    obj = Objective("DME", "w_r", "ellipsoid", "mean", c_comp=C2)
    try:
        free = optimize_design(ARM, DesignSpace(case2(), budget=2.0), DATA, obj, starts=4, evaluate=False)
    except SolverError as e:  # what IPOPT (CasADi 3.8) does here
        assert "w_r does not depend on the size of the set" in str(e) and "limit_bounds" in str(e)
    else:  # should a solver converge, it is to the shrinking actuators' floor
        assert free.half_range[1:].max() < 1e-3
    space = DesignSpace(case2(), budget=2.0, limit_bounds={n: (0.2, 2.0) for n in case2().names})
    res = optimize_design(ARM, space, DATA, obj, starts=4, evaluate=False)
    np.testing.assert_allclose(res.half_range, [1.6, 0.2, 0.2], atol=1e-6)
    grid = [objective_value(obj, ARM, DATA, space.actuation([a, b, 2.0 - a - b]))
            for a in np.linspace(0.2, 1.6, 15) for b in np.linspace(0.2, 1.8 - a, 15)]
    assert res.value >= max(grid) * (1 - 1e-9)
    np.testing.assert_allclose(res.value, max(grid), rtol=1e-6)


def test_term_values_and_gradients_match_finite_differences():
    """CasADi's per-posture w_v (paper ellipsoid; exact polytope with free alignment) and its gradient against the
    analysis library and central differences of it."""
    space = DesignSpace(case2(), budget=2.0, free_alignment={(0, 2): (0.2, 2.0), (1, 2): (0.2, 2.0)})
    sym = DesignSymbols(space, DATA)
    r0, a0 = np.array([0.6, 0.5, 0.9]), np.array([0.9, 1.2])
    for obj in (Objective("MFE", "w_v", "ellipsoid", "mean", c_comp=C2), Objective("DME", "w_v", "polytope", "mean")):
        term = ellipsoid_term(sym, obj) if obj.representation == "ellipsoid" else polytope_term(sym, obj)
        x = ca.SX.sym("x", 5)
        v = term.fun.map(DATA.n_postures)(x[:3], x[3:], ca.SX(0, DATA.n_postures), ca.DM(term.const))[0]
        F = ca.Function("F", [x], [v, ca.jacobian(v, x)])
        x0 = np.concatenate([r0, a0])
        val, jac = (np.array(o) for o in F(x0))

        def ref(xx, obj=obj):
            act = space.actuation(xx[:3], xx[3:])
            return posture_values(obj, ARM, DATA, act)

        np.testing.assert_allclose(val.reshape(-1), ref(x0), rtol=1e-10)
        h = 1e-6
        fd = np.column_stack([(ref(x0 + h * e) - ref(x0 - h * e)) / (2 * h) for e in np.eye(5)])
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_ipopt_failures_are_reported():
    space = DesignSpace(case2(), budget=2.0)
    obj = Objective("MFE", "w_r", "ellipsoid", "mean", c_comp=C2)
    prob = nlp.build_nlp_problem(space, obj, DATA, max_iter=1)
    with pytest.raises(SolverError, match="IPOPT failed from all 3 starts") as info:
        nlp.solve_nlp_problem(prob, starts=3)
    assert info.value.status == "Maximum_Iterations_Exceeded" and info.value.solver == "IPOPT"


def test_multistart_reports_statuses_and_conventional_reference():
    space = DesignSpace(case2(), budget=2.0)
    obj = Objective("MFE", "w_r", "ellipsoid", "mean", c_comp=C2)
    res = optimize_design(ARM, space, DATA, obj, starts=5, seed=3)
    cert = res.certificate
    assert cert.kind == "local" and cert.starts == 5
    assert 1 <= cert.starts_at_best <= 5 - len(cert.failed_starts)
    conv = objective_value(obj.with_c_comp(1.0), ARM, DATA, conventional())
    np.testing.assert_allclose(res.conventional_value, conv, rtol=1e-12)
    np.testing.assert_allclose(res.start_value, objective_value(obj, ARM, DATA, case2()), rtol=1e-12)
    assert res.value >= res.start_value
    # the result carries every index of the optimum under every measure
    assert res.evaluation.get("DME", "polytope", "w_m", "min") > 0


@pytest.mark.parametrize("lam, mu", [(1000.0, 1000.0), (1e-3, 1e-3)], ids=["mm-g", "micro"])
@pytest.mark.parametrize("obj", [Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=C2),
                                 Objective("DME", "w_m", "polytope", "min"),
                                 Objective("MFE", "w_r", "ellipsoid", "mean", c_comp=C2),
                                 Objective("MFE", "w_v", "mvie", "geomean")],
                         ids=lambda o: o.label.replace(" ", "-"))
def test_optimal_split_does_not_depend_on_units(lam, mu, obj):
    """The same arm in millimetres and grams (torques x1e9) or as a micro-arm (x1e-9): the same split (1e-6 of the
    budget) and the value in its unit (force x mu*lam, acceleration x lam, ratios x1, MFE area x (mu*lam)^2)."""
    from manipulability import PlanarArm

    q = paper_sweep(7)
    si = PlanarArm([1.0, 1.0], [1.0, 0.5])
    other = PlanarArm([lam, lam], [mu, 0.5 * mu])
    t = mu * lam**2
    a = optimize_design(si, DesignSpace(case2(), budget=2.0), q, obj, starts=3, evaluate=False)
    b = optimize_design(other, DesignSpace(case2().with_limits(case2().half_range * t), budget=2.0 * t), q, obj,
                        starts=3, evaluate=False)
    np.testing.assert_allclose(b.half_range / t, a.half_range, atol=2e-6)
    unit = {"w_m": mu * lam if obj.measure == "MFE" else lam, "w_r": 1.0, "w_v": (mu * lam) ** 2}[obj.index]
    np.testing.assert_allclose(b.value, a.value * unit, rtol=1e-6)
    assert a.solver == b.solver
