"""Independent references for the polytope tests: brute force over the actuator box, LP support queries, and a few
arms and alignments used by several test modules (tests/test_polytopes_refs.py checks them against each other)."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull, QhullError

from manipulability import Actuation, PinocchioArm, PlanarArm

# -- arms ----------------------------------------------------------------------------------------------------------


def sample_6dof(gravity=(0.0, 0.0, 0.0)) -> PinocchioArm:
    """pinocchio's sample manipulator (6 revolute joints), tip position task (k = 3)."""
    import pinocchio as pin

    return PinocchioArm(pin.buildSampleModelManipulator(), "effector_body", task="position", gravity=list(gravity))


def sample_3dof() -> PinocchioArm:
    """The sample manipulator with the wrist joints and shoulder3 locked: 3 joints, tip position (k = n = 3)."""
    import pinocchio as pin

    model = pin.buildSampleModelManipulator()
    lock = [model.getJointId(nm) for nm in ("shoulder3_joint", "wrist1_joint", "wrist2_joint")]
    reduced = pin.buildReducedModel(model, lock, np.zeros(model.nq))
    return PinocchioArm(reduced, "effector_body", task="position", gravity=[0.0, 0.0, 0.0])


def nine_actuators() -> np.ndarray:
    """6 mono-articular actuators and 3 bi-articular ones with unequal moment arms, for the 6-dof arm (6, 9)."""
    A = np.hstack([np.eye(6), np.zeros((6, 3))])
    A[[1, 3], 6] = [1.0, 0.8]  # shoulder2 + elbow
    A[[3, 4], 7] = [0.6, 0.5]  # elbow + wrist1
    A[[0, 2], 8] = [0.7, 0.9]  # shoulder1 + shoulder3
    return A


def three_link() -> PlanarArm:
    return PlanarArm([0.6, 0.5, 0.4], [1.2, 0.8, 0.5])


#: A redundant planar alignment: 3 mono-articular, 2 bi-articular, 1 tri-articular actuator (3, 6).
THREE_LINK_ALIGNMENT = np.array([
    [1.0, 0.0, 0.0, 0.9, 0.0, 0.5],
    [0.0, 1.0, 0.0, 1.1, 0.7, 0.6],
    [0.0, 0.0, 1.0, 0.0, 0.8, 0.4],
])

#: Pull-only muscles in antagonistic pairs for the paper's 2-joint arm: columns come in (+, -) pairs.
PAIRED_ALIGNMENT = np.array([[1.0, -1.0, 0.0, 0.0, 1.0, -1.0], [0.0, 0.0, 1.0, -1.0, 1.0, -1.0]])


def pull_only(A, upper) -> Actuation:
    upper = np.asarray(upper, dtype=float)
    return Actuation(A, (np.zeros_like(upper), upper))


# -- brute force ---------------------------------------------------------------------------------------------------


def box_corners(actuation: Actuation) -> np.ndarray:
    """Every corner of the actuator box, (2^m, m)."""
    return np.array(list(itertools.product(*zip(actuation.lower, actuation.upper))))


def corner_images(kind, G, bias, actuation, i=0) -> np.ndarray:
    """Outputs at every box corner for an image map or a square preimage (MFE, k = n)."""
    tau = box_corners(actuation) @ actuation.alignment.T
    if kind == "image":
        return tau @ G[i].T + bias[i]
    return np.linalg.solve(G[i], (tau - bias[i]).T).T


def preimage_basic_points(JT, A, lower, upper, grav) -> np.ndarray:
    """Every basic solution of {(F, u) : J^T F = A u - grav, lower <= u <= upper}, projected on F.

    The lifted polytope has dimension k + m - n; its vertices have k + m - n actuators at a bound. Their F parts
    include every vertex of the projection (brute force, like corner enumeration for a square arm)."""
    n, k = JT.shape
    m = A.shape[1]
    pts = []
    for S in itertools.combinations(range(m), k + m - n):
        free = [j for j in range(m) if j not in S]
        Mx = np.hstack([JT, -A[:, free]])
        if abs(np.linalg.det(Mx)) < 1e-12:
            continue
        for bnd in itertools.product(*[(lower[j], upper[j]) for j in S]):
            x = np.linalg.solve(Mx, A[:, list(S)] @ np.array(bnd) - grav)
            uf = x[k:]
            if np.all(uf >= lower[free] - 1e-10) and np.all(uf <= upper[free] + 1e-10):
                pts.append(x[:k])
    return np.array(pts)


def lp_support(JT, A, lower, upper, grav, d) -> float:
    """max d.F s.t. J^T F = A u - grav, lower <= u <= upper (HiGHS with tight tolerances)."""
    n, k = JT.shape
    m = A.shape[1]
    c = np.concatenate([-np.asarray(d, dtype=float), np.zeros(m)])
    res = linprog(c, A_eq=np.hstack([JT, -A]), b_eq=-grav, bounds=[(None, None)] * k + list(zip(lower, upper)),
                  method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    assert res.status == 0, res.message
    return -res.fun


class HullRef:
    """Convex hull of points: vertices, volume, merged unit-normal facets (qhull), inradius / circumradius."""

    def __init__(self, points):
        h = ConvexHull(points)
        self.vertices = points[h.vertices]
        self.volume = h.volume
        eq = h.equations  # n.x + c <= 0
        rows = np.column_stack([eq[:, :-1], -eq[:, -1]])
        keep = []
        for r in rows:
            if not any(np.allclose(r, q, atol=1e-9) for q in keep):
                keep.append(r)
        self.halfspaces = np.array(keep)
        self.points = points

    def inradius(self, op) -> float:
        s = np.min(self.halfspaces[:, -1] - self.halfspaces[:, :-1] @ op)
        return max(s, 0.0)

    def circumradius(self, op) -> float:
        return float(np.max(np.linalg.norm(self.points - op, axis=1)))


def hausdorff(A, B) -> float:
    D = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=-1)
    return float(max(D.min(axis=1).max(), D.min(axis=0).max()))


def match_rows(H1, H2) -> float:
    """Largest distance from a row of H1 to the nearest row of H2 and back (same set of facets)."""
    return hausdorff(np.asarray(H1), np.asarray(H2))


# -- the references agree with each other ------------------------------------------------------------------------


# -- a mean of the exact force set's w_m clamped at 0 (postures a design cannot hold count 0) ------------------------
#: The paper's bi-articular alignment (shoulder, elbow, bi-articular) and the unit torque box's 8 corners.
BIART_2 = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
BOX_CORNERS_3 = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T


def clamped_mean_wm(arm: PlanarArm, q: np.ndarray, r: np.ndarray) -> float:
    """The mean over postures ``q`` of a 2-link arm's exact force set's w_m for half-ranges ``r`` of
    :data:`BIART_2`, clamped at 0 as the library reports it: each polygon the hull of the torque box's corners mapped
    by J^-T (scipy ConvexHull), its distance from zero force to the nearest edge."""
    total = 0.0
    for qi in q:
        J = arm.jacobian(qi[None])[0]
        g = arm.gravity_torque(qi[None])[0]
        forces = np.linalg.solve(J.T, ((BOX_CORNERS_3 * r) @ BIART_2.T - g).T).T  # J^T f = A u - G
        try:
            hull = ConvexHull(forces)
        except QhullError:  # a flat set (an actuator at 0 on the grid's edge): no inradius
            continue
        total += max(0.0, float(np.min(-hull.equations[:, 2])))  # distance from f = 0 to the nearest edge
    return total / len(q)


def best_clamped_mean_wm(arm: PlanarArm, q: np.ndarray, budget: float) -> float:
    """The best :func:`clamped_mean_wm` on the budget simplex: a 61-point grid, its best 4 polished by
    Nelder-Mead."""
    def value(xy):
        r = np.array([xy[0], xy[1], budget - xy[0] - xy[1]])
        return clamped_mean_wm(arm, q, r) if np.all(r >= 0) else -1.0

    grid = np.linspace(0.0, budget, 61)
    points = sorted(((value((x, y)), (x, y)) for x in grid for y in grid if x + y <= budget), reverse=True)[:4]
    best = points[0][0]
    for _, xy in points:
        out = minimize(lambda v: -value(v), xy, method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-12})
        best = max(best, -out.fun)
    return best
