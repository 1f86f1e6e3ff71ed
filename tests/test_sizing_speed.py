"""optimize.solvers.sizing_lp's constraint generation (the box of an RMS-rated trajectory kept at a working set of
samples, the rest compressed into the RMS cones) against an independent dense cvxpy model written here: one force
column per sample, the box at every sample, the RMS over all of them."""

import cvxpy as cp
import numpy as np
import pytest

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from optimize.sizing import TaskSetRequirement, TrajectoryRequirement, box_vertices, size_actuators, sizing_problem
from optimize.sizing.trajectory import minimum_jerk
from optimize.solvers import sizing_lp

ARM = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.5, 0.5], gravity=9.81)


def _actuation(rng) -> Actuation:
    """Three mono-articular actuators and two random multi-articular ones (five actuators, three joints)."""
    A = np.zeros((3, 5))
    A[:, :3] = np.eye(3)
    A[:2, 3] = rng.uniform(0.3, 1.0, 2) * rng.choice([-1, 1], 2)
    A[1:, 4] = rng.uniform(0.3, 1.0, 2) * rng.choice([-1, 1], 2)
    return Actuation(A, np.ones(5), names=["s", "e", "w", "a", "b"])


def _trajectory(rng, samples: int, rms, times: bool) -> TrajectoryRequirement:
    way = np.radians(rng.uniform([0, 20, -60], [120, 140, 60], (4, 3)))
    mv = minimum_jerk(way, list(rng.uniform(0.4, 1.2, 3)), samples=samples)
    t = np.cumsum(rng.uniform(0.5, 1.5, mv.q.shape[0])) if times else None
    return TrajectoryRequirement(mv.q, mv.qdot, mv.qddot, payload_mass=float(rng.uniform(0, 1)), rms_ratio=rms,
                                 times=t, name="move")


def _dense(arm, act: Actuation, req: TrajectoryRequirement, cost: np.ndarray) -> float:
    """min c^T L s.t. A u_s = tau_s, |u_s| <= L at every sample, sqrt(sum_s w_s u_si^2) <= rho_i L_i."""
    tau = arm.inverse_dynamics(req.q, req.qdot, req.qddot, payload_mass=req.payload_mass)
    S, m = tau.shape[0], act.n_actuators
    if req.times is None:
        w = np.full(S, 1.0 / S)
    else:
        dt = np.diff(req.times)
        w = np.zeros(S)
        w[:-1] += dt / 2
        w[1:] += dt / 2
        w /= w.sum()
    L, U = cp.Variable(m, nonneg=True), cp.Variable((S, m))
    cons = [U @ act.alignment.T == tau, U <= np.ones((S, 1)) @ cp.reshape(L, (1, m), order="C"),
            U >= -np.ones((S, 1)) @ cp.reshape(L, (1, m), order="C")]
    if req.rms_ratio is not None:
        rho = np.broadcast_to(np.asarray(req.rms_ratio, dtype=float), (m,))
        cons.append(cp.norm(cp.multiply(np.sqrt(w)[:, None], U), 2, axis=0) <= cp.multiply(rho, L))
    prob = cp.Problem(cp.Minimize(cost @ L), cons)
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status == cp.OPTIMAL
    return float(prob.value)


@pytest.mark.parametrize("seed, rms, times", [(0, 0.5, False), (1, 0.7, True), (2, [0.4, 0.6, 0.5, 0.8, 0.3], False),
                                              (3, None, False), (4, 0.9, True)])
def test_constraint_generation_meets_the_dense_optimum(seed, rms, times):
    rng = np.random.default_rng(seed)
    act, req = _actuation(rng), _trajectory(rng, 60, rms, times)
    cost = rng.uniform(0.5, 2.0, 5)
    res = size_actuators(ARM, act, req, cost=cost)
    assert res.certificate.kind == "global"
    assert res.cost == pytest.approx(_dense(ARM, act, req, cost), rel=1e-7)
    if rms is None:  # a peak-only trajectory is containment rows, no forces to check
        return
    # the realising forces meet every sample's box, the torques and the rating (not only the working set's); an
    # actuator the optimum removes keeps interior-point forces of the solver's tolerance
    U = res.solution.extras["block_forces"][0]
    tau = ARM.inverse_dynamics(req.q, req.qdot, req.qddot, payload_mass=req.payload_mass)
    tol = 1e-7 * res.limits.max()
    assert np.allclose(U @ act.alignment.T, tau, atol=1e-7)
    assert np.all(np.abs(U) <= res.limits + tol)
    assert np.all(np.sqrt(req.weights() @ U**2) <= np.asarray(rms) * res.limits + tol)


@pytest.mark.parametrize("seed, times", [(5, False), (6, True)])
def test_many_actuators_meet_the_dense_optimum(seed, times):
    """24 actuators on 3 joints (a null space of 21): the forces are variables held to the torques, not A^+ tau + N z
    (whose 21 columns in every force made 4.2 million nonzeros for 40 muscles and took minutes)."""
    rng = np.random.default_rng(seed)
    A = rng.uniform(-1, 1, (3, 24)) * (rng.random((3, 24)) < 0.6)
    A[:, :3] += np.eye(3)
    act, req = Actuation(A, np.ones(24)), _trajectory(rng, 40, 0.6, times)
    assert sizing_lp._by_torques(np.linalg.matrix_rank(A), 24, 21)  # the case this test is about
    cost = rng.uniform(0.5, 2.0, 24)
    res = size_actuators(ARM, act, req, cost=cost)
    assert res.cost == pytest.approx(_dense(ARM, act, req, cost), rel=1e-7)
    U = res.solution.extras["block_forces"][0]
    tau = ARM.inverse_dynamics(req.q, req.qdot, req.qddot, payload_mass=req.payload_mass)
    tol = 1e-7 * res.limits.max()
    assert np.allclose(U @ A.T, tau, atol=1e-7 * np.abs(tau).max())
    assert np.all(np.abs(U) <= res.limits + tol)
    assert np.all(np.sqrt(req.weights() @ U**2) <= 0.6 * res.limits + tol)


@pytest.mark.parametrize("seed, rms, times", [(0, 0.5, False), (1, 0.7, True), (3, None, False)])
def test_forces_held_to_the_torques_meet_the_dense_optimum_for_five_actuators(seed, rms, times, monkeypatch):
    """The same model with forces held to the torques where the null-space form would be chosen: one optimum."""
    monkeypatch.setattr(sizing_lp, "_by_torques", lambda *a: True)
    rng = np.random.default_rng(seed)
    act, req = _actuation(rng), _trajectory(rng, 60, rms, times)
    cost = rng.uniform(0.5, 2.0, 5)
    assert size_actuators(ARM, act, req, cost=cost).cost == pytest.approx(_dense(ARM, act, req, cost), rel=1e-7)


def test_working_set_grows_until_the_box_holds_everywhere_and_the_dropped_rows_have_zero_duals():
    rng = np.random.default_rng(7)
    act, req = _actuation(rng), _trajectory(rng, 400, 0.6, False)
    problem = sizing_problem(ARM, act, req)
    sol = sizing_lp.solve(problem)
    kept = sol.extras["working"][0]
    assert 0 < kept.size < req.n_samples / 2
    hi, lo, _ = sol.extras["block_duals"][0]
    dropped = np.setdiff1d(np.arange(req.n_samples), kept)
    assert not np.any(hi[dropped]) and not np.any(lo[dropped])
    assert sol.value == pytest.approx(_dense(ARM, act, req, problem.cost), rel=1e-7)
    # a working set far too small: its relaxation's forces break the box somewhere, and the broken samples are named
    model = sizing_lp.build(problem, working={0: np.arange(2)})
    model.problem.solve(solver="CLARABEL")
    assert isinstance(model.blocks[0], sizing_lp._CompressedBlock)
    assert model.problem.value * problem.scale <= sol.value * (1 + 1e-7)  # a relaxation
    broken = model.blocks[0].broken(model.x.value, sizing_lp.ADD_PER_ROUND)
    U, x = model.blocks[0].forces(1.0), model.x.value
    outside = np.setdiff1d(np.arange(req.n_samples), np.arange(2))
    breaks = outside[np.max(np.abs(U[outside]) - x, axis=1) > 1e-6 * x.max()]
    assert breaks.size and np.all(np.isin(breaks, broken))


def test_a_long_trajectory_keeps_a_small_conic_model():
    rng = np.random.default_rng(5)
    act, req = _actuation(rng), _trajectory(rng, 2000, 0.5, False)  # 6,001 samples
    problem = sizing_problem(ARM, act, req)
    sol = sizing_lp.solve(problem)
    assert sol.certificate.kind == "global"
    small, *_ = sizing_lp.build(problem, working=sol.extras["working"]).problem.get_problem_data(cp.CLARABEL)
    full, *_ = sizing_lp.build(problem).problem.get_problem_data(cp.CLARABEL)
    assert small["A"].shape[0] < full["A"].shape[0] / 5  # the box at a few stretches of samples, the cones small
    assert sol.value == pytest.approx(_dense(ARM, act, req, problem.cost), rel=1e-7)


def test_a_task_set_with_a_long_rated_trajectory_matches_the_full_model():
    rng = np.random.default_rng(6)
    act, req = _actuation(rng), _trajectory(rng, 300, 0.55, True)
    box = TaskSetRequirement("MFE", req.q[::50], box_vertices([3.0, 3.0]), name="box")
    problem = sizing_problem(ARM, act, [req, box])
    fast = sizing_lp.solve(problem)
    assert fast.extras["working"]
    model = sizing_lp.build(problem)  # every sample's box: the model before constraint generation
    model.problem.solve(solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert fast.value == pytest.approx(model.problem.value * problem.scale, rel=1e-7)
    assert fast.extras["prices"] == pytest.approx(-model.sigma_con.dual_value * problem.scale, rel=1e-4, abs=1e-6)


def test_a_crowded_working_set_gives_way_to_the_full_block(monkeypatch):
    rng = np.random.default_rng(8)
    act, req = _actuation(rng), _trajectory(rng, 100, 0.6, True)
    problem = sizing_problem(ARM, act, req)
    monkeypatch.setattr(sizing_lp, "CROWDED", 0.0)  # any added sample crowds the working set
    sol = sizing_lp.solve(problem)
    assert sol.extras["rounds"] >= 2 and not sol.extras["working"]
    assert sol.value == pytest.approx(_dense(ARM, act, req, problem.cost), rel=1e-7)


def test_the_torque_rows_complete_the_null_space_of_an_ill_conditioned_alignment():
    """The rows holding the forces to the torques came from the SVD of A^+ cut at 1e-12 of its largest value
    (1 / sigma_min), so for cond(A) between 1e12 and 1e15 they lost A's strongest direction: with the null space
    (cut on A's own values) they no longer spanned the forces. Both now come from A at one threshold."""
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V, _ = np.linalg.qr(rng.normal(size=(20, 20)))
    A = U @ np.diag([1.0, 1e-6, 1e-13]) @ V[:3]  # cond 1e13
    B, N = sizing_lp._split_basis(A)
    assert B.shape[1] + N.shape[1] == 20
    np.testing.assert_allclose(B.T @ N, 0, atol=1e-12)
    np.testing.assert_allclose(np.hstack([B, N]).T @ np.hstack([B, N]), np.eye(20), atol=1e-12)
