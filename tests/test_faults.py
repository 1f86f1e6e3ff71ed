"""Single-actuator failures: each failed set against the hull of box-corner images with that actuator at zero, the
worst case as the minimum of the indices, and the guaranteed set against point-membership sampling."""

from __future__ import annotations

import numpy as np
import pytest

from manipulability import Actuation
from manipulability.ellipsoids import output_maps
from manipulability.faults import single_failures
from manipulability.paper import PAPER_POSTURE, case1, case2, conventional, paper_arm, paper_sweep
from references import HullRef, corner_images, hausdorff, nine_actuators, sample_6dof


@pytest.mark.parametrize("measure,mp", [("MFE", None), ("DME", None), ("IME", 0.5)])
def test_each_failure_equals_the_hull_of_corners_with_that_actuator_at_zero(measure, mp):
    arm, act = paper_arm(), case2()
    ft = single_failures(arm, act, PAPER_POSTURE, measure=measure, payload_mass=mp)
    kind, G, bias = output_maps(arm.posture_data(PAPER_POSTURE[None]), act, measure, mp)
    for j in range(3):
        lo, hi = act.lower.copy(), act.upper.copy()
        lo[j] = hi[j] = 0.0
        ref = HullRef(corner_images(kind, G, bias, Actuation(act.alignment, (lo, hi), allow_zero=True)))
        P = ft.failed[j][0]
        assert hausdorff(P.vertices, ref.vertices) < 1e-12
        np.testing.assert_allclose(ft.w_v[j, 0], ref.volume / np.pi, rtol=1e-12)
        assert ft.intact[0].contains(P.vertices).all()
        assert np.all(P.actuator_torques[:, j] == 0.0)


def test_worst_case_and_critical_actuator():
    Q = paper_sweep(7)
    ft = single_failures(paper_arm(), case2(), Q, measure="MFE")
    for name, w in (("w_v", ft.w_v), ("w_m", ft.w_m), ("w_r", ft.w_r)):
        np.testing.assert_array_equal(getattr(ft.worst, name), w.min(axis=0))
    np.testing.assert_array_equal(ft.critical[1], np.argmin(ft.w_m, axis=0))
    full = ft.intact.indices()
    assert np.all(ft.worst.w_v < full.w_v) and np.all(ft.worst.w_m <= full.w_m + 1e-12)
    # case 2: the strong bi-articular actuator is the one whose loss hurts the volume most
    assert np.all(ft.critical[0] == 2)


def test_guaranteed_set_is_the_intersection_of_the_failure_sets():
    ft = single_failures(paper_arm(), case1(), PAPER_POSTURE, measure="DME")
    G = ft.guaranteed[0]
    sets = [f[0] for f in ft.failed]
    rng = np.random.default_rng(0)
    R = ft.intact.circumradius[0]
    pts = rng.uniform(-R, R, (4000, 2))
    inside_all = np.all([S.contains(pts, tol=0) for S in sets], axis=0)
    np.testing.assert_array_equal(G.contains(pts, tol=0), inside_all)
    assert 0 < G.volume < min(S.volume for S in sets)
    gi = ft.guaranteed.indices()
    assert gi.w_m[0] <= ft.worst.w_m[0] + 1e-12 and gi.w_v[0] <= ft.worst.w_v[0] + 1e-12


def test_a_conventional_arm_loses_a_direction_with_any_failure():
    ft = single_failures(paper_arm(), conventional(), PAPER_POSTURE, measure="MFE")
    assert ft.failed == (None, None) and ft.guaranteed is None
    assert np.all(ft.w_v == 0) and np.all(ft.worst.w_m == 0)
    bi = single_failures(paper_arm(), case1(), PAPER_POSTURE, measure="MFE")
    assert all(f is not None for f in bi.failed) and bi.worst.w_m[0] > 0.3


def test_failures_on_the_6dof_arm_with_9_actuators():
    """Redundant MFE (preimage): every joint but the last (wrist2, mono-articular only) has a bi-articular backup."""
    arm = sample_6dof()
    act = Actuation(nine_actuators(), np.linspace(0.5, 1.5, 9))
    q = np.array([0.2, -0.5, 0.7, 1.0, -0.3, 0.4])
    ft = single_failures(arm, act, q, measure="MFE")
    assert [f is None for f in ft.failed] == [j == 5 for j in range(9)]
    assert ft.w_v[5, 0] == 0.0 and ft.worst.w_v[0] == 0.0 and ft.critical[0, 0] == 5 and ft.guaranteed is None
    for j, f in enumerate(ft.failed):
        if f is not None:
            assert ft.intact[0].contains(f[0].vertices).all()
            assert 0 < f.volume[0] < ft.intact.volume[0]
    # with a bi-articular wrist actuator added, every single failure is survivable
    A = np.hstack([nine_actuators(), np.eye(6)[:, [5]] + np.eye(6)[:, [4]]])
    ft = single_failures(arm, Actuation(A, np.linspace(0.5, 1.5, 10)), q, measure="MFE")
    assert all(f is not None for f in ft.failed) and ft.worst.w_m[0] > 0
    assert ft.guaranteed is not None and 0 < ft.guaranteed.volume[0] < min(f.volume[0] for f in ft.failed)
