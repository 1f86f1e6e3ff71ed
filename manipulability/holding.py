r"""Whether the actuators can hold the arm against gravity: the static test every capability set under gravity rests on.

At rest with no force at the tip the joints need the gravity torque :math:`G(q)`, and the actuators give the joint
torques :math:`A u` with :math:`u` in their box. The arm holds itself at posture :math:`q` when

.. math::
    \exists\, u:\quad A(q)\,u = G(q),\qquad u_{lo} \le u \le u_{hi},

that is when :math:`G(q)` lies in the joint-torque zonotope. Where it does not, the exact force set of the MFE has
no zero-force point (its ``w_m`` and ``w_r`` are 0 there, whatever the design's other strengths), and a redundant
arm's force set may be empty. :func:`holding_residuals` solves one linear program (HiGHS) for all postures at once,

.. math::
    \min \sum_p \|s_p\|_1\quad\text{s.t.}\quad A(q_p)\,u_p + s_p = G(q_p),\ u_{lo} \le u_p \le u_{hi},

whose optimum splits into the per-posture parts :math:`\|s_p\|_1` (the postures do not share variables), the
torque that is missing at each posture (0 where the arm is held).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from .actuation import Actuation
from .arms.base import PostureData
from .errors import SolverError, ValueDomainError

__all__ = ["holding_residuals", "unheld_postures", "HOLD_RTOL", "cone_residuals", "unholdable_postures"]

#: A posture is held when its missing torque is at most this fraction of the torques involved there (the gravity
#: torque and the largest actuator torque): the LP's own feasibility tolerance is about 1e-7 of its data.
HOLD_RTOL = 1e-6


def holding_residuals(data: PostureData, actuation: Actuation) -> np.ndarray:
    r"""The joint torque the actuators cannot give at each posture to hold the arm at rest with no tip force,
    :math:`\min_u \|A(q_p)u - G(q_p)\|_1` over the actuator box, (N,) [N m] (see the module docstring).

    Parameters
    ----------
    data : the posture data (its ``gravity`` :math:`G(q)`, (N, n)).
    actuation : the design (a constant alignment or :math:`A(q)`).
    """
    return _residuals(data, actuation)[0]


def unheld_postures(data: PostureData, actuation: Actuation) -> np.ndarray:
    """Indices of the postures where the actuators cannot hold the arm against gravity (with no tip force): its
    missing torque (:func:`holding_residuals`) is above :data:`HOLD_RTOL` of the torques at that posture (the
    gravity torque and the largest actuator torque)."""
    missing, scale = _residuals(data, actuation)
    return np.flatnonzero(missing > HOLD_RTOL * np.maximum(scale, 1e-300))


def _residuals(data: PostureData, actuation: Actuation) -> tuple[np.ndarray, np.ndarray]:
    """The missing torque per posture (N,) and the size of the torques there (N,), from one LP."""
    G = np.asarray(data.gravity, dtype=float)
    N, n = G.shape
    A = np.asarray(actuation.alignments(data, spanning=False), dtype=float)  # (N, n, m)
    if not np.all(np.isfinite(G)) or not np.all(np.isfinite(A)):
        raise ValueDomainError("the gravity torques or the alignment are not finite at some posture: the holding "
                               "test needs finite numbers (check the arm's masses)")
    biggest = float(np.max(np.abs(np.concatenate([actuation.lower, actuation.upper]))))
    scale = np.maximum(np.max(np.abs(G), axis=1), np.max(np.abs(A), axis=(1, 2)) * biggest)
    if not np.any(G):
        return np.zeros(N), scale
    return _l1_misses(A, G, actuation.lower, actuation.upper, "holding"), scale


def _l1_misses(A: np.ndarray, T: np.ndarray, lo_u: np.ndarray, hi_u: np.ndarray, what: str) -> np.ndarray:
    r"""Per row p, :math:`\min_u \|A_p u - T_p\|_1` with ``lo_u <= u <= hi_u`` (A (N, n, m), T (N, n)), one LP
    (HiGHS); variables per row: u (m), s+ (n), s- (n) with A u + s+ - s- = T."""
    N, n, m = A.shape
    block = [sp.hstack([sp.csr_matrix(A[p]), sp.identity(n), -sp.identity(n)]) for p in range(N)]
    a_eq = sp.block_diag(block, format="csr")
    cost = np.tile(np.concatenate([np.zeros(m), np.ones(2 * n)]), N)
    lo = np.tile(np.concatenate([lo_u, np.zeros(2 * n)]), N)
    hi = np.tile(np.concatenate([hi_u, np.full(2 * n, np.inf)]), N)
    res = linprog(cost, A_eq=a_eq, b_eq=T.reshape(-1), bounds=np.column_stack([lo, hi]), method="highs")
    if res.status != 0:
        raise SolverError(f"the {what} LP did not solve (HiGHS status {res.status}: {res.message})",
                          status=str(res.status), solver="HIGHS")
    return np.sum(res.x.reshape(N, m + 2 * n)[:, m:], axis=1)


def cone_residuals(torques, alignments, lower, upper) -> np.ndarray:
    r"""The joint torque no limits of these actuators can give: per row :math:`p`,
    :math:`\min_u \|A_p u - \tau_p\|_1` over the actuators' directions alone, (N,) [N m].

    Each actuator keeps the kind its box gives it and nothing else of its limits: pull-only where its lower limit
    is at least 0 (a tendon, a muscle), push-only where its upper limit is at most 0 (and its lower below 0),
    two-sided otherwise,

    .. math::
        \min_{u}\ \|A_p u - \tau_p\|_1\quad\text{s.t.}\quad u_j \ge 0\ (\text{lower}_j \ge 0),\quad
        u_j \le 0\ (\text{upper}_j \le 0),\quad u_j \in \mathbb{R}\ \text{otherwise},

    so 0 where :math:`\tau_p` lies in the cone of the (signed) columns of :math:`A_p`: some limits of the same kinds
    give it, however large they must be. Above 0, no budget and no bounds can: only other moment arms (routing) or
    actuators can. One linear program (HiGHS) for all rows, as :func:`holding_residuals`.

    Parameters
    ----------
    torques : the joint torques to give, (N, n) [N m] (the gravity torques :math:`G(q)` of the postures).
    alignments : the alignment, (n, m) for all rows or (N, n, m) one per row.
    lower, upper : the actuators' limits, (m,) (only their signs count).
    """
    T = np.atleast_2d(np.asarray(torques, dtype=float))
    N, n = T.shape
    A = np.asarray(alignments, dtype=float)
    A = np.broadcast_to(A, (N,) + A.shape) if A.ndim == 2 else A
    if A.shape[:2] != (N, n):
        raise ValueDomainError(f"the alignments must have shape ({n}, m) or ({N}, {n}, m) for {N} torques of {n} "
                               f"joints, got {np.asarray(alignments).shape}")
    m = A.shape[2]
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    lo_u = np.where(lower >= 0, 0.0, -np.inf)  # pull-only (a box [0, 0] counts as one: "lower limit 0")
    hi_u = np.where((upper <= 0) & (lower < 0), 0.0, np.inf)  # push-only
    if lo_u.shape != (m,) or hi_u.shape != (m,):
        raise ValueDomainError(f"lower and upper must have one limit per actuator ({m}), got {np.shape(lower)} and "
                               f"{np.shape(upper)}")
    if not np.all(np.isfinite(T)) or not np.all(np.isfinite(A)):
        raise ValueDomainError("the torques or the alignments are not finite: the cone test needs finite numbers")
    if not np.any(T):
        return np.zeros(N)
    # the cone does not change when a column of A_p or the row tau_p is scaled by a positive number (u is unbounded
    # in its sign's direction), so both are scaled to 1 for the LP (exact) and the residual is scaled back
    size = np.max(np.abs(T), axis=1)
    size = np.where(size > 0, size, 1.0)
    col = np.max(np.abs(A), axis=1, keepdims=True)
    A = A / np.where(col > 0, col, 1.0)
    return _l1_misses(A, T / size[:, None], lo_u, hi_u, "cone") * size


def unholdable_postures(data: PostureData, actuation: Actuation) -> np.ndarray:
    r"""Indices of the postures where no limits of these actuators can hold the arm against gravity (with no tip
    force): the gravity torque :math:`G(q)` is outside the cone of the actuators' signed moment arms
    (:func:`cone_residuals` above :data:`HOLD_RTOL` of :math:`\max_i |G_i(q)|`),

    .. math::
        \nexists\, u:\quad A(q)\,u = G(q),\qquad u_j \ge 0\ \text{for a pull-only actuator}\ (u_{lo,j} \ge 0),

    (:math:`u_j \le 0` for a push-only one, free for a two-sided one). These postures are among
    :func:`unheld_postures` whatever the design's limits: a larger budget or wider bounds cannot hold them, other
    moment arms (routing) or other actuators can.
    """
    G = np.asarray(data.gravity, dtype=float)
    A = np.asarray(actuation.alignments(data, spanning=False), dtype=float)  # (N, n, m)
    missing = cone_residuals(G, A, actuation.lower, actuation.upper)
    return np.flatnonzero(missing > HOLD_RTOL * np.maximum(np.max(np.abs(G), axis=1), 1e-300))
