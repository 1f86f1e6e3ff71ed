r"""The bounded-variable dual simplex of the section supports, compiled (numba; internal).

For each of D objective rows ``c`` it solves :math:`\max c^T u` s.t. :math:`E u = e`, :math:`lo \le u \le hi`
(``E`` r x m, r small) from a starting basis (r columns of ``E``): every non-basic effort sits at the bound its
reduced cost points to (dual feasible for any objective), and while a basic effort lies outside its box it leaves at
the violated bound, the entering effort chosen by the dual ratio test; the r x r basis inverse is kept by rank-one
updates and refreshed every 20 steps. It is the algorithm of :func:`manipulability.section.batch_support`, written
per direction with scalar loops: the vectorised numpy form spent most of its time on per-step array overheads (about
25 microseconds per support at m = 50, against about 3 here).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Status codes per direction: converged, not converged in the step limit (the caller hands it to HiGHS), no
#: entering effort (the LP is infeasible).
CONVERGED, STEP_LIMIT, INFEASIBLE = 0, 1, 2


@njit(cache=True)
def _inverse(E, B, out):  # pragma: no cover - compiled
    """``out = E[:, B]^-1`` by Gauss-Jordan with partial pivoting (r is small: LAPACK's call costs more)."""
    r = B.size
    M = np.empty((r, 2 * r))
    for i in range(r):
        for k in range(r):
            M[i, k] = E[i, B[k]]
            M[i, r + k] = 1.0 if i == k else 0.0
    for col in range(r):
        piv = col
        for i in range(col + 1, r):
            if abs(M[i, col]) > abs(M[piv, col]):
                piv = i
        if piv != col:
            for k in range(2 * r):
                M[col, k], M[piv, k] = M[piv, k], M[col, k]
        d = M[col, col]
        for k in range(2 * r):
            M[col, k] /= d
        for i in range(r):
            if i != col:
                f = M[i, col]
                if f != 0.0:
                    for k in range(2 * r):
                        M[i, k] -= f * M[col, k]
    for i in range(r):
        for k in range(r):
            out[i, k] = M[i, r + k]


@njit(cache=True)
def _price(c, E, B, Binv, isb, at_hi, tola, s, y):  # pragma: no cover - compiled
    """Reduced costs ``s = c - E^T y`` (``B^T y = c_B``) and each non-basic effort at the bound its cost points to
    (``at_hi``; ties within ``tola`` keep their bound)."""
    r, m = E.shape
    for k in range(r):
        y[k] = 0.0
        for t in range(r):
            y[k] += c[B[t]] * Binv[t, k]
    for j in range(m):
        s[j] = c[j]
    for k in range(r):  # j innermost: independent, vectorisable
        for j in range(m):
            s[j] -= y[k] * E[k, j]
    for j in range(m):
        at_hi[j] = (not isb[j]) and (s[j] > tola or (at_hi[j] and s[j] >= -tola))


@njit(cache=True)
def _basics(E, e, lo, hi, span, B, Binv, x, xB, below, rhs):  # pragma: no cover - compiled
    """The basic efforts ``xB = B^-1 (e - E x)`` and ``below = lo_B - xB``; returns (the most violated basic
    position, its violation relative to its range)."""
    r, m = E.shape
    p, worst = 0, -np.inf
    for k in range(r):
        rhs[k] = e[k]
    for j in range(m):  # k innermost: r independent sums
        for k in range(r):
            rhs[k] -= E[k, j] * x[j]
    for t in range(r):
        v = 0.0
        for k in range(r):
            v += Binv[t, k] * rhs[k]
        xB[t] = v
        below[t] = lo[B[t]] - v
        viol = max(below[t], v - hi[B[t]]) / span[B[t]]
        if viol > worst:
            p, worst = t, viol
    return p, worst


@njit(cache=True)
def _entering(E, Binv, p, to_lo, isb, at_hi, s, alpha):  # pragma: no cover - compiled
    """The dual ratio test for the leaving basic position ``p``: the entering effort, or -1 if none is eligible
    (alpha = row p of B^-1 E; alpha > 0 where the leaving goes to lo and the entering sits at hi, and so on)."""
    r, m = E.shape
    for j in range(m):
        alpha[j] = 0.0
    for k in range(r):  # j innermost: independent, vectorisable
        for j in range(m):
            alpha[j] += Binv[p, k] * E[k, j]
    amax = 0.0
    for j in range(m):
        amax = max(amax, abs(alpha[j]))
    q, best = -1, np.inf
    for j in range(m):
        a = alpha[j]
        if isb[j] or not abs(a) > 1e-12 * amax or (a > 0) != (to_lo == at_hi[j]):
            continue
        if abs(s[j]) / abs(a) < best:
            q, best = j, abs(s[j]) / abs(a)
    return q


@njit(cache=True)
def _pivot(E, Binv, p, q, w, piv):  # pragma: no cover - compiled
    """The rank-one update of ``Binv`` when column ``q`` replaces basic position ``p``."""
    r = E.shape[0]
    for t in range(r):  # w = B^-1 a_q
        w[t] = 0.0
        for k in range(r):
            w[t] += Binv[t, k] * E[k, q]
    for k in range(r):
        piv[k] = Binv[p, k] / w[p]
    for t in range(r):
        for k in range(r):
            Binv[t, k] = piv[k] if t == p else Binv[t, k] - w[t] * piv[k]


@njit(cache=True)
def _one(c, E, e, lo, hi, span, B, x, limit, feas):  # pragma: no cover - compiled
    """Solve one direction in place: ``B`` (r,) the basis, ``x`` (m,) the efforts; returns the status code."""
    r, m = E.shape
    isb = np.zeros(m, dtype=np.bool_)
    at_hi = np.zeros(m, dtype=np.bool_)
    for t in range(r):
        isb[B[t]] = True
    Binv = np.empty((r, r))
    _inverse(E, B, Binv)
    cmax = 0.0
    for j in range(m):
        cmax = max(cmax, abs(c[j]))
    tola = 1e-12 * max(cmax, 1e-300)
    s, alpha = np.empty(m), np.empty(m)  # work arrays
    xB, below, y, rhs, w, piv = np.empty(r), np.empty(r), np.empty(r), np.empty(r), np.empty(r), np.empty(r)
    steps = 0
    while True:
        steps += 1
        if steps % 20 == 0:
            _inverse(E, B, Binv)
        _price(c, E, B, Binv, isb, at_hi, tola, s, y)
        for j in range(m):
            x[j] = hi[j] if at_hi[j] else (0.0 if isb[j] else lo[j])
        p, worst = _basics(E, e, lo, hi, span, B, Binv, x, xB, below, rhs)
        if worst <= feas or steps > limit:
            for t in range(r):
                x[B[t]] = xB[t]
            return CONVERGED if worst <= feas else STEP_LIMIT
        to_lo = below[p] > 0  # the leaving effort goes to this bound
        q = _entering(E, Binv, p, to_lo, isb, at_hi, s, alpha)
        if q < 0:
            return INFEASIBLE
        at_hi[B[p]] = not to_lo
        isb[B[p]] = False
        isb[q] = True
        B[p] = q
        _pivot(E, Binv, p, q, w, piv)


@njit(cache=True)
def dual_simplex(C, E, e, lo, hi, bases, limit, feas):  # pragma: no cover - compiled
    """Supports for the D objective rows ``C`` (D, m) from ``bases`` (D, r): ``(x (D, m), bases (D, r), status (D,))``
    with ``x`` clipped to the box; ``status`` per :data:`CONVERGED`, :data:`STEP_LIMIT`, :data:`INFEASIBLE`."""
    D, m = C.shape
    span = np.empty(m)
    for j in range(m):
        span[j] = max(hi[j] - lo[j], 1e-300)
    x = np.empty((D, m))
    B = np.empty_like(bases)
    for i in range(D):
        for t in range(bases.shape[1]):
            B[i, t] = bases[i, t]
    status = np.zeros(D, dtype=np.int64)
    for i in range(D):
        status[i] = _one(C[i], E, e, lo, hi, span, B[i], x[i], limit, feas)
        for j in range(m):
            x[i, j] = min(max(x[i, j], lo[j]), hi[j])
    return x, B, status
