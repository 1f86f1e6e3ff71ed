r"""The terms of the NLP back end (:mod:`optimize.nlp`): each objective's per-posture index as a CasADi function.

Symbols: ``r`` (m,) the half-ranges (box centres :math:`\rho_j r_j`), ``a`` (n_free,) the free alignment values,
``A`` the alignment with those entries symbolic (``None`` where the moment arms change with the posture: then
:math:`A(q_i)` enters each posture's constants, through the output generators :math:`G A`, the factor :math:`K`,
the facet and support rows, and the alignment is never free); ``c`` one posture's constants (Jacobian,
output map, facet rows) as a symbol, ``const`` (n_c, N) their values (column-major per matrix, :func:`flat`);
``aux`` one posture's auxiliary variables (epigraph bounds); ``g`` its constraints, all :math:`g \ge 0`. Every index
is written without an SVD:

* **paper ellipsoid** (eq. 18, :func:`ellipsoid_term`): the Gram matrix :math:`S = K^T L^{-2} K`,
  :math:`K = c_{comp}^{-1}A^{+}Q`, :math:`A^+ = A^T(AA^T)^{-1}` (semi-axes :math:`\lambda_i(S)^{-1/2}`; MFE of any arm
  without gravity, DME/IME of square arms), or for a redundant arm's DME/IME the shape
  :math:`P = c_{comp}^2 G (A^{+T}L^{-2}A^{+})^{-1} G^T` (semi-axes :math:`\lambda_i(P)^{1/2}`):

  .. math::
      w_v = \det S^{-1/2}\ (\det P^{1/2}),\qquad
      w_m \ge \tau \iff I - \tau^2 S \succeq 0\ (P - \tau^2 I \succeq 0),\qquad
      w_r^2 \ge w \iff \exists s:\ sI - S \succeq 0,\ S - w s I \succeq 0,

  the matrix inequalities as "every principal minor >= 0" (smooth, exact for PSD). For k = 2,
  :math:`w_r \ge w \iff w^2\operatorname{tr}^2 \le (1 + w^2)^2\det`: the closed-form eigenvalues would put a
  square root that is not differentiable where the isotropic optimum lies; this form has no such point. The variable
  of ``w_m`` is :math:`\tau` itself (scaled), not :math:`\lambda_{max}(S) = \tau^{-2}`: the objective is then linear
  in it, where :math:`s^{-1/2}` of an epigraph bound :math:`s \ge \lambda_{max}(S)` flattens as the design gets worse
  (its gradient :math:`s^{-3/2}/2` vanishes), so that IPOPT crawled for thousands of iterations from a poor start, or
  stopped there "acceptable" at a w_m near 0 (issue 12: a Pareto front over free moment arms, 7.6 minutes). The
  variable is bounded above by twice a ceiling no design of the space exceeds (:meth:`_ScaledShape.w_m_ceiling`).
* **exact polytope** (:func:`polytope_term`): inradius :math:`t \le h_i(r, a)` over the candidate facets
  (:class:`FacetRows`; with free alignment the normals are symbolic cofactor normals, unnormalised:
  :math:`t\|\nu_i\| \le h(\nu_i)`), volume
  :math:`2^k\sum_{|S|=k}|\det g_S|\prod_{j\in S}r_j/\mathrm{vol}(\mathbb{B}^k)`, :math:`w_r = t / R` with
  :math:`R^2 \ge \|y_c\|^2` over the images of all box corners, support :math:`h(d)`.
* **MVIE** (:func:`mvie_term`): :math:`\{Lx + x_c\}`, :math:`L` lower-triangular per posture,
  :math:`\|L^T \nu_i\|^2 \le (h_i - \nu_i\cdot x_c)^2`, :math:`w_v = \prod_i L_{ii}`.
* **velocity** (square arms, :func:`velocity_term`): :math:`t^2 \|J^{-T}a_j\|^2 \le v_j^2` for the inradius of
  :math:`\{J\dot q : |A^T\dot q| \le v\}`.

With ``failures`` a term is the worst over the single-actuator failures: one expression per failed half-range vector
under an epigraph variable, or, for numeric facet rows, the rows of every failed design side by side.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np
import scipy.linalg

from manipulability import zonotope
from manipulability.arms.base import PostureData
from manipulability.output_maps import image_maps

from . import _prepare
from .design_space import DesignSpace
from .objectives import Objective

__all__ = ["Term", "DesignSymbols", "FacetRows", "ellipsoid_term", "polytope_term", "mvie_term", "velocity_term",
           "symbolic_alignment", "flat"]

_TINY = 1e-14  # the floor of auxiliaries that must stay positive


@dataclass(frozen=True, eq=False)
class Term:
    """One objective per posture: ``fun(r, a, aux, c) -> (value, log value, g)`` with ``n_g`` constraints, ``n_aux``
    auxiliaries in ``[aux_lb, aux_ub]`` started by ``init_aux(r0, a0) -> (n_aux, N)``, the constants ``const``;
    ``needs_positive_r`` when it divides by the half-ranges, ``holds`` rows ``(e, C)``, ``e + C r >= 0``, the design
    must meet for the set to exist (:attr:`optimize._prepare.FacetData.hold`); ``inside`` the facet rows ``(e (N, F),
    C (N, F, m))`` whose least ``e + C r`` is the inradius about the operating point, for a term whose variables
    need that point strictly inside the set (polytope ``w_r``, a geomean of inradii)."""

    objective: Objective
    n_aux: int
    aux_lb: np.ndarray
    aux_ub: np.ndarray
    const: np.ndarray
    fun: ca.Function
    init_aux: Callable[[np.ndarray, np.ndarray], np.ndarray]
    n_g: int
    needs_positive_r: bool = False
    holds: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    inside: tuple[np.ndarray, np.ndarray] | None = None


def flat(arr: np.ndarray) -> np.ndarray:
    """(N, rows, cols) -> (rows * cols, N), column-major per posture (as :func:`casadi.reshape` reads it)."""
    return np.transpose(arr, (0, 2, 1)).reshape(arr.shape[0], -1).T


def symbolic_alignment(space: DesignSpace, a):
    """The start's alignment matrix with the free entries replaced by the symbols ``a`` (SX or MX)."""
    A = (ca.MX if isinstance(a, ca.MX) else ca.SX)(ca.DM(space.start.alignment))
    for i, e in enumerate(space.free_alignment):
        A[e.joint, e.actuator] = a[i]
    return A


def _principal_minors(M) -> list:
    idx = [list(s) for size in range(1, M.shape[0] + 1) for s in itertools.combinations(range(M.shape[0]), size)]
    return [ca.det(M[s, s]) for s in idx]


class DesignSymbols:
    """The symbolic design of one NLP (``r``, ``a``, ``A``; see module) and the data its terms read: the space, the
    posture data, sizes ``m, n, k, N`` and the actuators' ``centre_ratio`` (:attr:`DesignSpace.centre_ratio`)."""

    def __init__(self, space: DesignSpace, data: PostureData):
        self.space, self.data = space, data
        self.m, self.n, self.k, self.N = space.n_actuators, space.n_joints, data.J.shape[1], data.n_postures
        self.centre_ratio = space.centre_ratio
        self.r = ca.SX.sym("r", self.m)
        self.a = ca.SX.sym("a", len(space.free_alignment))
        #: the alignment as :mod:`optimize._prepare` takes it (:meth:`DesignSpace.fixed_alignment`): the start's
        #: (n, m), or A(q) at the postures (N, n, m)
        self.fixed_alignment = space.fixed_alignment(data)
        #: A(q) (N, n, m) where the moment arms change with the posture, else None
        self.alignments = self.fixed_alignment if space.start.posture_dependent else None
        self.A = symbolic_alignment(space, self.a) if self.alignments is None else None

    @property
    def symbolic_A(self) -> ca.SX:
        """The alignment with its free entries symbolic (a space without A(q): only there is the alignment one
        matrix, and only there can it be free)."""
        if self.A is None:
            raise AssertionError("moment arms that change with the posture have no one symbolic alignment")
        return self.A

    def term(self, o: Objective, name: str, aux, c, const, outputs: tuple, bounds: tuple = ((), ()), init=None,
             **extra) -> Term:
        """The :class:`Term` of ``outputs = (value, log value, g)``, auxiliaries ``aux`` in ``bounds``."""
        g = ca.vertcat(*outputs[2]) if len(outputs[2]) else ca.SX(0, 1)
        g = g if g.numel() else ca.SX(0, 1)
        f = ca.Function(name, [self.r, self.a, aux, c], [outputs[0], outputs[1], g])
        lb, ub = (np.asarray(b, dtype=float).reshape(aux.numel()) for b in bounds)
        return Term(o, int(aux.numel()), lb, ub, const, f, init or self._no_aux, int(g.numel()), **extra)

    def _no_aux(self, r0, a0) -> np.ndarray:
        return np.zeros((0, self.N))

    def failure_variants(self, o: Objective) -> list:
        """``[r]``, or with ``failures`` ``r`` with each actuator's half-range zero in turn."""
        variants = []
        for j in range(self.m if o.failures else 0):
            rj = ca.SX(self.r)
            rj[j] = 0
            variants.append(rj)
        return variants or [self.r]

    def support_sum(self, v, directions, r):
        r""":math:`\sum_j r_j(\rho_j\, v\cdot d_j + |v\cdot d_j|)` (the actuator box's support along ``v``,
        :func:`manipulability.zonotope.support_coefficient`) over the columns or generators ``directions``.

        Written with the dot product twice, not through ``support_coefficient``: one shared node changes CasADi's
        derivatives in the last bit, and that moves ill-conditioned IPOPT runs (free alignment, ties, polytope w_r:
        2.5e-3 in the value)."""
        rho = self.centre_ratio
        return sum(r[j] * (rho[j] * ca.dot(v, directions[j]) + ca.fabs(ca.dot(v, directions[j])))
                   for j in range(self.m))

    def worst_variant_term(self, o: Objective, name: str, c, const, exprs: list, *, floor: float,
                           lower: float) -> Term:
        """One expression per failure variant: the expression, or with failures its minimum through an epigraph
        variable (bounded below by ``lower``, started just below the smallest variant but not below ``floor``)."""
        if len(exprs) == 1:
            return self.term(o, name, ca.SX.sym("aux", 0), c, const, (exprs[0], ca.log(exprs[0]), []))
        aux = ca.SX.sym("aux", 1)
        variants = ca.Function(f"{name}_variants", [self.r, self.a, c], [ca.vertcat(*exprs)])

        def init(r0, a0):
            z = np.array(variants.map(self.N)(r0, a0, const))
            return (np.maximum(np.min(z, axis=0), floor) * (1 - 1e-3))[None, :]

        return self.term(o, name, aux, c, const, (aux[0], ca.log(aux[0]), [e - aux[0] for e in exprs]),
                         ([lower], [np.inf]), init)


# -- paper ellipsoid ------------------------------------------------------------------------------------------------

def _largest_half_ranges(space: DesignSpace) -> np.ndarray:
    """The largest half-range each actuator may take, (m,): its upper bound or the whole budget, whichever is less
    (the start's with fixed limits)."""
    if not space.limits_free:
        return np.asarray(space.start.half_range, dtype=float)
    return np.minimum(space.upper, space.total / space.budget_weights)


def _null_basis(sym: DesignSymbols):
    """A basis of the null space of the alignment (m, m - n): orthonormal for a fixed alignment; with free entries
    ``[-A_S^-1 A_T; I]`` over the n columns ``S`` best conditioned at the start (symbolic, permuted back)."""
    A0 = np.asarray(sym.space.start.alignment, dtype=float)
    if not sym.space.alignment_free:
        return ca.DM(scipy.linalg.null_space(A0))
    n, m = A0.shape
    best = max(itertools.combinations(range(m), n), key=lambda S: abs(np.linalg.det(A0[:, list(S)])))
    rest = [j for j in range(m) if j not in best]
    A = sym.symbolic_A
    Z = ca.SX(m, m - n)
    Z[list(best), :] = -ca.solve(A[:, list(best)], A[:, rest])
    Z[rest, :] = ca.SX.eye(m - n)
    return Z


def _distribution_form(sym: DesignSymbols):
    r"""The actuator-space matrix :math:`\Phi` of the P-form, :math:`P = c_{comp}^2\,(GA)\,\Phi\,(GA)^T`:

    .. math::
        \Phi = D - DZ\,(Z^TDZ)^{-1}Z^TD,\qquad D = L^2,\quad AZ = 0,

    since :math:`(A^{+T}L^{-2}A^+)^{-1} = AA^T (AL^{-2}A^T)^{-1} AA^T` and
    :math:`b^T(AL^{-2}A^T)^{-1}b = \min\{x^TL^2x : Ax = b\} = b^TA^{+T}\Phi A^+b` (x = A^+b + Zw). Written in
    :math:`L^2`, not :math:`L^{-2}`: a small half-range is then a small entry, not a huge one (the inverse of
    :math:`A^{+T}L^{-2}A^+` by CasADi's minor expansion lost every digit as a half-range approached its floor, so
    IPOPT followed a false ascent into it and failed from every start). :math:`Z^TDZ` by a Cholesky factor
    :math:`R^TR`: :math:`\Phi = D - W^TW`, :math:`W = R^{-T}Z^TD`."""
    D = ca.diag(sym.r**2)
    Z = _null_basis(sym)
    if Z.shape[1] == 0:
        return D
    DZ = D @ Z
    W = ca.solve(ca.chol(Z.T @ DZ).T, DZ.T)
    return D - W.T @ W


class _ScaledShape:
    r"""One posture's shape matrix (:math:`S` if ``s_form``, else :math:`P`) of ``(r, a, c)`` divided by its largest
    eigenvalue at the start design (``scale`` (N,), the last entry of ``c``), so that the constraints of different
    postures have comparable magnitudes (IPOPT converges in far fewer iterations)."""

    def __init__(self, sym: DesignSymbols, o: Objective):
        self.sym, self.s_form = sym, _prepare.s_form(o.measure, sym.data)
        self._trace_floor = np.zeros(sym.N)  # of tr S over the design space (S-form; set by _shape)
        M, c, const = self._shape(sym, o)
        self._matrix, self._raw_const = ca.Function("mat", [sym.r, sym.a, c], [M]), const
        r_start = np.maximum(sym.space.project_limits(sym.space.start.half_range), 1e-6 * sym.space.total)
        self.scale = np.maximum(self.eigenvalues(r_start, sym.space.alignment_values())[:, -1], 1e-300)
        self.const = np.vstack([const, self.scale[None, :]])
        self.c = ca.SX.sym("cs", self.const.shape[0])
        self.matrix = ca.substitute(M, c, self.c[:-1]) / self.c[-1]
        self.log_scale = ca.log(self.c[-1])
        self.I = ca.SX.eye(sym.k)

    def _shape(self, sym: DesignSymbols, o: Objective):
        data, m, n, k = sym.data, sym.m, sym.n, sym.k
        inv_r2 = 1.0 / sym.r**2
        if self.s_form and not sym.space.alignment_free:
            K_num = _prepare.ellipsoid_factor(data, sym.fixed_alignment, o.measure, o.c_comp, o.payload_mass)
            self._trace_floor = np.einsum("pjk,pjk,j->p", K_num, K_num, 1.0 / _largest_half_ranges(sym.space) ** 2)
            c = ca.SX.sym("c", m * k)
            K = ca.reshape(c, m, k)
            return K.T @ ca.diag(inv_r2) @ K, c, flat(K_num)
        A = sym.symbolic_A  # the P-form with A(q) is declined (optimize.nlp.nlp_support)
        if self.s_form:
            A_pinv = ca.solve(A @ A.T, A).T if sym.space.alignment_free else \
                ca.DM(np.linalg.pinv(sym.space.start.alignment))
            Q = np.swapaxes(data.J, 1, 2) if o.measure == "MFE" else np.linalg.inv(
                image_maps(data, o.measure, o.payload_mass)[0])
            # ||K||_F >= ||Q||_F / (c sigma_max(A)) and sigma_max(A) <= ||A||_F <= its largest value in the bounds
            A_big = np.abs(sym.space.start.alignment)
            for e in sym.space.free_alignment:
                A_big[e.joint, e.actuator] = max(abs(e.low), abs(e.high))
            self._trace_floor = np.sum(Q**2, axis=(1, 2)) / (o.c_comp**2 * np.sum(A_big**2) *
                                                             np.max(_largest_half_ranges(sym.space)) ** 2)
            c = ca.SX.sym("c", n * k)
            K = (A_pinv @ ca.reshape(c, n, k)) / o.c_comp
            return K.T @ ca.diag(inv_r2) @ K, c, flat(Q)
        c = ca.SX.sym("c", k * n)
        generators = ca.reshape(c, k, n) @ A  # G A (k, m)
        P = o.c_comp**2 * (generators @ _distribution_form(sym) @ generators.T)
        return 0.5 * (P + P.T), c, flat(image_maps(data, o.measure, o.payload_mass)[0])

    def w_m_ceiling(self) -> np.ndarray:
        r"""An upper bound on ``w_m`` over the whole design space, per posture (N,) (S-form only):

        .. math::
            w_m^2 = \lambda_{max}(S)^{-1} \le k / \operatorname{tr} S,\qquad
            \operatorname{tr} S = \sum_j \|k_j\|^2 / r_j^2 \ge \sum_j \|k_j\|^2 / \bar r_j^2

        with :math:`\bar r_j` the largest half-range the space allows actuator j; with free alignment
        :math:`\operatorname{tr} S \ge \|K\|_F^2 / \max_j \bar r_j^2` and
        :math:`\|K\|_F \ge \|Q\|_F / (c_{comp}\,\sigma_{max}(A))`, :math:`\sigma_{max}(A) \le \|A\|_F` at its
        largest over the coefficient bounds. Loose (several times the optimum), but it keeps IPOPT's iterates in a
        bounded set: unbounded, a start far from a Pareto bound could drive ``w_m``'s variable up while restoring
        feasibility and loop in IPOPT's emergency mode to the iteration limit."""
        with np.errstate(divide="ignore"):
            return np.sqrt(self.sym.k / self._trace_floor)

    def eigenvalues(self, r0, a0) -> np.ndarray:
        """The unscaled matrices' eigenvalues at a design, (N, k) ascending."""
        k, N = self.sym.k, self.sym.N
        Ms = np.transpose(np.array(self._matrix.map(N)(r0, a0, self._raw_const)).reshape(k, N, k), (1, 0, 2))
        return np.linalg.eigvalsh(0.5 * (Ms + np.swapaxes(Ms, 1, 2)))

    def term(self, o: Objective, aux, outputs: tuple, bounds: tuple = ((), ()), init=None) -> Term:
        return self.sym.term(o, f"ell_{o.index}", aux, self.c, self.const, outputs, bounds, init,
                             needs_positive_r=True)


def ellipsoid_term(sym: DesignSymbols, o: Objective) -> Term:
    """The paper ellipsoid's ``o.index`` (see module); a k = 2 ``w_r`` is one constraint per posture instead of two
    matrix inequalities."""
    shape = _ScaledShape(sym, o)
    M, scale, log_scale = shape.matrix, shape.c[-1], shape.log_scale
    if o.index == "w_v":
        log_v = (-0.5 if shape.s_form else 0.5) * (ca.log(ca.det(M)) + sym.k * log_scale)
        return shape.term(o, ca.SX.sym("aux", 0), (ca.exp(log_v), log_v, []))
    aux = ca.SX.sym("aux", 1 if o.index == "w_m" or sym.k == 2 else 2)
    if o.index == "w_m" and shape.s_form:  # v^2 <= scale / lambda_max(S), w_m = v scale^-1/2 (linear in v)
        v = aux[0]
        v_max = 2.0 * float(np.max(shape.w_m_ceiling() * np.sqrt(shape.scale)))  # twice a bound no design exceeds
        return shape.term(o, aux, (v / ca.sqrt(scale), ca.log(v) - 0.5 * log_scale,
                                   _principal_minors(shape.I - v**2 * M)), ([_TINY], [v_max]),
                          lambda r0, a0: (np.maximum(shape.eigenvalues(r0, a0)[:, -1] / shape.scale, 1e-300) ** -0.5
                                          * (1 - 1e-2))[None])
    if o.index == "w_m":  # u <= lambda_min(P) / scale, w_m = (u scale)^1/2
        u = aux[0]
        return shape.term(o, aux, (ca.sqrt(u * scale), 0.5 * (ca.log(u) + log_scale),
                                   _principal_minors(M - u * shape.I)), ([_TINY], [np.inf]),
                          lambda r0, a0: (shape.eigenvalues(r0, a0)[:, 0] / shape.scale * (1 - 1e-2))[None])
    return _ellipsoid_isotropy(shape, o, aux)


def _ellipsoid_isotropy(shape: _ScaledShape, o: Objective, aux) -> Term:
    r"""The ellipsoid's ``w_r`` from the shape matrix ``M`` (scaled at the start design; in the P-form divided by its
    trace as well, :math:`\hat M = M / \operatorname{tr} M`).

    The P-form's matrix shrinks toward 0 as half-ranges approach their floor (the set collapses), and the rows below
    are homogeneous in it: unnormalised they vanished there, and IPOPT met them with any isotropy (it reported
    w_r = 1 at designs whose w_r was 0.58). :math:`w_r` does not depend on the size, so the trace-normalised rows
    state the same bound with no such point; the S-form's matrix grows instead, and keeps its rows."""
    M = shape.matrix if shape.s_form else shape.matrix / ca.trace(shape.matrix)

    def eigenvalues(r0, a0):
        lam = shape.eigenvalues(r0, a0)
        return lam / (shape.scale[:, None] if shape.s_form else np.sum(lam, axis=1, keepdims=True))

    if aux.numel() == 1:
        # q = lambda_min / lambda_max: det / tr^2 = q / (1 + q)^2 increases with q, so w_r = sqrt(q) >= w  <=>
        # w^2 tr^2 <= (1 + w^2)^2 det (one smooth constraint, w in [0, 1])
        w = aux[0]

        def init_2d(r0, a0):
            lam = shape.eigenvalues(r0, a0)
            return (0.98 * np.sqrt(np.maximum(lam[:, 0], 0) / lam[:, -1]))[None, :]

        return shape.term(o, aux, (w, ca.log(w), [(1 + w**2) ** 2 * ca.det(M) - w**2 * ca.trace(M) ** 2]),
                          ([_TINY], [1.0]), init_2d)
    # any k: s >= lambda_max, w s <= lambda_min (of M), w_r = sqrt(w) (S-form and P-form alike)
    s, w = aux[0], aux[1]

    def init(r0, a0):
        lam = eigenvalues(r0, a0)
        s0 = lam[:, -1] * (1 + 1e-2) + 1e-12
        return np.vstack([s0, 0.98 * lam[:, 0] / s0])

    return shape.term(o, aux, (ca.sqrt(w), 0.5 * ca.log(w),
                               _principal_minors(s * shape.I - M) + _principal_minors(M - w * s * shape.I)),
                      ([_TINY, _TINY], [np.inf, 1.0]), init)


# -- exact polytope -------------------------------------------------------------------------------------------------

def _image_consts(sym: DesignSymbols, o: Objective) -> np.ndarray:
    """The image map ``G`` and bias ``b`` of :func:`manipulability.output_maps.image_maps` per posture; with A(q)
    the generators ``G A(q)`` themselves (k x m) in place of ``G``."""
    G, b = image_maps(sym.data, o.measure, o.payload_mass)
    return np.vstack([flat(G if sym.alignments is None else G @ sym.alignments), b.T])


def _image_generators(sym: DesignSymbols, c) -> tuple[list, ca.SX]:
    """The generators ``G a_j`` and bias ``b`` read from the constants of :func:`_image_consts` (symbolic in the
    free alignment, read as constants with A(q))."""
    if sym.alignments is not None:
        G = ca.reshape(c[: sym.k * sym.m], sym.k, sym.m)
        return [G[:, j] for j in range(sym.m)], c[sym.k * sym.m: sym.k * sym.m + sym.k]
    G = ca.reshape(c[: sym.k * sym.n], sym.k, sym.n)
    return [G @ sym.symbolic_A[:, j] for j in range(sym.m)], c[sym.k * sym.n: sym.k * sym.n + sym.k]


def _cofactor(vectors: list):
    return ca.vertcat(*zonotope.cofactor_normal(ca.horzcat(*vectors).T, ca.det))


class FacetRows:
    r"""The candidate facets of one objective's exact set as CasADi rows and the constants ``const`` they read.

    With fixed alignment the numeric rows :math:`e + Cr` of :func:`optimize._prepare.facets` (unit normals, first in
    ``const`` with ``normals``; with failures the rows of each failed design side by side); with free alignment
    symbolic normals :math:`\nu` (cofactor normals of the generators) and supports :math:`h(\nu)`. ``holds``: the rows
    the design must meet (:attr:`Term.holds`).
    """

    def __init__(self, sym: DesignSymbols, o: Objective, *, normals: bool = False):
        self.sym, self.o, self.numeric = sym, o, not sym.space.alignment_free
        self.holds: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
        if not self.numeric:
            self.const = np.vstack([flat(sym.data.J), sym.data.gravity.T]) if o.measure == "MFE" else \
                _image_consts(sym, o)
            return
        data = _prepare.facets(sym.data, sym.fixed_alignment, sym.centre_ratio, o.measure, o.payload_mass)
        unit, self.e, self.C = data.normals, data.e, data.C
        self.holds = () if data.hold is None else (data.hold,)
        if o.failures:
            unit, (self.e, self.C) = np.concatenate([unit] * sym.m, axis=1), _prepare.failure_variants(self.e, self.C)
        self.n_facets = self.e.shape[1]
        self._n_normal = self.n_facets * sym.k if normals else 0
        self.const = np.vstack(([flat(unit)] if normals else []) + [self.e.T, flat(self.C)])

    def _offsets(self, c):
        F, block = self.n_facets, c[self._n_normal:]  # e (F), then C (F, m) column-major
        return block[:F] + ca.reshape(block[F:], F, self.sym.m) @ self.sym.r

    def pairs(self, c, r=None) -> list:
        """``[(normal, support)]`` of every candidate facet at half-ranges ``r`` (default the design's)."""
        sym, out = self.sym, []
        if self.numeric:
            normals, h = ca.reshape(c[: self._n_normal], self.n_facets, sym.k), self._offsets(c)
            return [(normals[i, :].T, h[i]) for i in range(self.n_facets)]
        r, A, n, k = sym.r if r is None else r, sym.symbolic_A, sym.n, sym.k
        if self.o.measure == "MFE":  # normals J nu of the preimage, nu orthogonal to n - 1 alignment columns
            J, grav, columns = ca.reshape(c[: k * n], k, n), c[k * n: k * n + n], [A[:, j] for j in range(sym.m)]
            for subset in itertools.combinations(range(sym.m), n - 1):
                nu = _cofactor([A[:, j] for j in subset])
                for sgn in (1.0, -1.0):
                    v = sgn * nu
                    out.append((J @ v, -ca.dot(v, grav) + sym.support_sum(v, columns, r)))
            return out
        gens, _ = _image_generators(sym, c)
        for subset in itertools.combinations(range(sym.m), k - 1):
            nu = _cofactor([gens[j] for j in subset])
            for sgn in (1.0, -1.0):  # about the operating point (the drift b): nu . b drops out
                v = sgn * nu
                out.append((v, sym.support_sum(v, gens, r)))
        return out

    def inequalities(self, c, t) -> list:
        r"""The rows of "inradius :math:`\ge t`": ``h - t`` (unit normals) or :math:`h - t\|\nu\|`, every variant."""
        if self.numeric:
            return [self._offsets(c) - t]
        return [h - t * ca.sqrt(ca.sumsqr(nu) + 1e-24)
                for rv in self.sym.failure_variants(self.o) for nu, h in self.pairs(c, rv)]

    def rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The numeric rows ``(e (N, F), C (N, F, m))`` (``None`` with free alignment: symbolic normals)."""
        return (self.e, self.C) if self.numeric else None

    def inradius(self, r0, a0) -> np.ndarray:
        """The inradius about the operating point at a design (the worst failure's with failures), (N,): symbolic
        rows ``h - t s`` are evaluated at ``t = 0`` and ``t = 1``."""
        if self.numeric:
            return np.min(self.e + self.C @ r0, axis=1)
        sym, t, c = self.sym, ca.SX.sym("t", 1), ca.SX.sym("c", self.const.shape[0])
        rows = ca.Function("facets", [sym.r, sym.a, t, c], [ca.vertcat(*self.inequalities(c, t[0]))]).map(sym.N)
        z0, z1 = (np.array(rows(r0, a0, np.full((1, sym.N), t0), self.const)) for t0 in (0.0, 1.0))
        slope = z0 - z1
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.min(np.where(slope > 0, z0 / np.where(slope > 0, slope, 1.0), np.inf), axis=0)


def polytope_term(sym: DesignSymbols, o: Objective) -> Term:
    """The exact set's ``o.index``: inradius ``w_m``, ``support``, volume ``w_v`` or isotropy ``w_r`` (see module)."""
    return {"w_m": _inradius, "support": _support, "w_v": _volume}.get(o.index, _isotropy)(sym, o)


def _inradius(sym: DesignSymbols, o: Objective) -> Term:
    aux = ca.SX.sym("aux", 1)
    t, facets = aux[0], FacetRows(sym, o)
    c = ca.SX.sym("c", facets.const.shape[0])
    geomean = o.posture_aggregate == "geomean"

    def init(r0, a0):
        t0 = facets.inradius(r0, a0)
        t0 = t0 - 1e-3 * np.abs(t0) - 1e-9
        return (np.maximum(t0, 1e-9) if geomean else t0)[None, :]

    return sym.term(o, "poly_wm", aux, c, facets.const, (t, ca.log(ca.fmax(t, 1e-300)), facets.inequalities(c, t)),
                    ([1e-12 if geomean else -np.inf], [np.inf]), init, holds=facets.holds,
                    inside=facets.rows() if geomean else None)


def _support(sym: DesignSymbols, o: Objective) -> Term:
    d, n, variants = np.asarray(o.direction, dtype=float), sym.n, sym.failure_variants(o)
    if not sym.space.alignment_free:
        e, C = _prepare.support_rows(sym.data, sym.fixed_alignment, sym.centre_ratio, o.measure, d, o.payload_mass)
        const, c = np.vstack([e[None, :], C.T]), ca.SX.sym("c", 1 + sym.m)
        supports = [c[0] + ca.dot(c[1:], rv) for rv in variants]
    elif o.measure == "MFE":  # along J^-1 d in joint space, about the gravity torque
        nu = np.linalg.solve(sym.data.J, np.broadcast_to(d, (sym.N, d.size))[..., None])[..., 0]
        const, c = np.vstack([nu.T, sym.data.gravity.T]), ca.SX.sym("c", 2 * n)
        columns = [sym.symbolic_A[:, j] for j in range(sym.m)]
        supports = [-ca.dot(c[:n], c[n:]) + sym.support_sum(c[:n], columns, rv) for rv in variants]
    else:
        const = _image_consts(sym, o)
        c = ca.SX.sym("c", const.shape[0])
        gens, b = _image_generators(sym, c)
        supports = [ca.dot(d, b) + sym.support_sum(d, gens, rv) for rv in variants]
    return sym.worst_variant_term(o, "poly_sup", c, const, supports, floor=-np.inf, lower=1e-12)


def _volume(sym: DesignSymbols, o: Objective) -> Term:
    const = _image_consts(sym, o)
    c = ca.SX.sym("c", const.shape[0])
    gens, _ = _image_generators(sym, c)
    ball = 1.0 / zonotope.unit_ball_volume(sym.k)
    volumes = [zonotope.zonotope_volume_expr(gens, rv, det=ca.det, fabs=ca.fabs, hstack=ca.horzcat) * ball
               for rv in sym.failure_variants(o)]
    return sym.worst_variant_term(o, "poly_wv", c, const, volumes, floor=1e-9, lower=1e-14)


def _isotropy(sym: DesignSymbols, o: Objective) -> Term:
    """w_r = t / R: t below every facet's support, R above the distance of every box corner's image."""
    aux = ca.SX.sym("aux", 2)
    t, R = aux[0], aux[1]
    image, facets = _image_consts(sym, o), FacetRows(sym, o)
    const = np.vstack([image, facets.const])
    c = ca.SX.sym("c", const.shape[0])
    gens, b = _image_generators(sym, c)
    op = b if o.measure != "MFE" else 0  # corners about the operating point (drift; F = 0 for the MFE)
    rho, signs = sym.centre_ratio, zonotope.sign_patterns(sym.m)
    corners = [b - op + sum(sym.r[j] * (rho[j] + sign[j]) * gens[j] for j in range(sym.m)) for sign in signs]
    g = facets.inequalities(c[image.shape[0]:], t) + [R**2 - ca.sumsqr(y) for y in corners]
    distances = ca.Function("corners", [sym.r, sym.a, c], [ca.vertcat(*[ca.sumsqr(y) for y in corners])])

    def init(r0, a0):
        R0 = np.sqrt(np.max(np.array(distances.map(sym.N)(r0, a0, const)), axis=0))
        return np.vstack([np.maximum(facets.inradius(r0, a0) * (1 - 1e-3), 1e-9), R0 * (1 + 1e-3) + 1e-12])

    return sym.term(o, "poly_wr", aux, c, const, (t / R, ca.log(t) - ca.log(R), g), ([1e-12] * 2, [np.inf] * 2),
                    init, holds=facets.holds, inside=facets.rows())


def mvie_term(sym: DesignSymbols, o: Objective) -> Term:
    """The MVIE's ``w_v``: lower-triangular ``L`` and centre ``x_c`` per posture inside every facet (see module)."""
    k = sym.k
    tri = [(i, j) for i in range(k) for j in range(i + 1)]  # lower triangle
    aux = ca.SX.sym("aux", len(tri) + k)
    L = ca.SX(k, k)
    for p, (i, j) in enumerate(tri):
        L[i, j] = aux[p]
    facets = FacetRows(sym, o, normals=True)
    c = ca.SX.sym("c", facets.const.shape[0])
    g = []
    for nu, h in facets.pairs(c):
        slack = h - ca.dot(nu, aux[len(tri):])
        g += [slack, slack**2 - ca.sumsqr(L.T @ nu)]
    log_v = sum(ca.log(L[i, i]) for i in range(k))
    diagonal = np.array([i == j for i, j in tri] + [False] * k)

    def init(r0, a0):
        out = np.zeros((diagonal.size, sym.N))
        out[diagonal] = 0.5 * np.maximum(facets.inradius(r0, a0), 1e-6)
        return out

    return sym.term(o, "mvie", aux, c, facets.const, (ca.exp(log_v), log_v, g),
                    (np.where(diagonal, 1e-12, -np.inf), np.full(diagonal.size, np.inf)), init, holds=facets.holds)


def velocity_term(sym: DesignSymbols, o: Objective) -> Term:
    """The inradius of a square arm's velocity set: ``t ||J^-T a_j|| <= v_j`` for every actuator."""
    v_max = np.asarray(sym.space.start.speed_limits, dtype=float)
    JinvT = image_maps(sym.data, "MFE")[0]
    if sym.alignments is not None:  # A(q): the directions J^-T a_j(q) themselves
        const, c = flat(JinvT @ sym.alignments), ca.SX.sym("c", sym.k * sym.m)
        directions = [ca.reshape(c, sym.k, sym.m)[:, j] for j in range(sym.m)]
    else:
        const, c = flat(JinvT), ca.SX.sym("c", sym.k * sym.n)  # J^-T
        directions = [ca.reshape(c, sym.k, sym.n) @ sym.symbolic_A[:, j] for j in range(sym.m)]
    aux = ca.SX.sym("aux", 1)
    t = aux[0]
    norms = ca.Function("vn", [sym.r, sym.a, c], [ca.vertcat(*[ca.norm_2(dj) for dj in directions])]).map(sym.N)

    def init(r0, a0):
        return (np.min(v_max[:, None] / np.maximum(np.array(norms(r0, a0, const)), 1e-300), axis=0) * (1 - 1e-3))[None]

    return sym.term(o, "vel_wm", aux, c, const, (t, ca.log(t), [v_max[j] ** 2 - t**2 * ca.sumsqr(dj)
                                                               for j, dj in enumerate(directions)]),
                    ([1e-12], [np.inf]), init)
