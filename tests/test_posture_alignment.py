"""Posture-dependent alignment ``A(q)`` (issue 14, part 1) in ``Actuation`` and every analysis path.

References are independent of the per-posture machinery under test: the constant ``Actuation`` of today (the
constant model and an (N, n, m) stack of the same matrix must reproduce it exactly), a constant
``Actuation(model.moment_arms(arm, q_i), ...)`` built by hand at each single posture, and a scipy ``linprog`` written
here for the support of the static force set, :math:`\\max d\\cdot F` s.t. :math:`J^T F = A(q)u - G(q)`,
:math:`u_{lo} \\le u \\le u_{hi}`.
"""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability import Actuation, PinocchioArm, PlanarArm
from manipulability.ellipsoids import ellipsoid_indices, ellipsoids_from_data
from manipulability.errors import (
    PostureDependentError,
    ProtrusionWarning,
    ShapeError,
    UnactuatedJointError,
    ValueDomainError,
)
from manipulability.faults import single_failures
from manipulability.fidelity import fidelity
from manipulability.moment_arms import ConstantMomentArms, LineActuators, MomentArmTable
from manipulability.output_maps import image_generators
from manipulability.paper import PAPER_PAYLOAD_MASS, case1, case2, paper_arm, paper_sweep
from manipulability.polytopes import capability_halfspaces, capability_polytope, polytopes_from_data
from manipulability.section import section_polytopes

ROOT = Path(__file__).resolve().parents[1]
MEASURES = ("MFE", "DME", "IME", "velocity")

# Six line actuators of a planar 2-link arm (body 0 = base; (x, y) in link coordinates): antagonistic pairs at each
# joint and a bi-articular pair, so that pull-only forces span the joint torques.
PLANAR_LINES = [((0, (0.1, 0.06)), (1, (0.3, 0.04))), ((0, (0.1, -0.06)), (1, (0.3, -0.04))),
                ((1, (0.6, 0.05)), (2, (0.2, 0.03))), ((1, (0.6, -0.05)), (2, (0.2, -0.03))),
                ((0, (-0.1, 0.1)), (2, (0.2, 0.06))), ((0, (-0.1, -0.1)), (2, (0.2, -0.06)))]
# Six line actuators on tests/data/planar3.urdf (frames base, link1..3; the plane is z = 0).
URDF_LINES = [(("base", (0.05, 0.06, 0.0)), ("link1", (0.2, 0.04, 0.0))),
              (("base", (0.05, -0.06, 0.0)), ("link1", (0.2, -0.04, 0.0))),
              (("link1", (0.3, 0.05, 0.0)), ("link2", (0.15, 0.03, 0.0))),
              (("link1", (0.3, -0.05, 0.0)), ("link3", (0.1, -0.03, 0.0))),
              (("link2", (0.2, 0.05, 0.0)), ("link3", (0.1, 0.03, 0.0))),
              (("link2", (0.2, -0.05, 0.0)), ("link3", (0.15, -0.02, 0.0)))]
FORCE = np.array([400.0, 380.0, 300.0, 320.0, 250.0, 260.0])  # [N], pull-only 0 <= u <= F


def _kw(measure: str) -> dict:
    return {"payload_mass": PAPER_PAYLOAD_MASS} if measure == "IME" else {}


def _three_link():
    arm = PlanarArm([0.8, 0.6, 0.4], [1.2, 0.7, 0.3])
    A = np.array([[1.0, 0.0, 0.0, 0.6, 0.0], [0.0, 1.0, 0.0, 0.6, 0.5], [0.0, 0.0, 1.0, 0.0, 0.5]])
    act = Actuation(A, ([-1.0, -2.0, -1.0, -0.5, -0.8], [2.0, 1.0, 1.5, 1.0, 0.8]), speed_limits=[2, 3, 4, 2, 3])
    Q = np.random.default_rng(3).uniform(-1.5, 1.5, (6, 3))
    Q[:, 1:] = np.abs(Q[:, 1:]) + 0.2  # away from the straight arm
    return arm, act, Q


def _paper():
    act = case2()
    act = Actuation(act.alignment, act.limits, names=act.names, speed_limits=[3.0, 2.0, 4.0])
    return paper_arm(), act, paper_sweep(7)


def _same_actuation_three_ways(arm, act, Q):
    model = ConstantMomentArms.from_actuation(act).actuation(arm, act.limits, speed_limits=act.speed_limits)
    stack = Actuation(np.repeat(act.alignment[None], Q.shape[0], axis=0), act.limits, names=act.names,
                      speed_limits=act.speed_limits)
    assert model.posture_dependent and stack.posture_dependent and not act.posture_dependent
    return model, stack


def _assert_same_ellipsoids(a, b):
    for f in ("center", "shape", "semi_axes", "axes", "w_v", "w_m", "w_r", "c_comp"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def _assert_same_batches(a, b, check_vertices=True):
    for f in ("volume", "inradius", "circumradius", "operating_point", "center"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    if check_vertices:
        for i in (0, len(a) - 1):
            np.testing.assert_array_equal(a[i].vertices, b[i].vertices)


@pytest.mark.parametrize("case", [_paper, _three_link], ids=["paper", "3-link"])
def test_constant_model_and_stack_reproduce_the_constant_actuation(case):
    arm, act, Q = case()
    for other in _same_actuation_three_ways(arm, act, Q):
        for measure in MEASURES:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ref = ellipsoid_indices(arm, act, Q, measure=measure, **_kw(measure))
                got = ellipsoid_indices(arm, other, Q, measure=measure, **_kw(measure))
            _assert_same_ellipsoids(got, ref)
            _assert_same_batches(capability_polytope(arm, other, Q, measure=measure, **_kw(measure)),
                                 capability_polytope(arm, act, Q, measure=measure, **_kw(measure)))
        ref_f = single_failures(arm, act, Q, measure="DME")
        got_f = single_failures(arm, other, Q, measure="DME")
        for f in ("w_v", "w_m", "w_r", "critical"):
            np.testing.assert_array_equal(getattr(got_f, f), getattr(ref_f, f))
        assert [x is None for x in got_f.failed] == [x is None for x in ref_f.failed]


def test_constant_model_reproduces_the_paper_cases_at_one_posture():
    arm = paper_arm()
    q = np.deg2rad([30.0, 60.0])
    for act in (case1(), case2()):
        model = ConstantMomentArms.from_actuation(act).actuation(arm, act.limits)
        for measure in ("MFE", "DME", "IME"):
            a = ellipsoid_indices(arm, act, q, measure=measure, c_comp=np.sqrt(2), **_kw(measure))
            b = ellipsoid_indices(arm, model, q, measure=measure, c_comp=np.sqrt(2), **_kw(measure))
            assert (a.w_v, a.w_m, a.w_r) == (b.w_v, b.w_m, b.w_r)
            pa = capability_polytope(arm, act, q, measure=measure, **_kw(measure))
            pb = capability_polytope(arm, model, q, measure=measure, **_kw(measure))
            np.testing.assert_array_equal(pa.vertices, pb.vertices)
            assert (pa.volume, pa.inradius) == (pb.volume, pb.inradius)


# -- line actuators: per-posture reference built by hand -----------------------------------------------------------
def _planar_lines():
    arm = PlanarArm([1.0, 0.8], [0.3, 0.2], gravity=9.81)
    model = LineActuators(PLANAR_LINES)
    Q = np.column_stack([np.linspace(-0.6, 0.9, 5), np.linspace(0.4, 2.2, 5)])
    return arm, model, Q


def _urdf_lines():
    arm = PinocchioArm.from_urdf(ROOT / "tests" / "data" / "planar3.urdf", "tip", task="planar")
    model = LineActuators(URDF_LINES)
    Q = np.column_stack([np.linspace(-0.5, 0.7, 4), np.linspace(0.3, 1.5, 4), np.linspace(0.5, 1.6, 4)])
    return arm, model, Q


def _by_hand(arm, model, q, speed_limits=None) -> Actuation:
    return Actuation(model.moment_arms(arm, q), (np.zeros(6), FORCE), names=model.names, speed_limits=speed_limits)


@pytest.mark.parametrize("case", [_planar_lines, _urdf_lines], ids=["planar2", "urdf-planar3"])
def test_line_actuators_equal_constant_actuation_built_at_each_posture(case):
    arm, model, Q = case()
    v = np.full(6, 0.5)
    act = model.actuation(arm, (np.zeros(6), FORCE), speed_limits=v)
    A = act.alignments(Q)
    assert len({A[i].tobytes() for i in range(len(Q))}) == len(Q)  # every posture its own alignment
    measures = ("MFE", "DME", "velocity") if arm.task_dim == arm.n_joints else ("MFE", "DME")
    data = arm.posture_data(Q)
    for measure in measures:
        batch = capability_polytope(arm, act, Q, measure=measure)
        ell = ellipsoid_indices(arm, act, Q, measure=measure, check_fidelity=False)
        hs = capability_halfspaces(data, act, measure)
        for i, q in enumerate(Q):
            ref = _by_hand(arm, model, q, v)
            p = capability_polytope(arm, ref, q, measure=measure)
            np.testing.assert_allclose(batch[i].vertices, p.vertices, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose([batch.volume[i], batch.inradius[i]], [p.volume, p.inradius], rtol=1e-12)
            e = ellipsoid_indices(arm, ref, q, measure=measure, check_fidelity=False)
            np.testing.assert_allclose([ell.w_v[i], ell.w_m[i], ell.w_r[i]], [e.w_v, e.w_m, e.w_r], rtol=1e-12)
            np.testing.assert_allclose(ell.shape[i], e.shape, rtol=1e-12, atol=1e-15)
            if hs is not None:
                h = capability_halfspaces(arm.posture_data(q[None]), ref, measure)
                np.testing.assert_allclose(hs.at(i), h.at(0), rtol=1e-12, atol=1e-12)
        report = fidelity(ell, batch)
        for i in range(len(Q)):
            one = fidelity(ell.at(i), batch[i])
            np.testing.assert_allclose(report.protrusion[i], one.protrusion, rtol=1e-12)
            np.testing.assert_allclose(report.coverage[i], one.coverage, rtol=1e-12)


def test_failures_and_sections_per_posture():
    arm, model, Q = _planar_lines()
    act = model.actuation(arm, (np.zeros(6), FORCE))
    ft = single_failures(arm, act, Q, measure="MFE")
    for i, q in enumerate(Q):
        one = single_failures(arm, _by_hand(arm, model, q), q, measure="MFE")
        np.testing.assert_allclose(ft.w_m[:, i], one.w_m[:, 0], rtol=1e-12)
        np.testing.assert_array_equal(ft.critical[:, i], one.critical[:, 0])
        np.testing.assert_allclose(ft.intact[i].vertices, one.intact[0].vertices, rtol=1e-12, atol=1e-12)
    uarm, umodel, UQ = _urdf_lines()
    uact = umodel.actuation(uarm, (np.zeros(6), FORCE))
    sec = section_polytopes(uarm.posture_data(UQ), uact)
    for i, q in enumerate(UQ):
        one = section_polytopes(uarm.posture_data(q[None]), _by_hand(uarm, umodel, q))
        np.testing.assert_allclose(sec.volume[i], one.volume[0], rtol=1e-10)
        np.testing.assert_allclose(sec.inradius[i], one.inradius[0], rtol=1e-10)
    G, _ = image_generators(uarm.posture_data(UQ), uact.alignments(UQ), "DME")
    for i, q in enumerate(UQ):
        Gi, _ = image_generators(uarm.posture_data(q[None]), umodel.moment_arms(uarm, q), "DME")
        np.testing.assert_allclose(G[i], Gi[0], rtol=1e-12)


def _lp_support(J, A, grav, lo, hi, d) -> float:
    """max d.F s.t. J^T F = A u - G, lo <= u <= hi (variables F free, u boxed)."""
    k, m = J.shape[0], A.shape[1]
    res = linprog(np.concatenate([-d, np.zeros(m)]), A_eq=np.hstack([J.T, -A]), b_eq=-grav,
                  bounds=[(None, None)] * k + list(zip(lo, hi)), method="highs")
    assert res.status == 0, res.message
    return -res.fun


@pytest.mark.parametrize("case", [_planar_lines, _urdf_lines], ids=["planar2", "urdf-planar3"])
def test_force_polytope_support_equals_linprog(case):
    arm, model, Q = case()
    act = model.actuation(arm, (np.zeros(6), FORCE))
    batch = capability_polytope(arm, act, Q, measure="MFE")
    data = arm.posture_data(Q)
    D = np.random.default_rng(7).normal(size=(25, 2))
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    for i in range(len(Q)):
        A = model.moment_arms(arm, Q[i])
        got = batch[i].support(D)
        ref = np.array([_lp_support(data.J[i], A, data.gravity[i], np.zeros(6), FORCE, d) for d in D])
        np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-8 * np.max(np.abs(ref)))
    assert np.any(data.gravity != 0) or arm.task_dim == 2


# -- the interface -------------------------------------------------------------------------------------------------
def test_interface_of_posture_dependent_actuations():
    arm, model, Q = _planar_lines()
    act = model.actuation(arm, (np.zeros(6), FORCE))
    assert act.names == model.names and act.n_joints == 2 and act.n_actuators == 6
    assert not act.is_conventional and not act.symmetric
    A = act.alignments(arm.posture_data(Q))
    np.testing.assert_array_equal(A, model.moment_arms(arm, Q))
    np.testing.assert_array_equal(act.alignments(Q[0]), A[:1])
    stack = Actuation(A, (np.zeros(6), FORCE), postures=Q)
    perm = [3, 0, 4]
    np.testing.assert_array_equal(stack.alignments(Q[perm]), A[perm])  # matched by joint angles, any order
    const = act.at_posture(A[2])
    assert not const.posture_dependent
    np.testing.assert_array_equal(const.alignment, A[2])
    np.testing.assert_array_equal(const.upper, act.upper)
    failed = act.with_failed("a3")
    assert failed.posture_dependent and failed.upper[2] == 0 and failed.at_posture(A[0]).half_range[2] == 0
    assert act.with_limits(np.full(6, 5.0)).posture_dependent
    assert stack.with_failed(0).alignments(Q[perm]).shape == (3, 2, 6)
    assert not act.with_alignment(A[0]).posture_dependent
    assert act.with_speed_limits(np.ones(6)).speed_limits is not None
    assert "per posture" in repr(act) and "postures of (2, 6)" in repr(stack)
    assert act.total_output == pytest.approx(FORCE.sum() / 2)
    c = Actuation(np.eye(2), [1.0, 2.0])
    assert c.alignments(Q).shape == (5, 2, 2) and c.is_conventional and not c.posture_dependent
    # polytopes_from_data and ellipsoids_from_data on plain arrays of posture data
    data = arm.posture_data(Q)
    np.testing.assert_array_equal(polytopes_from_data(data, act, "DME").volume,
                                  capability_polytope(arm, act, Q, measure="DME").volume)
    np.testing.assert_array_equal(ellipsoids_from_data(data, act, "DME", c_comp=np.linspace(1, 2, 5)).c_comp,
                                  np.linspace(1, 2, 5))


# -- hostile inputs: one line each, naming what is wrong ----------------------------------------------------------
def _one_line(excinfo) -> str:
    msg = str(excinfo.value)
    assert "\n" not in msg
    return msg


def test_hostile_inputs():
    arm, model, Q = _planar_lines()
    A = model.moment_arms(arm, Q)
    lim = (np.zeros(6), FORCE)
    stack = Actuation(A, lim)
    with pytest.raises(ShapeError, match=r"alignments for 5 postures .* but 4 postures came") as e:
        capability_polytope(arm, stack, Q[:4], measure="MFE")
    _one_line(e)
    with pytest.raises(ShapeError, match=r"alignment must have 2 rows"):
        capability_polytope(arm, Actuation(np.random.default_rng(0).normal(size=(5, 3, 6)), lim), Q, measure="MFE")
    with pytest.raises(ShapeError, match=r"lower limits must have 5 entries"):
        Actuation(np.ones((5, 2, 5)), lim)
    bad = A.copy()
    bad[2, 1, 4] = np.nan
    with pytest.raises(ValueDomainError, match=r"alignment must be finite, got nan at index \(2, 1, 4\)"):
        Actuation(bad, lim)
    with pytest.raises(ValueDomainError, match=r"posture 0 \(q = \[.*\] rad\) is not among the actuation's 5 "
                                               r"postures") as e:
        Actuation(A, lim, postures=Q).alignments(Q[:1] + 0.01)
    _one_line(e)
    with pytest.raises(ShapeError, match=r"postures must have shape \(5, 2\)"):
        Actuation(A, lim, postures=Q[:3])
    with pytest.raises(ShapeError, match=r"postures= goes with per-posture alignments"):
        Actuation(A[0], lim, postures=Q)
    dead = A.copy()
    dead[3, 1, :] = 0.0
    with pytest.raises(UnactuatedJointError, match=r"leaves joint 2 unactuated at posture 3") as e:
        Actuation(dead, lim)
    _one_line(e)
    with pytest.raises(PostureDependentError, match=r"depends on the posture: use actuation.alignments\(q\)") as e:
        _ = stack.alignment
    _one_line(e)
    with pytest.raises(PostureDependentError):
        model.actuation(arm, lim).torque_ellipsoid_factor()
    with pytest.raises(PostureDependentError):
        ConstantMomentArms.from_actuation(stack)
    with pytest.raises(ValueError):  # PostureDependentError is a ValueError for callers that do not know our types
        _ = model.actuation(arm, lim).alignment


def test_model_that_leaves_a_joint_unactuated_names_the_posture():
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    P = np.array([[0.1, 0.5], [0.2, 0.6], [0.3, 0.7]])
    T = np.repeat(np.array([[[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]]]), 3, axis=0)
    T[1, 1, :] = 0.0  # at the second posture no actuator reaches joint 2
    act = MomentArmTable(P, T).actuation(arm, [1.0, 1.0, 1.0])
    capability_polytope(arm, act, P[[0, 2]], measure="DME")  # the other postures are fine
    with pytest.raises(UnactuatedJointError, match=r"leaves joint 2 unactuated at posture 1 \(q = \[0.2, 0.6\] "
                                                   r"rad\)") as e:
        capability_polytope(arm, act, P, measure="DME")
    _one_line(e)
    nan_act = Actuation.from_function(lambda Q: np.full((Q.shape[0], 2, 3), np.nan), 2, 3, [1.0, 1.0, 1.0])
    with pytest.raises(ValueDomainError, match=r"not finite at posture 0") as e:
        ellipsoid_indices(arm, nan_act, P, measure="MFE")
    _one_line(e)
    wrong = Actuation.from_function(lambda Q: np.ones((Q.shape[0], 3, 3)), 2, 3, [1.0, 1.0, 1.0])
    with pytest.raises(ShapeError, match=r"must give alignments of shape \(3, 2, 3\)"):
        wrong.alignments(P)


def test_one_protrusion_warning_over_all_postures_at_the_callers_line():
    arm, Q = paper_arm(), paper_sweep(3)
    stack = Actuation(np.stack([np.eye(2) * (1.0 + 0.1 * i) for i in range(3)]), [1.0, 1.0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ellipsoid_indices(arm, stack, Q, measure="DME", c_comp=2.0)  # twice the ellipse inscribed in each rectangle
    assert len(caught) == 1 and caught[0].category is ProtrusionWarning
    assert caught[0].filename == __file__
    assert "at 3 of 3 postures" in str(caught[0].message) and "factor 2 to fit" in str(caught[0].message)


def test_a_failure_that_unactuates_a_joint_at_some_postures_only():
    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    Q = np.array([[0.2, 0.9], [0.4, 1.2], [0.1, 0.7]])
    A = np.array([[[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]],
                  [[1.0, 0.0, 0.0], [0.0, 1.0, 0.5]],  # at posture 1 actuator 1 is the only one on joint 1
                  [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]]])
    ft = single_failures(arm, Actuation(A, [1.0, 1.0, 1.0]), Q, measure="DME")
    assert ft.failed[0] is None and ft.guaranteed is None  # its failure leaves joint 1 unactuated at posture 1
    assert ft.failed[1] is not None and ft.failed[2] is not None
    assert ft.w_m[0, 1] == 0.0 and ft.w_m[0, 0] > 0.0 and ft.worst.w_m[1] == 0.0
    for i in (0, 2):
        one = single_failures(arm, Actuation(A[i], [1.0, 1.0, 1.0]), Q[i], measure="DME")
        np.testing.assert_allclose(ft.w_m[:, i], one.w_m[:, 0], rtol=1e-12)
        np.testing.assert_allclose(ft.worst.w_v[i], one.worst.w_v[0], rtol=1e-12)


def test_a_model_actuation_pickles():
    for case in (_planar_lines, _urdf_lines):
        arm, model, Q = case()
        act = model.actuation(arm, (np.zeros(6), FORCE))
        np.testing.assert_array_equal(pickle.loads(pickle.dumps(act)).alignments(Q), act.alignments(Q))
