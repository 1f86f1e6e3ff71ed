"""Arm models: the analytic planar arm against pinocchio and against finite differences, and model validation.

References: pinocchio on the URDFs in ``tests/data`` (written once by ``PlanarArm.to_urdf()``), central finite
differences of the Jacobian and of the mass matrix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulability import ModelError, PinocchioArm, PlanarArm, ShapeError, ValueDomainError

DATA = Path(__file__).parent / "data"
#: (URDF file, lengths, masses) of the arms kept in tests/data.
ARMS = {
    "planar2": ([1.0, 1.0], [1.0, 0.5]),
    "planar3": ([0.8, 0.6, 0.4], [1.2, 0.7, 0.3]),
}
G0 = 9.81


def _pair(name: str, gravity: float) -> tuple[PlanarArm, PinocchioArm]:
    lengths, masses = ARMS[name]
    planar = PlanarArm(lengths, masses, gravity=gravity)
    pino = PinocchioArm.from_urdf(DATA / f"{name}.urdf", "tip", task="planar", gravity=[0.0, -gravity, 0.0])
    return planar, pino


def test_urdf_files_are_what_to_urdf_writes():
    for name, (lengths, masses) in ARMS.items():
        assert (DATA / f"{name}.urdf").read_text() == PlanarArm(lengths, masses).to_urdf()


@pytest.mark.parametrize("name", sorted(ARMS))
@pytest.mark.parametrize("gravity", [0.0, G0])
def test_planar_equals_pinocchio(name, gravity):
    planar, pino = _pair(name, gravity)
    rng = np.random.default_rng(7)
    n = planar.n_joints
    q = rng.uniform(-np.pi, np.pi, (25, n))
    qd = rng.normal(scale=2.0, size=(25, n))
    a = planar.posture_data(q, qd)
    b = pino.posture_data(q, qd)
    assert (planar.n_joints, planar.task_dim) == (pino.n_joints, pino.task_dim) == (n, 2)
    for field in ("J", "M", "gravity", "coriolis", "jdot_qdot", "g_task"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-12, err_msg=field)
    # the per-quantity accessors agree with posture_data, batched and for one posture
    np.testing.assert_allclose(planar.jacobian(q), a.J, rtol=0, atol=0)
    np.testing.assert_allclose(pino.mass_matrix(q[3]), b.M[3], rtol=0, atol=0)
    np.testing.assert_allclose(planar.gravity_torque(q), a.gravity, rtol=0, atol=0)
    np.testing.assert_allclose(pino.coriolis_torque(q[2], qd[2]), b.coriolis[2], rtol=0, atol=0)
    np.testing.assert_allclose(planar.jdot_qdot(q, qd), a.jdot_qdot, rtol=0, atol=0)
    # tip positions: planar (x, y) equals pinocchio's world (x, y), z = 0
    xp = planar.forward_kinematics(q)
    xq = pino.forward_kinematics(q)
    np.testing.assert_allclose(xq[:, :2], xp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(xq[:, 2], 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_jacobian_is_derivative_of_tip_position(name):
    planar, _ = _pair(name, 0.0)
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (10, planar.n_joints))
    h = 1e-6
    J = planar.jacobian(q)
    for j in range(planar.n_joints):
        e = np.zeros(planar.n_joints)
        e[j] = h
        fd = (planar.forward_kinematics(q + e) - planar.forward_kinematics(q - e)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", sorted(ARMS))
@pytest.mark.parametrize("which", ["planar", "pinocchio"])
def test_jdot_qdot_by_central_differences(name, which):
    r"""``Jdot qdot = d/dt J(q + t qdot) qdot`` at t = 0, by central differences (step 1e-5, error O(h^2))."""
    arm = _pair(name, 0.0)[0 if which == "planar" else 1]
    rng = np.random.default_rng(2)
    n = arm.n_joints
    q = rng.uniform(-np.pi, np.pi, (8, n))
    qd = rng.normal(scale=1.5, size=(8, n))
    h = 1e-5
    Jp, Jm = arm.jacobian(q + h * qd), arm.jacobian(q - h * qd)
    fd = np.einsum("nkj,nj->nk", (Jp - Jm) / (2 * h), qd)
    np.testing.assert_allclose(arm.jdot_qdot(q, qd), fd, rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_coriolis_by_finite_differences_of_mass_matrix(name):
    r"""Lagrange: :math:`C(q,\dot q) = \dot M \dot q - \tfrac12 \partial_q(\dot q^T M \dot q)`, both by central
    differences (step 1e-5)."""
    planar, _ = _pair(name, 0.0)
    rng = np.random.default_rng(3)
    n = planar.n_joints
    h = 1e-5
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.normal(scale=1.5, size=n)
        Mdot = (planar.mass_matrix(q + h * qd) - planar.mass_matrix(q - h * qd)) / (2 * h)
        grad = np.empty(n)
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            grad[j] = (qd @ planar.mass_matrix(q + e) @ qd - qd @ planar.mass_matrix(q - e) @ qd) / (2 * h)
        ref = Mdot @ qd - 0.5 * grad
        np.testing.assert_allclose(planar.coriolis_torque(q, qd), ref, rtol=0, atol=1e-8)


def test_gravity_is_gradient_of_potential_energy():
    """G(q) = dV/dq with V = g sum_i m_i y_ci, the links' centres of mass at mid-length (central differences)."""
    lengths, masses = np.array(ARMS["planar3"][0]), np.array(ARMS["planar3"][1])
    arm = PlanarArm(lengths, masses, gravity=G0)

    def potential(q):
        phi = np.cumsum(q)
        joint_y = np.concatenate([[0.0], np.cumsum(lengths * np.sin(phi))[:-1]])
        return G0 * masses @ (joint_y + 0.5 * lengths * np.sin(phi))

    q = np.array([0.3, -1.1, 2.0])
    h = 1e-6
    fd = np.array([(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(arm.gravity_torque(q), fd, rtol=0, atol=1e-7)


def test_mass_matrix_of_two_link_arm_closed_form():
    """The textbook 2-link thin-rod inertia matrix (written out here)."""
    l1, l2, m1, m2 = 1.0, 1.0, 1.0, 0.5
    arm = PlanarArm([l1, l2], [m1, m2])
    q2 = np.linspace(0.1, 3.0, 7)
    q = np.column_stack([np.full_like(q2, 0.4), q2])
    c2 = np.cos(q2)
    m11 = m1 * l1**2 / 3 + m2 * (l1**2 + l2**2 / 3 + l1 * l2 * c2)
    m12 = m2 * (l2**2 / 3 + l1 * l2 * c2 / 2)
    m22 = np.full_like(q2, m2 * l2**2 / 3)
    ref = np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)
    np.testing.assert_allclose(arm.mass_matrix(q), ref, rtol=0, atol=1e-14)


def test_single_link_arm():
    arm = PlanarArm([2.0], [3.0], gravity=G0)
    q = np.array([0.5])
    np.testing.assert_allclose(arm.jacobian(q), [[-2 * np.sin(0.5)], [2 * np.cos(0.5)]], atol=1e-15)
    np.testing.assert_allclose(arm.mass_matrix(q), [[3.0 * 4.0 / 3.0]], atol=1e-14)
    np.testing.assert_allclose(arm.gravity_torque(q), [3.0 * G0 * 1.0 * np.cos(0.5)], atol=1e-13)


# -- validation ---------------------------------------------------------------------------------------------------


def test_planar_arm_validation():
    with pytest.raises(ShapeError, match="lengths must be a non-empty 1-D array"):
        PlanarArm([], [])
    with pytest.raises(ShapeError, match="lengths must be a non-empty 1-D array"):
        PlanarArm([[1.0, 1.0]], [[1.0, 1.0]])
    with pytest.raises(ShapeError, match="masses must have 2 entries"):
        PlanarArm([1.0, 1.0], [1.0])
    with pytest.raises(ValueDomainError, match="lengths must be finite and positive, got 0.0 for link 2"):
        PlanarArm([1.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueDomainError, match="masses must be finite and positive, got nan for link 1"):
        PlanarArm([1.0, 1.0], [np.nan, 1.0])
    with pytest.raises(ValueDomainError, match="masses must be finite and positive, got -1.0"):
        PlanarArm([1.0, 1.0], [1.0, -1.0])
    with pytest.raises(ValueDomainError, match="lengths must be finite and positive, got inf"):
        PlanarArm([np.inf, 1.0], [1.0, 1.0])
    with pytest.raises(ValueDomainError, match="gravity must be finite"):
        PlanarArm([1.0], [1.0], gravity=np.nan)


@pytest.mark.parametrize("which", ["planar", "pinocchio"])
def test_posture_validation(which):
    arm = _pair("planar2", 0.0)[0 if which == "planar" else 1]
    with pytest.raises(ShapeError, match=r"q must have shape \(N, 2\) or \(2,\) for an arm with 2 joints, got \(3,\)"):
        arm.jacobian([0.1, 0.2, 0.3])
    with pytest.raises(ShapeError, match=r"q must have shape \(N, 2\)"):
        arm.mass_matrix(np.zeros((2, 2, 2)))
    with pytest.raises(ValueDomainError, match="q must be finite, got nan at posture 1, joint 0"):
        arm.jacobian([[0.1, 0.2], [np.nan, 0.0]])
    with pytest.raises(ShapeError, match=r"qdot must have shape \(1, 2\) or \(2,\), got \(3,\)"):
        arm.coriolis_torque([0.1, 0.2], [1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match=r"qdot must have shape \(2, 2\) or \(2,\)"):
        arm.posture_data(np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueDomainError, match="qdot must be finite"):
        arm.jdot_qdot([0.1, 0.2], [np.inf, 0.0])


def test_pinocchio_arm_validation(tmp_path):
    model = pin.buildModelFromUrdf(str(DATA / "planar2.urdf"))
    with pytest.raises(ValueDomainError, match=r"task must be one of \['full', 'planar', 'position'\], got 'xy'"):
        PinocchioArm(model, "tip", task="xy")
    with pytest.raises(ModelError, match="tip frame 'hand' is not in the model; frames are"):
        PinocchioArm(model, "hand")
    with pytest.raises(ValueDomainError, match="gravity must be a finite 3-vector"):
        PinocchioArm(model, "tip", gravity=[0.0, -9.81])
    with pytest.raises(ValueDomainError, match="gravity must be a finite 3-vector"):
        PinocchioArm(model, "tip", gravity=[0.0, np.nan, 0.0])
    # a continuous joint has nq = 2 (cos, sin) and nv = 1
    text = (DATA / "planar2.urdf").read_text()
    text = text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    cont = tmp_path / "continuous.urdf"
    cont.write_text(text)
    with pytest.raises(ModelError, match=r"nq == nv\), got nq=3, nv=2"):
        PinocchioArm.from_urdf(cont, "tip")
    # a free-flyer base: nq = 7 + 2, nv = 6 + 2
    ff = pin.buildModelFromUrdf(str(DATA / "planar2.urdf"), pin.JointModelFreeFlyer())
    with pytest.raises(ModelError, match="nq=9, nv=8"):
        PinocchioArm(ff, "tip")
    with pytest.raises(ModelError, match="URDF file not found: .*missing.urdf"):
        PinocchioArm.from_urdf(tmp_path / "missing.urdf", "tip")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match="URDF broken.urdf does not parse"):
        PinocchioArm.from_urdf(broken, "tip")


def test_pinocchio_arm_does_not_change_the_callers_model():
    model = pin.buildModelFromUrdf(str(DATA / "planar2.urdf"))
    before = np.array(model.gravity.linear)
    arm = PinocchioArm(model, "tip", task="position", gravity=[0.0, -G0, 0.0])
    np.testing.assert_array_equal(np.array(model.gravity.linear), before)
    np.testing.assert_allclose(arm.posture_data([0.2, 0.3]).g_task, [0.0, -G0, 0.0])
    assert arm.task_dim == 3 and arm.joint_names == ("joint1", "joint2")
    lo, hi = arm.joint_limits
    np.testing.assert_allclose(lo, [-3.2, -3.2])
    np.testing.assert_allclose(hi, [3.2, 3.2])


@pytest.mark.parametrize("lengths, masses, gravity, words", [
    ([1e-4, 1e4], [1.0, 0.5], 0.0, "at most 1000 times the smallest"),      # DME area 16.9 where it is 11.33
    ([1e200, 1e200], [1.0, 0.5], 0.0, "lengths must lie within"),            # w_v nan
    ([1e-300, 1e-300], [1.0, 0.5], 0.0, "lengths must lie within"),          # LinAlgError inside numpy
    ([1.0, 1.0], [1e300, 1e300], 0.0, "masses must lie within"),             # w_v 0
    ([1.0, 1.0], [1e-300, 1e-300], 0.0, "masses must lie within"),           # w_v nan
    ([1.0, 1.0], [1.0, 1e-5], 0.0, "at most 10000 times the smallest"),
    ([1.0, 1.0], [1.0, 0.5], 1e300, "gravity must be at most"),              # MFE w_v inf
])
def test_a_planar_arm_refuses_magnitudes_it_cannot_represent(lengths, masses, gravity, words):
    """Only finiteness and sign were checked: these arms gave wrong areas, NaN, 0 or a numpy LinAlgError."""
    with pytest.raises(ValueDomainError, match=words) as err:
        PlanarArm(lengths, masses, gravity=gravity)
    assert "\n" not in str(err.value)


def test_a_planar_arm_of_more_links_than_its_dynamics_can_hold_is_refused():
    """A hostile tester's 200-link PlanarArm grew to 12.7 GB in its n^4 dynamics tensors; the cap is refused in one
    line, and an arm at the cap still has a symmetric positive definite mass matrix."""
    from manipulability.arms.planar import MAX_LINKS
    from manipulability.errors import ValueDomainError

    with pytest.raises(ValueDomainError, match=f"at most {MAX_LINKS} links .* got {MAX_LINKS + 1}"):
        PlanarArm(np.ones(MAX_LINKS + 1), np.ones(MAX_LINKS + 1))
    M = PlanarArm(np.ones(MAX_LINKS), np.ones(MAX_LINKS)).posture_data(np.full((1, MAX_LINKS), 0.05)).M[0]
    np.testing.assert_allclose(M, M.T, atol=1e-9 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0
