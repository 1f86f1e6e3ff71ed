"""Trajectories for sizing: inverse dynamics (pinocchio's RNEA against the planar analytic model, and the payload and
tip-force terms against pinocchio models that carry the payload as a body and the force as an external force),
minimum-jerk paths (waypoints, rest at waypoints, finite differences, task-space waypoints by IK), and the CSV
format (round trip, and each bad file refused naming its line).

References are independent computations: pinocchio's RNEA with an appended body or with ``fext``, central finite
differences of the sampled positions, forward kinematics, ``numpy.trapezoid``, and CSV text written by the test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulability import PinocchioArm, PlanarArm, ShapeError, ValueDomainError
from optimize.sizing import trajectory as trajectory_module
from optimize.sizing.trajectory import (
    IK_TOLERANCE,
    Trajectory,
    minimum_jerk,
    read_trajectory_csv,
    write_trajectory_csv,
)

ROOT = Path(__file__).resolve().parents[1]
G0 = 9.81
ARMS = {2: ([1.0, 1.0], [1.0, 0.5]), 3: ([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])}


def _pair(n: int, gravity: float = G0) -> tuple[PlanarArm, PinocchioArm]:
    lengths, masses = ARMS[n]
    planar = PlanarArm(lengths, masses, gravity=gravity)
    model = pin.buildModelFromXML(planar.to_urdf())
    return planar, PinocchioArm(model, "tip", task="planar", gravity=[0.0, -gravity, 0.0])


def _path(n: int, samples: int = 40) -> Trajectory:
    rng = np.random.default_rng(n)
    return minimum_jerk(rng.uniform(-2.0, 2.0, (4, n)), [0.6, 0.9, 0.5], samples=samples)


# --- inverse dynamics ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3])
def test_rnea_equals_the_planar_model_along_a_minimum_jerk_path(n):
    planar, pino = _pair(n)
    traj = _path(n)
    rng = np.random.default_rng(10 + n)
    cases = [{}, {"payload_mass": 0.8}, {"wrench": rng.normal(size=2)},
             {"payload_mass": 1.3, "wrench": rng.normal(size=(traj.n_samples, 2))}]
    for kw in cases:
        a = planar.inverse_dynamics(traj.q, traj.qdot, traj.qddot, **kw)
        b = pino.inverse_dynamics(traj.q, traj.qdot, traj.qddot, **kw)
        assert a.shape == b.shape == (traj.n_samples, n)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10, err_msg=str(kw))
        assert np.max(np.abs(a)) > 1.0  # gravity and inertia make the comparison meaningful
    # the bare model is eq. 4 from the posture data, written out here
    data = planar.posture_data(traj.q, traj.qdot)
    tau = np.einsum("nij,nj->ni", data.M, traj.qddot) + data.coriolis + data.gravity
    np.testing.assert_allclose(planar.inverse_dynamics(traj.q, traj.qdot, traj.qddot), tau, rtol=0, atol=1e-12)
    # one sample in, one sample out
    np.testing.assert_allclose(pino.inverse_dynamics(traj.q[7], traj.qdot[7], traj.qddot[7], payload_mass=0.8),
                               pino.inverse_dynamics(traj.q, traj.qdot, traj.qddot, payload_mass=0.8)[7],
                               rtol=0, atol=1e-12)


def _spatial_arm() -> PinocchioArm:
    return PinocchioArm.from_urdf(ROOT / "configs" / "urdf" / "arm3.urdf", "tool", task="position")


def test_payload_is_a_point_mass_at_the_tip():
    """The payload term against pinocchio's RNEA of the model with the payload appended as a body at the tip."""
    mp = 0.9
    for arm in (_pair(3)[1], _spatial_arm()):
        traj = _path(arm.n_joints)
        model = arm.model.copy()
        frame = model.frames[arm.frame_id]
        model.appendBodyToJoint(frame.parentJoint, pin.Inertia(mp, frame.placement.translation, np.zeros((3, 3))),
                                pin.SE3.Identity())
        data = model.createData()
        ref = np.array([pin.rnea(model, data, q, v, a).copy() for q, v, a in zip(traj.q, traj.qdot, traj.qddot)])
        got = arm.inverse_dynamics(traj.q, traj.qdot, traj.qddot, payload_mass=mp)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
        assert np.max(np.abs(got - arm.inverse_dynamics(traj.q, traj.qdot, traj.qddot))) > 1e-2


def test_wrench_is_the_force_the_tip_exerts_on_the_environment():
    """``J^T f`` against pinocchio's RNEA with the reaction ``-f`` applied at the tip as an external force."""
    for arm in (_pair(2)[1], _spatial_arm()):
        traj = _path(arm.n_joints, samples=10)
        k = arm.task_dim
        rng = np.random.default_rng(3)
        f = rng.normal(size=(traj.n_samples, k))
        model, data = arm.model, arm.model.createData()
        frame = model.frames[arm.frame_id]
        ref = np.empty((traj.n_samples, arm.n_joints))
        for i, (q, v, a) in enumerate(zip(traj.q, traj.qdot, traj.qddot)):
            pin.forwardKinematics(model, data, q)
            R = data.oMi[frame.parentJoint].rotation
            force_world = np.zeros(3)
            force_world[arm.rows] = -f[i]  # the environment pushes back on the tip
            local = R.T @ force_world
            fext = [pin.Force.Zero() for _ in range(model.njoints)]
            fext[frame.parentJoint] = pin.Force(local, np.cross(frame.placement.translation, local))
            ref[i] = pin.rnea(model, data, q, v, a, fext)
        got = arm.inverse_dynamics(traj.q, traj.qdot, traj.qddot, wrench=f)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)


def test_inverse_dynamics_refuses_bad_arguments_in_one_line():
    planar, pino = _pair(2)
    q = np.zeros((5, 2))
    cases = [
        (dict(qdot=np.zeros((4, 2))), ShapeError, "qdot must have shape (5, 2)"),
        (dict(qddot=np.zeros(3)), ShapeError, "qddot must have shape (5, 2) or (2,)"),
        (dict(qddot=np.array([[np.nan, 0]] * 5)), ValueDomainError, "rad/s^2"),
        (dict(wrench=np.zeros(3)), ShapeError, "wrench must have shape (5, 2) or (2,)"),
        (dict(wrench=[np.inf, 0.0]), ValueDomainError, "[N]"),
        (dict(payload_mass=-1.0), ValueDomainError, "payload_mass"),
    ]
    for arm in (planar, pino):
        for kw, err, text in cases:
            args = {"qdot": np.zeros((5, 2)), "qddot": np.zeros((5, 2)), **kw}
            with pytest.raises(err) as info:
                arm.inverse_dynamics(q, args.pop("qdot"), args.pop("qddot"), **args)
            assert text in str(info.value) and "\n" not in str(info.value)
    full = PinocchioArm.from_urdf(ROOT / "configs" / "urdf" / "arm3.urdf", "tool", task="full")
    with pytest.raises(ValueDomainError, match="translational task"):
        full.inverse_dynamics(np.zeros(3), None, None, payload_mass=1.0)


# --- minimum jerk -------------------------------------------------------------------------------------------------


def test_minimum_jerk_meets_its_waypoints_at_rest():
    rng = np.random.default_rng(0)
    W, n, samples = 4, 3, 25
    waypoints = rng.uniform(-2.0, 2.0, (W, n))
    durations = np.array([0.5, 1.2, 0.8])
    traj = minimum_jerk(waypoints, durations, samples=samples)
    assert traj.n_samples == samples * (W - 1) + 1
    at = np.arange(W) * samples
    np.testing.assert_array_equal(traj.q[at], waypoints)
    np.testing.assert_array_equal(traj.qdot[at], 0.0)
    np.testing.assert_array_equal(traj.qddot[at], 0.0)
    np.testing.assert_allclose(traj.times[at], np.concatenate([[0.0], np.cumsum(durations)]), rtol=0, atol=1e-15)
    assert np.all(np.diff(traj.times) > 0)
    # halfway through a segment the minimum-jerk profile (symmetric) is at the midpoint, at its peak speed
    mid = at[:-1] + samples // 2 if samples % 2 == 0 else None
    if mid is not None:
        np.testing.assert_allclose(traj.q[mid], 0.5 * (waypoints[:-1] + waypoints[1:]), rtol=0, atol=1e-15)
    # one duration for every segment is the same as repeating it
    a = minimum_jerk(waypoints, 0.7, samples=10)
    b = minimum_jerk(waypoints, [0.7, 0.7, 0.7], samples=10)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.times, b.times)


def test_minimum_jerk_derivatives_match_finite_differences():
    rng = np.random.default_rng(1)
    samples = 400
    traj = minimum_jerk(rng.uniform(-1.0, 1.0, (3, 2)), [0.4, 1.5], samples=samples)
    for s in range(2):  # inside each segment the samples are equally spaced
        sl = slice(s * samples, (s + 1) * samples + 1)
        t, q, qd, qdd = traj.times[sl], traj.q[sl], traj.qdot[sl], traj.qddot[sl]
        h = t[1] - t[0]
        np.testing.assert_allclose(t[2:] - t[:-2], 2 * h, rtol=1e-9)
        scale_v, scale_a = np.max(np.abs(qd)), np.max(np.abs(qdd))
        np.testing.assert_allclose((q[2:] - q[:-2]) / (2 * h), qd[1:-1], rtol=0, atol=1e-4 * scale_v)
        np.testing.assert_allclose((qd[2:] - qd[:-2]) / (2 * h), qdd[1:-1], rtol=0, atol=1e-4 * scale_a)


@pytest.mark.parametrize("n", [2, 3])
def test_task_space_waypoints_are_met_to_the_ik_tolerance(n):
    planar, pino = _pair(n)
    reach = sum(ARMS[n][0])
    waypoints = reach * np.array([[0.6, 0.3], [0.2, 0.7], [-0.3, 0.5], [0.5, -0.2]])
    samples = 15
    for arm in (planar, pino):
        traj = minimum_jerk(waypoints, 0.8, samples=samples, arm=arm, task_space=True, q0=np.full(n, 0.3))
        at = np.arange(len(waypoints)) * samples
        tips = np.atleast_2d(arm.forward_kinematics(traj.q[at]))[:, :2]
        assert np.all(np.linalg.norm(tips - waypoints, axis=1) <= IK_TOLERANCE)
        np.testing.assert_array_equal(traj.qdot[at], 0.0)


def test_minimum_jerk_refuses_an_unreachable_waypoint_and_bad_arguments():
    planar, _ = _pair(2)
    with pytest.raises(ValueDomainError) as info:
        minimum_jerk([[1.0, 0.5], [2.5, 0.0]], 1.0, arm=planar, task_space=True)
    msg = str(info.value)
    assert "waypoint 1" in msg and " m " in msg and "tip error" in msg and "\n" not in msg
    with pytest.raises(ShapeError, match=r"durations must have shape \(2,\)"):
        minimum_jerk(np.zeros((3, 2)), [1.0, 1.0, 1.0])
    with pytest.raises(ValueDomainError, match="segment 1"):
        minimum_jerk(np.zeros((3, 2)), [1.0, 0.0])
    with pytest.raises(ShapeError, match="W >= 2"):
        minimum_jerk(np.zeros((1, 2)), 1.0)
    with pytest.raises(ValueDomainError, match="needs arm"):
        minimum_jerk(np.zeros((2, 2)), 1.0, task_space=True)
    with pytest.raises(ShapeError, match="2 columns"):
        minimum_jerk(np.zeros((2, 3)), 1.0, arm=planar)


# --- weights ------------------------------------------------------------------------------------------------------


def test_weights_are_the_normalised_trapezoid_rule():
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.01, 0.2, 30))
    u = rng.normal(size=30)
    traj = Trajectory(np.zeros((30, 2)), np.zeros((30, 2)), np.zeros((30, 2)), t)
    w = traj.weights()
    assert w.shape == (30,) and np.all(w > 0)
    np.testing.assert_allclose(w.sum(), 1.0, rtol=1e-14)
    np.testing.assert_allclose(w @ u**2, np.trapezoid(u**2, t) / (t[-1] - t[0]), rtol=1e-12)
    untimed = Trajectory(np.zeros((30, 2)), np.zeros((30, 2)), np.zeros((30, 2)))
    np.testing.assert_array_equal(untimed.weights(), np.full(30, 1 / 30))
    with pytest.raises(ValueDomainError, match="increase strictly"):
        Trajectory(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)), [0.0, 0.2, 0.2])


# --- CSV ----------------------------------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    return repr(float(x))


def test_csv_round_trip(tmp_path):
    traj = _path(2, samples=7)
    n = traj.n_joints
    # written here by hand: comments, a blank line, columns in another order than the reader's
    names = ["t"] + [f"qddot{j + 1}" for j in range(n)] + [f"q{j + 1}" for j in range(n)] + \
        [f"qdot{j + 1}" for j in range(n)]
    rows = np.hstack([traj.times[:, None], traj.qddot, traj.q, traj.qdot])
    text = "# a test trajectory\n\n" + " , ".join(names) + "\n" + "\n".join(
        ",".join(_fmt(x) for x in row) + ("\n# a comment between samples" if i == 3 else "")
        for i, row in enumerate(rows)) + "\n"
    path = tmp_path / "hand.csv"
    path.write_text(text)
    got = read_trajectory_csv(path, n)
    for field in ("q", "qdot", "qddot", "times"):
        np.testing.assert_array_equal(getattr(got, field), getattr(traj, field), err_msg=field)
    # the writer's file reads back exactly; without times the samples weigh the same
    out = write_trajectory_csv(tmp_path / "written.csv", traj)
    back = read_trajectory_csv(out, n)
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.times, traj.times)
    with pytest.raises(ValueDomainError, match="exists"):
        write_trajectory_csv(out, traj)
    untimed = write_trajectory_csv(tmp_path / "untimed.csv", Trajectory(traj.q, traj.qdot, traj.qddot))
    assert read_trajectory_csv(untimed, n).times is None


def _good_lines(n: int = 2, T: int = 6) -> list[str]:
    rng = np.random.default_rng(5)
    header = ",".join(["t"] + [f"{p}{j + 1}" for p in ("q", "qdot", "qddot") for j in range(n)])
    rows = [",".join([_fmt(0.1 * i)] + [_fmt(x) for x in rng.normal(size=3 * n)]) for i in range(T)]
    return ["# comment on line 1", header] + rows  # header on line 2, samples on lines 3..


def _bad(tmp_path, lines: list[str]) -> str:
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises((ValueDomainError, ShapeError)) as info:
        read_trajectory_csv(path, 2)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def test_bad_csv_files_name_the_line(tmp_path):
    lines = _good_lines()
    nan = list(lines)
    cells = nan[4].split(",")
    cells[2] = "NaN"
    nan[4] = ",".join(cells)
    msg = _bad(tmp_path, nan)
    assert "line 5" in msg and "q2" in msg and "not finite" in msg and "[rad]" in msg

    ragged = list(lines)
    ragged[5] = ",".join(ragged[5].split(",")[:-1])
    msg = _bad(tmp_path, ragged)
    assert "line 6" in msg and "expected 7 cells" in msg and "got 6" in msg

    missing = [",".join(c for i, c in enumerate(line.split(",")) if i != 4) if not line.startswith("#") else line
               for line in lines]  # drop column qdot2 everywhere
    msg = _bad(tmp_path, missing)
    assert "line 2" in msg and "missing column qdot2" in msg

    decreasing = list(lines)
    cells = decreasing[6].split(",")
    cells[0] = "0.05"
    decreasing[6] = ",".join(cells)
    msg = _bad(tmp_path, decreasing)
    assert "line 7" in msg and "increase strictly" in msg and "line 6" in msg

    text = list(lines)
    cells = text[3].split(",")
    cells[5] = "1.0x"
    text[3] = ",".join(cells)
    msg = _bad(tmp_path, text)
    assert "line 4" in msg and "qddot1" in msg and "not a number" in msg

    assert "unknown column" in _bad(tmp_path, lines[:1] + lines[2:])  # no header: the first sample is not one
    assert "no samples" in _bad(tmp_path, lines[:2])


def test_csv_size_cap(tmp_path, monkeypatch):
    path = tmp_path / "big.csv"
    path.write_text("\n".join(_good_lines(T=50)) + "\n")
    monkeypatch.setattr(trajectory_module, "MAX_CSV_BYTES", 200)
    with pytest.raises(ValueDomainError, match="larger than the limit of 200 bytes"):
        read_trajectory_csv(path, 2)


def test_every_task_space_waypoint_out_of_reach_is_named_at_once():
    """Only the first unreachable waypoint was named, so a file took a round of check per waypoint. The paper arm
    reaches radii up to 2 m: waypoints 1 and 3 (5.1 m and 6 m out) cannot be met, 0 and 2 can."""
    from manipulability.paper import paper_arm

    X = np.array([[1.2, 0.8], [5.0, 1.0], [1.0, 1.0], [0.0, -6.0]])
    with pytest.raises(ValueDomainError, match=r"waypoints 1 \[5\.0, 1\.0\] m .*; 3 \[0\.0, -6\.0\] m .* are not "
                                                r"reached") as err:
        minimum_jerk(X, [1.0, 1.0, 1.0], arm=paper_arm(), task_space=True, q0=np.radians([30, 60]))
    assert "\n" not in str(err.value) and "waypoints 0" not in str(err.value) and "; 2 " not in str(err.value)
