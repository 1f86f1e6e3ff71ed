r"""Actuator sizing (issue 13) against independent references written from the mathematics.

Every requirement is written here again as *samples*: a sample is one (posture, vertex) pair of a task set or one time
sample of a trajectory, and it asks for actuator forces :math:`u_s` with

.. math::
    E_s u_s = d_{0,s} + \sigma D_s,\qquad \alpha_i L_i \le u_{s,i} \le \beta_i L_i,

where :math:`\alpha, \beta` are the start actuation's box divided by its peak magnitude (pull-only: 0 and 1),
:math:`D_s` the demand (a task set's vertex, a trajectory's torque minus the arm's own gravity) and :math:`\sigma` its
scale (1 as given). For the MFE and trajectories :math:`E_s = A`; for the DME :math:`E_s = J M^{-1} A` and
:math:`d_{0,s} = J M^{-1}(C + G) - \dot J\dot q`. A velocity sample asks for joint velocities with :math:`J\dot q = v`
and :math:`|A^T \dot q| \le V`. An RMS rating adds :math:`\|u_{:,i}\|_2 \le \rho_i \sqrt{T} L_i` per actuator.

The references are one dense program with one variable vector per sample: ``scipy.optimize.linprog`` (HiGHS) when
every constraint is linear, a plain cvxpy model (Clarabel) when an RMS rating makes it a second-order-cone program.
Torques of trajectories are computed here from the posture data, :math:`M\ddot q + C + G + J^T(m_p(J\ddot q +
\dot J\dot q - g) + w)`; minimum-jerk paths are the quintic written here.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog

from manipulability import Actuation, PlanarArm
from manipulability.paper import case1, conventional, paper_arm
from optimize.sizing import (
    TaskSetRequirement,
    TrajectoryRequirement,
    ball_vertices,
    box_vertices,
    size_actuators,
    sizing_margin,
)

REL = 1e-7  # agreement of optimal costs (issue 13)
SHRINK = 0.99  # tightness: one actuator 1 % smaller
FD_STEP = 0.01  # prices: demand scaled by 1 +- 1 %
#: Clarabel settings tried in turn: with its static regularisation on it can stall just short of 1e-9 on these
#: degenerate programs (AlmostSolved, many optimal force distributions), without it it gets there.
CLARABEL_ATTEMPTS = ({"tol": 1e-9, "static_regularization_enable": False}, {"tol": 1e-9},
                     {"tol": 1e-8, "static_regularization_enable": False})


# -- the samples of each requirement, written from the mathematics ---------------------------------------------------
@dataclass
class Block:
    """The samples of one requirement: ``E (S, r, m) u = d0 + scale * D`` per sample (torque kind), or
    ``J (S, k, n) qdot = scale * D`` with ``|A^T qdot| <= V`` (speed kind); ``rho`` the RMS ratios (m,) or None."""

    name: str
    kind: str
    E: np.ndarray
    d0: np.ndarray
    D: np.ndarray
    rho: np.ndarray | None = None


def mfe_block(name, arm, A, q, vertices, payload_mass=0.0):
    """tau = J^T f + G(q) - m_p J^T g at every (posture, vertex), posture-major."""
    data = arm.posture_data(q)
    JT = np.swapaxes(data.J, 1, 2)  # (N, n, k)
    hold = data.gravity - payload_mass * JT @ data.g_task  # (N, n)
    N, K = len(q), len(vertices)
    D = np.einsum("pnk,vk->pvn", JT, vertices).reshape(N * K, -1)
    d0 = np.repeat(hold, K, axis=0)
    return Block(name, "torque", np.broadcast_to(A, (N * K, *A.shape)), d0, D)


def dme_block(name, arm, A, q, qdot, vertices):
    """xdd = J M^-1 (A u - C - G) + Jdot qdot must reach every vertex."""
    data = arm.posture_data(q, qdot)
    JMinv = data.J @ np.linalg.inv(data.M)  # (N, k, n)
    d0 = np.einsum("pkn,pn->pk", JMinv, data.coriolis + data.gravity) - data.jdot_qdot
    N, K = len(q), len(vertices)
    E = np.repeat(JMinv @ A, K, axis=0)
    return Block(name, "torque", E, np.repeat(d0, K, axis=0), np.tile(vertices, (N, 1)))


def speed_block(name, arm, q, vertices):
    """J qdot = v at every (posture, vertex)."""
    J = arm.jacobian(q)
    N, K = len(q), len(vertices)
    return Block(name, "speed", np.repeat(J, K, axis=0), np.zeros((N * K, J.shape[1])), np.tile(vertices, (N, 1)))


def joint_torques(arm, q, qd, qdd, payload_mass=0.0, wrench=None):
    """M qdd + C + G + J^T (m_p (J qdd + Jdot qdot - g) + w), and G."""
    data = arm.posture_data(q, qd)
    tip_force = payload_mass * (np.einsum("tkn,tn->tk", data.J, qdd) + data.jdot_qdot - data.g_task)
    if wrench is not None:
        tip_force = tip_force + wrench
    tau = np.einsum("tij,tj->ti", data.M, qdd) + data.coriolis + data.gravity
    return tau + np.einsum("tkn,tk->tn", data.J, tip_force), data.gravity


def trajectory_block(name, arm, A, q, qd, qdd, payload_mass=0.0, wrench=None, rho=None):
    """Peak (and RMS) of u(t) with A u(t) = tau(t); the demand is tau - G (the arm's own weight does not scale)."""
    tau, G = joint_torques(arm, q, qd, qdd, payload_mass, wrench)
    rho = None if rho is None else np.broadcast_to(np.asarray(rho, float), (A.shape[1],))
    return Block(name, "torque", np.broadcast_to(A, (len(q), *A.shape)), G, tau - G, rho)


def minimum_jerk_path(waypoints, samples_per_segment):
    """Quintic rest-to-rest segments q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5), unit time per segment."""
    q, qd, qdd = [], [], []
    s = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        h = b - a
        q.append(a + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, h))
        qd.append(np.outer(30 * s**2 - 60 * s**3 + 30 * s**4, h))
        qdd.append(np.outer(60 * s - 180 * s**2 + 120 * s**3, h))
    return np.vstack(q), np.vstack(qd), np.vstack(qdd)


def unit_box(start):
    """Each actuator's box divided by its peak magnitude: alpha L <= u <= beta L."""
    peak = np.maximum(np.abs(start.lower), np.abs(start.upper))
    return start.lower / peak, start.upper / peak


# -- the dense linear program (scipy linprog, HiGHS) ------------------------------------------------------------------
def _place(mat, col, ncols):
    mat = sp.coo_matrix(mat)
    return sp.coo_matrix((mat.data, (mat.row, mat.col + col)), shape=(mat.shape[0], ncols))


def lp_reference(blocks, A, box, cost, speed_cost=None, *, mode="cost", limits=None, speed_limits=None,
                 scales=None):
    """One dense LP over every sample's forces (and joint velocities).

    mode "cost": minimise cost @ L (+ speed_cost @ V); returns the optimal cost.
    mode "inflate": L = t * limits, V = t * speed_limits, minimise t (feasible as given iff t <= 1); returns t.
    mode "margin": L, V fixed, demands scaled by a free s, maximise s; returns s.
    """
    n, m = A.shape
    alpha, beta = box
    scales = scales or {}
    speed = any(b.kind == "speed" for b in blocks)
    nV = m if speed else 0
    extra = 1 if mode in ("inflate", "margin") else 0
    cols = m + nV + extra
    offsets = []
    for b in blocks:
        offsets.append(cols)
        cols += b.E.shape[0] * (m if b.kind == "torque" else n)
    eq, beq, ub = [], [], []
    for b, c0 in zip(blocks, offsets):
        S = b.E.shape[0]
        scale = scales.get(b.name, 1.0)
        eq.append(_place(sp.block_diag(list(b.E)), c0, cols))
        if mode == "margin":
            eq[-1] = (eq[-1] + _place(-b.D.reshape(-1, 1), m + nV, cols)).tocoo()
            beq.append(b.d0.ravel())
        else:
            beq.append((b.d0 + scale * b.D).ravel())
        if b.kind == "torque":
            eye = sp.identity(S * m)
            ub.append(_place(eye, c0, cols) + _place(sp.kron(np.ones((S, 1)), sp.diags(-beta)), 0, cols))
            ub.append(_place(-eye, c0, cols) + _place(sp.kron(np.ones((S, 1)), sp.diags(alpha)), 0, cols))
        else:
            AT = sp.block_diag([A.T] * S)
            speeds = sp.kron(np.ones((S, 1)), -sp.identity(m))
            ub.append(_place(AT, c0, cols) + _place(speeds, m, cols))
            ub.append(_place(-AT, c0, cols) + _place(speeds, m, cols))
    c = np.zeros(cols)
    bounds = [(0, None)] * (m + nV) + [(None, None)] * (cols - m - nV)
    if mode == "cost":
        c[:m] = cost
        if speed:
            c[m:m + nV] = speed_cost
    elif mode == "inflate":
        fixed = np.concatenate([limits, speed_limits if speed else []])
        eq.append(_place(sp.hstack([sp.identity(m + nV), -fixed.reshape(-1, 1)]), 0, cols))
        beq.append(np.zeros(m + nV))
        c[m + nV] = 1.0
        bounds[m + nV] = (0, None)
    else:
        fixed = np.concatenate([limits, speed_limits if speed else []])
        bounds[:m + nV] = [(v, v) for v in fixed]
        c[m + nV] = -1.0
        bounds[m + nV] = (0, None)
    res = linprog(c, A_ub=sp.vstack(ub).tocsr(), b_ub=np.zeros(sum(u.shape[0] for u in ub)),
                  A_eq=sp.vstack(eq).tocsr(), b_eq=np.concatenate(beq), bounds=bounds, method="highs",
                  options=dict(primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10))
    assert res.status == 0, f"reference LP ({mode}) failed: {res.message}"
    return res.fun if mode == "cost" else (res.x[m + nV] if mode == "inflate" else -res.fun)


# -- the plain cvxpy model (one variable per sample) for RMS ratings -------------------------------------------------
class SocpReference:
    """The same program in cvxpy with one Variable per sample and the RMS cones; modes "cost" (minimise cost @ L)
    and "inflate" (L = t * limits, minimise t). Demand scales and limits are parameters: built once, solved often."""

    def __init__(self, blocks, A, box, cost, mode):
        m = A.shape[1]
        alpha, beta = box
        self.scales = {b.name: cp.Parameter(nonneg=True, value=1.0) for b in blocks}
        self.limits = cp.Parameter(m, nonneg=True)
        cons = []
        if mode == "inflate":
            t = cp.Variable(nonneg=True)
            L = t * self.limits
        else:
            L = cp.Variable(m, nonneg=True)
        for b in blocks:
            assert b.kind == "torque"
            u = [cp.Variable(m) for _ in range(b.E.shape[0])]
            for s, us in enumerate(u):
                cons += [b.E[s] @ us == b.d0[s] + self.scales[b.name] * b.D[s], us <= cp.multiply(beta, L),
                         us >= cp.multiply(alpha, L)]
            if b.rho is not None:
                U = cp.vstack(u)  # (T, m)
                root_T = np.sqrt(len(u))
                cons += [cp.norm(U[:, i], 2) <= b.rho[i] * root_T * L[i] for i in range(m)]
        self.mode = mode
        self.problem = cp.Problem(cp.Minimize(cost @ L if mode == "cost" else t), cons)

    def __call__(self, *, limits=None, scales=None):
        for name, par in self.scales.items():
            par.value = (scales or {}).get(name, 1.0)
        self.limits.value = np.ones(self.limits.shape) if limits is None else np.asarray(limits, float)
        prob = self.problem
        for attempt in CLARABEL_ATTEMPTS:
            options = dict(attempt)
            tol = options.pop("tol")
            with warnings.catch_warnings():  # "Solution may be inaccurate": the next attempt is tried
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver="CLARABEL", tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, max_iter=500,
                           **options)
            if prob.status == cp.OPTIMAL:
                break
        assert prob.status == cp.OPTIMAL, f"reference SOCP ({self.mode}) ended {prob.status}"
        return prob.value


def reference(case, *, mode="cost", **kw):
    """The case's program through the LP, or the SOCP where a block has an RMS rating (built once per case)."""
    if any(b.rho is not None for b in case.blocks):
        kw.pop("speed_limits", None)
        if mode not in case.socp:
            case.socp[mode] = SocpReference(case.blocks, case.A, case.box, case.cost, mode)
        return case.socp[mode](**kw)
    return lp_reference(case.blocks, case.A, case.box, case.cost, case.speed_cost, mode=mode, **kw)


# -- the problems -------------------------------------------------------------------------------------------------
@dataclass
class Case:
    arm: object
    start: Actuation
    requirements: list
    blocks: list
    cost: np.ndarray
    speed_cost: np.ndarray | None = None
    homogeneous: bool = False  # no gravity, payload weight or velocity bias: the costs scale with the demand
    socp: dict = field(default_factory=dict)  # the cvxpy references, built once

    @property
    def A(self):
        return self.start.alignment

    @property
    def box(self):
        return unit_box(self.start)

    def size(self):
        kw = {} if self.speed_cost is None else {"speed_cost": self.speed_cost}
        return size_actuators(self.arm, self.start, self.requirements, cost=self.cost, **kw)


PAPER_Q = np.column_stack([np.full(71, np.deg2rad(30.0)), np.deg2rad(np.linspace(20.0, 160.0, 71))])
FORCE_BOX = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])  # |Fx|, |Fy| <= 1 N


def paper_case(start):
    arm, A = paper_arm(), start.alignment
    req = TaskSetRequirement("MFE", PAPER_Q, FORCE_BOX, name="force box")
    return Case(arm, start, [req], [mfe_block("force box", arm, A, PAPER_Q, FORCE_BOX)],
                np.ones(start.n_actuators), homogeneous=True)


def three_link_arm(gravity=9.81):
    return PlanarArm([0.4, 0.35, 0.25], [2.0, 1.5, 0.8], gravity=gravity)


def six_actuators():
    """3 mono-articular (symmetric), a pull-only bi-articular (joints 1-2), an asymmetric bi-articular (2-3) and a
    pull-only tri-articular actuator."""
    A = np.array([[1.0, 0.0, 0.0, 0.8, 0.0, 0.6],
                  [0.0, 1.0, 0.0, 0.8, 0.7, 0.6],
                  [0.0, 0.0, 1.0, 0.0, 0.7, 0.6]])
    lower = np.array([-1.0, -1.0, -1.0, 0.0, -0.5, 0.0])
    upper = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 2.0])
    return Actuation(A, (lower, upper), names=("mono1", "mono2", "mono3", "bi12", "bi23", "tri"))


SIX_COST = np.array([1.0, 1.0, 1.0, 0.8, 0.8, 0.7])


def three_link_postures(count, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.5, 1.0, count), rng.uniform(0.3, 2.0, count),
                            rng.uniform(0.3, 1.8, count)])


def gravity_box_case(force_scale=1.0):
    arm, start = three_link_arm(), six_actuators()
    q = three_link_postures(12, seed=4)
    box = force_scale * np.array([[x, y] for x in (-15.0, 15.0) for y in (-10.0, 10.0)])
    req = TaskSetRequirement("MFE", q, box, payload_mass=0.5, name="tip box")
    return Case(arm, start, [req], [mfe_block("tip box", arm, start.alignment, q, box, 0.5)], SIX_COST)


def pick_and_place():
    waypoints = np.array([[0.2, 1.4, 0.6], [0.9, 0.7, 1.1], [0.4, 1.6, 0.3]])
    return minimum_jerk_path(waypoints, 20)  # 40 samples over 2 s (unit time per segment)


def trajectory_case(rho=0.5):
    arm, start = three_link_arm(), six_actuators()
    q, qd, qdd = pick_and_place()
    wrench = np.array([0.0, -2.0])
    req = TrajectoryRequirement(q, qd, qdd, payload_mass=0.3, wrench=wrench, rms_ratio=rho, name="pick")
    blk = trajectory_block("pick", arm, start.alignment, q, qd, qdd, 0.3, wrench, rho)
    return Case(arm, start, [req], [blk], SIX_COST)


def dme_case():
    arm, start = three_link_arm(), six_actuators()
    q = three_link_postures(8, seed=7)
    qdot = np.random.default_rng(8).uniform(-1.0, 1.0, q.shape)
    octagon = 3.0 * np.column_stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)])
    req = TaskSetRequirement("DME", q, octagon, qdot=qdot, name="acceleration")
    return Case(arm, start, [req], [dme_block("acceleration", arm, start.alignment, q, qdot, octagon)], SIX_COST)


def velocity_case():
    """Tip velocities |vx|, |vy| <= 0.5 m/s (speeds sized) together with a force box (limits sized)."""
    arm, start = three_link_arm(gravity=0.0), six_actuators()
    q = three_link_postures(10, seed=11)
    vbox, fbox = 0.5 * FORCE_BOX, 10.0 * FORCE_BOX
    reqs = [TaskSetRequirement("velocity", q, vbox, name="speed"), TaskSetRequirement("MFE", q, fbox, name="force")]
    blocks = [speed_block("speed", arm, q, vbox), mfe_block("force", arm, start.alignment, q, fbox)]
    return Case(arm, start, reqs, blocks, SIX_COST, speed_cost=np.array([0.3, 0.3, 0.3, 0.2, 0.2, 0.1]),
                homogeneous=True)


def combined_case():
    """A task set at postures and an RMS-rated trajectory at once (one set of limits for both)."""
    box_case, traj_case = gravity_box_case(force_scale=0.05), trajectory_case()
    return Case(box_case.arm, box_case.start, box_case.requirements + traj_case.requirements,
                box_case.blocks + traj_case.blocks, SIX_COST)


CASES = {
    "paper-conventional": lambda: paper_case(conventional()),
    "paper-case1": lambda: paper_case(case1()),
    "3link-gravity-payload-box": gravity_box_case,
    "3link-trajectory-peak-rms": trajectory_case,
    "3link-dme-octagon": dme_case,
    "3link-velocity-and-force": velocity_case,
    "3link-box-plus-trajectory": combined_case,
}


@pytest.fixture(scope="module")
def sized():
    """Each case built and sized once for the module (its reference cost computed once too)."""
    cache = {}

    def get(name):
        if name not in cache:
            case = CASES[name]()
            cache[name] = (case, case.size(), reference(case))
        return cache[name]

    return get


# -- the checks ---------------------------------------------------------------------------------------------------
def _speed_limits(case, result):
    return None if case.speed_cost is None else np.asarray(result.speed_limits, float)


def _positive(values, weights):
    values = np.asarray(values, float)
    return [i for i in range(values.size) if values[i] > 1e-6 * values.max() and weights[i] > 0]


@pytest.mark.parametrize("name", list(CASES))
def test_optimal_cost_matches_the_dense_reference(sized, name):
    case, result, ref = sized(name)
    assert result.certificate.kind == "global"
    assert result.cost == pytest.approx(ref, rel=REL)
    total = case.cost @ result.limits
    if case.speed_cost is not None:
        total += case.speed_cost @ result.speed_limits
    assert result.cost == pytest.approx(total, rel=1e-9)
    alpha, beta = case.box
    scale = float(np.max(result.limits))
    np.testing.assert_allclose(result.actuation.lower, alpha * result.limits, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(result.actuation.upper, beta * result.limits, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("name", list(CASES))
def test_sized_design_is_feasible_and_tight(sized, name):
    """Our own program finds forces with the sized limits (inflation t <= 1), and one actuator 1 % smaller needs
    t > 1 (by optimality this holds for every actuator with a positive limit and cost; each must also be named in
    the binding requirements)."""
    case, result, _ = sized(name)
    L, V = np.asarray(result.limits, float), _speed_limits(case, result)
    assert reference(case, mode="inflate", limits=L, speed_limits=V) <= 1 + 1e-7
    binding_actuators = {a for b in result.binding for a in b.actuators}
    assert {b.requirement for b in result.binding} <= set(result.requirement_names)
    for i in _positive(L, case.cost):
        assert case.start.names[i] in binding_actuators, f"{case.start.names[i]} has a limit but binds nowhere"
        small = L.copy()
        small[i] *= SHRINK
        assert reference(case, mode="inflate", limits=small, speed_limits=V) > 1 + 1e-6, case.start.names[i]
    if V is not None:
        for i in _positive(V, case.speed_cost):
            small = V.copy()
            small[i] *= SHRINK
            assert lp_reference(case.blocks, case.A, case.box, case.cost, case.speed_cost, mode="inflate",
                                limits=L, speed_limits=small) > 1 + 1e-6, f"speed of {case.start.names[i]}"


@pytest.mark.parametrize("name", list(CASES))
def test_realising_forces_meet_every_sample(sized, name):
    case, result, _ = sized(name)
    lo, hi = result.actuation.lower, result.actuation.upper
    tol = 1e-6 * float(np.max(result.limits))
    for b in case.blocks:
        if b.kind != "torque":
            continue
        u = np.asarray(result.forces[b.name], float).reshape(b.E.shape[0], -1)
        np.testing.assert_allclose(np.einsum("srm,sm->sr", b.E, u), b.d0 + b.D, rtol=0,
                                   atol=1e-6 * max(1.0, float(np.max(np.abs(b.d0 + b.D)))))
        assert np.all(u >= lo - tol) and np.all(u <= hi + tol)
        if b.rho is not None:
            assert np.all(np.sqrt(np.mean(u**2, axis=0)) <= b.rho * result.limits + tol)


@pytest.mark.parametrize("name", list(CASES))
def test_margin_of_the_sized_design_is_one(sized, name):
    case, result, _ = sized(name)
    assert sizing_margin(case.arm, result.actuation, case.requirements) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("name", [n for n in CASES if n.startswith("paper") or "velocity" in n])
def test_twice_the_limits_meet_twice_the_demand_without_gravity(sized, name):
    case, result, _ = sized(name)
    assert case.homogeneous
    act = result.actuation
    twice = Actuation(act.alignment, (2 * act.lower, 2 * act.upper), names=act.names, allow_zero=True,
                      speed_limits=None if act.speed_limits is None else 2 * act.speed_limits)
    assert sizing_margin(case.arm, twice, case.requirements) == pytest.approx(2.0, abs=1e-6)


@pytest.mark.parametrize("name", ["3link-gravity-payload-box", "3link-dme-octagon"])
def test_margin_under_gravity_matches_the_reference(sized, name):
    """With the arm's weight (and velocity bias) fixed, 1.5x limits do not meet 1.5x the demand: our own LP."""
    case, result, _ = sized(name)
    act = result.actuation
    bigger = Actuation(act.alignment, (1.5 * act.lower, 1.5 * act.upper), names=act.names, allow_zero=True)
    ref = lp_reference(case.blocks, case.A, case.box, case.cost, mode="margin", limits=1.5 * result.limits)
    assert ref > 1.0 and abs(ref - 1.5) > 1e-3  # the fixed terms matter here
    assert sizing_margin(case.arm, bigger, case.requirements) == pytest.approx(ref, rel=1e-6)


@pytest.mark.parametrize("name", ["paper-case1", "3link-gravity-payload-box", "3link-trajectory-peak-rms",
                                  "3link-dme-octagon", "3link-velocity-and-force", "3link-box-plus-trajectory"])
def test_prices_match_finite_differences(sized, name):
    """d cost / d s for each requirement's demand scaled by 1 + s: the optimal cost is convex in s, so the price
    (a subgradient) lies between the backward and forward differences of our reference at s = +-1 %."""
    case, result, ref = sized(name)
    for b in case.blocks:
        up = reference(case, scales={b.name: 1 + FD_STEP})
        down = reference(case, scales={b.name: 1 - FD_STEP})
        price = result.prices[b.name].per_scale
        tol = 1e-6 * ref
        assert (ref - down) / FD_STEP - tol <= price <= (up - ref) / FD_STEP + tol, (b.name, down, ref, up, price)
        if name == "3link-box-plus-trajectory":
            assert up > ref * (1 + 1e-4), f"{b.name} should bind in the combined case"
        if case.homogeneous and len(case.blocks) == 1:
            assert price == pytest.approx(ref, rel=1e-6)  # cost(s) = (1 + s) cost(0)


def test_conventional_paper_arm_has_the_closed_form_cost(sized):
    """A = I: each joint's limit is its largest |J^T f| over postures and the box corners, max_p sum_k |J_kj|."""
    _, result, _ = sized("paper-conventional")
    J = paper_arm().jacobian(PAPER_Q)
    need = np.max(np.sum(np.abs(J), axis=1), axis=0)
    np.testing.assert_allclose(result.limits, need, rtol=REL)


def test_speeds_of_a_square_arm_have_the_closed_form():
    """The paper arm (J square): qdot = J^-1 v, so V_i = max over postures and corners of |a_i^T J^-1 v|; the force
    box is sized alongside and the two parts of the cost add."""
    arm, start = paper_arm(), case1()
    q = PAPER_Q[::5]
    vbox = 0.5 * FORCE_BOX
    reqs = [TaskSetRequirement("velocity", q, vbox, name="speed"), TaskSetRequirement("MFE", q, FORCE_BOX,
                                                                                      name="force")]
    speed_cost = np.array([0.5, 0.5, 0.25])
    result = size_actuators(arm, start, reqs, speed_cost=speed_cost)
    qdot = np.linalg.solve(arm.jacobian(q)[:, None], vbox[None, :, :, None])[..., 0]  # (N, K, n)
    V = np.max(np.abs(qdot @ start.alignment), axis=(0, 1))
    np.testing.assert_allclose(result.speed_limits, V, rtol=REL)
    force_only = lp_reference([mfe_block("force", arm, start.alignment, q, FORCE_BOX)], start.alignment,
                              unit_box(start), np.ones(3))
    assert result.cost == pytest.approx(force_only + speed_cost @ V, rel=REL)
    assert result.certificate.kind == "global"


def test_trajectory_speeds_are_the_peak_actuator_speeds():
    """speed=True: V_i = max_t |a_i^T qdot(t)|; with peak torques only the limits are the LP's."""
    arm, start = three_link_arm(), six_actuators()
    q, qd, qdd = pick_and_place()
    req = TrajectoryRequirement(q, qd, qdd, speed=True, name="pick")
    speed_cost = np.full(6, 0.2)
    result = size_actuators(arm, start, [req], cost=SIX_COST, speed_cost=speed_cost)
    V = np.max(np.abs(qd @ start.alignment), axis=0)
    np.testing.assert_allclose(result.speed_limits, V, rtol=REL, atol=1e-9 * V.max())
    peak = lp_reference([trajectory_block("pick", arm, start.alignment, q, qd, qdd)], start.alignment,
                        unit_box(start), SIX_COST)
    assert result.cost == pytest.approx(peak + speed_cost @ V, rel=REL)


def test_trajectory_torques_are_the_inverse_dynamics():
    """The torques this file sizes for are the arm's inverse dynamics (payload and wrench included)."""
    arm = three_link_arm()
    q, qd, qdd = pick_and_place()
    tau, _ = joint_torques(arm, q, qd, qdd, 0.3, np.array([0.0, -2.0]))
    ours = arm.inverse_dynamics(q, qd, qdd, payload_mass=0.3, wrench=np.array([0.0, -2.0]))
    np.testing.assert_allclose(ours, tau, rtol=0, atol=1e-10 * np.max(np.abs(tau)))


def test_vertex_helpers_give_the_box_corners_and_a_regular_polygon():
    corners = box_vertices([2.0, 3.0])
    assert corners.shape == (4, 2)
    assert {tuple(v) for v in np.asarray(corners).tolist()} == {(2.0, 3.0), (2.0, -3.0), (-2.0, 3.0), (-2.0, -3.0)}
    assert box_vertices([1.0, 1.0, 1.0]).shape == (8, 3)
    poly = np.asarray(ball_vertices(2.0, 2, 12))
    assert poly.shape == (12, 2)
    np.testing.assert_allclose(np.linalg.norm(poly, axis=1), 2.0, rtol=1e-12)
    angles = np.sort(np.mod(np.arctan2(poly[:, 1], poly[:, 0]), 2 * np.pi))
    np.testing.assert_allclose(np.diff(angles), 2 * np.pi / 12, rtol=1e-9)
