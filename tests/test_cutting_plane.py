"""The cutting-plane solver of polytope objectives (optimize.solvers.cutting_plane) against independent references:
the enumerating solvers (fast, cvxpy + Clarabel) on small arms, a dense LP over every candidate facet of the torque
zonotope (brute-force enumeration, scipy linprog) on a 4-joint 10-actuator arm, with constant and per-posture
alignments; the certificate's bounds bracket the optimum; the enumerating solvers decline at scale; and (slow tier)
a 7-joint 30-actuator strength split over 50 postures checked against scipy linprog supports, a dense LP over the
final active facets and perturbations of the optimum."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability import Actuation, PlanarArm
from manipulability.arms.base import Arm, PostureData
from manipulability.errors import ValueDomainError
from manipulability.paper import case1, paper_arm, paper_sweep
from manipulability.section import section_polytopes
from optimize import optimize_design, solvers
from optimize.design_space import DesignSpace
from optimize.objectives import Objective
from optimize.problem import design_problem
from optimize.solvers import cutting_plane as cp

RTOL = 1e-6


class TableArm(Arm):
    """An arm given by its posture data (random Jacobians, the way pycapacity is benchmarked)."""

    def __init__(self, data: PostureData):
        self.data, self.n_joints, self.task_dim = data, data.J.shape[2], data.J.shape[1]
        self.joint_names = tuple(f"q{i}" for i in range(self.n_joints))

    def _compute(self, q, qdot):
        return self.data

    def forward_kinematics(self, q):
        raise NotImplementedError


def random_data(rng, N: int, k: int, n: int, gravity: float = 0.0) -> PostureData:
    J = rng.uniform(-1, 1, (N, k, n))
    z = np.zeros((N, n))
    g = gravity * rng.uniform(-1, 1, (N, n))
    return PostureData(z, z, J, np.tile(np.eye(n), (N, 1, 1)), g, z, np.zeros((N, k)), np.zeros(k))


def limits(m: int, pull: bool, scale: float = 1.0):
    return (np.zeros(m), np.full(m, 2.0 * scale)) if pull else np.full(m, scale)


# -- (a) small problems: the enumerating solvers' optimum -------------------------------------------------------------

MUSCLES_2 = np.array([[1.0, -1.0, 0.0, 0.0, 1.0, -1.0], [0.0, 0.0, 1.0, -1.0, 1.0, -1.0]])
MUSCLES_3 = np.array([[1.0, -1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0, 0.6, -0.6],
                      [0.0, 0.0, 0.0, 0.0, 1.0, -1.0]])


def small_cases():
    """(id, arm, space, postures, objective, reference solver)."""
    q2, rng = paper_sweep(9), np.random.default_rng(3)
    arm3 = PlanarArm([1.0, 0.8, 0.6], [1.0, 0.8, 0.6])
    q3 = np.column_stack([rng.uniform(-1, 1, 8), rng.uniform(0.4, 2.4, 8), rng.uniform(0.4, 2.4, 8)])
    sym2 = DesignSpace(case1(), budget=2.0)
    pull2 = DesignSpace(Actuation(MUSCLES_2, limits(6, True, 0.5)), budget=3.0)
    out = []
    for agg in ("min", "mean"):
        out.append((f"paper sym MFE w_m {agg}", paper_arm(), sym2, q2, Objective("MFE", "w_m", "polytope", agg),
                    "fast"))
        out.append((f"paper pull MFE w_m {agg}", paper_arm(), pull2, q2, Objective("MFE", "w_m", "polytope", agg),
                    "fast"))
    out.append(("paper sym DME w_m min", paper_arm(), sym2, q2, Objective("DME", "w_m", "polytope", "min"), "fast"))
    out.append(("paper sym MFE support min", paper_arm(), sym2, q2,
                Objective("MFE", "support", "polytope", "min", direction=np.array([1.0, 0.3])), "fast"))
    out.append(("paper gravity MFE w_m min", paper_arm(9.81), DesignSpace(case1(), budget=40.0), q2,
                Objective("MFE", "w_m", "polytope", "min"), "fast"))
    arm3g = PlanarArm([1.0, 0.8, 0.6], [1.0, 0.8, 0.6], gravity=9.81)
    for budget in (60.0, 200.0):  # 60: some splits cannot hold the arm (the hold rows)
        out.append((f"3-link gravity pull MFE w_m min b={budget:g}", arm3g,
                    DesignSpace(Actuation(MUSCLES_3, limits(6, True, budget / 6)), budget=budget), q3,
                    Objective("MFE", "w_m", "polytope", "min"), "fast"))
    sym3 = DesignSpace(Actuation(MUSCLES_3, limits(6, False)), budget=6.0)
    out.append(("3-link IME w_m min", arm3, sym3, q3, Objective("IME", "w_m", "polytope", "min", payload_mass=1.0),
                "fast"))
    out.append(("3-link DME w_m mean failures", arm3, sym3, q3,
                Objective("DME", "w_m", "polytope", "mean", failures=True), "cvxpy"))
    out.append(("3-link MFE w_m mean failures", arm3, sym3, q3,
                Objective("MFE", "w_m", "polytope", "mean", failures=True), "cvxpy"))
    out.append(("3-link DME support min failures", arm3, sym3, q3,
                Objective("DME", "support", "polytope", "min", failures=True, direction=np.array([1.0, 0.5])),
                "cvxpy"))
    out.append(("paper sym MFE w_m min failures", paper_arm(), DesignSpace(Actuation(MUSCLES_2, limits(6, False)),
                budget=3.0), q2, Objective("MFE", "w_m", "polytope", "min", failures=True), "cvxpy"))
    for pull in (True, False):
        space3 = DesignSpace(Actuation(MUSCLES_3, limits(6, pull)), budget=6.0)
        name = "pull" if pull else "sym"
        for agg in ("min", "mean"):
            out.append((f"3-link {name} MFE w_m {agg}", arm3, space3, q3, Objective("MFE", "w_m", "polytope", agg),
                        "fast"))
    return out


@pytest.mark.parametrize("case", small_cases(), ids=lambda c: c[0])
def test_small_problems_match_the_enumerating_solvers(case):
    _, arm, space, q, objective, reference = case
    problem = design_problem(arm, space, q, objective)
    assert cp.supports(problem) is None
    ref = solvers.solve(problem, reference)
    sol = cp.solve(problem)
    assert sol is not None and sol.backend == cp.NAME and sol.is_optimal() and sol.certificate.kind == "global"
    np.testing.assert_allclose(sol.term_values[0], ref.term_values[0], rtol=RTOL)
    np.testing.assert_allclose(space.budget_weights @ sol.half_range, space.budget, rtol=1e-9)
    # (c) the certificate's bounds bracket the optimum
    lower, upper = sol.extras["lower_bound"], sol.value
    assert lower <= ref.term_values[0] * (1 + 1e-9) + 1e-12
    assert upper >= ref.term_values[0] * (1 - 1e-9) - 1e-12
    assert upper - lower <= RTOL * abs(upper)


@pytest.mark.parametrize("aggregate", ["min", "mean"])
def test_support_of_a_redundant_arm_matches_a_joint_lp(aggregate):
    """The support of a redundant arm's MFE (which the enumerating solvers refuse) against one LP in the split, the
    forces and the efforts of every posture: max agg_p d.f_p s.t. J_p^T f_p = A u_p, r(rho - 1) <= u_p <= r(rho + 1),
    sum r = b."""
    rng = np.random.default_rng(4)
    N, m, d = 6, 6, np.array([1.0, 0.5]) / np.hypot(1.0, 0.5)
    arm = PlanarArm([1.0, 0.8, 0.6], [1.0, 0.8, 0.6])
    q = np.column_stack([rng.uniform(-1, 1, N), rng.uniform(0.4, 2.4, N), rng.uniform(0.4, 2.4, N)])
    space = DesignSpace(Actuation(MUSCLES_3, limits(m, True)), budget=6.0)
    problem = design_problem(arm, space, q, Objective("MFE", "support", "polytope", aggregate, direction=d))
    assert "redundant" in solvers.fast.supports(problem)
    sol = cp.solve(problem)
    J, A, rho = problem.data.J, MUSCLES_3, space.centre_ratio
    k, n = J.shape[1:]
    nv = m + 1 + N * (k + m)  # r, t, then f_p, u_p per posture
    c, A_eq, b_eq, A_ub, b_ub = np.zeros(nv), [], [], [], []
    for p in range(N):
        f0, u0 = m + 1 + p * (k + m), m + 1 + p * (k + m) + k
        for i in range(n):
            row = np.zeros(nv)
            row[f0:f0 + k], row[u0:u0 + m] = J[p][:, i], -A[i]
            A_eq.append(row)
            b_eq.append(0.0)
        for j in range(m):
            for sign, edge in ((1.0, rho[j] + 1.0), (-1.0, -(rho[j] - 1.0))):
                row = np.zeros(nv)
                row[u0 + j], row[j] = sign, -edge  # u <= r (rho + 1), -u <= -r (rho - 1)
                A_ub.append(row)
                b_ub.append(0.0)
        if aggregate == "min":
            row = np.zeros(nv)
            row[m], row[f0:f0 + k] = 1.0, -d  # t <= d . f_p
            A_ub.append(row)
            b_ub.append(0.0)
        else:
            c[f0:f0 + k] = -d / N
    c[m] = -1.0 if aggregate == "min" else 0.0
    A_eq.append(np.concatenate([np.ones(m), np.zeros(nv - m)]))
    b_eq.append(6.0)
    res = linprog(c, A_ub=np.array(A_ub), b_ub=b_ub, A_eq=np.array(A_eq), b_eq=b_eq,
                  bounds=[(0, None)] * m + [(None, None)] * (nv - m), method="highs")
    assert res.status == 0
    np.testing.assert_allclose(sol.term_values[0], -res.fun, rtol=RTOL)


def test_auto_uses_cutting_planes_only_at_scale():
    """Below the limit "auto" keeps the enumerating fast path; above it fast, cvxpy and ipopt decline naming
    C(m, n-1) and the cutting planes solve it."""
    problem = design_problem(paper_arm(), DesignSpace(case1(), budget=2.0), paper_sweep(5),
                             Objective("MFE", "w_m", "polytope", "min"))
    assert solvers.select(problem)[0].NAME == "fast"
    rng = np.random.default_rng(0)
    data = random_data(rng, 3, 3, 7)
    big = design_problem(TableArm(data), DesignSpace(Actuation(rng.uniform(-1, 1, (7, 20)), limits(20, False)),
                                                     budget=20.0), data, Objective("MFE", "w_m", "polytope", "min"))
    for s in (solvers.fast, solvers.cvxpy_clarabel, solvers.ipopt):
        assert "C(20, 6) = 38,760 candidate facet pairs per posture" in s.supports(big)
    assert [s.NAME for s in solvers.select(big)] == [cp.NAME]
    assert [s.NAME for s in solvers.select(big, "convex")] == [cp.NAME]


@pytest.mark.parametrize("objective, match", [
    (Objective("MFE", "w_m", "polytope", "geomean"), "aggregate 'geomean'"),
    (Objective("MFE", "w_v", "polytope", "min"), "polytope w_v"),
    (Objective("MFE", "w_m", "ellipsoid", "min"), "representation 'ellipsoid'"),
])
def test_supports_names_what_it_does_not_take(objective, match):
    problem = design_problem(paper_arm(), DesignSpace(case1(), budget=2.0), paper_sweep(3), objective)
    assert match in cp.supports(problem)


def test_free_alignment_is_declined():
    space = DesignSpace(case1(), budget=2.0, free_alignment={(0, 2): (0.5, 1.5)})
    problem = design_problem(paper_arm(), space, paper_sweep(3), Objective("MFE", "w_m", "polytope", "min"))
    assert "alignment coefficients are free" in cp.supports(problem)


# -- (b) a dense LP over every candidate facet -------------------------------------------------------------------------

def dense_lp(J, A, rho, budget, aggregate="min", weights=None):
    """The optimum of the inradius split over every candidate facet of the torque zonotope (no gravity): normals nu
    orthogonal to n-1 columns of A_p, rows t ||J nu|| <= sum_j r_j (rho_j nu.a_j + |nu.a_j|), by scipy linprog."""
    N, k, n = J.shape
    A = np.broadcast_to(A, (N, n, A.shape[-1]))
    m = A.shape[2]
    n_t = 1 if aggregate == "min" else N
    rows, rhs = [], []
    for p in range(N):
        for sub in itertools.combinations(range(m), n - 1):
            nu = np.linalg.svd(A[p][:, sub].T)[2][-1]
            for s in (nu, -nu):
                scale = np.linalg.norm(J[p] @ s)
                if scale < 1e-12:
                    continue
                dots = s @ A[p]
                t = np.zeros(n_t)
                t[0 if aggregate == "min" else p] = 1.0
                rows.append(np.concatenate([-(rho * dots + np.abs(dots)) / scale, t]))
                rhs.append(0.0)
    wt = np.ones(1) if aggregate == "min" else (np.full(N, 1.0 / N) if weights is None else weights)
    res = linprog(np.concatenate([np.zeros(m), -wt]), A_ub=np.array(rows), b_ub=rhs,
                  A_eq=np.concatenate([np.ones(m), np.zeros(n_t)])[None], b_eq=[budget],
                  bounds=[(0, None)] * m + [(None, None)] * n_t, method="highs")
    assert res.status == 0
    return -res.fun, res.x[:m]


@pytest.mark.parametrize("pull", [True, False], ids=["pull-only", "symmetric"])
@pytest.mark.parametrize("aggregate", ["min", "mean"])
def test_dense_lp_over_every_candidate_facet_4_joints_10_actuators(pull, aggregate):
    rng = np.random.default_rng(11)
    J, A = rng.uniform(-1, 1, (4, 3, 4)), rng.uniform(-1, 1, (4, 10))
    rho = np.full(10, 1.0 if pull else 0.0)
    ref, _ = dense_lp(J, A, rho, 10.0, aggregate)
    res = cp.cutting_plane(cp.mfe_split(J, A, rho, 10.0, aggregate=aggregate))
    assert res.converged
    np.testing.assert_allclose(res.value, ref, rtol=RTOL)
    assert res.value <= ref * (1 + 1e-9) and res.upper >= ref * (1 - 1e-9)


def test_per_posture_alignment_matches_the_dense_lp():
    """A (N, n, m) taken natively: each posture its own moment arms."""
    rng = np.random.default_rng(5)
    N = 4
    J, B = rng.uniform(-1, 1, (N, 3, 4)), rng.uniform(-1, 1, (N, 4, 5))
    A, rho = np.concatenate([B, -B], axis=2), np.ones(10)  # antagonist pairs: pull-only muscles span every way
    ref, _ = dense_lp(J, A, rho, 10.0)
    res = cp.cutting_plane(cp.mfe_split(J, A, rho, 10.0))
    np.testing.assert_allclose(res.value, ref, rtol=RTOL)


def test_posture_dependent_actuation_end_to_end():
    """An Actuation with per-posture alignments: the DesignSpace takes it with the limits free, every convex back
    end solves it (the enumerating ones with each posture's own candidate facets), to the dense LP's optimum."""
    rng = np.random.default_rng(8)
    N = 4
    data = random_data(rng, N, 3, 4)
    B = rng.uniform(-1, 1, (N, 4, 5))
    A = np.concatenate([B, -B], axis=2)
    space = DesignSpace(Actuation(A, limits(10, True)), budget=10.0)
    problem = design_problem(TableArm(data), space, data, Objective("MFE", "w_m", "polytope", "min"))
    assert solvers.fast.supports(problem) is None and solvers.cvxpy_clarabel.supports(problem) is None
    ref, _ = dense_lp(data.J, A, np.ones(10), 10.0)
    for name in ("cutting_plane", "fast", "cvxpy_clarabel"):
        result = optimize_design(TableArm(data), space, data, Objective("MFE", "w_m", "polytope", "min"),
                                 solver=name, evaluate=False)
        np.testing.assert_allclose(result.value, ref, rtol=RTOL, err_msg=name)
    with pytest.raises(ValueDomainError, match="free_alignment needs a constant alignment"):
        DesignSpace(Actuation(A, limits(10, True)), budget=10.0, free_alignment={(0, 0): (-1.0, 1.0)})


def test_seven_joints_small_enough_to_enumerate_matches_fast():
    """7 joints, 14 actuators (C(14, 6) = 3,003 candidates), 10 postures, pull-only antagonist pairs: the same
    optimum as cvxpy + Clarabel's LP over the enumerated candidates."""
    rng = np.random.default_rng(2)
    data = random_data(rng, 10, 3, 7)
    B = rng.uniform(-1, 1, (7, 7))
    space = DesignSpace(Actuation(np.hstack([B, -B]), limits(14, True)), budget=14.0)
    problem = design_problem(TableArm(data), space, data, Objective("MFE", "w_m", "polytope", "min"))
    ref = solvers.solve(problem, "cvxpy")
    sol = cp.solve(problem)
    np.testing.assert_allclose(sol.term_values[0], ref.term_values[0], rtol=RTOL)


# -- (d) musculoskeletal scale -----------------------------------------------------------------------------------------

def support_lp(JT, A, lo, hi, d):
    """max d.f s.t. J^T f = A u, lo <= u <= hi (scipy linprog over (f, u))."""
    n, k = JT.shape
    m = A.shape[1]
    res = linprog(np.concatenate([-d, np.zeros(m)]), A_eq=np.hstack([JT, -A]), b_eq=np.zeros(n),
                  bounds=[(None, None)] * k + list(zip(lo, hi)), method="highs")
    assert res.status == 0
    return -res.fun


def dual_row(JT, A, r, rho, d):
    r"""The row of direction d at the design r by scipy linprog of the dual: min_lam sum_j r_j (rho_j s_j + a_j),
    a >= |s|, s = A^T lam, J lam = d; the row's coefficients (rho_j s_j + |s_j|)."""
    n, m = A.shape
    cost = np.concatenate([A @ (r * rho), r])
    A_ub = np.block([[A.T, -np.eye(m)], [-A.T, -np.eye(m)]])
    res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * m), A_eq=np.hstack([JT.T, np.zeros((JT.shape[1], m))]),
                  b_eq=d, bounds=[(None, None)] * n + [(0, None)] * m, method="highs")
    assert res.status == 0
    s = A.T @ res.x[:n]
    return rho * s + np.abs(s)


@pytest.mark.slow
@pytest.mark.parametrize("pull", [True, False], ids=["pull-only", "symmetric"])
def test_seven_joints_thirty_actuators_fifty_postures(pull):
    rng = np.random.default_rng(2026)
    N, n, m = 50, 7, 30
    data = random_data(rng, N, 3, n)
    A = rng.uniform(-1, 1, (n, m))
    space = DesignSpace(Actuation(A, limits(m, pull)), budget=float(m))
    problem = design_problem(TableArm(data), space, data, Objective("MFE", "w_m", "polytope", "min"))
    assert [s.NAME for s in solvers.select(problem)] == [cp.NAME]
    sol = solvers.solve(problem)
    r, value = sol.half_range, sol.term_values[0]
    assert sol.value - sol.extras["lower_bound"] <= RTOL * sol.value
    rho = space.centre_ratio
    lo, hi = r * (rho - 1), r * (rho + 1)
    # the exact sets of the design (the library's section) and their inradius: the reported value is their minimum
    polys = section_polytopes(data, space.actuation(r))
    np.testing.assert_allclose(np.min(polys.inradius), value, rtol=1e-8)
    # the facets of every posture within 2 % of the value (the active ones at the optimum among them; at most 20 a
    # posture): each a supporting plane by scipy linprog, and its row by the dual LP at the design
    rows, rhs, JT = [], [], np.swapaxes(data.J, 1, 2)
    for p in range(N):
        H = polys[p].halfspaces
        off = H[:, -1] / np.linalg.norm(H[:, :-1], axis=1)
        near = np.flatnonzero(off <= 1.02 * value)
        for i in near[np.argsort(off[near])[:20]]:
            d = H[i, :-1] / np.linalg.norm(H[i, :-1])
            np.testing.assert_allclose(support_lp(JT[p], A, lo, hi, d), off[i], rtol=1e-7)
            rows.append(np.concatenate([-dual_row(JT[p], A, r, rho, d), [1.0]]))
            rhs.append(0.0)
    # an independent LP on these rows (a relaxation: its optimum is at least the true one; with the active rows it
    # is the optimum, by the KKT conditions of the full problem at the design) meets the value
    assert rows
    res = linprog(np.concatenate([np.zeros(m), [-1.0]]), A_ub=np.array(rows), b_ub=rhs,
                  A_eq=np.concatenate([np.ones(m), [0.0]])[None], b_eq=[float(m)],
                  bounds=[(0, None)] * m + [(None, None)], method="highs")
    np.testing.assert_allclose(-res.fun, value, rtol=RTOL)
    # no random perturbation of the split within the budget beats it (checked on the binding postures, whose
    # minimum bounds the worst case from above)
    binding = np.flatnonzero(polys.inradius <= value * (1 + 1e-3))
    sub = PostureData(*(getattr(data, f)[binding] for f in ("q", "qdot", "J", "M", "gravity", "coriolis",
                                                          "jdot_qdot")), data.g_task)
    for _ in range(3):
        r2 = np.maximum(r + rng.normal(scale=0.05, size=m) * r.mean(), 0.0)
        r2 *= m / r2.sum()
        assert np.min(section_polytopes(sub, space.actuation(r2)).inradius) <= value * (1 + 1e-9)
