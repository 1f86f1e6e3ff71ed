"""Actuation: the alignment matrix and actuator limits, their derived quantities and every validation branch."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation, ShapeError, UnactuatedJointError, ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, case1, case2, conventional

A3 = BIARTICULAR_ALIGNMENT


def test_symmetric_limits_derived_quantities():
    act = Actuation(A3, [0.5, 0.5, 1.0], names=("s", "e", "bi"))
    np.testing.assert_array_equal(act.lower, [-0.5, -0.5, -1.0])
    np.testing.assert_array_equal(act.upper, [0.5, 0.5, 1.0])
    np.testing.assert_array_equal(act.centre, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(act.half_range, [0.5, 0.5, 1.0])
    np.testing.assert_array_equal(act.limits, [0.5, 0.5, 1.0])
    assert act.symmetric and act.n_joints == 2 and act.n_actuators == 3
    assert act.total_output == pytest.approx(2.0, abs=1e-15)
    assert act.names == ("s", "e", "bi")
    assert act.index("bi") == 2 and act.index(1) == 1
    with pytest.raises(ValueError):  # read-only arrays: a frozen actuation cannot be changed behind its back
        act.alignment[0, 0] = 5.0


def test_asymmetric_limits_pull_only():
    act = Actuation(A3, ([0.0, 0.0, 0.0], [1.0, 2.0, 4.0]))
    assert not act.symmetric
    np.testing.assert_array_equal(act.centre, [0.5, 1.0, 2.0])
    np.testing.assert_array_equal(act.half_range, [0.5, 1.0, 2.0])
    lo, hi = act.limits
    np.testing.assert_array_equal(lo, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(hi, [1.0, 2.0, 4.0])
    assert act.names == ("a1", "a2", "a3")


def test_paper_actuations_have_equal_total_output():
    """Section 3.1: the three arms are compared at equal total actuator output (2)."""
    for act in (conventional(), case1(), case2()):
        assert act.total_output == pytest.approx(2.0, abs=1e-14)
    np.testing.assert_array_equal(conventional().alignment, np.eye(2))
    assert conventional().names == ("shoulder", "elbow")


def test_torque_ellipsoid_factor_is_eq18():
    r""":math:`B = c^{-1}L^{-1}A^+` with :math:`A^+ = A^T(AA^T)^{-1}` written out for the full-row-rank alignment."""
    act = case2()
    c = np.sqrt(2.0)
    Aplus = A3.T @ np.linalg.inv(A3 @ A3.T)
    ref = np.diag(1.0 / np.array([0.5, 0.5, 1.0])) @ Aplus / c
    np.testing.assert_allclose(act.torque_ellipsoid_factor(c), ref, rtol=0, atol=1e-14)
    E = ref.T @ ref  # eq. (18)
    np.testing.assert_allclose(E, Aplus.T @ np.diag([4.0, 4.0, 1.0]) @ Aplus / 2.0, rtol=0, atol=1e-14)


def test_failed_actuator_drops_out_of_the_torque_ellipsoid():
    act = case1().with_failed("biarticular")
    np.testing.assert_array_equal(act.half_range, [2 / 3, 2 / 3, 0.0])
    B = act.torque_ellipsoid_factor(1.0)
    np.testing.assert_allclose(B, np.eye(2) * 1.5, rtol=0, atol=1e-14)  # only the two mono-articular rows
    asym = Actuation(A3, ([-1.0, 0.0, -2.0], [1.0, 1.0, 2.0])).with_failed(0)
    lo, hi = asym.limits
    np.testing.assert_array_equal(lo, [0.0, 0.0, -2.0])
    np.testing.assert_array_equal(hi, [0.0, 1.0, 2.0])


def test_with_limits_and_with_alignment_keep_the_rest():
    act = case1()
    other = act.with_limits([1.0, 1.0, 0.0], allow_zero=True)
    assert other.names == act.names
    np.testing.assert_array_equal(other.alignment, act.alignment)
    swapped = act.with_alignment([[1.0, 0.0, 1.0], [0.0, 1.0, -1.0]])
    np.testing.assert_array_equal(swapped.limits, act.limits)
    assert "biarticular" in repr(swapped)


def test_conventional_with_tuple_limits_and_one_row_alignment():
    act = Actuation.conventional(([-1.0, -2.0], [3.0, 2.0]))
    assert act.names == ("mono1", "mono2")
    np.testing.assert_array_equal(act.centre, [1.0, 0.0])
    one = Actuation([1.0, 2.0], [1.0, 1.0])  # a 1-D alignment is one joint driven by two actuators
    assert one.alignment.shape == (1, 2)


# -- validation: one test per branch -----------------------------------------------------------------------------


def test_alignment_shape_and_values():
    with pytest.raises(ShapeError, match=r"alignment must be a 2-D array \(n_joints, n_actuators\) or a 3-D array "
                                       r"\(N postures, n_joints, n_actuators\), got shape \(2, 2, 1, 1\)"):
        Actuation(np.ones((2, 2, 1, 1)), [1.0, 1.0])  # (N, n, m) is a per-posture alignment (issue 14)
    with pytest.raises(ShapeError, match=r"alignment must be a 2-D array .*got shape \(0, 0\)"):
        Actuation(np.zeros((0, 0)), [])
    with pytest.raises(ValueDomainError, match=r"alignment must be finite, got nan at index \(1, 0\)"):
        Actuation([[1.0, 0.0], [np.nan, 1.0]], [1.0, 1.0])
    with pytest.raises(ValueDomainError, match="alignment must be finite, got inf"):
        Actuation([[np.inf, 0.0], [0.0, 1.0]], [1.0, 1.0])


def test_symmetric_limit_branches():
    with pytest.raises(ShapeError, match=r"limits must have 3 entries \(one per actuator, columns of "
                                       r"alignment\), got shape \(2,\)"):
        Actuation(A3, [1.0, 1.0])
    with pytest.raises(ValueDomainError, match=r"limits must be finite, got nan at index \(2,\)"):
        Actuation(A3, [1.0, 1.0, np.nan])
    with pytest.raises(ValueDomainError, match="limits must be finite, got inf"):
        Actuation(A3, [np.inf, 1.0, 1.0])
    with pytest.raises(ValueDomainError, match=r"limits must be positive \(symmetric \|u\| <= L\), "
                                             r"got 0.0 for actuator 3; a failed"):
        Actuation(A3, [1.0, 1.0, 0.0])
    with pytest.raises(ValueDomainError, match="limits must be positive .*got -1.0 for actuator 1; a failed"):
        Actuation(A3, [-1.0, 1.0, 1.0])
    with pytest.raises(ValueDomainError, match=r"got -0.5 for actuator 2$"):
        Actuation(A3, [1.0, -0.5, 1.0], allow_zero=True)
    with pytest.raises(ValueDomainError, match=r"at least one actuator must have a positive range "
                                             r"\(all limits are zero\)"):
        Actuation(A3, [0.0, 0.0, 0.0], allow_zero=True)


def test_tuple_limit_branches():
    with pytest.raises(ShapeError, match="limits as a tuple must be \\(lower, upper\\), got a tuple of 3"):
        Actuation(A3, ([0.0] * 3, [1.0] * 3, [2.0] * 3))
    with pytest.raises(ShapeError, match=r"lower limits must have 3 entries .*got shape \(2,\)"):
        Actuation(A3, ([0.0, 0.0], [1.0, 1.0, 1.0]))
    with pytest.raises(ShapeError, match=r"upper limits must have 3 entries .*got shape \(4,\)"):
        Actuation(A3, ([0.0, 0.0, 0.0], [1.0] * 4))
    with pytest.raises(ValueDomainError, match="lower limits must be finite, got -inf"):
        Actuation(A3, ([-np.inf, 0.0, 0.0], [1.0, 1.0, 1.0]))
    with pytest.raises(ValueDomainError, match="upper limits must be finite, got nan"):
        Actuation(A3, ([0.0, 0.0, 0.0], [1.0, np.nan, 1.0]))
    with pytest.raises(ValueDomainError, match="limits are crossed for actuator 2: lower 1.5 > upper 1.0"):
        Actuation(A3, ([0.0, 1.5, 0.0], [1.0, 1.0, 1.0]))
    with pytest.raises(ValueDomainError, match=r"limits of actuator 3 have zero range "
                                             r"\(lower = upper = 0.5\); .*allow_zero=True"):
        Actuation(A3, ([0.0, 0.0, 0.5], [1.0, 1.0, 0.5]))
    ok = Actuation(A3, ([0.0, 0.0, 0.5], [1.0, 1.0, 0.5]), allow_zero=True)
    np.testing.assert_array_equal(ok.half_range, [0.5, 0.5, 0.0])
    with pytest.raises(ValueDomainError, match="at least one actuator must have a positive range"):
        Actuation(np.eye(2), ([1.0, 2.0], [1.0, 2.0]), allow_zero=True)


def test_names_branches():
    with pytest.raises(ShapeError, match=r"names must have 3 entries \(one per actuator\), got 2"):
        Actuation(A3, [1.0, 1.0, 1.0], names=("a", "b"))
    with pytest.raises(ValueDomainError, match=r"actuator names must be unique, got \['a', 'b', 'a'\]"):
        Actuation(A3, [1.0, 1.0, 1.0], names=("a", "b", "a"))
    act = Actuation(A3, [1.0, 1.0, 1.0], names=("a", "b", "c"))
    with pytest.raises(ValueDomainError, match=r"unknown actuator 'd'; actuators are \['a', 'b', 'c'\]"):
        act.index("d")
    with pytest.raises(ValueDomainError, match=r"actuator index 3 out of range 0..2"):
        act.with_failed(3)
    with pytest.raises(ValueDomainError, match=r"actuator index -1 out of range"):
        act.index(-1)


def test_speed_limit_branches():
    act = Actuation(A3, [1.0, 1.0, 1.0], speed_limits=[2.0, 2.0, 3.0])
    np.testing.assert_array_equal(act.speed_limits, [2.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match=r"speed_limits must have 3 entries \(one per actuator\), got shape \(2,\)"):
        Actuation(A3, [1.0, 1.0, 1.0], speed_limits=[1.0, 1.0])
    with pytest.raises(ValueDomainError, match="speed_limits must be finite, got nan"):
        Actuation(A3, [1.0, 1.0, 1.0], speed_limits=[1.0, np.nan, 1.0])
    with pytest.raises(ValueDomainError, match="speed_limits must be positive, got 0.0 for actuator 3"):
        Actuation(A3, [1.0, 1.0, 1.0], speed_limits=[1.0, 1.0, 0.0])


def test_unactuated_joint_is_named():
    with pytest.raises(UnactuatedJointError, match=r"alignment leaves joint 2 unactuated "
                                                 r"\(row of zeros among active actuators\)"):
        Actuation([[1.0, 1.0], [0.0, 0.0]], [1.0, 1.0])
    with pytest.raises(UnactuatedJointError, match="alignment leaves joint 1, joint 3 unactuated"):
        Actuation([[0.0], [1.0], [0.0]], [1.0])
    # the only actuator of joint 1 failed: joint 1 is left without any active actuator
    with pytest.raises(UnactuatedJointError, match="alignment leaves joint 1 unactuated"):
        Actuation(np.eye(2), [0.0, 1.0], allow_zero=True)
    with pytest.raises(UnactuatedJointError, match="alignment leaves joint 2 unactuated"):
        conventional().with_failed("elbow")


def test_rank_deficient_alignment_without_zero_row():
    with pytest.raises(UnactuatedJointError, match=r"alignment has rank 1 < 2 joints: the actuators cannot "
                                                 r"produce every joint torque direction"):
        Actuation([[1.0, 2.0], [1.0, 2.0]], [1.0, 1.0])
    # failing the elbow of case 1 leaves shoulder + bi-articular: still rank 2, so this is allowed
    act = case1().with_failed("elbow")
    assert act.half_range[1] == 0.0
    # failing two of three leaves rank 1 with no zero row
    with pytest.raises(UnactuatedJointError, match="alignment has rank 1 < 2"):
        Actuation(A3, [0.0, 0.0, 1.0], allow_zero=True)


def test_c_comp_must_be_positive():
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueDomainError, match="c_comp must be a positive number, got"):
            case1().torque_ellipsoid_factor(bad)


def test_an_alignment_too_small_to_represent_is_refused():
    """An alignment times 1e-300 was accepted, then overflowed in the ellipsoid ('the MFE set is flat')."""
    with pytest.raises(ValueDomainError, match="largest alignment coefficient is 1e-300"):
        Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]) * 1e-300, np.ones(3))


def test_a_range_far_below_the_largest_is_refused_not_computed_to_inf():
    """A half-range 1e-160 of the largest gave MFE w_v and w_m inf (1e-100: NaN): the closed forms' squares overflow.
    Below 1e-60 of the largest it is refused by name; 0 leaves the actuator out; solver near-zeros pass."""
    from manipulability import ellipsoid_indices
    from manipulability.paper import BIARTICULAR_ALIGNMENT, paper_arm

    for s in (1e-100, 1e-160):
        with pytest.raises(ValueDomainError, match=r"actuator sh's half-range 1e-\d+ is below 1e-60 of the largest"):
            Actuation(BIARTICULAR_ALIGNMENT, np.array([s, 1.0, 1.0]), names=["sh", "el", "bi"])
    for s in (1e-16, 1e-50):
        r = ellipsoid_indices(paper_arm(), Actuation(BIARTICULAR_ALIGNMENT, np.array([s, 1.0, 1.0])),
                              np.array([0.3, 1.0]), measure="MFE")
        assert np.isfinite(r.w_v) and np.isfinite(r.w_m) and 0 < r.w_m < 1
    assert Actuation(BIARTICULAR_ALIGNMENT, np.array([0.0, 1.0, 1.0]), allow_zero=True).half_range[0] == 0
