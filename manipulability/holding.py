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

__all__ = ["holding_residuals", "unheld_postures", "HOLD_RTOL"]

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
    m = A.shape[2]
    if not np.all(np.isfinite(G)) or not np.all(np.isfinite(A)):
        raise ValueDomainError("the gravity torques or the alignment are not finite at some posture: the holding "
                               "test needs finite numbers (check the arm's masses)")
    biggest = float(np.max(np.abs(np.concatenate([actuation.lower, actuation.upper]))))
    scale = np.maximum(np.max(np.abs(G), axis=1), np.max(np.abs(A), axis=(1, 2)) * biggest)
    if not np.any(G):
        return np.zeros(N), scale
    # variables per posture: u (m), s+ (n), s- (n); A u + s+ - s- = G
    block = [sp.hstack([sp.csr_matrix(A[p]), sp.identity(n), -sp.identity(n)]) for p in range(N)]
    a_eq = sp.block_diag(block, format="csr")
    cost = np.tile(np.concatenate([np.zeros(m), np.ones(2 * n)]), N)
    lo = np.tile(np.concatenate([actuation.lower, np.zeros(2 * n)]), N)
    hi = np.tile(np.concatenate([actuation.upper, np.full(2 * n, np.inf)]), N)
    res = linprog(cost, A_eq=a_eq, b_eq=G.reshape(-1), bounds=np.column_stack([lo, hi]), method="highs")
    if res.status != 0:
        raise SolverError(f"the holding LP did not solve (HiGHS status {res.status}: {res.message})",
                          status=str(res.status), solver="HIGHS")
    x = res.x.reshape(N, m + 2 * n)
    return np.sum(x[:, m:], axis=1), scale
