r"""Posture sets of a study: sweeps, grids, lists, seeded random samples, and task-space points by inverse kinematics.

Angles arrive in degrees (as written in the study file) and leave in radians, shape ``(N, n)`` in the arm's joint
order. Errors are :class:`~optimize.study.errors.StudyError` naming the key of the posture set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from manipulability.arms.base import Arm
from manipulability.ik import IKResult, solve_ik, task_position

from .errors import StudyError
from .schema import MAX_POSTURES, GridPostures, ListPostures, RandomPostures, SweepPostures, TaskPointPostures

#: ``solve_ik``, ``task_position`` and ``IKResult`` live in :mod:`manipulability.ik`; they are re-exported here.
__all__ = ["PostureSet", "build_postures", "solve_ik", "task_position", "IKResult", "REDUCED_POSTURES",
           "MAX_IK_ITERATIONS"]

#: Postures kept per posture set in reduced mode.
REDUCED_POSTURES = 5
#: Most inverse-kinematics iterations one study may spend on its task-point posture sets, all points and restarts
#: together (about 10 s on a slow machine): ``actdesign check`` and ``run`` both solve the IK, and this bounds their
#: time. A reachable point usually takes a handful of iterations from its neighbour's solution.
MAX_IK_ITERATIONS = 50_000


@dataclass(frozen=True)
class PostureSet:
    """Postures of one entry of ``postures``: ``q`` (N, n) [rad] and where they came from."""

    kind: str
    q: np.ndarray
    key: str
    kept: np.ndarray | None = None  # indices of the full set kept in reduced mode or when skipping (None: all)
    full_count: int = 0


def _joint_index(arm: Arm, joint: str, key: str) -> int:
    names = list(arm.joint_names)
    if joint not in names:
        shown = ", ".join(names[:20]) + (", ..." if len(names) > 20 else "")
        raise StudyError(key, f"unknown joint {joint!r}; joints of the arm are {shown}")
    return names.index(joint)


def _fill(arm: Arm, fixed: dict, free: list[str], key: str) -> tuple[np.ndarray, list[int]]:
    """Base posture [rad] from ``fixed`` [deg] and the indices of the free joints; every joint must be covered."""
    n = arm.n_joints
    base = np.full(n, np.nan)
    for j, deg in fixed.items():
        base[_joint_index(arm, j, f"{key}.fixed.{j}")] = np.deg2rad(deg)
    free_idx = []
    for j in free:
        i = _joint_index(arm, j, f"{key}.{j}" if "." not in j else key)
        if not np.isnan(base[i]):
            raise StudyError(f"{key}.fixed.{j}", f"joint {j} is both fixed and varied; give it in one place only")
        free_idx.append(i)
    missing = [arm.joint_names[i] for i in range(n) if np.isnan(base[i]) and i not in free_idx]
    if missing:
        raise StudyError(f"{key}.fixed", f"no angle for joint {missing[0]}; expected every joint to be fixed or "
                                         "varied (angles in degrees)")
    return base, free_idx


def _axis(ax) -> np.ndarray:
    return np.deg2rad(np.linspace(ax.start, ax.stop, ax.num))


def _limits_deg(arm: Arm, planar_limits: dict | None) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = (np.array(v, dtype=float) for v in arm.joint_limits)
    lo, hi = np.rad2deg(lo), np.rad2deg(hi)
    for j, (a, b) in (planar_limits or {}).items():
        i = list(arm.joint_names).index(j)
        lo[i], hi[i] = a, b
    return lo, hi


def check_within_limits(arm: Arm, q: np.ndarray, key: str, planar_limits: dict | None = None,
                        labels=None) -> None:
    """Refuse postures outside the joint limits (the URDF's, or the planar arm's ``joint_limits``)."""
    lo, hi = _limits_deg(arm, planar_limits)
    deg = np.rad2deg(q)
    tol = 1e-9
    bad = (deg < lo - tol) | (deg > hi + tol)
    if np.any(bad):
        p, j = (int(v) for v in np.argwhere(bad)[0])
        where = labels(p, j) if labels else f"{key} (posture {p})"
        raise StudyError(where, f"{deg[p, j]:g} deg is outside the limits of joint {arm.joint_names[j]} "
                                f"[{lo[j]:g}, {hi[j]:g}] deg")


def _reduce(q: np.ndarray, reduced: bool) -> np.ndarray | None:
    """Indices kept in reduced mode (evenly spread, ends included), or None to keep all."""
    if not reduced or q.shape[0] <= REDUCED_POSTURES:
        return None
    return np.unique(np.round(np.linspace(0, q.shape[0] - 1, REDUCED_POSTURES)).astype(int))


def build_postures(arm: Arm, specs, *, key: str = "postures", seed: int = 0, reduced: bool = False,
                   planar_limits: dict | None = None) -> list[PostureSet]:
    """Every posture set of a study, in radians, checked against the joint limits."""
    out: list[PostureSet] = []
    total = 0
    ik_budget = _IKBudget(MAX_IK_ITERATIONS)
    failed: list[StudyError] = []  # every set's problems, not only the first set's
    for s_i, spec in enumerate(specs):
        k = f"{key}[{s_i}]"
        try:
            q = _posture_set(arm, spec, k, seed, planar_limits, ik_budget)
        except StudyError as e:
            failed.append(e)
            continue
        full = q.shape[0]
        kept = _reduce(q, reduced)
        if kept is not None:
            q = q[kept]
        total += q.shape[0]
        if total > MAX_POSTURES:
            raise StudyError(key, f"{total} postures in all, more than the limit of {MAX_POSTURES}")
        q = np.ascontiguousarray(q)
        q.setflags(write=False)
        out.append(PostureSet(spec.type, q, k, kept, full))
    if failed:
        raise failed[0] if len(failed) == 1 else StudyError.of([p for e in failed for p in e.problems])
    return out


def _posture_set(arm: Arm, spec, k: str, seed: int, planar_limits: dict | None, ik_budget: "_IKBudget") -> np.ndarray:
    """The postures (N, n) [rad] of one posture set, whose key is ``k``."""
    if isinstance(spec, SweepPostures):
        return _sweep(arm, spec, k, planar_limits)
    if isinstance(spec, GridPostures):
        return _grid(arm, spec, k, planar_limits)
    if isinstance(spec, ListPostures):
        return _listed(arm, spec, k, planar_limits)
    if isinstance(spec, RandomPostures):
        return _random(arm, spec, k, seed, planar_limits)
    if isinstance(spec, TaskPointPostures):
        return _task_points(arm, spec, k, planar_limits, ik_budget)
    raise StudyError(f"{k}.type", f"unknown posture set {type(spec).__name__}")  # pragma: no cover - schema


def _sweep(arm: Arm, spec: SweepPostures, k: str, planar_limits: dict | None) -> np.ndarray:
    """One joint swept over ``spec.sweep``, the others at ``spec.fixed``."""
    ax = spec.sweep
    if ax.joint is None:
        raise StudyError(f"{k}.sweep.joint", "missing required key: the name of the swept joint")
    base, (i,) = _fill(arm, spec.fixed, [ax.joint], k)
    _joint_index(arm, ax.joint, f"{k}.sweep.joint")
    q = np.tile(base, (ax.num, 1))
    q[:, i] = _axis(ax)
    check_within_limits(arm, q, f"{k}.sweep", planar_limits)
    return q


def _grid(arm: Arm, spec: GridPostures, k: str, planar_limits: dict | None) -> np.ndarray:
    """The full grid over ``spec.axes`` (the first axis varies slowest), the other joints at ``spec.fixed``."""
    for j, ax in spec.axes.items():
        _joint_index(arm, j, f"{k}.axes.{j}")
        if ax.joint is not None and ax.joint != j:
            raise StudyError(f"{k}.axes.{j}.joint", "a grid axis is named by its key; leave joint out")
    size = math.prod(ax.num for ax in spec.axes.values())  # Python integers: 16 axes of 16 overflow int64
    if size > MAX_POSTURES:
        raise StudyError(f"{k}.axes", f"the grid has {size} postures, more than the limit of {MAX_POSTURES}")
    base, idx = _fill(arm, spec.fixed, list(spec.axes), k)
    mesh = np.meshgrid(*[_axis(ax) for ax in spec.axes.values()], indexing="ij")
    q = np.tile(base, (size, 1))
    for i, m in zip(idx, mesh):
        q[:, i] = m.ravel()
    check_within_limits(arm, q, f"{k}.axes", planar_limits)
    return q


def _listed(arm: Arm, spec: ListPostures, k: str, planar_limits: dict | None) -> np.ndarray:
    """The postures as listed, one row of joint angles [deg] each."""
    n = arm.n_joints
    for p, row in enumerate(spec.angles):
        if len(row) != n:
            raise StudyError(f"{k}.angles[{p}]", f"expected {n} joint angles [deg] (one per joint: "
                                                 f"{', '.join(arm.joint_names)}), got {len(row)}")
    q = np.deg2rad(np.array(spec.angles, dtype=float))
    check_within_limits(arm, q, f"{k}.angles", planar_limits, labels=lambda p, j: f"{k}.angles[{p}][{j}]")
    return q


def _random(arm: Arm, spec: RandomPostures, k: str, seed: int, planar_limits: dict | None) -> np.ndarray:
    """``spec.count`` postures drawn uniformly in the joint ranges, seeded (the set's seed, else the study's)."""
    for j in spec.ranges:
        _joint_index(arm, j, f"{k}.ranges.{j}")
    free = [j for j in arm.joint_names if j not in spec.fixed]
    base, idx = _fill(arm, spec.fixed, free, k)
    lo, hi = _limits_deg(arm, planar_limits)
    rng = np.random.default_rng(spec.seed if spec.seed is not None else seed)
    q = np.tile(base, (spec.count, 1))
    for i in idx:
        j = arm.joint_names[i]
        a, b = spec.ranges.get(j, (lo[i], hi[i]))
        if not (np.isfinite(a) and np.isfinite(b)):
            raise StudyError(f"{k}.ranges.{j}", f"the arm gives no limits for joint {j}; expected a range "
                                                "[min, max] in degrees")
        if a < lo[i] - 1e-9 or b > hi[i] + 1e-9:
            raise StudyError(f"{k}.ranges.{j}", f"[{a:g}, {b:g}] deg leaves the limits of joint {j} "
                                                f"[{lo[i]:g}, {hi[i]:g}] deg")
        q[:, i] = np.deg2rad(rng.uniform(a, b, spec.count))
    check_within_limits(arm, q, k, planar_limits)
    return q


class _IKBudget:
    """The inverse-kinematics iterations a study has left (:data:`MAX_IK_ITERATIONS` in all)."""

    def __init__(self, total: int):
        self.total = total
        self.left = total

    def cap(self, wanted: int) -> int:
        """The iterations the next solve may use: ``wanted``, or what is left (at least one)."""
        return max(1, min(wanted, self.left))

    def spend(self, res: IKResult, key: str, p: int, n_points: int) -> None:
        self.left -= res.iterations
        if self.left <= 0 and not res.converged:
            raise StudyError(key, f"inverse kinematics used up its budget of {self.total} iterations in all at point "
                                  f"{p} of {n_points} (refused to keep check and run bounded in time): give fewer "
                                  "points, a looser tolerance, points well inside the workspace or list postures")


def _task_points(arm: Arm, spec: TaskPointPostures, k: str, planar_limits, ik_budget: _IKBudget) -> np.ndarray:
    task = getattr(arm, "task", "planar")
    if task == "full":
        raise StudyError(f"{k}.type", "task_points need a translational task (arm.task planar or position), got full")
    dim = arm.task_dim
    n = arm.n_joints
    lo, hi = (np.deg2rad(v) for v in _limits_deg(arm, planar_limits))
    if spec.initial is not None:
        if len(spec.initial) != n:
            raise StudyError(f"{k}.initial", f"expected {n} joint angles [deg] (one per joint), got "
                                             f"{len(spec.initial)}")
        q0 = np.deg2rad(np.array(spec.initial, dtype=float))
        if np.any(q0 < lo - 1e-12) or np.any(q0 > hi + 1e-12):
            raise StudyError(f"{k}.initial", "the initial guess is outside the joint limits")
    else:
        bounded = np.isfinite(lo) & np.isfinite(hi)
        mid = np.zeros(n)
        mid[bounded] = 0.5 * (lo[bounded] + hi[bounded])
        q0 = mid + 0.1  # off any symmetric singularity
        q0 = np.clip(q0, lo, hi)
    out = np.empty((len(spec.points), n))
    q = q0
    unmet: list[tuple[str, str]] = []  # every point that cannot be met, not only the first
    for p, point in enumerate(spec.points):
        if len(point) != dim:
            raise StudyError(f"{k}.points[{p}]", f"expected {dim} coordinates [m] for a {task} task, got {len(point)}")
        res = solve_ik(arm, point, q, tolerance=spec.tolerance, max_iterations=ik_budget.cap(spec.max_iterations),
                       damping=spec.damping, limits=(lo, hi))
        ik_budget.spend(res, f"{k}.points[{p}]", p, len(spec.points))
        if not res.converged:
            # one restart from the initial guess before giving up (continuation can wander off)
            res2 = solve_ik(arm, point, q0, tolerance=spec.tolerance,
                            max_iterations=ik_budget.cap(spec.max_iterations), damping=spec.damping, limits=(lo, hi))
            ik_budget.spend(res2, f"{k}.points[{p}]", p, len(spec.points))
            res = res2 if res2.error < res.error else res
        if not res.converged:
            unmet.append((f"{k}.points[{p}]", f"inverse kinematics did not reach {list(point)} (tip error "
                                              f"{res.error:.3g} m after {res.iterations} iterations); the point may "
                                              "be out of reach"))
            continue
        sv = _singular_to_tolerance(arm, res.q, spec.tolerance)
        if sv is not None:
            # a singular posture may be IK's choice, not the point's: other starts may find a regular one
            for shift in _RESTARTS:
                alt = solve_ik(arm, point, np.clip(q0 + shift[:n], lo, hi), tolerance=spec.tolerance,
                               max_iterations=ik_budget.cap(spec.max_iterations), damping=spec.damping,
                               limits=(lo, hi))
                ik_budget.spend(alt, f"{k}.points[{p}]", p, len(spec.points))
                if alt.converged and _singular_to_tolerance(arm, alt.q, spec.tolerance) is None:
                    res = alt
                    break
            else:
                try:
                    _refuse_boundary_point(res.q, sv, point, spec.tolerance, f"{k}.points[{p}]")
                except StudyError as e:
                    unmet.append((e.key, e.message))
                    continue
        out[p] = res.q
        q = res.q
    if unmet:
        raise StudyError.of(unmet)
    return out


#: Shifts [rad] of the initial guess from which IK is tried again when it met a point at a singular posture.
_RESTARTS = tuple(np.array(v) for v in ([0.9, -1.3, 1.1, -0.7, 0.8, -1.2, 1.0], [-1.1, 1.4, -0.9, 1.2, -1.0, 0.7, -0.8],
                                        [2.0, 0.8, -1.6, 0.5, -2.1, 1.3, 0.6]))


def _singular_to_tolerance(arm: Arm, q: np.ndarray, tolerance: float) -> np.ndarray | None:
    """The singular values of the Jacobian at ``q`` where it is singular to within the IK tolerance (see
    :func:`_refuse_boundary_point`), else None."""
    s = np.linalg.svd(arm.posture_data(q[None, :]).J[0], compute_uv=False)
    return s if s[-1] < 2.0 * np.sqrt(tolerance * s[0]) else None


def _refuse_boundary_point(q: np.ndarray, s: np.ndarray, point, tolerance: float, key: str) -> None:
    r"""A point on the boundary of the workspace (an arm stretched or folded to reach it) is met only to within the
    IK tolerance, by a posture singular to within it: the indices there are set by the tolerance, not by the arm.
    Near a boundary the tip gap grows with the square of the distance from the singular posture and the smallest
    singular value of J linearly, so a posture within the tolerance of it has :math:`\sigma_{min} \lesssim
    \sqrt{tol\,\sigma_{max}}`; twice that is refused. ``s`` are the Jacobian's singular values at ``q``."""
    raise StudyError(key, f"{list(point)} is met only at a posture singular to within the IK tolerance "
                          f"({tolerance:g} m) from every start tried ({', '.join(f'{v:.4g}' for v in np.rad2deg(q))} "
                          f"deg, Jacobian condition number {s[0] / s[-1]:.3g}), whose indices depend on the "
                          "tolerance, not the arm: the point is on the boundary of the workspace (the arm stretched "
                          "or folded) or on a singular line of it; move the point, or give postures.initial a "
                          "posture near a regular solution")
