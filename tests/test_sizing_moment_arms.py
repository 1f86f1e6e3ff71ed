"""Sizing muscles whose moment arms change with the posture (``Actuation`` with :math:`A(q)`): optima against dense
references written here with one force variable per sample and the alignment of that sample's posture (scipy
linprog for the LPs, a plain cvxpy model for the RMS cone), feasibility and tightness of the sized design, and the
constant model reproducing the constant alignment's result."""

import cvxpy as cp
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.moment_arms import ConstantMomentArms, LineActuators
from optimize.sizing import TaskSetRequirement, TrajectoryRequirement, box_vertices, size_actuators
from optimize.sizing.problem import InfeasibleRequirement
from optimize.sizing.trajectory import minimum_jerk

REL = 1e-7
ARM = PlanarArm([0.3, 0.25], [2.0, 1.2], gravity=9.81)
# six muscles of a planar shoulder and elbow: flexor / extensor pairs, mono-articular and bi-articular
MUSCLES = LineActuators([
    ((0, (-0.05, 0.06)), (1, (0.12, 0.02))),  # shoulder flexor
    ((0, (0.04, -0.07)), (1, (0.12, -0.02))),  # shoulder extensor
    ((1, (0.15, 0.03)), (2, (0.04, 0.015))),  # elbow flexor
    ((1, (0.22, -0.03)), (2, (-0.03, -0.01))),  # elbow extensor (behind the elbow)
    ((0, (-0.04, 0.05)), (2, (0.05, 0.02))),  # bi-articular flexor
    ((0, (0.03, -0.06)), (2, (-0.02, -0.015))),  # bi-articular extensor
], names=["sf", "se", "ef", "ee", "bf", "be"])
M = 6
PULL = (np.zeros(M), np.ones(M))
START = MUSCLES.actuation(ARM, PULL)
POSTURES = np.column_stack([np.radians(np.linspace(10, 80, 9)), np.radians(np.linspace(30, 110, 9))])
COST = np.array([1.0, 1.0, 0.8, 0.8, 1.3, 1.3])


def _trajectory():
    return minimum_jerk(np.radians([[20, 40], [60, 90], [35, 60]]), [0.6, 0.5], samples=25)


def _torque_samples(requirement):
    """(samples (S, n) postures, joint torques (S, n) the muscles must give) of a requirement, from the arm's
    inverse dynamics and the MFE statics written here: tau = J^T f + G(q) (the tip holds f against gravity)."""
    if isinstance(requirement, TrajectoryRequirement):
        tau = ARM.inverse_dynamics(requirement.q, requirement.qdot, requirement.qddot,
                                   payload_mass=requirement.payload_mass)
        return requirement.q, np.atleast_2d(tau)
    q, V = requirement.postures, requirement.vertices
    J = ARM.jacobian(q)
    G = ARM.gravity_torque(q)
    tau = np.einsum("pkn,vk->pvn", J, V) + G[:, None, :]
    return np.repeat(q, V.shape[0], axis=0), tau.reshape(-1, q.shape[1])


def _dense_lp(requirements, cost, limits=None):
    """min cost . L s.t. A(q_s) u_s = tau_s, lo L <= u_s <= hi L at every sample (one u per sample); with
    ``limits`` given, only whether forces exist (the status)."""
    Q, T = zip(*(_torque_samples(r) for r in requirements))
    Q, T = np.concatenate(Q), np.concatenate(T)
    A = MUSCLES.moment_arms(ARM, Q)  # (S, n, m)
    S, n = T.shape
    rows_eq = sp.block_diag([A[s] for s in range(S)])
    A_eq = sp.hstack([sp.csr_matrix((S * n, M)), rows_eq]).tocsr()
    lo, hi = PULL
    eye = sp.identity(S * M, format="csr")
    Lrep = sp.vstack([sp.identity(M, format="csr")] * S)
    A_ub = sp.vstack([sp.hstack([-sp.diags(np.tile(hi, S)) @ Lrep, eye]),
                      sp.hstack([sp.diags(np.tile(lo, S)) @ Lrep, -eye])]).tocsr()
    b_ub = np.zeros(2 * S * M)
    c = np.concatenate([cost, np.zeros(S * M)])
    bounds = [(0, None)] * M + [(None, None)] * (S * M)
    if limits is not None:
        bounds = [(float(v), float(v)) for v in limits] + [(None, None)] * (S * M)
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=T.reshape(-1), bounds=bounds, method="highs")
    return res


def _rms_reference(trajectory, rho):
    """The RMS-rated trajectory as a plain cvxpy model: one force vector per sample."""
    q, tau = _torque_samples(trajectory)
    A = MUSCLES.moment_arms(ARM, q)
    w = trajectory.weights()
    S = q.shape[0]
    L = cp.Variable(M, nonneg=True)
    u = cp.Variable(S * M)  # sample-major: u[s * M + i]
    B = sp.block_diag([A[s] for s in range(S)], format="csr")
    cons = [u >= 0, u <= sp.vstack([sp.identity(M)] * S, format="csr") @ L, B @ u == tau.reshape(-1)]
    pick = [sp.csr_matrix((np.sqrt(w), (np.arange(S), np.arange(S) * M + i)), shape=(S, S * M)) for i in range(M)]
    cons += [cp.norm(pick[i] @ u) <= rho * L[i] for i in range(M)]
    prob = cp.Problem(cp.Minimize(COST @ L), cons)
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    return prob.value


@pytest.fixture(scope="module")
def force_box():
    return TaskSetRequirement("MFE", POSTURES, box_vertices([8.0, 8.0]), name="box")


@pytest.fixture(scope="module")
def carry():
    traj = _trajectory()
    return TrajectoryRequirement.from_trajectory(traj, payload_mass=1.0, name="carry")


def test_start_is_posture_dependent_and_its_moment_arms_change():
    A = START.alignments(POSTURES)
    assert START.posture_dependent
    assert np.ptp(A, axis=0).max() > 1e-3  # the moment arms really vary over the postures


def test_force_box_cost_matches_the_dense_reference(force_box):
    res = size_actuators(ARM, START, [force_box], cost=COST)
    ref = _dense_lp([force_box], COST)
    assert ref.status == 0
    assert res.certificate.kind == "global"
    np.testing.assert_allclose(res.cost, ref.fun, rtol=REL)


def test_trajectory_and_task_set_together_match_the_dense_reference(force_box, carry):
    res = size_actuators(ARM, START, [force_box, carry], cost=COST)
    ref = _dense_lp([force_box, carry], COST)
    np.testing.assert_allclose(res.cost, ref.fun, rtol=REL)


def test_sized_design_is_feasible_and_tight(force_box, carry):
    reqs = [force_box, carry]
    res = size_actuators(ARM, START, reqs, cost=COST)
    L = res.limits
    assert _dense_lp(reqs, COST, limits=L).status == 0  # exactly: the limits cover Clarabel's tolerance
    built = np.flatnonzero(L > 1e-9 * L.max())
    assert built.size
    for i in built:  # every built muscle is needed: 1 % weaker and some sample is out of reach
        weaker = L.copy()
        weaker[i] *= 0.99
        assert _dense_lp(reqs, COST, limits=weaker).status == 2, res.actuation.names[i]


def test_realising_forces_give_the_required_torques_at_every_sample(force_box, carry):
    res = size_actuators(ARM, START, [force_box, carry], cost=COST)
    for req in (force_box, carry):
        q, tau = _torque_samples(req)
        u = res.forces[req.name].reshape(-1, M)
        A = MUSCLES.moment_arms(ARM, q)
        np.testing.assert_allclose(np.einsum("snm,sm->sn", A, u), tau, atol=1e-6 * np.abs(tau).max())
        assert np.all(u >= -1e-9 * res.limits.max()) and np.all(u <= res.limits * (1 + 1e-7) + 1e-9)


@pytest.mark.parametrize("by_torques", [False, True])
def test_rms_rating_matches_a_plain_cvxpy_model(carry, by_torques, monkeypatch):
    if by_torques:  # per-sample forces held to each sample's torques (the form of a wide null space, 40 muscles)
        from optimize.solvers import sizing_lp

        monkeypatch.setattr(sizing_lp, "_by_torques", lambda *a: True)
    rated = TrajectoryRequirement(carry.q, carry.qdot, carry.qddot, payload_mass=1.0, rms_ratio=0.4, name="rated")
    res = size_actuators(ARM, START, [rated], cost=COST)
    np.testing.assert_allclose(res.cost, _rms_reference(rated, 0.4), rtol=1e-6)


def test_sized_speeds_are_the_largest_muscle_shortening_speeds(carry):
    fast = TrajectoryRequirement(carry.q, carry.qdot, carry.qddot, payload_mass=1.0, speed=True, name="fast")
    res = size_actuators(ARM, START, [fast], cost=COST, speed_cost=np.full(M, 0.1))
    A = MUSCLES.moment_arms(ARM, carry.q)
    need = np.max(np.abs(np.einsum("tn,tnm->tm", carry.qdot, A)), axis=0)  # |a_i(q)^T qdot|, -dl/dt
    # the speeds' share of the cost is small (0.1 per rad/s against ~500 N): Clarabel's 1e-8 gap leaves them ~1e-6 off
    np.testing.assert_allclose(res.speed_limits, need, rtol=1e-5)
    assert np.all(res.speed_limits >= need * (1 - 1e-9))


def test_constant_model_reproduces_the_constant_alignment(force_box, carry):
    A0 = MUSCLES.moment_arms(ARM, POSTURES[4])
    fixed = Actuation(A0, PULL, names=MUSCLES.names)
    varying = ConstantMomentArms(A0, names=MUSCLES.names).actuation(ARM, PULL)
    a = size_actuators(ARM, fixed, [force_box, carry], cost=COST)
    b = size_actuators(ARM, varying, [force_box, carry], cost=COST)
    np.testing.assert_allclose(b.cost, a.cost, rtol=REL)  # rows per posture instead of one map: same LP optimum
    np.testing.assert_allclose(b.limits, a.limits, rtol=1e-6, atol=1e-9 * a.limits.max())


def test_sized_actuation_keeps_the_moment_arm_model(force_box):
    res = size_actuators(ARM, START, [force_box], cost=COST)
    act = res.actuation
    assert act.posture_dependent
    np.testing.assert_allclose(act.alignments(POSTURES), START.alignments(POSTURES))
    np.testing.assert_allclose(act.upper, res.limits)


def test_a_push_the_muscles_cannot_give_is_refused_with_the_posture():
    # flexors only: nothing can extend the elbow, so a tip force that needs elbow extension is refused
    flexors = LineActuators([MUSCLES.paths[0], MUSCLES.paths[1], MUSCLES.paths[2], MUSCLES.paths[4]],
                            names=["sf", "se", "ef", "bf"]).actuation(ARM, (np.zeros(4), np.ones(4)))
    req = TaskSetRequirement("MFE", POSTURES, box_vertices([5.0, 5.0]), name="push")
    with pytest.raises(InfeasibleRequirement, match="push: no design can meet it"):
        size_actuators(ARM, flexors, [req])


def test_force_variable_path_matches_the_dense_reference(force_box, carry, monkeypatch):
    # above MAX_FACET_CANDIDATES rows per map, torque requirements take per-sample forces u = A(q)^+ tau + N(q) z
    import optimize.sizing.problem as problem

    monkeypatch.setattr(problem, "MAX_FACET_CANDIDATES", 0)
    built = problem.sizing_problem(ARM, START, [force_box, carry], cost=COST)
    assert not built.facets and len(built.forces) == 2 and all(b.alignment is not None for b in built.forces)
    res = size_actuators(ARM, START, [force_box, carry], cost=COST)
    np.testing.assert_allclose(res.cost, _dense_lp([force_box, carry], COST).fun, rtol=REL)
    from optimize.solvers import sizing_lp

    monkeypatch.setattr(sizing_lp, "_by_torques", lambda *a: True)  # per-sample forces held to the torques
    res = size_actuators(ARM, START, [force_box, carry], cost=COST)
    np.testing.assert_allclose(res.cost, _dense_lp([force_box, carry], COST).fun, rtol=REL)


def test_required_tip_velocities_size_the_muscle_speeds():
    # a square arm: qdot = J^-1 v is unique, so each muscle's speed limit is max |a_i(q)^T J(q)^-1 v| (closed form)
    V = box_vertices([0.5, 0.5])
    req = TaskSetRequirement("velocity", POSTURES, V, name="reach")
    res = size_actuators(ARM, START.with_speed_limits(np.ones(M)), [req], cost=np.zeros(M), speed_cost=np.ones(M))
    qdot = np.linalg.solve(ARM.jacobian(POSTURES)[:, None], V[None, :, :, None])[..., 0]  # (N, K, n)
    speeds = np.einsum("pvn,pnm->pvm", qdot, MUSCLES.moment_arms(ARM, POSTURES))
    np.testing.assert_allclose(res.speed_limits, np.abs(speeds).max(axis=(0, 1)), rtol=1e-6)


def test_mono_articular_muscles_meet_a_ball_at_every_posture_exactly():
    # four mono-articular muscles: parallel generators, the pushes of the ball sit on the facets of the sized set
    # (seen in a study: forces of the sized design could not be recovered when the limits were Clarabel's own)
    mono = LineActuators(MUSCLES.paths[:4], names=MUSCLES.names[:4]).actuation(ARM, (np.zeros(4), np.ones(4)))
    ball = TaskSetRequirement("MFE", POSTURES, np.array([[20 * np.cos(a), 20 * np.sin(a)] for a in
                                                         np.linspace(0, 2 * np.pi, 16, endpoint=False)]),
                              payload_mass=2.0, name="ball")
    res = size_actuators(ARM, mono, [ball])
    q, tau = _torque_samples(ball)
    tau = tau + np.repeat(2.0 * 9.81 * ARM.jacobian(POSTURES)[:, 1, :], 16, axis=0)  # the payload's weight
    A = MUSCLES.moment_arms(ARM, q)[:, :, :4]
    for s in range(q.shape[0]):
        lp = linprog(np.zeros(4), A_eq=A[s], b_eq=tau[s], bounds=[(0.0, float(v)) for v in res.limits],
                     method="highs")
        assert lp.status == 0, s
    assert res.forces["ball"].shape == (POSTURES.shape[0], 16, 4)
