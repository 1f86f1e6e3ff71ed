"""Property tests (hypothesis) for random arms, alignments and limits: inscribed ellipsoids stay inside their polytope,
the polytope contains every achievable output of the actuator-box corners, and scaling every limit by ``s`` scales the
volume by ``s^k`` and the in- and circumradii by ``s``. Tolerances are stated per assertion (relative to the set's
size)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from manipulability import Actuation, PlanarArm, ellipsoid_indices
from manipulability.ellipsoids import output_maps
from manipulability.inscribed import max_volume_inscribed_ellipsoid
from manipulability.polytopes import capability_polytope
from references import corner_images, preimage_basic_points, sample_3dof

SETTINGS = settings(max_examples=40, deadline=None)
MEASURES = ("MFE", "DME", "IME")


@st.composite
def planar_case(draw, max_links=3):
    n = draw(st.integers(2, max_links))
    floats = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)  # noqa: E731
    lengths = [draw(floats(0.3, 1.5)) for _ in range(n)]
    masses = [draw(floats(0.2, 2.0)) for _ in range(n)]
    q = [draw(floats(-1.0, 1.0))] + [draw(floats(0.3, 2.8)) for _ in range(n - 1)]
    extra = draw(st.integers(0, 3))
    cols = [[draw(floats(-1.5, 1.5)) for _ in range(n)] for _ in range(extra)]
    A = np.hstack([np.eye(n), np.array(cols).T.reshape(n, extra)])
    m = A.shape[1]
    hi = np.array([draw(floats(0.1, 5.0)) for _ in range(m)])
    if draw(st.booleans()):
        lo = -hi
    else:
        lo = -hi * np.array([draw(floats(0.0, 1.0)) for _ in range(m)])
    measure = draw(st.sampled_from(MEASURES))
    return PlanarArm(lengths, masses), Actuation(A, (lo, hi)), np.array(q), measure


def _mp(measure):
    return 0.7 if measure == "IME" else None


def _reachable(arm, act, q, measure):
    """Outputs at the box corners (images, square MFE) or the basic solutions (redundant MFE)."""
    data = arm.posture_data(q[None])
    kind, G, bias = output_maps(data, act, measure, _mp(measure))
    if kind == "preimage" and arm.n_joints > arm.task_dim:
        return preimage_basic_points(data.J[0].T, act.alignment, act.lower, act.upper, data.gravity[0])
    return corner_images(kind, G, bias, act)


def _inside(ell, P, rtol):
    H = P.halfspaces
    reach = np.sqrt(np.einsum("fi,ij,fj->f", H[:, :-1], ell.shape, H[:, :-1]))
    return np.all(H[:, :-1] @ ell.center + reach <= H[:, -1] + rtol * P.circumradius)


@SETTINGS
@given(planar_case())
def test_polytope_contains_every_reachable_output(case):
    arm, act, q, measure = case
    P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure))
    pts = _reachable(arm, act, q, measure)
    assert P.contains(pts, tol=1e-9).all()  # 1e-9 of the set's size
    # and those outputs span it: their hull has the same volume
    from scipy.spatial import ConvexHull

    np.testing.assert_allclose(ConvexHull(pts).volume, P.volume, rtol=1e-9)


# a parallelogram on which Clarabel's log-det solve is inaccurate in the scaled frame (MVIE volume 2.4e-6 short of the
# paper ellipsoid it must equal); the whitened frame solves it (found by ACTDESIGN_HYPOTHESIS=explore, seed 35)
_CLARABEL_INACCURATE = (
    PlanarArm([0.9, 0.9048853090029274], [0.2, 0.5669730559831918]),
    Actuation(np.eye(2), (np.array([-3.38534369719029, -0.40748875368524223]),
                          np.array([3.38534369719029, 2.387181953677383]))),
    np.array([0.5, 1.5]),
    "DME",
)


@SETTINGS
@given(planar_case())
@example(_CLARABEL_INACCURATE)
def test_inscribed_ellipsoids_stay_inside(case):
    arm, act, q, measure = case
    P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure))
    mvie = max_volume_inscribed_ellipsoid(P)
    assert _inside(mvie, P, rtol=1e-7)  # Clarabel at 1e-10
    if measure != "MFE" or arm.n_joints == 2:  # the centre of the paper's ellipsoid is the zonotope centre
        ins = ellipsoid_indices(arm, act, q, measure=measure, c_comp="inscribed", payload_mass=_mp(measure))
        assert _inside(ins, P, rtol=1e-9)
        assert ins.w_v <= mvie.w_v * (1 + 1e-7)  # the MVIE is the largest


# a redundant arm whose third actuator is a tiny multiple of the second: its edge once made the 2-D chain drop two true
# corners at s = 3 (found by hypothesis in CI)
_TINY_PARALLEL = (
    PlanarArm([1.0, 0.984375], [1.0, 1.0]),
    Actuation(np.array([[1.0, 0.0, 0.0, 0.0, 0.0625], [0.0, 1.0, 1e-10, 1.0, 0.0]]), 
              (-np.array([1.0, 1.0, 1.0, 3.0, 1.0]), np.array([1.0, 1.0, 1.0, 3.0, 1.0]))),
    np.array([0.09375, 1.892578125]),
    "MFE",
)


@SETTINGS
@given(planar_case(), st.floats(0.2, 5.0))
@example(_TINY_PARALLEL, 3.0)
def test_scaling_all_limits_scales_volume_by_s_to_the_k_and_radii_by_s(case, s):
    arm, act, q, measure = case
    P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure))
    Ps = capability_polytope(arm, act.with_limits((s * act.lower, s * act.upper)), q, measure=measure,
                             payload_mass=_mp(measure))
    np.testing.assert_allclose(Ps.volume, s**2 * P.volume, rtol=1e-9)
    np.testing.assert_allclose(Ps.inradius, s * P.inradius, rtol=1e-9, atol=1e-12 * Ps.circumradius)
    np.testing.assert_allclose(Ps.circumradius, s * P.circumradius, rtol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
       st.lists(st.floats(0.2, 3.0), min_size=6, max_size=6),
       st.sampled_from(MEASURES), st.floats(0.3, 3.0))
def test_3d_properties_on_a_spatial_arm(q, limits, measure, s):
    arm = sample_3dof()
    q = np.asarray(q)
    J = arm.jacobian(q)
    assume(np.linalg.cond(J) < 1e3)
    A = np.array([[1, 0, 0, 1.0, 0.0, 0.6], [0, 1, 0, 1.0, 0.8, 0.0], [0, 0, 1, 0.0, 0.5, 0.9]])
    act = Actuation(A, np.asarray(limits))
    P = capability_polytope(arm, act, q, measure=measure, payload_mass=_mp(measure))
    assert P.contains(_reachable(arm, act, q, measure), tol=1e-9).all()
    assert _inside(max_volume_inscribed_ellipsoid(P), P, rtol=1e-7)
    Ps = capability_polytope(arm, act.with_limits(s * np.asarray(limits)), q, measure=measure,
                             payload_mass=_mp(measure))
    np.testing.assert_allclose(Ps.volume, s**3 * P.volume, rtol=1e-9)
    np.testing.assert_allclose(Ps.inradius, s * P.inradius, rtol=1e-9)
