r"""Nonlinear back end (CasADi + IPOPT): free alignment coefficients, volume and isotropy indices, combinations.

The design variables are the half-ranges :math:`r` and the free alignment entries :math:`a`; every index is written
without an SVD (CasADi has none), posture by posture, and mapped over the postures:

* **paper ellipsoid** (eq. 18): the Gram matrix :math:`S = K^T L^{-2} K` with :math:`K = c^{-1}A^{+}Q`,
  :math:`A^+ = A^T(AA^T)^{-1}` (semi-axes :math:`\lambda_i(S)^{-1/2}`; MFE of any arm without gravity, DME/IME of
  square arms), or for a redundant arm's DME/IME the shape :math:`P = c^2 G (A^{+T}L^{-2}A^{+})^{-1} G^T`
  (semi-axes :math:`\lambda_i(P)^{1/2}`). Then

  .. math::
      w_v = \det S^{-1/2}\ (\det P^{1/2}),\qquad
      w_m \ge \tau \iff \tau^{-2} I - S \succeq 0\ (P - \tau^2 I \succeq 0),\qquad
      w_r^2 \ge \rho \iff \exists s:\ sI - S \succeq 0,\ S - \rho s I \succeq 0,

  the matrix inequalities written as "every principal minor >= 0" (smooth polynomial constraints, exact for PSD).
  The closed-form eigenvalues of a 2x2 Gram matrix would put a square root that is not differentiable exactly where
  the isotropic optimum of :math:`w_r` lies; the epigraph form has no such point.
* **exact polytope**: inradius :math:`t \le h_i(r, a)` over the candidate facets of the zonotope (see
  :mod:`optimize._prepare`; with free alignment the normals are symbolic cross products, unnormalised:
  :math:`t\|\nu_i\| \le h(\nu_i)`), volume
  :math:`2^k\sum_{|S|=k}|\det g_S|\prod_{j\in S}r_j / \mathrm{vol}(\mathbb{B}^k)`,
  :math:`w_r = t / R` with :math:`R^2 \ge \|y_c\|^2` over the images of all box corners, support :math:`h(d)`.
* **MVIE volume**: :math:`\{Lx + c\}` with lower-triangular :math:`L` per posture, :math:`\|L^T \nu_i\|^2 \le
  (h_i - \nu_i\cdot c)^2`, :math:`w_v = \prod_i L_{ii}`.
* **velocity** (square arms): :math:`t^2 \|J^{-T}a_j\|^2 \le v_j^2` for the inradius of
  :math:`\{J\dot q : |A^T\dot q| \le v\}`.

Aggregates: mean (and weighted), geomean (:math:`\sum\omega_p\log w_p`) and min (one epigraph variable). IPOPT runs
from several seeded, spread-out starts (:meth:`DesignSpace.starting_designs`); the best successful local optimum
wins and the number of starts that reached it is the certificate.
"""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from manipulability.arms.base import PostureData
from manipulability.ellipsoids import output_maps
from manipulability.errors import SolverError, ValueDomainError
from manipulability.polytopes import unit_ball_volume

from . import _prepare
from .design_space import DesignSpace
from .objectives import CombinedObjective, Objective

__all__ = ["NlpProblem", "NlpSolution", "NlpStart", "nlp_support", "build_nlp_problem", "solve_nlp_problem"]

log = logging.getLogger(__name__)

_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: For k = 2 write the paper ellipsoid's w_r with one smooth constraint per posture (see ``_TermBuilder.ellipsoid``)
#: instead of the two matrix inequalities used for any k.
WR_CLOSED_FORM_2D = True


def nlp_support(space: DesignSpace, objective, data: PostureData) -> str | None:
    """``None`` if the NLP back end handles the problem, else the reason (one line)."""
    terms = objective.objectives if isinstance(objective, CombinedObjective) else (objective,)
    for o in terms:
        why = _term_support(o, space, data)
        if why:
            return why
    return None


def _term_support(o: Objective, space: DesignSpace, data: PostureData) -> str | None:
    k, n = data.J.shape[1], data.J.shape[2]
    square = k == n
    if o.measure == "velocity":
        if space.start.speed_limits is None:
            return "measure 'velocity' needs speed_limits on the start actuation"
        if not square:
            return "measure 'velocity' is supported for square arms only"
        if o.index != "w_m":
            return f"velocity index {o.index!r} is not supported by the NLP back end (only w_m)"
        if o.failures:
            return "velocity with failures is not supported"
        return None
    if o.representation == "ellipsoid":
        if o.measure == "MFE" and not _prepare.s_form("MFE", data):
            return "the MFE ellipsoid of a redundant arm under gravity is not supported"
        if o.index == "support":
            return "index 'support' needs representation 'polytope'"
        return None
    if o.representation == "mvie":
        if o.failures:
            return "MVIE with failures is not supported"
        if o.measure == "MFE" and not square and space.alignment_free:
            return "MVIE of a redundant arm's MFE with free alignment is not supported"
        return None
    if o.measure == "MFE" and not square and o.index in ("w_v", "w_r", "support"):
        return f"polytope {o.index} of a redundant arm's MFE is not supported"
    if o.failures and o.index == "w_r":
        return "polytope w_r with failures is not supported"
    return None


# -- symbolic helpers ------------------------------------------------------------------------------------------------

def _principal_minors(M) -> list:
    k = M.shape[0]
    out = []
    for size in range(1, k + 1):
        for idx in itertools.combinations(range(k), size):
            out.append(ca.det(M[list(idx), list(idx)]))
    return out


def _gencross(vectors: list):
    """Vector orthogonal to d-1 SX vectors of length d (cofactor expansion)."""
    d = vectors[0].shape[0]
    V = ca.horzcat(*vectors).T  # (d-1, d)
    if d == 2:
        return ca.vertcat(-V[0, 1], V[0, 0])
    out = []
    for i in range(d):
        cols = [j for j in range(d) if j != i]
        out.append((-1) ** i * ca.det(V[:, cols]))
    return ca.vertcat(*out)


def _sym_alignment(space: DesignSpace, a):
    A = ca.SX(ca.DM(space.start.alignment))
    for i, e in enumerate(space.free_alignment):
        A[e.joint, e.actuator] = a[i]
    return A


def _unflat(c, rows: int, cols: int):
    return ca.reshape(c, rows, cols)  # column-major, matched by _flat


def _flat(arr: np.ndarray) -> np.ndarray:
    """(N, rows, cols) -> (rows*cols, N) in column-major order per posture."""
    N = arr.shape[0]
    return np.transpose(arr, (0, 2, 1)).reshape(N, -1).T


@dataclass
class _Term:
    objective: Objective
    n_aux: int
    aux_lb: np.ndarray
    aux_ub: np.ndarray
    const: np.ndarray  # (nc, N)
    fun: ca.Function  # (r, a, aux_p, c_p) -> (v, logv, g)
    init_aux: object  # callable(r, a) -> (n_aux, N)
    n_g: int
    needs_positive_r: bool = False


class _TermBuilder:
    def __init__(self, space: DesignSpace, data: PostureData):
        self.space, self.data = space, data
        self.m, self.n = space.n_actuators, space.n_joints
        self.k = data.J.shape[1]
        self.nf = len(space.free_alignment)
        self.N = data.n_postures
        self.rho = space.centre_ratio
        self.r = ca.SX.sym("r", self.m)
        self.a = ca.SX.sym("a", self.nf)
        self.A = _sym_alignment(space, self.a)
        self.holds: list = []  # (e, C): rows e + C r >= 0 of fixed-alignment facets (FacetData.hold)

    def _fun(self, name, aux, c, outs):
        v, logv, g = outs
        g = ca.vertcat(*g) if isinstance(g, list) else g
        if g.numel() == 0:
            g = ca.SX(0, 1)
        return ca.Function(name, [self.r, self.a, aux, c], [v, logv, g]), int(g.numel())

    def _numeric(self, f: ca.Function, r, a, aux, const):
        """Evaluate a per-posture SX function over all postures numerically."""
        F = f.map(self.N)
        return [np.array(o) for o in F(r, a, aux, const)]

    # -- ellipsoid --------------------------------------------------------------------------------------------------
    def ellipsoid(self, o: Objective) -> _Term:
        data, m, n, k = self.data, self.m, self.n, self.k
        sform = _prepare.s_form(o.measure, data)
        r, A = self.r, self.A
        inv_r2 = 1.0 / r**2
        if sform:
            if not self.space.alignment_free:
                K = _prepare.ellipsoid_factor(data, self.space.start.alignment, o.measure, o.c_comp, o.payload_mass)
                const = _flat(K)
                c = ca.SX.sym("c", m * k)
                Ks = _unflat(c, m, k)
            else:
                Q = np.swapaxes(data.J, 1, 2) if o.measure == "MFE" else np.linalg.inv(
                    output_maps(data, None, o.measure, o.payload_mass)[1])
                const = _flat(Q)
                c = ca.SX.sym("c", n * k)
                Ap = ca.solve(A @ A.T, A).T  # A^+ = A^T (A A^T)^-1, (m, n)
                Ks = (Ap @ _unflat(c, n, k)) / o.c_comp
            M = Ks.T @ ca.diag(inv_r2) @ Ks  # S
        else:
            G = output_maps(data, None, o.measure, o.payload_mass)[1]  # (N, k, n)
            const = _flat(G)
            c = ca.SX.sym("c", k * n)
            Gs = _unflat(c, k, n)
            if self.space.alignment_free:
                Ap = ca.solve(A @ A.T, A).T
            else:
                Ap = ca.DM(np.linalg.pinv(self.space.start.alignment))
            E1 = Ap.T @ ca.diag(inv_r2) @ Ap
            M = o.c_comp**2 * (Gs @ ca.solve(E1, Gs.T))  # P
            M = 0.5 * (M + M.T)
        I = ca.SX.eye(k)
        mat_fun = ca.Function("mat", [self.r, self.a, c], [M])
        raw_const = const

        def eig_at(r0, a0):
            Ms = np.array(mat_fun.map(self.N)(r0, a0, raw_const)).reshape(k, self.N, k)
            Ms = np.transpose(Ms, (1, 0, 2))
            return np.linalg.eigvalsh(0.5 * (Ms + np.swapaxes(Ms, 1, 2)))  # (N, k) ascending

        # Scale each posture's matrix by its largest eigenvalue at the start design: the constraints of different
        # postures then have comparable magnitudes (IPOPT converges in far fewer iterations).
        r_start = np.maximum(self.space.project_limits(self.space.start.half_range), 1e-6 * self.space.total)
        sc = np.maximum(eig_at(r_start, self.space.alignment_values())[:, -1], 1e-300)
        const = np.vstack([const, sc[None, :]])
        cs = ca.SX.sym("cs", const.shape[0])
        Mt = ca.substitute(M, c, cs[:-1]) / cs[-1]  # scaled matrix
        lsc = ca.log(cs[-1])
        c = cs
        if o.index == "w_v":
            aux = ca.SX.sym("aux", 0)
            ld = ca.log(ca.det(Mt)) + k * lsc
            logv = -0.5 * ld if sform else 0.5 * ld
            f, ng = self._fun("ell_wv", aux, c, (ca.exp(logv), logv, []))
            return _Term(o, 0, np.zeros(0), np.zeros(0), const, f, lambda r0, a0: np.zeros((0, self.N)), ng, True)
        if o.index == "w_m":
            aux = ca.SX.sym("aux", 1)
            if sform:  # s >= lambda_max(S) / sc, w_m = (s sc)^-1/2
                s = aux[0]
                g = _principal_minors(s * I - Mt)
                f, ng = self._fun("ell_wm", aux, c, ((s * cs[-1]) ** -0.5, -0.5 * (ca.log(s) + lsc), g))

                def init(r0, a0):
                    return (eig_at(r0, a0)[:, -1] / sc * (1 + 1e-2) + 1e-12)[None, :]
            else:  # u <= lambda_min(P) / sc, w_m = (u sc)^1/2
                u = aux[0]
                g = _principal_minors(Mt - u * I)
                f, ng = self._fun("ell_wm", aux, c, (ca.sqrt(u * cs[-1]), 0.5 * (ca.log(u) + lsc), g))

                def init(r0, a0):
                    return (eig_at(r0, a0)[:, 0] / sc * (1 - 1e-2))[None, :]
            return _Term(o, 1, np.array([1e-14]), np.array([np.inf]), const, f, init, ng, True)
        if k == 2 and WR_CLOSED_FORM_2D:
            # k = 2: with q = lambda_min / lambda_max, det / tr^2 = q / (1 + q)^2 increases with q, so
            # w_r = sqrt(q) >= rho  <=>  rho^2 tr^2 <= (1 + rho^2)^2 det  (one smooth constraint, rho in [0, 1])
            aux = ca.SX.sym("aux", 1)
            rho = aux[0]
            tr, det = ca.trace(Mt), ca.det(Mt)
            g = [(1 + rho**2) ** 2 * det - rho**2 * tr**2]
            f, ng = self._fun("ell_wr", aux, c, (rho, ca.log(rho), g))

            def init(r0, a0):
                lam = eig_at(r0, a0)
                return (0.98 * np.sqrt(np.maximum(lam[:, 0], 0) / lam[:, -1]))[None, :]

            return _Term(o, 1, np.array([1e-14]), np.array([1.0]), const, f, init, ng, True)
        # any k: s >= lambda_max / sc, rho s <= lambda_min / sc, w_r = sqrt(rho) (S-form and P-form alike)
        aux = ca.SX.sym("aux", 2)
        s, rho = aux[0], aux[1]
        g = _principal_minors(s * I - Mt) + _principal_minors(Mt - rho * s * I)
        f, ng = self._fun("ell_wr", aux, c, (ca.sqrt(rho), 0.5 * ca.log(rho), g))

        def init(r0, a0):
            lam = eig_at(r0, a0) / sc[:, None]
            s0 = lam[:, -1] * (1 + 1e-2) + 1e-12
            return np.vstack([s0, 0.98 * lam[:, 0] / s0])

        return _Term(o, 2, np.array([1e-14, 1e-14]), np.array([np.inf, 1.0]), const, f, init, ng, True)

    # -- polytope facets --------------------------------------------------------------------------------------------
    def _image_map_consts(self, o: Objective):
        """Per-posture (G, b) of the image form: MFE (square) G = J^-T, b = -J^-T G_grav."""
        data = self.data
        if o.measure == "MFE":
            JinvT = np.linalg.inv(np.swapaxes(data.J, 1, 2))
            return JinvT, -np.einsum("nkj,nj->nk", JinvT, data.gravity)
        _, G, b = output_maps(data, None, o.measure, o.payload_mass)
        return G, b

    def _sym_facets(self, o: Objective, c, r):
        """Symbolic candidate facets [(task normal nu, h(nu))] with free alignment; consts layout per measure."""
        A, rho, n, m, k = self.A, self.rho, self.n, self.m, self.k
        out = []
        if o.measure == "MFE":
            J = _unflat(c[: k * n], k, n)
            grav = c[k * n: k * n + n]
            for S in itertools.combinations(range(m), n - 1):
                nu = _gencross([A[:, j] for j in S])
                for sgn in (1.0, -1.0):
                    v = sgn * nu
                    h = -ca.dot(v, grav) + sum(r[j] * (rho[j] * ca.dot(v, A[:, j]) + ca.fabs(ca.dot(v, A[:, j])))
                                               for j in range(m))
                    out.append((J @ v, h))
            return out
        G = _unflat(c[: k * n], k, n)
        gens = [G @ A[:, j] for j in range(m)]
        for S in itertools.combinations(range(m), k - 1):
            nu = _gencross([gens[j] for j in S])
            for sgn in (1.0, -1.0):
                v = sgn * nu
                # about the operating point (the drift b): nu . b drops out
                h = sum(r[j] * (rho[j] * ca.dot(v, gens[j]) + ca.fabs(ca.dot(v, gens[j]))) for j in range(m))
                out.append((v, h))
        return out

    def _facet_consts(self, o: Objective) -> np.ndarray:
        data = self.data
        if o.measure == "MFE":
            return np.vstack([_flat(data.J), data.gravity.T])
        _, G, b = output_maps(data, None, o.measure, o.payload_mass)
        return np.vstack([_flat(G), b.T])

    def _failure_variants(self, o: Objective):
        """Half-range vectors to evaluate: r itself, or r with each actuator failed."""
        if not o.failures:
            return [self.r]
        out = []
        for j in range(self.m):
            rj = ca.SX(self.r)
            rj[j] = 0
            out.append(rj)
        return out

    def _numeric_facets(self, o: Objective, with_failures: bool = True):
        f = _prepare.facets(self.data, self.space.start.alignment, self.rho, o.measure, o.payload_mass)
        normals, e, C = f.normals, f.e, f.C
        if f.hold is not None:
            self.holds.append(f.hold)
        if o.failures and with_failures:
            Cs = []
            for j in range(self.m):
                Cj = np.array(C)
                Cj[:, :, j] = 0.0
                Cs.append(Cj)
            normals = np.concatenate([normals] * self.m, axis=1)
            e = np.concatenate([e] * self.m, axis=1)
            C = np.concatenate(Cs, axis=1)
        return normals, e, C

    def _inradius_start(self, o: Objective, r0) -> np.ndarray:
        """Numeric inradius bound at the start alignment and half-ranges r0, (N,)."""
        _, e, C = self._numeric_facets(o)
        return np.min(e + C @ r0, axis=1)

    def polytope(self, o: Objective) -> _Term:
        if o.index == "w_m":
            return self._poly_wm(o)
        if o.index == "support":
            return self._poly_support(o)
        if o.index == "w_v":
            return self._poly_wv(o)
        return self._poly_wr(o)

    def _poly_wm(self, o: Objective) -> _Term:
        aux = ca.SX.sym("aux", 1)
        t = aux[0]
        lb = 1e-12 if o.posture_aggregate == "geomean" else -np.inf
        if not self.space.alignment_free:
            _, e, C = self._numeric_facets(o)
            F = e.shape[1]
            const = np.vstack([e.T, _flat(C.reshape(self.N, F, self.m))])  # e (F), C (F*m) column-major
            c = ca.SX.sym("c", F + F * self.m)
            h = c[:F] + _unflat(c[F:], F, self.m) @ self.r
            g = [h - t]
            init_fn = self._inradius_start
        else:
            const = self._facet_consts(o)
            c = ca.SX.sym("c", const.shape[0])
            g = []
            for rv in self._failure_variants(o):
                for nu, h in self._sym_facets(o, c, rv):
                    g.append(h - t * ca.sqrt(ca.sumsqr(nu) + 1e-24))
            init_fn = None
        f, ng = self._fun("poly_wm", aux, c, (t, ca.log(ca.fmax(t, 1e-300)), g))

        def init(r0, a0):
            if init_fn is not None:
                t0 = init_fn(o, r0)
            else:
                t0 = self._sym_eval_min(f, r0, a0, const)
            t0 = t0 - 1e-3 * np.abs(t0) - 1e-9
            if o.posture_aggregate == "geomean":
                t0 = np.maximum(t0, 1e-9)
            return t0[None, :]

        return _Term(o, 1, np.array([lb]), np.array([np.inf]), const, f, init, ng)

    def _sym_eval_min(self, f: ca.Function, r0, a0, const) -> np.ndarray:
        """Largest t with g(t) >= 0 for constraints of the form h_i - t * |nu_i| (evaluate at t = 0 and t = 1)."""
        z0 = self._numeric(f, r0, a0, np.zeros((1, self.N)), const)[2]
        z1 = self._numeric(f, r0, a0, np.ones((1, self.N)), const)[2]
        slope = z0 - z1  # |nu_i|
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(slope > 0, z0 / np.where(slope > 0, slope, 1.0), np.inf)
        return np.min(ratio, axis=0)

    def _poly_support(self, o: Objective) -> _Term:
        d = o.direction
        m = self.m
        if not self.space.alignment_free:
            e, C = _prepare.support_rows(self.data, self.space.start.alignment, self.rho, o.measure, d,
                                         o.payload_mass)
            const = np.vstack([e[None, :], C.T])
            c = ca.SX.sym("c", 1 + m)
            hs = [c[0] + ca.dot(c[1:], rv) for rv in self._failure_variants(o)]
        else:
            if o.measure == "MFE":
                nu = np.linalg.solve(self.data.J, np.broadcast_to(d, (self.N, d.size))[..., None])[..., 0]
                const = np.vstack([nu.T, self.data.gravity.T])
                c = ca.SX.sym("c", 2 * self.n)
                nus, grav = c[: self.n], c[self.n:]
                hs = [-ca.dot(nus, grav) + sum(rv[j] * (self.rho[j] * ca.dot(nus, self.A[:, j])
                                                         + ca.fabs(ca.dot(nus, self.A[:, j]))) for j in range(m))
                      for rv in self._failure_variants(o)]
            else:
                G, b = self._image_map_consts(o)
                const = np.vstack([_flat(G), b.T])
                c = ca.SX.sym("c", const.shape[0])
                gens, bs = self._gens_sym(o, c)
                hs = [ca.dot(d, bs) + sum(rv[j] * (self.rho[j] * ca.dot(d, gens[j]) + ca.fabs(ca.dot(d, gens[j])))
                                          for j in range(m)) for rv in self._failure_variants(o)]
        return self._worst_variant_term(o, "poly_sup", c, const, hs, floor=-np.inf, lower=1e-12)

    def _worst_variant_term(self, o: Objective, name: str, c, const, exprs, *, floor: float, lower: float) -> _Term:
        """The term of one expression per failure variant: the expression itself, or (with failures) its minimum over
        the variants through an epigraph variable, started just below the smallest variant (not below ``floor``) and
        bounded below by ``lower``."""
        if len(exprs) == 1:
            aux = ca.SX.sym("aux", 0)
            f, ng = self._fun(name, aux, c, (exprs[0], ca.log(exprs[0]), []))
            return _Term(o, 0, np.zeros(0), np.zeros(0), const, f, lambda r0, a0: np.zeros((0, self.N)), ng)
        aux = ca.SX.sym("aux", 1)
        f, ng = self._fun(name, aux, c, (aux[0], ca.log(aux[0]), [e - aux[0] for e in exprs]))
        fe = ca.Function(f"{name}_variants", [self.r, self.a, c], [ca.vertcat(*exprs)])

        def init(r0, a0):
            z = np.array(fe.map(self.N)(r0, a0, const))
            return (np.maximum(np.min(z, axis=0), floor) * (1 - 1e-3))[None, :]

        return _Term(o, 1, np.array([lower]), np.array([np.inf]), const, f, init, ng)

    def _gens_sym(self, o: Objective, c):
        k, n = self.k, self.n
        G = _unflat(c[: k * n], k, n)
        b = c[k * n: k * n + k]
        return [G @ self.A[:, j] for j in range(self.m)], b

    def _volume_expr(self, gens, rv):
        k = self.k
        tot = 0
        for S in itertools.combinations(range(self.m), k):
            det = ca.fabs(ca.det(ca.horzcat(*[gens[j] for j in S])))
            prod = 1
            for j in S:
                prod = prod * rv[j]
            tot = tot + det * prod
        return (2.0**k / unit_ball_volume(k)) * tot

    def _poly_wv(self, o: Objective) -> _Term:
        G, b = self._image_map_consts(o)
        const = np.vstack([_flat(G), b.T])
        c = ca.SX.sym("c", const.shape[0])
        gens, _ = self._gens_sym(o, c)
        vols = [self._volume_expr(gens, rv) for rv in self._failure_variants(o)]
        return self._worst_variant_term(o, "poly_wv", c, const, vols, floor=1e-9, lower=1e-14)

    def _poly_wr(self, o: Objective) -> _Term:
        G, b = self._image_map_consts(o)
        m = self.m
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=m)))
        aux = ca.SX.sym("aux", 2)
        t, R = aux[0], aux[1]
        img = np.vstack([_flat(G), b.T])
        if not self.space.alignment_free:
            _, e, C = self._numeric_facets(o)
            F = e.shape[1]
            const = np.vstack([img, e.T, _flat(C)])
            c = ca.SX.sym("c", const.shape[0])
            off = img.shape[0]
            h = c[off: off + F] + _unflat(c[off + F:], F, m) @ self.r
            g = [h - t]
        else:
            fc = self._facet_consts(o)
            const = np.vstack([img, fc])
            c = ca.SX.sym("c", const.shape[0])
            off = img.shape[0]
            g = [hh - t * ca.sqrt(ca.sumsqr(nu) + 1e-24) for nu, hh in self._sym_facets(o, c[off:], self.r)]
        gens, bs = self._gens_sym(o, c)
        op = bs if o.measure != "MFE" else 0  # corners about the operating point (drift; F = 0 for the MFE)
        for s in signs:
            y = bs - op + sum(self.r[j] * (self.rho[j] + s[j]) * gens[j] for j in range(m))
            g.append(R**2 - ca.sumsqr(y))
        f, ng = self._fun("poly_wr", aux, c, (t / R, ca.log(t) - ca.log(R), g))
        fy = ca.Function("corners", [self.r, self.a, c],
                         [ca.vertcat(*[ca.sumsqr(bs - op + sum(self.r[j] * (self.rho[j] + s[j]) * gens[j]
                                                          for j in range(m))) for s in signs])])

        def init(r0, a0):
            if not self.space.alignment_free:
                t0 = self._inradius_start(o, r0)
            else:
                t0 = self._sym_eval_min(ca.Function("tmp", [self.r, self.a, aux[0:1], c],
                                                    [t, t, ca.vertcat(*g[: len(g) - len(signs)])]), r0, a0, const)
            R0 = np.sqrt(np.max(np.array(fy.map(self.N)(r0, a0, const)), axis=0))
            return np.vstack([np.maximum(t0 * (1 - 1e-3), 1e-9), R0 * (1 + 1e-3) + 1e-12])

        return _Term(o, 2, np.array([1e-12, 1e-12]), np.array([np.inf, np.inf]), const, f, init, ng)

    # -- MVIE ---------------------------------------------------------------------------------------------------------
    def mvie(self, o: Objective) -> _Term:
        k, m = self.k, self.m
        tri = [(a, b) for a in range(k) for b in range(a + 1)]  # lower triangle
        naux = len(tri) + k
        aux = ca.SX.sym("aux", naux)
        L = ca.SX(k, k)
        for i, (a, b) in enumerate(tri):
            L[a, b] = aux[i]
        cen = aux[len(tri):]
        if not self.space.alignment_free:
            normals, e, C = self._numeric_facets(o)
            F = e.shape[1]
            const = np.vstack([_flat(normals), e.T, _flat(C)])
            c = ca.SX.sym("c", const.shape[0])
            Nn = _unflat(c[: F * k], F, k)
            h = c[F * k: F * k + F] + _unflat(c[F * k + F:], F, m) @ self.r
            pairs = [(Nn[i, :].T, h[i]) for i in range(F)]
        else:
            const = self._facet_consts(o)
            c = ca.SX.sym("c", const.shape[0])
            pairs = self._sym_facets(o, c, self.r)
        g = []
        for nu, h in pairs:
            slack = h - ca.dot(nu, cen)
            g += [slack, slack**2 - ca.sumsqr(L.T @ nu)]
        diag = [L[i, i] for i in range(k)]
        logv = sum(ca.log(d) for d in diag)
        f, ng = self._fun("mvie", aux, c, (ca.exp(logv), logv, g))
        lb = np.full(naux, -np.inf)
        for i, (a, b) in enumerate(tri):
            if a == b:
                lb[i] = 1e-12

        def init(r0, a0):
            if not self.space.alignment_free:
                t0 = self._inradius_start(o, r0)
            else:
                tmp = self.polytope(Objective(o.measure, "w_m", "polytope", "mean", payload_mass=o.payload_mass))
                t0 = self._sym_eval_min(tmp.fun, r0, a0, tmp.const)
            t0 = np.maximum(t0, 1e-6)
            out = np.zeros((naux, self.N))
            for i, (a, b) in enumerate(tri):
                if a == b:
                    out[i] = 0.5 * t0
            return out

        return _Term(o, naux, lb, np.full(naux, np.inf), const, f, init, ng)

    # -- velocity -----------------------------------------------------------------------------------------------------
    def velocity(self, o: Objective) -> _Term:
        k, n, m = self.k, self.n, self.m
        v = np.asarray(self.space.start.speed_limits, dtype=float)
        JinvT = np.linalg.inv(np.swapaxes(self.data.J, 1, 2))
        const = _flat(JinvT)
        c = ca.SX.sym("c", k * n)
        Jt = _unflat(c, k, n)
        aux = ca.SX.sym("aux", 1)
        t = aux[0]
        g = [v[j] ** 2 - t**2 * ca.sumsqr(Jt @ self.A[:, j]) for j in range(m)]
        f, ng = self._fun("vel_wm", aux, c, (t, ca.log(t), g))
        fn = ca.Function("vn", [self.r, self.a, c], [ca.vertcat(*[ca.norm_2(Jt @ self.A[:, j]) for j in range(m)])])

        def init(r0, a0):
            nrm = np.array(fn.map(self.N)(r0, a0, const))
            return (np.min(v[:, None] / np.maximum(nrm, 1e-300), axis=0) * (1 - 1e-3))[None, :]

        return _Term(o, 1, np.array([1e-12]), np.array([np.inf]), const, f, init, ng)

    def term(self, o: Objective) -> _Term:
        if o.measure == "velocity":
            return self.velocity(o)
        if o.representation == "ellipsoid":
            return self.ellipsoid(o)
        if o.representation == "mvie":
            return self.mvie(o)
        return self.polytope(o)


@dataclass(frozen=True, eq=False)
class NlpProblem:
    """A built NLP: the IPOPT solver and the layout of the decision vector.

    ``x = [r / r_scale (m), a (n_free), aux of each term / aux_scales (n_aux * N), epigraph t of each "min" term /
    f_starts]``; constraints ``g = [budget (1 if limits free), ties, column norms, term constraints, min epigraphs,
    Pareto bound]``, each normalised at the start design.
    """

    solver: ca.Function
    space: DesignSpace
    objective: object
    constraint_objective: Objective | None
    terms: tuple
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n_x: int
    term_values: ca.Function  # x -> (n_terms + has_constraint,) aggregate values f_i
    aux_slices: tuple
    min_index: tuple
    budget_row: int | None
    epsilon_row: int | None
    epsilon_log: bool
    scale: float
    n_postures: int
    build_time: float = 0.0
    r_scale: float = 1.0
    aux_scales: tuple = ()
    f_starts: tuple = ()
    epsilon_scale: float = 1.0


@dataclass(frozen=True)
class NlpStart:
    """One IPOPT run: its start, status, objective and design."""

    half_range0: np.ndarray
    alignment0: np.ndarray
    status: str
    success: bool
    goal: float
    half_range: np.ndarray
    alignment_values: np.ndarray
    iterations: int


@dataclass(frozen=True)
class NlpSolution:
    """Best of the multi-start IPOPT runs.

    Attributes
    ----------
    status : IPOPT's return status of the best run.
    half_range, alignment_values : the best design.
    value : the objective as the NLP sees it (aggregate for one objective, sum of weighted logs for a combination).
    term_values : each term's aggregate value.
    starts : every run (:class:`NlpStart`), ``n_at_best`` how many successful runs reached the best value (1e-6 rel.).
    iterations : total IPOPT iterations, ``solve_time`` total wall time [s].
    """

    status: str
    half_range: np.ndarray
    alignment_values: np.ndarray
    value: float
    term_values: tuple[float, ...]
    starts: tuple[NlpStart, ...]
    n_at_best: int
    iterations: int
    solve_time: float = field(default=0.0)


def _start_point(space: DesignSpace, lbx_r, ubx_r):
    r0 = np.clip(space.project_limits(space.start.half_range), lbx_r, ubx_r)
    return r0, space.alignment_values()


def build_nlp_problem(space: DesignSpace, objective, data: PostureData, *, constraint_objective=None,
                      tol: float = 1e-10, max_iter: int = 3000, ipopt_options=None) -> NlpProblem:
    r"""Build the IPOPT problem maximising ``objective`` over ``space`` at the postures of ``data``.

    .. math::
        \max_{r, a}\ f(r, a)\quad\text{s.t.}\quad (r, a) \in \mathcal{D},\ [\,g(r, a) \ge \varepsilon\,]

    The budget and the Pareto bound :math:`\varepsilon` are constraint bounds, changed per solve without rebuilding.
    Everything IPOPT sees is normalised at the start design (half-ranges by the total output, auxiliary variables and
    constraints by their typical size there, aggregates by their start value), so the answer does not depend on the
    units of the arm.

    Raises
    ------
    ValueDomainError
        If a term is not supported (the message says why).
    """
    t0 = time.perf_counter()
    why = nlp_support(space, objective, data)
    if why is None and constraint_objective is not None:
        why = nlp_support(space, constraint_objective, data)
    if why:
        raise ValueDomainError(f"not supported by the NLP back end: {why}")
    tb = _TermBuilder(space, data)
    objs = list(objective.objectives) if isinstance(objective, CombinedObjective) else [objective]
    if constraint_objective is not None:
        objs.append(constraint_objective)
    terms = [tb.term(o) for o in objs]
    N, m, nf = data.n_postures, space.n_actuators, len(space.free_alignment)
    R = float(space.total)  # half-ranges in units of the total output
    rs = ca.MX.sym("rs", m)
    a = ca.MX.sym("a", nf)
    r = R * rs
    xs = [rs, a]
    lo_r = np.array(space.lower if space.limits_free else space.start.half_range, dtype=float)
    hi_r = np.array(space.upper if space.limits_free else space.start.half_range, dtype=float)
    if any(t.needs_positive_r for t in terms) and space.limits_free:
        lo_r = np.maximum(lo_r, 1e-6 * space.total)
    lbx = [lo_r / R, np.array([e.low for e in space.free_alignment])]
    ubx = [hi_r / R, np.array([e.high for e in space.free_alignment])]
    r0, a0 = _start_point(space, lo_r, hi_r)
    g, lbg, ubg = [], [], []
    budget_row = None
    if space.limits_free:
        budget_row = 0
        g.append(ca.dot(ca.DM(space.budget_weights), rs))
        lbg.append([space.budget / R]), ubg.append([space.budget / R])
    for grp in space.ties:
        for j in grp[1:]:
            g.append(rs[j] - rs[grp[0]])
            lbg.append([0.0]), ubg.append([0.0])
    if space.fixed_column_norms:
        Asym = ca.MX(ca.DM(space.start.alignment))
        for i, e in enumerate(space.free_alignment):
            Asym[e.joint, e.actuator] = a[i]
        for j, nrm in zip(space.fixed_column_norms, space.column_norms):
            g.append(ca.sumsqr(Asym[:, j]) / nrm**2 - 1.0)
            lbg.append([0.0]), ubg.append([0.0])
    for he, hC in tb.holds:  # the design holds the arm along joint directions that do not move the tip
        g.append(ca.mtimes(ca.DM(hC), r) + ca.DM(he))
        lbg.append(np.zeros(he.size)), ubg.append(np.full(he.size, np.inf))
    values, logs, aux_slices, min_index, aux_scales, f_starts = [], [], [], [], [], []
    offset = m + nf
    for t in terms:
        # scales at the start design: auxiliaries by their typical size, constraints by theirs with zero auxiliaries
        aux0 = np.asarray(t.init_aux(r0, a0), dtype=float).reshape(t.n_aux, N) if t.n_aux else np.zeros((0, N))
        asc = np.ones(t.n_aux)
        for i in range(t.n_aux):
            med = float(np.median(np.abs(aux0[i]))) if N else 0.0
            asc[i] = med if np.isfinite(med) and med > 0 else 0.0
        fallback = asc[asc > 0].max() if np.any(asc > 0) else 1.0
        asc = np.where(asc > 0, asc, fallback)
        F = t.fun.map(N)
        if t.n_g:
            g0 = np.abs(np.array(F(r0, a0, np.zeros((t.n_aux, N)), t.const)[2]))  # (n_g, N)
            gsc = np.median(g0, axis=1)
            top = float(np.max(gsc)) if gsc.size else 1.0
            gsc = np.where(np.isfinite(gsc) & (gsc > 1e-12 * max(top, 1e-300)), gsc, max(top, 1e-300))
        else:
            gsc = np.ones(0)
        aux = ca.MX.sym("aux", t.n_aux, N)
        xs.append(ca.vec(aux))
        aux_slices.append((offset, t.n_aux))
        aux_scales.append(asc)
        offset += t.n_aux * N
        lb_s = np.where(t.aux_lb > 0, 1e-12, t.aux_lb / asc)  # tiny positive floors are relative
        lbx.append(np.tile(lb_s, N)), ubx.append(np.tile(t.aux_ub / asc, N))
        v, lv, gg = F(r, a, ca.diag(ca.DM(asc)) @ aux if t.n_aux else aux, ca.DM(t.const))
        if t.n_g:
            g.append(ca.vec(ca.diag(ca.DM(1.0 / gsc)) @ gg))
            lbg.append(np.zeros(t.n_g * N)), ubg.append(np.full(t.n_g * N, np.inf))
        o = t.objective
        w = ca.DM(o.posture_weights(N))
        v0 = np.array(F(r0, a0, aux0, t.const)[0]).reshape(-1)
        if o.posture_aggregate == "min":
            fs = float(np.min(np.abs(v0))) if np.min(np.abs(v0)) > 0 else float(np.max(np.abs(v0)) or 1.0)
            T = ca.MX.sym("T")
            xs.append(T)
            min_index.append(offset)
            offset += 1
            lbx.append([-np.inf if o.representation == "polytope" and o.index == "w_m" else 1e-12])
            ubx.append([np.inf])
            g.append((ca.vec(v) - fs * T) / fs)
            lbg.append(np.zeros(N)), ubg.append(np.full(N, np.inf))
            values.append(fs * T), logs.append(ca.log(fs * T))
        elif o.posture_aggregate == "mean":
            fs = abs(float(o.posture_weights(N) @ v0)) or 1.0
            val = ca.mtimes(v, w)
            values.append(val), logs.append(ca.log(val))
            min_index.append(None)
        else:
            lv0 = np.array(F(r0, a0, aux0, t.const)[1]).reshape(-1)
            fs = float(np.exp(o.posture_weights(N) @ lv0)) if np.all(np.isfinite(lv0)) else 1.0
            lg = ca.mtimes(lv, w)
            values.append(ca.exp(lg)), logs.append(lg)
            min_index.append(None)
        f_starts.append(fs if np.isfinite(fs) and fs > 0 else 1.0)
    eps_row, eps_log, eps_scale = None, False, 1.0
    n_obj = len(terms) - (1 if constraint_objective is not None else 0)
    if constraint_objective is not None:
        eps_log = constraint_objective.posture_aggregate == "geomean"
        eps_row = sum(np.size(x) for x in lbg)
        eps_scale = 1.0 if eps_log else f_starts[-1]
        g.append(logs[-1] if eps_log else values[-1] / eps_scale)
        lbg.append([-np.inf]), ubg.append([np.inf])
    x = ca.vertcat(*xs)
    if isinstance(objective, CombinedObjective):
        goal = sum(lam * lg for lam, lg in zip(objective.lambdas, logs[:n_obj]))
        scale = 1.0
    elif objective.posture_aggregate == "geomean":
        goal, scale = logs[0], 1.0
    else:
        goal, scale = values[0], f_starts[0]
    gvec = ca.vertcat(*g) if g else ca.MX(0, 1)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": tol,
            "ipopt.max_iter": max_iter, "ipopt.acceptable_tol": 1e-7, "ipopt.mu_strategy": "adaptive",
            "ipopt.bound_relax_factor": 0.0, "show_eval_warnings": False, **(ipopt_options or {})}
    solver = ca.nlpsol("design", "ipopt", {"x": x, "f": -goal / scale, "g": gvec}, opts)
    tv = ca.Function("term_values", [x], [ca.vertcat(*values)])
    cat = lambda parts: np.concatenate([np.atleast_1d(np.asarray(p, dtype=float)).reshape(-1) for p in parts])
    return NlpProblem(solver, space, objective, constraint_objective, tuple(terms), cat(lbx), cat(ubx), cat(lbg),
                      cat(ubg), int(x.numel()), tv, tuple(aux_slices), tuple(min_index), budget_row, eps_row,
                      eps_log, scale, N, time.perf_counter() - t0, R, tuple(aux_scales), tuple(f_starts),
                      eps_scale)


def _x0(problem: NlpProblem, r0: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Decision vector (scaled) for a start design: half-ranges r0 (physical) and alignment values a0."""
    x = np.zeros(problem.n_x)
    m, nf = problem.space.n_actuators, len(problem.space.free_alignment)
    R = problem.r_scale
    r0 = np.clip(r0, problem.lbx[:m] * R, problem.ubx[:m] * R)
    x[:m], x[m:m + nf] = r0 / R, a0
    N = problem.n_postures
    for t, (off, na), mi, asc, fs in zip(problem.terms, problem.aux_slices, problem.min_index, problem.aux_scales,
                                         problem.f_starts):
        aux0 = np.asarray(t.init_aux(r0, a0), dtype=float).reshape(na, N) if na else np.zeros((0, N))
        if na:
            lo = problem.lbx[off: off + na] * asc  # physical bounds of the first posture's block
            aux0 = np.clip(aux0, lo[:, None], t.aux_ub[:, None])
            x[off: off + na * N] = (aux0 / asc[:, None]).reshape(-1, order="F")
        if mi is not None:
            v = np.array(t.fun.map(N)(r0, a0, aux0, t.const)[0]).reshape(-1)
            x[mi] = (np.min(v) - 1e-3 * abs(np.min(v))) / fs
    return x


def solve_nlp_problem(problem: NlpProblem, *, starts: int = 16, seed: int = 0, budget: float | None = None,
                      epsilon: float | None = None, initial=None) -> NlpSolution:
    r"""Multi-start IPOPT: ``starts`` seeded designs from the design space (the start design first).

    ``initial`` optionally gives extra ``(half_range, alignment_values)`` starts tried first (e.g. warm starts along
    a Pareto front). ``epsilon`` bounds the constrained objective from below (its log for a geomean).

    Raises
    ------
    SolverError
        When no start succeeds, with IPOPT's statuses.
    """
    space = problem.space
    R = problem.r_scale
    lbg, ubg = problem.lbg.copy(), problem.ubg.copy()
    if budget is not None:
        if problem.budget_row is None:
            raise ValueDomainError("this problem has fixed limits: no budget to set")
        lbg[problem.budget_row] = ubg[problem.budget_row] = float(budget) / R
    if epsilon is not None:
        if problem.epsilon_row is None:
            raise ValueDomainError("this problem has no Pareto bound: build it with constraint_objective")
        lbg[problem.epsilon_row] = float(np.log(epsilon)) if problem.epsilon_log else float(epsilon) / \
            problem.epsilon_scale
    designs = list(initial or []) + space.starting_designs(starts, seed)
    if budget is not None:
        designs = [(r * budget / max(space.budget_weights @ r, 1e-300), a) for r, a in designs]
    t0 = time.perf_counter()
    runs, xs = [], []
    m, nf = space.n_actuators, len(space.free_alignment)
    for r0, a0 in designs:
        x0 = _x0(problem, np.asarray(r0, dtype=float), np.asarray(a0, dtype=float))
        try:
            sol = problem.solver(x0=x0, lbx=problem.lbx, ubx=problem.ubx, lbg=lbg, ubg=ubg)
            st = problem.solver.stats()
            status, ok = str(st.get("return_status", "unknown")), bool(st.get("success", False))
            x = np.array(sol["x"]).reshape(-1)
            goal = -float(sol["f"]) * problem.scale
            iters = int(st.get("iter_count", 0))
        except RuntimeError as e:  # evaluation errors inside IPOPT
            status, ok, x, goal, iters = f"error: {e}", False, x0, -np.inf, 0
        if ok and not np.isfinite(goal):
            ok = False
        xs.append(x)
        runs.append(NlpStart(np.asarray(r0, dtype=float), np.asarray(a0, dtype=float), status, ok, goal,
                             x[:m] * R, x[m:m + nf].copy(), iters))
        if not ok:
            log.info("IPOPT start %d: %s", len(runs), status)
    good = [s for s in runs if s.success]
    if not good:
        statuses = sorted({s.status for s in runs})
        terms = problem.objective.objectives if isinstance(problem.objective, CombinedObjective) \
            else (problem.objective,)
        hint = ""
        if any(o.index == "w_r" for o in terms) and problem.space.limits_free:
            hint = ("; w_r does not depend on the size of the set, so its best designs may shrink actuators toward "
                    "zero: bound the limits from below (limit_bounds) or combine w_r with w_m")
        raise SolverError(f"IPOPT failed from all {len(runs)} starts: {statuses}{hint}", status=statuses[0],
                          solver="IPOPT")
    ib = max((i for i, s in enumerate(runs) if s.success), key=lambda i: runs[i].goal)
    best = runs[ib]
    tol = 1e-6 * max(abs(best.goal), 1e-300) if not isinstance(problem.objective, CombinedObjective) else 1e-6
    n_best = sum(1 for s in good if abs(s.goal - best.goal) <= tol)
    tvals = tuple(float(v) for v in np.array(problem.term_values(xs[ib])).reshape(-1))
    value = best.goal if isinstance(problem.objective, CombinedObjective) else tvals[0]
    return NlpSolution(best.status, best.half_range, best.alignment_values, value, tvals, tuple(runs), n_best,
                       sum(s.iterations for s in runs), time.perf_counter() - t0)
