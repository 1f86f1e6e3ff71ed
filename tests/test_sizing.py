"""optimize.sizing: behaviour of the API around the exact sizing LP / SOCP (the independent references of its optima
are in tests/test_sizing_refs.py): prices against finite differences, margins against scaled designs, the envelope,
the registry, and refusals of requirements no design can meet."""

import numpy as np
import pytest

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.errors import ValueDomainError
from manipulability.paper import case1, conventional, paper_arm
from optimize import solvers
from optimize.sizing import (
    TaskSetRequirement,
    TrajectoryRequirement,
    ball_vertices,
    box_vertices,
    compare_sizing,
    size_actuators,
    sizing_margin,
    sizing_problem,
)
from optimize.sizing.trajectory import minimum_jerk

PAPER_Q = np.column_stack([np.full(15, np.radians(30)), np.radians(np.linspace(20, 160, 15))])
BOX = TaskSetRequirement("MFE", PAPER_Q, box_vertices([1.0, 1.0]), name="box")
ARM3 = PlanarArm([0.4, 0.35, 0.2], [2.0, 1.5, 0.5], gravity=9.81)
A3 = np.array([[1, 0, 0, 1, 0], [0, 1, 0, 1, 1], [0, 0, 1, 0, 1.0]])
ACT3 = Actuation(A3, np.ones(5), names=["s", "e", "w", "se", "ew"])
TRAJ = minimum_jerk(np.radians([[10, 40, 20], [60, 80, -20], [100, 30, 10]]), [1.0, 0.8], samples=40)


def _scaled(req, s):
    """The same requirement with its demand scaled by s (vertices; a trajectory by its payload-free motion)."""
    return TaskSetRequirement(req.measure, req.postures, s * req.vertices, payload_mass=req.payload_mass,
                              qdot=req.qdot, name=req.name)


def test_price_is_the_derivative_of_the_cost_in_the_demand_scale():
    fixed = TaskSetRequirement("MFE", TRAJ.q[::8], box_vertices([5.0, 5.0]), payload_mass=1.0, name="f")
    res = size_actuators(ARM3, ACT3, fixed)
    h = 1e-4
    up = size_actuators(ARM3, ACT3, _scaled(fixed, 1 + h)).cost
    dn = size_actuators(ARM3, ACT3, _scaled(fixed, 1 - h)).cost
    assert res.prices["f"].per_scale == pytest.approx((up - dn) / (2 * h), rel=1e-4)
    assert res.prices["f"].per_unit == pytest.approx(res.prices["f"].per_scale / (5 * np.sqrt(2)))


def test_margin_of_the_sized_design_is_one_and_grows_with_the_limits_without_gravity():
    res = size_actuators(paper_arm(), case1(), BOX)
    assert sizing_margin(paper_arm(), res.actuation, BOX) == pytest.approx(1.0, abs=1e-6)
    doubled = res.actuation.with_limits(2 * res.limits, allow_zero=True)
    assert sizing_margin(paper_arm(), doubled, BOX) == pytest.approx(2.0, rel=1e-6)


def test_margin_with_gravity_holds_the_arm_weight_fixed():
    req = TaskSetRequirement("MFE", TRAJ.q[::8], box_vertices([5.0, 5.0]), name="f")
    res = size_actuators(ARM3, ACT3, req)
    s = sizing_margin(ARM3, res.actuation.with_limits(1.5 * res.limits, allow_zero=True), req)
    assert s > 1.5  # the weight does not grow with the demand, so 1.5x limits carry more than 1.5x demand
    # and the design sized for that scaled demand costs no more than the 1.5x design
    assert size_actuators(ARM3, ACT3, _scaled(req, s)).cost <= 1.5 * res.cost * (1 + 1e-6)


def test_trajectory_margin_from_the_block_lp_agrees_with_resizing():
    tr = TrajectoryRequirement.from_trajectory(TRAJ, payload_mass=1.0, rms_ratio=0.6, name="t")
    res = size_actuators(ARM3, ACT3, tr)
    assert res.certificate.kind == "global"
    assert sizing_margin(ARM3, res.actuation, tr) == pytest.approx(1.0, abs=1e-6)
    F = res.forces["t"]
    tau = ARM3.inverse_dynamics(TRAJ.q, TRAJ.qdot, TRAJ.qddot, payload_mass=1.0)
    np.testing.assert_allclose(F @ A3.T, tau, atol=1e-6 * np.abs(tau).max())
    rms = np.sqrt(TRAJ.weights() @ F**2)
    assert np.all(rms <= 0.6 * res.limits * (1 + 1e-6) + 1e-9)


def test_envelope_with_given_speeds_shrinks_the_box_and_sized_speeds_are_declined():
    speeds = np.full(5, 3.0)
    act = Actuation(A3, np.ones(5), names=ACT3.names, speed_limits=speeds)
    tr = TrajectoryRequirement.from_trajectory(TRAJ, name="t")
    plain = size_actuators(ARM3, act, tr)
    env = size_actuators(ARM3, act, tr, envelope=True)
    assert env.cost > plain.cost
    F, s = env.forces["t"], np.abs(TRAJ.qdot @ A3)
    assert np.all(np.abs(F) <= env.limits * (1 - s / speeds) * (1 + 1e-6) + 1e-9)
    with pytest.raises(ValueDomainError, match="bilinear"):
        size_actuators(ARM3, ACT3, TrajectoryRequirement.from_trajectory(TRAJ, speed=True), envelope=True,
                       solver="sizing_lp")


def test_envelope_with_sized_speeds_is_feasible_and_beats_every_pinned_speed_lp():
    """Sized speeds with an envelope (bilinear): sizing_ipopt's design meets the envelope, the RMS rating and the
    torques, and costs no more than the exact LP at any speed limits proportional to the required speeds."""
    tr = TrajectoryRequirement.from_trajectory(TRAJ, speed=True, rms_ratio=0.7, name="t")
    speed_cost = np.full(5, 2.0)
    res = size_actuators(ARM3, ACT3, tr, envelope=True, speed_cost=speed_cost)
    assert res.solution.backend == "sizing_ipopt" and res.certificate.kind == "local"
    F, s = res.forces["t"], np.abs(TRAJ.qdot @ A3)
    tau = ARM3.inverse_dynamics(TRAJ.q, TRAJ.qdot, TRAJ.qddot)
    np.testing.assert_allclose(F @ A3.T, tau, atol=1e-6 * np.abs(tau).max())
    built = res.limits > 0
    use = np.abs(F[:, built]) / res.limits[built] + s[:, built] / res.speed_limits[built]
    assert use.max() <= 1 + 1e-6
    tol = 1e-7 * res.limits.max()  # an interior-point zero limit is snapped to 0; its forces are that small
    assert np.all(np.sqrt(TRAJ.weights() @ F**2) <= 0.7 * res.limits * (1 + 1e-6) + tol)
    assert np.all(np.abs(F[:, ~built]) <= tol)
    for kappa in (1.1, 1.5, 2.5, 5.0, 10.0):
        V = kappa * s.max(axis=0)
        pinned = size_actuators(ARM3, ACT3, tr, envelope=True, speed_bounds=(V, V))
        assert res.cost <= pinned.cost + speed_cost @ V + 1e-6 * res.cost


def test_envelope_on_some_actuators_only():
    speeds = np.full(5, 3.0)
    act = Actuation(A3, np.ones(5), names=ACT3.names, speed_limits=speeds)
    tr = TrajectoryRequirement.from_trajectory(TRAJ, name="t")
    some = size_actuators(ARM3, act, tr, envelope=["s", "se"])
    assert size_actuators(ARM3, act, tr).cost <= some.cost <= size_actuators(ARM3, act, tr, envelope=True).cost
    F, s = some.forces["t"], np.abs(TRAJ.qdot @ A3)
    factor = np.where(np.isin(ACT3.names, ["s", "se"]), 1 - s / speeds, 1.0)
    assert np.all(np.abs(F) <= some.limits * factor * (1 + 1e-6) + 1e-9)
    flags = size_actuators(ARM3, act, tr, envelope=[True, False, False, True, False])
    assert flags.cost == pytest.approx(some.cost, rel=1e-9)
    with pytest.raises(ValueDomainError, match="unknown actuator 'knee'"):
        size_actuators(ARM3, act, tr, envelope=["knee"])


def test_velocity_task_set_sizes_speed_limits_exactly_for_a_square_arm():
    arm = paper_arm()
    req = TaskSetRequirement("velocity", PAPER_Q, ball_vertices(0.5, 2, 12))
    res = size_actuators(arm, conventional(), req)
    qd = np.einsum("pij,kj->pki", np.linalg.inv(arm.jacobian(PAPER_Q)), req.vertices)
    np.testing.assert_allclose(res.speed_limits, np.abs(qd).max(axis=(0, 1)), rtol=1e-7)


@pytest.mark.parametrize("k, directions", [(2, 5), (2, 16), (3, 12), (3, 60)])
def test_ball_vertices_contain_holds_the_ball(k, directions):
    """contain=True: every direction's support of the vertices' hull is at least the radius (checked over random
    directions by the support function, the largest projection of a vertex), and equal to it on the hull's facets;
    the default points lie on the sphere."""
    from scipy.spatial import ConvexHull

    v = ball_vertices(2.5, k, directions, contain=True)
    d = np.random.default_rng(k * directions).normal(size=(20000, k))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert (d @ v.T).max(axis=1).min() >= 2.5 * (1 - 1e-12)
    np.testing.assert_allclose(-ConvexHull(v).equations[:, -1].max(), 2.5, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ball_vertices(2.5, k, directions), axis=1), 2.5, rtol=1e-12)


def test_compare_sizing_ranks_the_paper_topologies():
    cmp = compare_sizing(paper_arm(), {"conventional": conventional(), "case1": case1()}, BOX)
    assert cmp.ranking[0] == "case1"
    assert cmp.ratio("conventional", "case1") > 1
    for shares in cmp.contributions.values():
        assert sum(shares.values()) == pytest.approx(1.0)


def test_the_registry_keeps_sizing_and_design_solvers_apart():
    problem = sizing_problem(paper_arm(), case1(), BOX)
    assert [s.NAME for s in solvers.select(problem)] == ["sizing_lp"]
    with pytest.raises(ValueDomainError, match="does not solve a SizingProblem"):
        solvers.select(problem, "fast")


@pytest.mark.parametrize("case, match", [
    ("dme_singular", "singular posture"),
    ("pull_only", "no actuator gives"),
    ("speed_bound", "above its largest allowed speed limit"),
    ("limit_bound", r"no design within the limit bounds \(limit_bounds\)"),
    ("velocity_singular", "singular posture"),
])
def test_requirements_no_design_can_meet_are_refused_naming_where(case, match):
    arm = paper_arm()
    stretched = np.array([[0.3, 0.0]])
    with pytest.raises(ValueDomainError, match=match) as err:
        if case == "dme_singular":
            size_actuators(arm, case1(), TaskSetRequirement("DME", stretched, box_vertices([1.0, 1.0])))
        elif case == "pull_only":
            act = Actuation(np.eye(2), (np.zeros(2), np.ones(2)))
            size_actuators(arm, act, BOX)
        elif case == "speed_bound":
            tr = TrajectoryRequirement.from_trajectory(minimum_jerk(np.radians([[0, 30], [90, 60]]), 0.5), speed=True)
            size_actuators(arm, conventional(), tr, speed_bounds=(np.zeros(2), np.full(2, 0.1)))
        elif case == "limit_bound":
            size_actuators(arm, conventional(), BOX, limit_bounds=(np.zeros(2), np.full(2, 0.5)))
        else:
            size_actuators(arm, conventional(), TaskSetRequirement("velocity", stretched, box_vertices([1.0, 1.0])))
    message = str(err.value)
    assert "\n" not in message and ("posture 0" in message or "sample" in message)


def test_a_task_set_at_200_postures_and_three_trajectories_at_once():
    rng = np.random.default_rng(4)
    postures = np.radians(rng.uniform([0, 20, -60], [120, 140, 60], (200, 3)))
    moves = [minimum_jerk(np.radians(rng.uniform([0, 20, -60], [120, 140, 60], (3, 3))), 0.8, samples=30)
             for _ in range(3)]
    reqs = [TaskSetRequirement("MFE", postures, box_vertices([4.0, 4.0]), payload_mass=0.5, name="box")]
    reqs += [TrajectoryRequirement.from_trajectory(mv, payload_mass=0.5, rms_ratio=r, name=f"move {k}")
             for k, (mv, r) in enumerate(zip(moves, (None, 0.6, 0.8)))]
    res = size_actuators(ARM3, ACT3, reqs)
    assert res.certificate.kind == "global"
    alone = [size_actuators(ARM3, ACT3, r).cost for r in reqs]
    assert res.cost >= max(alone) * (1 - 1e-7)  # meeting all costs at least as much as the dearest alone
    assert sizing_margin(ARM3, res.actuation, reqs) == pytest.approx(1.0, abs=1e-6)
    for k, mv in enumerate(moves):
        tau = ARM3.inverse_dynamics(mv.q, mv.qdot, mv.qddot, payload_mass=0.5)
        np.testing.assert_allclose(res.forces[f"move {k}"] @ A3.T, tau, atol=1e-6 * np.abs(tau).max())


def test_bounds_as_an_array_and_candidates_as_a_list():
    m = ACT3.n_actuators
    req = TaskSetRequirement("MFE", TRAJ.q[::8], box_vertices([5.0, 5.0]), name="f")
    as_pair = size_actuators(ARM3, ACT3, req, limit_bounds=(np.full(m, 0.5), np.full(m, 30.0)))
    as_rows = size_actuators(ARM3, ACT3, req, limit_bounds=np.column_stack([np.full(m, 0.5), np.full(m, 30.0)]))
    assert as_rows.cost == pytest.approx(as_pair.cost, rel=1e-9)
    assert np.all(as_rows.limits >= 0.5)
    cmp = compare_sizing(ARM3, [ACT3, Actuation(np.eye(3), np.ones(3))], req)
    assert set(cmp.results) == {"candidate 1", "candidate 2"}
    with pytest.raises(ValueDomainError, match="speed_limits"):
        sizing_margin(paper_arm(), case1(), TaskSetRequirement("velocity", PAPER_Q, box_vertices([0.1, 0.1])))


def test_tendons_whose_pulls_cannot_combine_into_a_required_torque_are_refused_and_the_others_ranked():
    """Three pull-only tendons on three joints whose moment arms do not span every torque direction positively
    (no positive null vector): a fingertip force box under gravity needs joint torques outside the cone of their
    pulls. The candidate is refused naming a sample that linprog confirms is outside that cone; a fourth tendon
    makes the set positively spanning and that candidate is sized and ranked (the facet row of such a cone has
    coefficients that are rounding zeros, a_i x a_j dotted with a_i, not exact zeros)."""
    from scipy.optimize import linprog

    finger = PlanarArm([0.045, 0.025, 0.02], [0.02, 0.012, 0.008], gravity=9.81)
    cols = {"fdp": [0.010, 0.008, 0.006], "fds": [0.010, 0.008, 0.0], "ext": [-0.008, -0.006, -0.004],
            "intr": [0.004, -0.002, -0.002]}
    three = Actuation(np.array([cols[a] for a in ("fdp", "ext", "intr")]).T, (np.zeros(3), np.full(3, 50.0)))
    four = Actuation(np.array(list(cols.values())).T, (np.zeros(4), np.full(4, 40.0)))
    q = np.radians([[30, 50, 30], [10, 30, 20]])
    req = TaskSetRequirement("MFE", q, box_vertices([5.0, 5.0]), name="pinch")
    with pytest.raises(ValueDomainError, match=r"pinch: no design can meet it: at posture \d .*, vertex \d ") as err:
        size_actuators(finger, three, req)
    import re

    p, v = map(int, re.search(r"posture (\d) .*, vertex (\d) ", str(err.value)).groups())
    data = finger.posture_data(q[p:p + 1])
    tau = data.J[0].T @ req.vertices[v] + data.gravity[0]
    assert linprog(np.ones(3), A_eq=three.alignment, b_eq=tau, bounds=[(0, None)] * 3).status == 2  # infeasible
    both = compare_sizing(finger, {"three": three, "four": four}, req)
    assert both.ranking == ("four",) and "pinch: no design can meet it" in both.infeasible["three"]
    # when no candidate can, each one's reason is given (only the first was)
    other = Actuation(np.array([cols[a] for a in ("fds", "ext", "intr")]).T, (np.zeros(3), np.full(3, 50.0)))
    with pytest.raises(ValueDomainError, match="no candidate meets the requirements: candidate three: pinch: .*; "
                                               "candidate other: pinch: "):
        compare_sizing(finger, {"three": three, "other": other}, req)
    sized = both.results["four"]
    for p in range(2):  # the sized four tendons give every required torque within their limits
        data = finger.posture_data(q[p:p + 1])
        for f in req.vertices:
            tau = data.J[0].T @ f + data.gravity[0]
            res = linprog(np.ones(4), A_eq=four.alignment, b_eq=tau, bounds=list(zip(np.zeros(4), sized.limits)))
            assert res.status == 0


def test_cost_weights_beyond_the_study_files_cap_are_refused():
    """cost=[1e12, 1, 1] made Clarabel report a feasible LP infeasible ("the requirements may together exceed the
    limit bounds", with no bounds); the weights are capped at a study file's 1e6 instead."""
    from manipulability.paper import case1, paper_arm
    from optimize.sizing import TaskSetRequirement, size_actuators

    q = np.radians([[30.0, 60.0], [30.0, 90.0]])
    req = TaskSetRequirement("MFE", q, np.array([[1, 1], [1, -1], [-1, 1], [-1, -1.0]]))
    with pytest.raises(ValueDomainError, match="cost weights must be at most 1e"):
        size_actuators(paper_arm(), case1(), [req], cost=[1e12, 1, 1])
    assert size_actuators(paper_arm(), case1(), [req], cost=[1e6, 1, 1]).status == "optimal"


def test_a_box_of_more_dimensions_than_a_task_is_refused_before_allocating():
    """box_vertices(24 half-widths) tried to allocate 2^24 vertices (3 GiB); a task has at most 6 dimensions."""
    from optimize.sizing.requirements import box_vertices

    assert box_vertices(np.ones(6)).shape == (64, 6)
    with pytest.raises(ValueDomainError, match="at most 6 entries"):
        box_vertices(np.ones(24))


def test_binding_names_only_the_actuators_at_their_limit():
    """Every positive dual (an interior point's residue) named its actuator 'at its limit': sample 4 of this move
    listed five actuators where the elbow's force was 1.2 % of its limit. A peak binding now names the actuators
    whose force reaches their limit there (checked with the realising forces)."""
    req = TrajectoryRequirement.from_trajectory(TRAJ, rms_ratio=0.6, name="move")
    res = size_actuators(ARM3, ACT3, req)
    U, L = res.forces["move"].reshape(-1, 5), res.limits
    peaks = [b for b in res.binding if b.kind == "peak" and b.sample is not None]
    assert peaks
    for b in peaks:
        for a in b.actuators:
            j = ACT3.names.index(a)
            assert abs(U[b.sample, j]) >= L[j] * (1 - 1e-5), (b.sample, a, abs(U[b.sample, j]) / L[j])


def test_a_program_infeasible_within_the_bounds_names_the_requirement_that_alone_cannot_be_met():
    """A designer's 1500 kg payload read "no limits within its bounds meet every requirement at once
    (PrimalInfeasible)", naming neither requirement (an RMS rating: no check before the program). Here a heavy
    trajectory needs, at some sample, more than 15 N m of some actuator whatever the split (an LP of the smallest
    largest |u| with A u = tau per sample), and a small force box does not: the reason names the trajectory, not
    the box."""
    from scipy.optimize import linprog

    heavy = TrajectoryRequirement(TRAJ.q, TRAJ.qdot, TRAJ.qddot, times=TRAJ.times, payload_mass=30.0,
                                  rms_ratio=0.6, name="heavy_carry")
    light = TaskSetRequirement("MFE", TRAJ.q[::20], box_vertices([0.5, 0.5]), name="light_press")
    tau = ARM3.inverse_dynamics(TRAJ.q, TRAJ.qdot, TRAJ.qddot, payload_mass=30.0)
    m = A3.shape[1]

    def smallest_peak(t: np.ndarray) -> float:  # min s s.t. A u = t, |u_i| <= s
        c = np.r_[np.zeros(m), 1.0]
        a_ub = np.block([[np.eye(m), -np.ones((m, 1))], [-np.eye(m), -np.ones((m, 1))]])
        res = linprog(c, A_ub=a_ub, b_ub=np.zeros(2 * m), A_eq=np.c_[A3, np.zeros(3)], b_eq=t,
                      bounds=[(None, None)] * (m + 1), method="highs")
        return float(res.fun)

    assert max(smallest_peak(t) for t in tau) > 15.0
    bounds = (np.zeros(m), np.full(m, 15.0))
    assert size_actuators(ARM3, ACT3, [light], limit_bounds=bounds).cost > 0
    with pytest.raises(ValueDomainError) as err:
        compare_sizing(ARM3, {"five": ACT3}, [light, heavy], limit_bounds=bounds)
    text = str(err.value)
    assert "heavy_carry" in text and "light_press" not in text and "\n" not in text
