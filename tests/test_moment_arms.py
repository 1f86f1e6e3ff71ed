"""Moment-arm models (``manipulability.moment_arms``): ``A(q) = -dl/dq^T`` against central finite differences of the
model's own lengths, the planar analytic kinematics against pinocchio on the same arm (``PlanarArm.to_urdf``), the
actuator speed against a finite difference in time along a trajectory, the joints a line actuator spans, the constant
model against ``Actuation.alignment``, and the table formats (round trips, CSV text written here, each bad file).

References are independent computations: finite differences of ``length`` (no derivative code involved), pinocchio's
frame placements for the planar arm, and the arrays the test itself writes to the files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulability import Actuation, PinocchioArm, PlanarArm, ShapeError, SingularPostureError, ValueDomainError
from manipulability.errors import ArgumentTypeError
from manipulability.moment_arms import (
    ConstantMomentArms,
    LineActuators,
    MomentArmModel,
    MomentArmTable,
    ViaPointActuators,
)

ROOT = Path(__file__).resolve().parents[1]
ARMS = {2: ([1.0, 1.0], [1.0, 0.5]), 3: ([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])}
STEP = 1e-6  # [rad] central differences
FD_RTOL = 1e-7  # relative to max |A|

# Planar actuators: (body, (x, y)) in link coordinates; link 0 is the base.
PLANAR_LINES = {
    2: [((0, (0.1, 0.05)), (1, (0.3, 0.04))),  # mono-articular, joint 1
        ((1, (0.6, -0.05)), (2, (0.2, -0.03))),  # mono-articular, joint 2
        ((0, (-0.1, 0.1)), (2, (0.2, 0.06)))],  # bi-articular
    3: [((0, (0.1, 0.05)), (1, (0.3, 0.04))),
        ((1, (0.2, -0.05)), (3, (0.1, -0.03))),  # spans joints 2 and 3
        ((0, (-0.1, 0.1)), (3, (0.2, 0.06))),  # spans all three
        ((2, (0.1, 0.04)), (3, (0.15, 0.02)))],
}
PLANAR_VIA = {
    2: [[(0, (0.05, -0.08)), (1, (0.5, -0.06)), (2, (0.25, -0.05))],
        [(0, (0.0, 0.1)), (1, (0.4, 0.07)), (1, (0.9, 0.05)), (2, (0.3, 0.04))]],
    3: [[(0, (0.05, -0.08)), (1, (0.5, -0.06)), (2, (0.25, -0.05)), (3, (0.2, -0.04))],
        [(1, (0.3, 0.07)), (2, (0.1, 0.06)), (3, (0.3, 0.02))]],
}
# arm3.urdf: base (fixed) -> turret (base_yaw) -> upper_arm (shoulder) -> forearm (elbow) -> tool (fixed).
ARM3_LINES = [(("turret", (0.03, 0.02, 0.05)), ("upper_arm", (0.15, 0.01, 0.04))),
              (("upper_arm", (0.3, -0.02, -0.03)), ("forearm", (0.1, 0.01, -0.02))),
              (("turret", (-0.02, 0.03, 0.06)), ("forearm", (0.12, -0.01, 0.03))),
              (("base", (0.05, 0.04, 0.02)), ("upper_arm", (0.1, 0.03, 0.03))),
              (("base", (0.04, -0.05, 0.0)), ("tool", (-0.02, 0.01, 0.01)))]
ARM3_VIA = [[("turret", (0.02, 0.01, 0.04)), ("upper_arm", (0.2, 0.02, 0.05)), ("upper_arm", (0.38, 0.02, 0.04)),
             ("forearm", (0.1, 0.0, 0.03))],
            [("base", (0.0, 0.06, 0.05)), ("turret", (0.0, 0.05, 0.1)), ("forearm", (0.2, 0.01, -0.02))]]


def _planar(n: int) -> PlanarArm:
    return PlanarArm(*ARMS[n])


def _urdf_twin(n: int) -> PinocchioArm:
    return PinocchioArm(pin.buildModelFromXML(_planar(n).to_urdf()), "tip", task="planar")


def _arm3() -> PinocchioArm:
    return PinocchioArm.from_urdf(ROOT / "configs" / "urdf" / "arm3.urdf", "tool", task="position")


def _frame(body: int) -> str:
    return "base" if body == 0 else f"link{body}"


def _to_urdf_paths(paths):
    """The planar paths with link frames of ``to_urdf`` and a z coordinate (pinocchio bodies)."""
    return [[(_frame(b), (x, y, 0.0)) for b, (x, y) in path] for path in paths]


def _postures(n: int, N: int = 12, seed: int = 0, low=-2.0, high=2.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(low, high, (N, n))


def _fd_moment_arms(model: MomentArmModel, arm, Q: np.ndarray) -> np.ndarray:
    """-dl/dq^T by central differences of ``model.length`` (N, n, m)."""
    N, n = Q.shape
    out = np.empty((N, n, model.n_actuators))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = STEP
        out[:, j, :] = -(model.length(arm, Q + dq) - model.length(arm, Q - dq)) / (2 * STEP)
    return out


def _assert_fd(model: MomentArmModel, arm, Q: np.ndarray) -> None:
    A = model.moment_arms(arm, Q)
    assert A.shape == (Q.shape[0], Q.shape[1], model.n_actuators)
    fd = _fd_moment_arms(model, arm, Q)
    scale = np.max(np.abs(A))
    assert scale > 1e-3
    np.testing.assert_allclose(A, fd, rtol=0, atol=FD_RTOL * scale)


def _cases():
    for n in (2, 3):
        yield f"planar{n}-line", _planar(n), LineActuators(PLANAR_LINES[n]), n
        yield f"planar{n}-via", _planar(n), ViaPointActuators(PLANAR_VIA[n]), n
        yield f"urdf{n}-line", _urdf_twin(n), LineActuators(_to_urdf_paths(PLANAR_LINES[n])), n
        yield f"urdf{n}-via", _urdf_twin(n), ViaPointActuators(_to_urdf_paths(PLANAR_VIA[n])), n
    yield "arm3-line", _arm3(), LineActuators(ARM3_LINES), 3
    yield "arm3-via", _arm3(), ViaPointActuators(ARM3_VIA), 3


CASES = list(_cases())


@pytest.mark.parametrize("name, arm, model, n", CASES, ids=[c[0] for c in CASES])
def test_moment_arms_are_finite_differences_of_lengths(name, arm, model, n):
    _assert_fd(model, arm, _postures(n, seed=len(name)))


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("kind", ["line", "via"])
def test_planar_kinematics_match_pinocchio_on_the_same_arm(n, kind):
    paths = PLANAR_LINES[n] if kind == "line" else PLANAR_VIA[n]
    planar = ViaPointActuators(paths)
    urdf = ViaPointActuators(_to_urdf_paths(paths))
    Q = _postures(n, seed=7)
    np.testing.assert_allclose(planar.length(_planar(n), Q), urdf.length(_urdf_twin(n), Q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(planar.moment_arms(_planar(n), Q), urdf.moment_arms(_urdf_twin(n), Q), rtol=0,
                               atol=1e-12)


def test_lengths_are_distances_of_the_attachment_points_pinocchio_places():
    arm = _arm3()
    model = LineActuators(ARM3_LINES)
    Q = _postures(3, N=5, seed=3)
    data = arm.model.createData()
    for i, q in enumerate(Q):
        pin.framesForwardKinematics(arm.model, data, q)
        for k, ((b1, p1), (b2, p2)) in enumerate(ARM3_LINES):
            x1 = data.oMf[arm.model.getFrameId(b1)].act(np.array(p1))
            x2 = data.oMf[arm.model.getFrameId(b2)].act(np.array(p2))
            assert model.length(arm, q)[k] == pytest.approx(np.linalg.norm(x2 - x1), abs=1e-14)
            assert model.length(arm, Q)[i, k] == pytest.approx(np.linalg.norm(x2 - x1), abs=1e-14)


def test_a_line_with_both_ends_on_one_body_has_no_moment_arm():
    arm = _planar(2)
    model = LineActuators([((1, (0.1, 0.0)), (1, (0.5, 0.2)))])
    Q = _postures(2, seed=4)
    np.testing.assert_allclose(model.length(arm, Q), np.hypot(0.4, 0.2), rtol=0, atol=1e-14)
    np.testing.assert_allclose(model.moment_arms(arm, Q), 0.0, rtol=0, atol=1e-15)


def test_one_posture_drops_the_leading_axis():
    arm, model = _planar(3), ViaPointActuators(PLANAR_VIA[3])
    Q = _postures(3, N=4, seed=5)
    assert model.length(arm, Q[1]).shape == (2,)
    assert model.moment_arms(arm, Q[1]).shape == (3, 2)
    np.testing.assert_array_equal(model.moment_arms(arm, Q[1]), model.moment_arms(arm, Q)[1])
    np.testing.assert_array_equal(model.speed(arm, Q[1], [0.1, 0.2, 0.3]), model.speed(arm, Q, [0.1, 0.2, 0.3])[1])


# -- the joints a line spans ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("b1, b2", [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
def test_a_planar_line_turns_exactly_the_joints_between_its_bodies(b1, b2):
    arm = _planar(3)
    model = LineActuators([((b1, (0.11, 0.07)), (b2, (0.23, -0.05)))])
    A = model.moment_arms(arm, _postures(3, seed=b1 + 4 * b2))[:, :, 0]  # (N, n)
    spanned = np.array([b1 < j + 1 <= b2 for j in range(3)])  # joint j+1 moves body b2 but not body b1
    assert np.all(np.abs(A[:, spanned]) > 1e-4)
    np.testing.assert_allclose(A[:, ~spanned], 0.0, rtol=0, atol=1e-12)


def test_a_spatial_line_turns_exactly_the_joints_between_its_bodies():
    arm = _arm3()
    # turret -> forearm: shoulder and elbow; upper_arm -> forearm: elbow; base -> upper_arm: yaw and shoulder.
    spans = {0: (False, True, False), 1: (False, False, True), 2: (False, True, True), 3: (True, True, False),
             4: (True, True, True)}
    A = LineActuators(ARM3_LINES).moment_arms(arm, _postures(3, N=20, seed=11, low=-1.5, high=1.5))
    for i, spanned in spans.items():
        s = np.array(spanned)
        assert np.all(np.abs(A[:, s, i]) > 1e-5), i
        np.testing.assert_allclose(A[:, ~s, i], 0.0, rtol=0, atol=1e-12)


# -- speed ---------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, arm, model, n", [CASES[1], CASES[7], CASES[-1]], ids=[CASES[i][0] for i in (1, 7, -1)])
def test_speed_is_minus_the_time_derivative_of_length(name, arm, model, n):
    t = np.linspace(0.0, 0.5, 11)
    q0, amp, w = np.linspace(0.3, -0.4, n), np.linspace(0.8, 0.5, n), np.linspace(2.0, 3.5, n)

    def q(time):
        return q0 + amp * np.sin(np.outer(time, w))

    qdot = amp * w * np.cos(np.outer(t, w))
    dt = 1e-6
    fd = -(model.length(arm, q(t + dt)) - model.length(arm, q(t - dt))) / (2 * dt)
    v = model.speed(arm, q(t), qdot)
    np.testing.assert_allclose(v, fd, rtol=0, atol=FD_RTOL * np.max(np.abs(v)))
    np.testing.assert_allclose(v, np.einsum("kjm,kj->km", model.moment_arms(arm, q(t)), qdot), rtol=1e-15,
                               atol=1e-15)


# -- constant moment arms ------------------------------------------------------------------------------------------

def test_constant_model_reproduces_the_actuation_alignment_exactly():
    alignment = np.array([[0.05, 0.0, 0.03, -0.02], [0.0, 0.04, 0.025, 0.01]])
    actuation = Actuation(alignment, np.array([10.0, 8.0, 6.0, 4.0]), names=["s", "e", "bi", "x"])
    model = ConstantMomentArms.from_actuation(actuation)
    arm = _planar(2)
    Q = _postures(2, seed=9)
    A = model.moment_arms(arm, Q)
    assert A.shape == (Q.shape[0], 2, 4) and model.names == ("s", "e", "bi", "x") and model.n_actuators == 4
    for Ak in A:
        np.testing.assert_array_equal(Ak, actuation.alignment)
    np.testing.assert_array_equal(model.moment_arms(arm, Q[0]), actuation.alignment)
    _assert_fd(model, arm, Q)
    qdot = _postures(2, seed=10)
    np.testing.assert_allclose(model.speed(arm, Q, qdot), qdot @ actuation.alignment, rtol=1e-15, atol=1e-16)


def test_constant_model_lengths_follow_the_definition():
    A = np.array([[0.05, -0.03], [0.01, 0.04]])
    model = ConstantMomentArms(A, rest_lengths=[0.3, 0.25])
    q = np.array([0.4, -0.2])
    np.testing.assert_allclose(model.length(_planar(2), q), [0.3 - (0.05 * 0.4 - 0.01 * 0.2),
                                                             0.25 - (-0.03 * 0.4 - 0.04 * 0.2)], rtol=1e-15)


# -- tables --------------------------------------------------------------------------------------------------------

def _table_source(N: int = 9):
    arm = _planar(2)
    model = LineActuators(PLANAR_LINES[2], names=["flexor", "extensor", "biarticular"])
    Q = _postures(2, N=N, seed=12)
    return arm, model, Q


def _assert_same_table(a: MomentArmTable, b: MomentArmTable) -> None:
    np.testing.assert_array_equal(a.postures, b.postures)
    np.testing.assert_array_equal(a.table, b.table)
    assert (a.lengths is None) == (b.lengths is None)
    if a.lengths is not None:
        np.testing.assert_array_equal(a.lengths, b.lengths)
    assert a.names == b.names


@pytest.mark.parametrize("fmt", ["npz", "csv"])
def test_table_round_trip_and_lookup(tmp_path, fmt):
    arm, model, Q = _table_source()
    table = MomentArmTable(Q, model.moment_arms(arm, Q), lengths=model.length(arm, Q), names=model.names)
    path = tmp_path / f"arms.{fmt}"
    getattr(table, f"save_{fmt}")(path)
    back = getattr(MomentArmTable, f"from_{fmt}")(path)
    _assert_same_table(table, back)
    order = np.array([4, 0, 8, 4])
    probe = Q[order] + 5e-10  # within the lookup tolerance
    np.testing.assert_array_equal(back.moment_arms(arm, probe), model.moment_arms(arm, Q)[order])
    np.testing.assert_array_equal(back.length(arm, probe), model.length(arm, Q)[order])
    np.testing.assert_allclose(back.speed(arm, Q[order], [0.3, -0.2]), model.speed(arm, Q[order], [0.3, -0.2]),
                               rtol=1e-14, atol=1e-16)
    with pytest.raises(ValueDomainError, match=r"posture 1 \(q = .* rad\) is not in .*arms\.\w+ .*not interpolated"):
        back.moment_arms(arm, np.stack([Q[0], Q[0] + 1e-3]))


def test_table_without_lengths_refuses_lengths(tmp_path):
    arm, model, Q = _table_source()
    table = MomentArmTable(Q, model.moment_arms(arm, Q))
    table.save_npz(tmp_path / "a.npz")
    back = MomentArmTable.from_npz(tmp_path / "a.npz")
    assert back.lengths is None and back.names == ("a1", "a2", "a3")
    with pytest.raises(ValueDomainError, match="has no actuator lengths"):
        back.length(arm, Q)


def test_csv_text_written_here_is_read_as_written(tmp_path):
    text = ("# two joints, two actuators\n"
            "\n"
            "q2,q1,A1:biceps,A2:biceps,A2:triceps,A1:triceps,l:triceps,l:biceps\n"
            "0.5,0.0,0.03,0.02,-0.025,-0.03,0.28,0.31\n"
            "  # a comment between rows\n"
            "1.0,0.25,0.031,0.021,-0.026,-0.029,0.27,0.30\n")
    path = tmp_path / "arms.csv"
    path.write_text(text)
    table = MomentArmTable.from_csv(path)
    assert table.names == ("biceps", "triceps")
    np.testing.assert_array_equal(table.postures, [[0.0, 0.5], [0.25, 1.0]])
    np.testing.assert_array_equal(table.table, [[[0.03, -0.03], [0.02, -0.025]], [[0.031, -0.029], [0.021, -0.026]]])
    np.testing.assert_array_equal(table.lengths, [[0.31, 0.28], [0.30, 0.27]])
    np.testing.assert_array_equal(table.moment_arms(_planar(2), [0.25, 1.0]), table.table[1])


def test_one_joint_table_interpolates_linearly_on_request():
    arm = PlanarArm([0.5], [1.0])
    model = LineActuators([((0, (0.05, 0.1)), (1, (0.3, 0.02)))])
    grid = np.linspace(-1.0, 1.0, 5)[:, None]
    table = MomentArmTable(grid[::-1], model.moment_arms(arm, grid[::-1]), lengths=model.length(arm, grid[::-1]),
                           interpolate=True)
    mid = (grid[1:] + grid[:-1]) / 2
    A = model.moment_arms(arm, grid)
    np.testing.assert_allclose(table.moment_arms(arm, mid), (A[1:] + A[:-1]) / 2, rtol=1e-14)
    np.testing.assert_allclose(table.moment_arms(arm, grid), A, rtol=1e-14)
    l = model.length(arm, grid)
    np.testing.assert_allclose(table.length(arm, mid), (l[1:] + l[:-1]) / 2, rtol=1e-14)
    with pytest.raises(ValueDomainError,
                       match=r"posture 0 \(q = 1.5 rad\) is outside the range \[-1, 1\] rad .*\(no extrapolation\)"):
        table.moment_arms(arm, [1.5])
    with pytest.raises(ValueDomainError, match="1-joint tables only"):
        MomentArmTable(_postures(2, N=3), np.zeros((3, 2, 1)), interpolate=True)


def _npz(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


GOOD_Q = np.array([[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]])
GOOD_A = np.arange(12.0).reshape(3, 2, 2) / 100


@pytest.mark.parametrize("arrays, error, message", [
    ({"moment_arms": GOOD_A}, ShapeError, r"missing key 'postures'"),
    ({"postures": GOOD_Q}, ShapeError, r"missing key 'moment_arms'"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A[:, :1]}, ShapeError, r"moment_arms must have shape \(3, 2, m\)"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A[0]}, ShapeError, r"moment_arms must be a 3-D array"),
    ({"postures": np.where(GOOD_Q == 0.3, np.nan, GOOD_Q), "moment_arms": GOOD_A}, ValueDomainError,
     r"postures must be finite, got nan at index \(1, 1\)"),
    ({"postures": GOOD_Q, "moment_arms": np.where(GOOD_A == 0.05, np.inf, GOOD_A)}, ValueDomainError,
     r"moment_arms must be finite"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A, "lengths": np.ones((3, 3))}, ShapeError,
     r"lengths must be a \(3, 2\) array"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A, "names": np.array([1, 2])}, ShapeError,
     r"key 'names' must be a 1-D array of strings"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A, "names": np.array(["a", "a"])}, ValueDomainError,
     r"unique, got 'a' twice"),
    ({"postures": GOOD_Q, "moment_arms": GOOD_A, "radii": GOOD_Q}, ValueDomainError, r"unknown key 'radii'"),
    ({"postures": np.array([[0.0, 0.1], [0.2, 0.3], [0.0, 0.1 + 1e-12]]), "moment_arms": GOOD_A}, ValueDomainError,
     r"postures 0 and 2 are the same posture"),
    ({"postures": GOOD_Q, "moment_arms": np.array([{"a": 1}] * 12, dtype=object).reshape(3, 2, 2)},
     ValueDomainError, r"not a plain NPZ file"),
])
def test_bad_npz_tables_are_refused_in_one_line(tmp_path, arrays, error, message):
    path = _npz(tmp_path / "bad.npz", **arrays)
    with pytest.raises(error, match=message) as info:
        MomentArmTable.from_npz(path)
    assert "\n" not in str(info.value) and "bad.npz" in str(info.value)


HEADER = "q1,q2,A1:f,A2:f,l:f"


@pytest.mark.parametrize("text, error, message", [
    (f"{HEADER}\n0,0.1,0.03,0.02,0.3\n0.2,0.3,0.03,0.02\n", ShapeError, r"line 3: expected 5 cells .*got 4"),
    (f"{HEADER}\n0,0.1,0.03,0.02,0.3,9\n", ShapeError, r"line 2: expected 5 cells .*got 6"),
    (f"# c\n{HEADER}\n0,0.1,nan,0.02,0.3\n", ValueDomainError, r"line 3: column 'A1:f' must be finite, got nan"),
    (f"{HEADER}\n0,0.1,0.03,abc,0.3\n", ValueDomainError, r"line 2: column 'A2:f' must be a number, got 'abc'"),
    ("q1,q2,A1:f,l:f\n0,0.1,0.03,0.3\n", ValueDomainError, r"line 1: missing column 'A2:f'"),
    ("q1,A1:f,A2:f\n0,0.03,0.02\n", ValueDomainError, r"line 1: a moment-arm column for joint 2 .* q1 \.\. q1 only"),
    ("q1,q3,A1:f,A2:f\n0,0.1,0.03,0.02\n", ValueDomainError, r"line 1: missing column 'q2'"),
    ("q1,q2,A1:f,A2:f,A1:f\n0,0.1,0.03,0.02,0.1\n", ValueDomainError, r"line 1: column 'A1:f' appears twice"),
    ("q1,q2,A1:f,A2:f,torque\n0,0.1,0.03,0.02,1\n", ValueDomainError, r"line 1: unknown column 'torque'"),
    ("q1,q2\n0,0.1\n", ValueDomainError, r"line 1: no moment-arm columns"),
    ("q1,q2,A1:f,A2:f,A1:g,A2:g,l:f\n0,0.1,0.03,0.02,0.1,0.1,0.3\n", ValueDomainError,
     r"line 1: missing column 'l:g'"),
    ("q1,q2,A1:f,A2:f,l:h\n0,0.1,0.03,0.02,0.3\n", ValueDomainError, r"length column 'l:h' names no actuator"),
    ("# only comments\n\n", ShapeError, r"has no header line"),
    (f"{HEADER}\n", ShapeError, r"has a header \(line 1\) but no postures"),
    (f"{HEADER}\n0,0.1,0.03,0.02,0.3\n0,0.1,0.03,0.02,0.3\n", ValueDomainError, r"postures 0 and 1 are the same"),
])
def test_bad_csv_tables_are_refused_in_one_line(tmp_path, text, error, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(error, match=message) as info:
        MomentArmTable.from_csv(path)
    assert "\n" not in str(info.value) and "bad.csv" in str(info.value)


def test_missing_and_non_utf8_table_files_are_refused(tmp_path):
    with pytest.raises(ValueDomainError, match="does not exist"):
        MomentArmTable.from_csv(tmp_path / "none.csv")
    (tmp_path / "latin.csv").write_bytes(b"q1,A1:\xe9\n0,1\n")
    with pytest.raises(ValueDomainError, match="not UTF-8 text"):
        MomentArmTable.from_csv(tmp_path / "latin.csv")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueDomainError, match="junk.npz"):
        MomentArmTable.from_npz(tmp_path / "junk.npz")


def test_repeated_postures_are_found_when_not_neighbours_in_sorted_order():
    q = np.array([[0.0, 5.0], [1e-12, 0.0], [2e-12, 5.0], [1.0, 1.0]])
    with pytest.raises(ValueDomainError, match=r"postures 0 and 2 are the same posture"):
        MomentArmTable(q, np.ones((4, 2, 1)))
    MomentArmTable(q[[0, 1, 3]], np.ones((3, 2, 1)))  # distinct


def test_table_refuses_an_arm_with_other_joints():
    table = MomentArmTable(GOOD_Q, GOOD_A)
    with pytest.raises(ShapeError, match="postures of 2 joints but the arm has 3"):
        table.moment_arms(_planar(3), [0.0, 0.1, 0.2])


# -- validation ----------------------------------------------------------------------------------------------------

def test_attachment_errors_name_the_actuator_and_point():
    with pytest.raises(ValueDomainError, match=r"actuator 'a1', point 2: body must be a link index 0 \(base\) \.\. 2"):
        LineActuators([((0, (0.1, 0.0)), (3, (0.1, 0.0)))]).moment_arms(_planar(2), [0.1, 0.2])
    with pytest.raises(ShapeError, match=r"planar arm's point has 2 coordinates \(x, y\) \[m\]"):
        LineActuators([((0, (0.1, 0.0, 0.0)), (1, (0.1, 0.0)))]).length(_planar(2), [0.1, 0.2])
    with pytest.raises(ValueDomainError, match=r"actuator 'm', point 1: body must be a frame of the model, got 'hand'"):
        LineActuators([(("hand", (0.0, 0.0, 0.0)), ("forearm", (0.1, 0.0, 0.0)))], names=["m"]).length(
            _arm3(), [0.1, 0.2, 0.3])
    with pytest.raises(ShapeError, match=r"at least 2 \(body, point\) pairs"):
        ViaPointActuators([[(0, (0.1, 0.0))]])
    with pytest.raises(ShapeError, match=r"actuator 1, point 2: point must have 2 \(planar\) or 3"):
        ViaPointActuators([[(0, (0.1, 0.0)), (1, (0.1,))]])
    with pytest.raises(ArgumentTypeError, match="body must be a link index"):
        ViaPointActuators([[(0, (0.1, 0.0)), (1.5, (0.1, 0.0))]])
    with pytest.raises(ValueDomainError, match="finite"):
        ViaPointActuators([[(0, (0.1, np.nan)), (1, (0.1, 0.0))]])
    with pytest.raises(ShapeError, match=r"names must be 2 non-empty strings"):
        LineActuators(PLANAR_LINES[2][:2], names=["a"])


def test_a_segment_of_zero_length_is_a_singular_posture():
    model = LineActuators([((0, (1.0, 0.0)), (2, (0.0, 0.0)))])  # link 2's origin passes through (1, 0)
    arm = _planar(2)
    with pytest.raises(SingularPostureError, match=r"actuator 'a1': segment 1 .* at posture 1 \(q = \[0.0, 0.5\]"):
        model.moment_arms(arm, [[0.5, 0.0], [0.0, 0.5]])
    assert model.length(arm, [0.0, 0.5]) == pytest.approx(0.0, abs=1e-15)


def test_constant_model_validation():
    with pytest.raises(ShapeError, match="alignment has 2 rows .* the arm has 3 joints"):
        ConstantMomentArms(np.eye(2)).moment_arms(_planar(3), [0.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"rest_lengths must be a \(2,\) array"):
        ConstantMomentArms(np.eye(2), rest_lengths=[1.0])
    with pytest.raises(ShapeError, match=r"alignment must be a 2-D array of moment arms \[m\]"):
        ConstantMomentArms([1.0, 2.0])
    with pytest.raises(ArgumentTypeError, match="arm must be a manipulability Arm"):
        ConstantMomentArms(np.eye(2)).moment_arms("arm", [0.0, 0.0])
    with pytest.raises(ShapeError, match=r"qdot must have shape \(1, 2\)"):
        ConstantMomentArms(np.eye(2)).speed(_planar(2), [0.0, 0.0], [1.0, 2.0, 3.0])
