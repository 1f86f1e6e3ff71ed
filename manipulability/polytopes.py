r"""Exact capability polytopes: every task-space output the actuators can produce within their limits.

The extended ellipsoids of :mod:`manipulability.ellipsoids` approximate a set that can be computed exactly. With
joint torques :math:`\tau = A u` and actuator efforts in the box :math:`u_{lo} \le u \le u_{hi}` (eq. 10-12), written
:math:`u = u_c + \mathrm{diag}(r)\,s`, :math:`\|s\|_\infty \le 1`, the joint torques fill the zonotope

.. math::
    Z = \{A u_c + \textstyle\sum_j s_j h_j : |s_j| \le 1\},\qquad h_j = r_j a_j \ (a_j \text{ column } j \text{ of } A),

and each measure maps it to the task space with exactly the maps of :func:`~manipulability.ellipsoids.output_maps`
(so polytopes and ellipsoids describe the same physics, bias shifts included):

* **DME, IME** (images, any arm): :math:`P = \{G\tau + y_{bias} : \tau \in Z\}`, a zonotope in the k-D task space
  with generators :math:`G h_j` (eqs. 16, 17, 26, 27 of the paper).
* **MFE** (preimage): :math:`P = \{F : J^T F + G(q) \in Z\}` (eqs. 15, 25). For a square arm (k = n) this is the
  zonotope :math:`J^{-T}(Z - G(q))`; for a redundant arm (n > k) it is the section of the n-D zonotope by the k-D
  range of :math:`J^T`, whose facets are facets of ``Z`` pulled back through :math:`J^T`.
* **velocity**: by power conservation the speed of actuator ``j`` is :math:`a_j^T\dot q`, so speed limits give
  :math:`P = \{J\dot q : |A^T\dot q| \le v_{max}\}`; a zonotope :math:`J A^{-T}\mathrm{diag}(v_{max})[-1,1]^m` when
  ``A`` is square, otherwise the image of an intersection of slabs.

**Facets of a zonotope.** Each set of k-1 generators spanning a hyperplane gives a facet pair with unit normal
:math:`\pm\nu` orthogonal to them and offset :math:`\pm\nu\cdot c + \sum_j |\nu\cdot g_j|`
(:func:`zonotope_facet_normals`, :func:`zonotope_halfspaces`, :func:`preimage_halfspaces`). For k = 2 the normals
are the perpendiculars of the generators, for k = 3 the cross products of generator pairs. The fast paths (k = 2, 3)
are vectorised over postures and give volume :math:`2^k\sum_{|S|=k}|\det g_S|`, vertices from the sign vectors of the
normal-cone cells next to each facet normal, inradius and circumradius; the general path (any k, and every preimage or
slab set) intersects the halfspaces with :class:`scipy.spatial.HalfspaceIntersection`. Both agree in the tests.

**Operating point.** The reference for "available in every direction" is the output when the actuators add nothing
to the task: :math:`F = 0` for the MFE (no tip force; the actuators hold the arm against gravity), the drift
:math:`y_{bias}` (zero joint torque) for the DME and IME, and :math:`\dot x = 0` for the velocity. ``inradius`` is the
distance from it to the nearest facet (0 when it lies on the boundary or outside), ``circumradius`` the distance to
the farthest vertex.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property
from math import comb
from typing import Callable, Iterator

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from ._per_posture import gathers, split_postures, varies, where_in_groups
from ._validate import real_array, short_repr
from .actuation import Actuation
from .arms.base import Arm, PostureData
from .errors import ShapeError, SingularPostureError, SolverError, ValueDomainError
from .output_maps import output_maps, posture_call
from .vocabulary import MEASURES
from .zonotope import (
    RTOL,
    Halfspaces,
    preimage_halfspaces,
    unit_ball_volume,
    zonotope_facet_normals,
    zonotope_halfspaces,
    zonotope_volume,
)

__all__ = [
    "POLYTOPE_MEASURES",
    "CapabilityIndices",
    "Halfspaces",
    "Polytope",
    "PolytopeBatch",
    "capability_polytope",
    "polytopes_from_data",
    "capability_halfspaces",
    "zonotope_facet_normals",
    "zonotope_halfspaces",
    "preimage_halfspaces",
    "unit_ball_volume",
]

log = logging.getLogger(__name__)

#: Every measure has an exact capability set (the velocity set needs speed limits).
POLYTOPE_MEASURES = MEASURES


# ----------------------------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CapabilityIndices:
    r"""The paper's three indices of a capability set (floats for one posture, (N,) arrays for a batch).

    .. math::
        w_v = \mathrm{vol}(P)/\mathrm{vol}(B^k),\quad w_m = r_{in},\quad w_r = r_{in}/r_{out},

    the polytope counterparts of eqs. (19)-(21): for an ellipsoid they reduce to the product of the semi-axes, the
    shortest semi-axis and the ratio of the shortest to the longest one. Unpacks as ``w_v, w_m, w_r = ...``.
    """

    w_v: float | np.ndarray
    w_m: float | np.ndarray
    w_r: float | np.ndarray

    def __iter__(self):
        return iter((self.w_v, self.w_m, self.w_r))


def _indices(volume, inradius, circumradius, k: int) -> CapabilityIndices:
    vol = np.asarray(volume, dtype=float)
    rin = np.asarray(inradius, dtype=float)
    rout = np.asarray(circumradius, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_r = np.where((rout > 0) & np.isfinite(rout), rin / np.where(rout > 0, rout, 1.0), 0.0)
    w_v = vol / unit_ball_volume(k)
    if vol.ndim == 0:
        return CapabilityIndices(float(w_v), float(rin), float(w_r))
    return CapabilityIndices(w_v, rin.copy(), w_r)


@dataclass(frozen=True, eq=False)
class Polytope:
    r"""An exact capability set at one posture: :math:`P = \{y : n_f \cdot y \le b_f\} = \mathrm{conv}(V)`.

    Attributes
    ----------
    measure : "MFE", "DME", "IME", "velocity" (or a derived name such as "MFE, worst single failure").
    vertices : (V, k) vertices (counter-clockwise for k = 2).
    halfspaces : (F, k + 1) irredundant facets, rows ``[unit normal, offset]`` with ``normal . y <= offset``.
    operating_point : (k,) the output when the actuators add nothing to the task (see the module docstring).
    center : (k,) the output at the centre of the actuator box (the symmetry centre of a zonotope).
    volume : area for k = 2, volume for k = 3 (k-D Lebesgue measure).
    inradius : distance from ``operating_point`` to the nearest facet, 0 if it is on the boundary or outside.
    circumradius : distance from ``operating_point`` to the farthest vertex.
    actuator_torques : (V, m) actuator efforts ``u`` in their box realising each vertex (computed on first access);
        for the velocity polytope these are the actuator speeds :math:`A^T\dot q`.
    """

    measure: str
    vertices: np.ndarray
    halfspaces: np.ndarray
    operating_point: np.ndarray
    center: np.ndarray
    volume: float
    inradius: float
    circumradius: float
    _realise: Callable[["Polytope"], np.ndarray] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        for name in ("vertices", "halfspaces", "operating_point", "center"):
            arr = np.asarray(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def task_dim(self) -> int:
        """The task dimension k."""
        return self.vertices.shape[1]

    @cached_property
    def actuator_torques(self) -> np.ndarray:
        """(V, m) actuator efforts in their box realising each vertex (see the class docstring)."""
        if self._realise is None:
            raise ValueDomainError("this polytope was not built from an actuation: it has no actuator torques")
        u = np.asarray(self._realise(self), dtype=float)
        u.setflags(write=False)
        return u

    def support(self, direction) -> np.ndarray:
        r"""Largest output along unit ``direction`` (k,) or (D, k): :math:`h_P(d) = \max_{v \in V} d\cdot v`."""
        d = real_array(direction, "direction", finite=False, what="a task direction (k,) or (D, k)")
        if d.ndim not in (1, 2) or d.shape[-1] != self.task_dim:
            raise ShapeError(f"direction must have {self.task_dim} entries (the task dimension), got shape {d.shape}")
        big = np.max(np.abs(d), axis=-1, keepdims=True)
        if not np.all(np.isfinite(d)) or np.any(big == 0):
            raise ValueDomainError(f"direction must be finite and non-zero, got {short_repr(direction)}")
        d = d / big  # to the unit box first, so that the norm neither overflows nor underflows
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return np.max(d @ self.vertices.T, axis=-1)

    def contains(self, points, tol: float = 1e-9) -> np.ndarray:
        """Whether points (P, k) or (k,) satisfy every facet inequality up to ``tol`` times the polytope's size."""
        x = np.atleast_2d(np.asarray(points, dtype=float))
        if x.shape[1] != self.task_dim:
            raise ShapeError(f"points must have {self.task_dim} columns (the task dimension), got shape {x.shape}")
        scale = max(float(np.max(np.abs(self.vertices - self.center))), 1e-300)
        H = self.halfspaces
        return np.all(x @ H[:, :-1].T <= H[:, -1] + tol * scale, axis=1)

    def indices(self) -> CapabilityIndices:
        r"""The paper's indices of the exact set: :math:`w_v = \mathrm{vol}/\mathrm{vol}(B^k)`, :math:`w_m` =
        inradius, :math:`w_r` = inradius / circumradius."""
        return _indices(self.volume, self.inradius, self.circumradius, self.task_dim)

    def facets(self) -> list[np.ndarray]:
        """The vertices of each facet, ordered around it, as a list of (V_f, k) arrays (for drawing 3-D views)."""
        scale = max(float(np.max(np.abs(self.vertices - self.center))), 1e-300)
        out = []
        for row in self.halfspaces:
            nrm, b = row[:-1], row[-1]
            on = np.abs(self.vertices @ nrm - b) <= 1e-8 * scale
            pts = self.vertices[on]
            if self.task_dim == 3 and len(pts) >= 3:
                c = pts.mean(axis=0)
                d = pts - c
                dist = np.linalg.norm(d, axis=1)
                far = int(np.argmax(dist))
                if dist[far] > 1e-12 * scale:  # the farthest point sets the reference: the first may be the centroid
                    e1 = d[far] / dist[far]
                    x, y = d @ e1, d @ np.cross(nrm, e1)
                    # around the facet; along it where its points are collinear (a sliver: an edge and points on it)
                    pts = pts[np.argsort(x if np.ptp(y) <= 1e-9 * scale else np.arctan2(y, x))]
            out.append(pts)
        return out

    @classmethod
    def from_halfspaces(cls, halfspaces, *, measure: str, operating_point, interior_point=None) -> "Polytope":
        r"""A bounded polytope :math:`\{y : n_f\cdot y \le b_f\}` from rows ``[normal, offset]`` (any scaling).

        The interior point, if not given, is the Chebyshev centre (an LP, HiGHS via scipy). Used for intersections
        such as the worst case over actuator failures. ``center`` is set to the Chebyshev centre.
        """
        H = np.atleast_2d(np.asarray(halfspaces, dtype=float))
        k = H.shape[1] - 1
        nrm = np.linalg.norm(H[:, :-1], axis=1)
        if np.any(nrm == 0):
            raise ValueDomainError("halfspaces must have non-zero normals")
        H = H / nrm[:, None]
        op = np.asarray(operating_point, dtype=float)
        if op.shape != (k,):
            raise ShapeError(f"operating_point must have {k} entries, got shape {op.shape}")
        centre, radius = _chebyshev(H[:, :-1], H[:, -1])
        if radius <= 0:
            raise ValueDomainError("the halfspaces do not enclose a full-dimensional set (empty or flat polytope)")
        interior = centre if interior_point is None else np.asarray(interior_point, dtype=float)
        verts = _hsi(H[:, :-1], H[:, -1], interior)
        Hf = _irredundant(H[:, :-1], H[:, -1], verts)
        return _finish(measure, verts, Hf, op, centre, None)


def _finish(measure, verts, H, op, centre, realise, volume=None, ordered=False) -> Polytope:
    """Assemble a Polytope: order 2-D vertices (unless ``ordered``), compute volume, inradius, circumradius."""
    k = verts.shape[1]
    if k == 2 and not ordered:
        c = verts.mean(axis=0)
        order = np.argsort(np.arctan2(verts[:, 1] - c[1], verts[:, 0] - c[0]))
        verts = verts[order]
        if realise is not None and hasattr(realise, "reorder"):
            realise = realise.reorder(order)
    if volume is None:
        try:
            volume = float(ConvexHull(verts).volume) if k >= 2 else float(np.ptp(verts[:, 0]))
        except QhullError as e:  # fewer than k + 1 vertices in general position: no volume
            raise SingularPostureError(f"the {measure} set is flat ({len(verts)} vertices in {k}-D)") from e
    slack = H[:, -1] - H[:, :-1] @ op
    scale = float(np.sqrt(np.max(np.sum((verts - centre) ** 2, axis=1))))
    rin = float(max(np.min(slack), 0.0))
    if rin <= 1e-12 * scale:
        rin = 0.0
    rout = float(np.sqrt(np.max(np.sum((verts - op) ** 2, axis=1))))
    return Polytope(measure, verts, H, op, centre, float(volume), rin, rout, realise)


@dataclass(frozen=True, eq=False)
class PolytopeBatch:
    """Capability polytopes at N postures: vectorised indices, and a :class:`Polytope` per posture on indexing.

    Attributes
    ----------
    measure : the measure.
    volume, inradius, circumradius : (N,) arrays (``inf`` volume/circumradius for an unbounded set, e.g. the MFE at
        a singular posture; 0 volume for a flat one).
    operating_point, center : (N, k).

    vertex_chains : (N, 2m, 2) on the vectorised 2-D path (``None`` on the others): the vertices of every posture's
        zonogon in counter-clockwise order, computed for the whole batch at once; parallel or zero generators leave
        collinear or repeated points in a chain (``batch[i].vertices`` has them removed), unbounded sets are NaN.

    ``batch[i]`` is the :class:`Polytope` at posture ``i`` (built on first access and cached); iterating yields them
    in order; ``len(batch)`` is N.
    """

    measure: str
    volume: np.ndarray
    inradius: np.ndarray
    circumradius: np.ndarray
    operating_point: np.ndarray
    center: np.ndarray
    _build: Callable[[int], Polytope] = field(repr=False, compare=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)
    vertex_chains: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def task_dim(self) -> int:
        """The task dimension k."""
        return self.operating_point.shape[1]

    def __len__(self) -> int:
        return self.volume.shape[0]

    def __getitem__(self, i: int) -> Polytope:
        i = int(i)
        N = len(self)
        if not -N <= i < N:
            raise IndexError(f"posture index {i} out of range for a batch of {N}")
        i %= N
        if i not in self._cache:
            self._cache[i] = self._build(i)
        return self._cache[i]

    def __iter__(self) -> Iterator[Polytope]:
        for i in range(len(self)):
            yield self[i]

    def indices(self) -> CapabilityIndices:
        """(N,) arrays of :math:`w_v, w_m, w_r` (see :class:`CapabilityIndices`)."""
        return _indices(self.volume, self.inradius, self.circumradius, self.task_dim)

    @classmethod
    def from_polytopes(cls, polytopes, measure: str | None = None) -> "PolytopeBatch":
        """A batch holding given polytopes (all of one task dimension)."""
        polys = list(polytopes)
        if not polys:
            raise ValueDomainError("from_polytopes needs at least one polytope")
        cache = dict(enumerate(polys))
        return cls(
            measure or polys[0].measure,
            np.array([p.volume for p in polys]),
            np.array([p.inradius for p in polys]),
            np.array([p.circumradius for p in polys]),
            np.array([p.operating_point for p in polys]),
            np.array([p.center for p in polys]),
            cache.__getitem__,
            cache,
        )


@gathers(PolytopeBatch)
def _gather_batches(batches, groups, N) -> PolytopeBatch:
    """One batch in posture order from the batches of posture groups (an actuation with :math:`A(q)`)."""
    where = where_in_groups(groups, N)

    def rows(name: str) -> np.ndarray:
        out = np.empty((N,) + getattr(batches[0], name).shape[1:])
        for b, idx in zip(batches, groups):
            out[idx] = getattr(b, name)
        return out

    chains = None
    if all(b.vertex_chains is not None for b in batches):
        chains = np.full((N,) + batches[0].vertex_chains.shape[1:], np.nan)
        for b, idx in zip(batches, groups):
            chains[idx] = b.vertex_chains
    return PolytopeBatch(batches[0].measure, rows("volume"), rows("inradius"), rows("circumradius"),
                         rows("operating_point"), rows("center"), lambda i: batches[where[i, 0]][where[i, 1]],
                         vertex_chains=chains)


# ----------------------------------------------------------------------------------------------------------------
# Set-up: the exact set of one measure at N postures
# ----------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Setup:
    """The exact set of one measure at N postures, as the builders below need it (see :func:`_setup`)."""

    measure: str
    kind: str  # "zonotope" | "preimage" | "slabs"
    k: int
    op: np.ndarray  # (N, k)
    center: np.ndarray  # (N, k)
    u_c: np.ndarray  # (m,) actuator box centre (0 for velocity)
    r: np.ndarray  # (m,) half-ranges (speed limits for velocity)
    bounded: np.ndarray  # (N,) the set is bounded (J has full row rank where it matters)
    A: np.ndarray  # (n, m) alignment
    hs_fn: Callable[[], Halfspaces | None]  # candidate halfspaces, computed on first use
    gen: np.ndarray | None = None  # zonotope generators (N, k, m)
    zc: np.ndarray | None = None  # zonotope centre (N, k)
    JT: np.ndarray | None = None  # preimage (N, n, k)
    tc: np.ndarray | None = None  # preimage torque centre (N, n)
    J: np.ndarray | None = None  # slabs (N, k, n)
    grav: np.ndarray | None = None  # preimage gravity torque (N, n)

    @property
    def N(self) -> int:
        return self.op.shape[0]

    @cached_property
    def closed_form_rows(self) -> Halfspaces | None:
        """The candidate halfspaces, ``None`` where there are none in closed form (velocity slabs, m != n != k)."""
        return self.hs_fn()

    @property
    def hs(self) -> Halfspaces:
        """The candidate halfspaces of a zonotope or preimage set-up (always in closed form)."""
        hs = self.closed_form_rows
        assert hs is not None, f"the {self.kind} set-up has no closed-form halfspaces"
        return hs

    @property
    def zonotope(self) -> tuple[np.ndarray, np.ndarray]:
        """Generators (N, k, m) and centres (N, k) of a zonotope set-up."""
        assert self.gen is not None and self.zc is not None, f"the {self.kind} set-up is not a zonotope"
        return self.gen, self.zc


def _full_row_rank(J: np.ndarray) -> np.ndarray:
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] > 1e-12 * np.maximum(s[:, 0], 1e-300)


def _setup(data: PostureData, actuation: Actuation, measure: str, payload_mass=None, *, maps=None) -> _Setup:
    """The exact set's description: a zonotope, a preimage (MFE of a redundant arm) or slabs (velocity with m != n).

    ``maps`` may pass the result of ``output_maps`` when the caller has it already."""
    if measure == "velocity":
        return _setup_velocity(data, actuation)
    A = actuation.alignment
    N = data.n_postures
    n, m = A.shape
    k = data.J.shape[1]
    kind, G, bias = maps if maps is not None else output_maps(data, actuation, measure, payload_mass)
    u_c, r = actuation.centre, actuation.half_range
    tgen = A * r[None, :]  # (n, m): columns r_j a_j
    tau_c = A @ u_c
    if kind == "image":
        gen = G @ tgen
        zc = bias + G @ tau_c
        return _Setup(measure, "zonotope", k, bias.copy(), zc, u_c, r, np.ones(N, dtype=bool), A,
                      lambda: zonotope_halfspaces(zc, gen), gen=gen, zc=zc)
    JT = G
    tc = tau_c[None, :] - bias

    def pulled_back() -> Halfspaces:
        return preimage_halfspaces(JT, tc, tgen)

    bounded = _full_row_rank(data.J)
    zeros = np.zeros((N, k))
    if n == k:
        JTs = np.where(bounded[:, None, None], JT, np.eye(n)[None])
        gen = np.linalg.solve(JTs, np.broadcast_to(tgen, (N, n, m)))
        zc = np.linalg.solve(JTs, tc[:, :, None])[:, :, 0]
        gen = np.where(bounded[:, None, None], gen, 0.0)
        zc = np.where(bounded[:, None], zc, 0.0)
        return _Setup(measure, "zonotope", k, zeros, zc.copy(), u_c, r, bounded, A, pulled_back, gen=gen, zc=zc,
                      JT=JT, tc=tc, grav=bias)
    center = np.einsum("nki,ni->nk", np.linalg.pinv(JT), tc)
    return _Setup(measure, "preimage", k, zeros, center, u_c, r, bounded, A, pulled_back, JT=JT, tc=tc, grav=bias)


def _setup_velocity(data: PostureData, actuation: Actuation) -> _Setup:
    r"""The velocity set :math:`\{J\dot q : |A^T\dot q| \le v\}`: a zonotope for a square alignment, else slabs
    (with closed-form halfspaces when the arm is square, k = n)."""
    A = actuation.alignment
    N = data.n_postures
    n, m = A.shape
    k = data.J.shape[1]
    v = actuation.speed_limits
    if v is None:
        raise ValueDomainError("the velocity polytope needs actuation.speed_limits (one positive speed per actuator)")
    J = data.J
    zeros = np.zeros((N, k))
    bounded = np.ones(N, dtype=bool)
    if m == n:
        gen = (J @ np.linalg.inv(A.T)) * v[None, None, :]
        return _Setup("velocity", "zonotope", k, zeros, zeros.copy(), np.zeros(m), v.copy(), bounded, A,
                      lambda: zonotope_halfspaces(zeros, gen), gen=gen, zc=zeros.copy(), J=J)
    slabs = None
    if k == n:
        full = _full_row_rank(J)
        JTs = np.swapaxes(J, 1, 2)
        JTs = np.where(full[:, None, None], JTs, np.eye(n)[None])
        w = np.linalg.solve(JTs, np.broadcast_to(A, (N, n, m)))  # J^-T a_j, (N, k, m)
        wn = np.linalg.norm(w, axis=1)  # (N, m)
        nrm = np.swapaxes(w / wn[:, None, :], 1, 2)  # (N, m, k)
        off = v[None, :] / wn
        ok = np.broadcast_to(full[:, None], (N, m))
        slabs = Halfspaces(np.concatenate([nrm, -nrm], 1), np.concatenate([off, off], 1),
                           np.concatenate([ok, ok], 1))
    return _Setup("velocity", "slabs", k, zeros, zeros.copy(), np.zeros(m), v.copy(), bounded, A, lambda: slabs, J=J)


# ----------------------------------------------------------------------------------------------------------------
# Fast exact path: zonotopes with k = 2 or 3, vectorised over postures
# ----------------------------------------------------------------------------------------------------------------
def _sign_tol(x: np.ndarray, tol: np.ndarray) -> np.ndarray:
    return np.where(np.abs(x) > tol, np.sign(x), 0.0)


def _zonotope_vertex_signs(gen: np.ndarray, rtol: float = RTOL):
    r"""Sign vectors of the vertices of k = 2 or 3 zonotopes, (N, C, m), and which candidates are valid (N, C).

    Each vertex is :math:`c + G\,\mathrm{sign}(G^T d)` for ``d`` inside its normal cone. Every cell of the arrangement
    of the planes :math:`\{d : g_j\cdot d = 0\}` touches a facet normal :math:`\nu`, so the cells next to each
    :math:`\pm\nu` give every vertex: ``d`` = :math:`\nu + \epsilon t + \epsilon^2\sigma g_e` with ``g_e`` a generator
    orthogonal to :math:`\nu`, ``t`` = :math:`\pm\nu\times g_e` (k = 3) and :math:`\sigma = \pm 1`. Generators that are
    parallel or coplanar are handled by the tie-breaking order of the perturbation.
    """
    N, k, m = gen.shape
    gn = np.linalg.norm(gen, axis=1)  # (N, m)
    tol = rtol * np.maximum(gn, 1e-300)[:, None, :] * 10.0  # (N, 1, m)
    gram = np.swapaxes(gen, 1, 2) @ gen  # (N, m, m)
    if k == 2:
        nu, valid, subsets = zonotope_facet_normals(gen, rtol=rtol)  # (N, m, 2), subsets[:, 0] = e
        e = subsets[:, 0]
        dots = nu @ gen  # (N, m, m)
        par = _sign_tol(gram[:, e, :], tol * gn[:, e, None])  # sign(g_e . g_l)
        out = []
        for sn in (1.0, -1.0):
            for sig in (1.0, -1.0):
                out.append(np.where(np.abs(dots) > tol, np.sign(sn * dots), sig * par))
        signs = np.stack(out, axis=2).reshape(N, -1, m)  # (N, m*4, m)
        ok = np.repeat(valid, 4, axis=1)
        return signs, ok
    if k != 3:
        raise ShapeError(f"the fast zonotope path handles k = 2 or 3, got k = {k}")
    nu, valid, subsets = zonotope_facet_normals(gen, rtol=rtol)  # (N, F, 3)
    dots = nu @ gen  # (N, F, m)
    out = []
    for col in (0, 1):
        e = subsets[:, col]
        ge = np.moveaxis(gen[:, :, e], 1, 2)  # (N, F, 3)
        t = np.cross(nu, ge)
        tn = np.linalg.norm(t, axis=-1, keepdims=True)
        t = t / np.where(tn > 0, tn, 1.0)
        tdots = t @ gen
        par = _sign_tol(gram[:, e, :], tol * gn[:, e, None])
        for sn in (1.0, -1.0):
            for st in (1.0, -1.0):
                for sig in (1.0, -1.0):
                    inner = np.where(np.abs(tdots) > tol, np.sign(st * tdots), sig * par)
                    out.append(np.where(np.abs(dots) > tol, np.sign(sn * dots), inner))
    signs = np.stack(out, axis=2).reshape(N, -1, m)  # (N, F*16, m)
    ok = np.repeat(valid, 16, axis=1)
    return signs, ok


def _inradius(hs: Halfspaces, op: np.ndarray, scale: np.ndarray) -> np.ndarray:
    s = np.min(hs.slack(op), axis=1)
    s = np.where(np.isfinite(s), s, 0.0)
    return np.where(s > 1e-12 * scale, s, 0.0)


# ----------------------------------------------------------------------------------------------------------------
# General path helpers (one posture)
# ----------------------------------------------------------------------------------------------------------------
def _chebyshev(normals: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, float]:
    """Chebyshev centre and radius of {y : n.y <= b} with unit normals (HiGHS LP via scipy)."""
    F, k = normals.shape
    scale = max(float(np.max(np.abs(offsets))), 1.0)
    c = np.zeros(k + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.column_stack([normals, np.ones(F)]), b_ub=offsets / scale,
                  bounds=[(None, None)] * k + [(0, None)], method="highs")
    if res.status == 2:
        return np.zeros(k), -1.0
    if res.status != 0:
        raise SolverError(f"Chebyshev-centre LP failed: {res.message}", status=str(res.status), solver="HiGHS")
    return res.x[:k] * scale, float(res.x[-1]) * scale


def _dedupe(points: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the first representative of each cluster of points closer than ``tol``.

    The points are sorted by their first coordinate first, so a point closer than ``tol`` to point ``a`` lies in the
    window whose first coordinate is within ``tol`` of ``a``'s: only that window is measured (the whole tail was,
    97 % of the time of a 40-actuator polytope)."""
    keep: list[int] = []
    if len(points) == 0:
        return np.array(keep, dtype=int)
    order = np.lexsort(points.T[::-1])
    P = points[order]
    ends = np.searchsorted(P[:, 0], P[:, 0] + tol, side="right")
    used = np.zeros(len(P), dtype=bool)
    for a in range(len(P)):
        if used[a]:
            continue
        keep.append(order[a])
        end = max(int(ends[a]), a + 1)
        close = np.sqrt(np.sum((P[a:end] - P[a]) ** 2, axis=1)) <= tol
        used[a:end] |= close
    return np.sort(np.array(keep, dtype=int))


def _hsi(normals: np.ndarray, offsets: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """Vertices of {y : n.y <= b} via scipy's HalfspaceIntersection (deduplicated)."""
    keep = _dedupe(np.column_stack([normals, offsets]), 1e-12 * max(1.0, float(np.max(np.abs(offsets)))))
    nrm, off = normals[keep], offsets[keep]
    try:
        hsi = HalfspaceIntersection(np.column_stack([nrm, -off]), np.asarray(interior, dtype=float))
    except QhullError as e:
        raise SingularPostureError(f"the capability set is flat or unbounded (qhull: {str(e).splitlines()[0]})") from e
    pts = hsi.intersections
    if not np.all(np.isfinite(pts)):
        raise SingularPostureError("the capability set is unbounded (a halfspace intersection point is at infinity)")
    scale = float(np.max(np.linalg.norm(pts - interior, axis=1)))
    return pts[_dedupe(pts, 1e-9 * scale)]


def _irredundant(normals: np.ndarray, offsets: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Rows [n, b] that are facets: the vertices on them span a (k-1)-dimensional affine set; duplicates merged."""
    k = verts.shape[1]
    scale = float(np.max(np.linalg.norm(verts - verts.mean(axis=0), axis=1)))
    tol = 1e-8 * scale
    D = verts @ normals.T - offsets[None, :]  # (V, F)
    on = np.abs(D) <= tol
    cand = np.flatnonzero((np.max(D, axis=0) <= tol) & (np.count_nonzero(on, axis=0) >= k))
    cand = cand[_dedupe(normals[cand], 1e-9)]  # a facet's duplicates share its normal (and offset)
    rows = []
    for f in cand:
        P = verts[on[:, f]]
        P = P - P[0]
        if k == 1 or np.linalg.matrix_rank(P, tol=tol) == k - 1:
            rows.append(np.append(normals[f], offsets[f]))
    return np.array(rows).reshape(-1, k + 1)


def _realise_by_normal_cone(gen, zc, u_c, r):
    """Sign vectors of zonotope vertices from the sum of the active facet normals (inside the normal cone)."""

    def realise(poly: Polytope) -> np.ndarray:
        H = poly.halfspaces
        scale = float(np.max(np.linalg.norm(poly.vertices - poly.center, axis=1)))
        out = np.empty((len(poly.vertices), len(r)))
        gn = np.linalg.norm(gen, axis=0)
        for i, v in enumerate(poly.vertices):
            active = np.abs(H[:, :-1] @ v - H[:, -1]) <= 1e-8 * scale
            d = H[active, :-1].sum(axis=0)
            s = _sign_tol(d @ gen, RTOL * 10 * np.maximum(gn, 1e-300) * np.linalg.norm(d))
            out[i] = u_c + r * s
        return out

    return realise


def _realise_preimage(A, JT, grav, lower, upper):
    """Actuator efforts for preimage vertices: a feasibility LP A u = J^T F + G(q), lower <= u <= upper (HiGHS)."""

    def realise(poly: Polytope) -> np.ndarray:
        m = A.shape[1]
        out = np.empty((len(poly.vertices), m))
        for i, F in enumerate(poly.vertices):
            rhs = JT @ F + grav
            res = linprog(np.zeros(m), A_eq=A, b_eq=rhs, bounds=list(zip(lower, upper)), method="highs",
                          options={"primal_feasibility_tolerance": 1e-10})
            if res.status != 0:
                raise SolverError(f"no actuator efforts found for vertex {i}: {res.message}", status=str(res.status),
                                  solver="HiGHS")
            out[i] = res.x
        return out

    return realise


class _Rows:
    """Realiser for precomputed per-vertex rows that follows the vertex re-ordering of _finish."""

    def __init__(self, rows: np.ndarray):
        self.rows = rows

    def reorder(self, order):
        return _Rows(self.rows[order])

    def __call__(self, poly):
        return self.rows


# ----------------------------------------------------------------------------------------------------------------
# Building polytopes
# ----------------------------------------------------------------------------------------------------------------
def _fast_metrics(st: _Setup):
    """Vectorised volume, circumradius, inradius and vertex candidates of zonotope set-ups (k = 2, 3)."""
    gen, zc = st.zonotope
    signs, ok = _zonotope_vertex_signs(gen)
    verts = zc[:, None, :] + signs @ np.swapaxes(gen, 1, 2)
    dist = np.linalg.norm(verts - st.op[:, None, :], axis=-1)
    dist = np.where(ok, dist, -np.inf)
    rout = np.max(dist, axis=1)
    rout = np.where(np.isfinite(rout), rout, 0.0)
    vol = zonotope_volume(gen)
    scale = np.max(np.where(ok, np.linalg.norm(verts - zc[:, None, :], axis=-1), 0.0), axis=1)
    rin = _inradius(st.hs, st.op, scale)
    vol = np.where(st.bounded, vol, np.inf)
    rout = np.where(st.bounded, rout, np.inf)
    return vol, rin, rout, verts, signs, ok


def _chain_2d(gen: np.ndarray, zc: np.ndarray):
    r"""Vertices (N, 2m, 2), counter-clockwise, their sign vectors (N, 2m, m) and the edges (N, 2m, 2) of 2-D zonotopes.

    Orient every generator into the upper half-plane (:math:`o_j = \pm 1`), sort by angle, and walk from
    :math:`c - \sum_j o_j g_j` adding :math:`2 o_j g_j` in that order; the second half is the point reflection
    through ``c``. Edge ``j`` runs from vertex ``j`` to vertex ``j + 1`` and is taken from the generators, not from
    differences of vertices, so that a short edge keeps its direction to full precision. Parallel generators give
    collinear points and zero generators repeated ones (removed per polytope).
    """
    gx, gy = gen[:, 0, :], gen[:, 1, :]
    ang = np.arctan2(gy, gx)
    o = np.where((ang < 0) | (ang >= np.pi), -1.0, 1.0)
    ango = np.where(ang < 0, ang + np.pi, np.where(ang >= np.pi, ang - np.pi, ang))  # angle of o_j g_j, [0, pi]
    order = np.argsort(ango, axis=1)
    go = gen * o[:, None, :]
    gs = np.take_along_axis(go, order[:, None, :], axis=2)
    start = zc - go.sum(axis=2)
    steps = np.cumsum(2.0 * gs, axis=2)
    half = np.concatenate([start[:, :, None], start[:, :, None] + steps[:, :, :-1]], axis=2)  # (N, 2, m)
    verts = np.swapaxes(np.concatenate([half, 2.0 * zc[:, :, None] - half], axis=2), 1, 2)
    rank = np.argsort(order, axis=1)  # position of each generator in the walk
    m = gen.shape[2]
    i = np.arange(m)[None, :, None]
    sgn = np.where(rank[:, None, :] < i, o[:, None, :], -o[:, None, :])  # (N, m, m)
    edges = np.swapaxes(np.concatenate([2.0 * gs, -2.0 * gs], axis=2), 1, 2)
    return verts, np.concatenate([sgn, -sgn], axis=1), edges


def _fast_metrics_2d(st: _Setup):
    """Vectorised volume, inradius and circumradius of 2-D zonotopes, and their vertex chains."""
    (gen, zc), op = st.zonotope, st.op
    verts, signs, edges = _chain_2d(gen, zc)
    rout = np.sqrt(np.max(np.sum((verts - op[:, None, :]) ** 2, axis=2), axis=1))
    gx, gy = gen[:, 0, :], gen[:, 1, :]
    cross = gx[:, :, None] * gy[:, None, :] - gy[:, :, None] * gx[:, None, :]  # (N, m, m)
    vol = 2.0 * np.sum(np.abs(cross), axis=(1, 2))  # 4 sum_{i<j} |det(g_i, g_j)|
    gn = np.sqrt(gx**2 + gy**2)
    d = zc - op
    # facet pair with normal perp(g_e)/|g_e|: slacks reach_e -+ nu_e.d; reach_e = sum_l |det(g_e, g_l)| / |g_e|
    ok = gn > 0
    with np.errstate(invalid="ignore", divide="ignore"):  # zero generators: masked by ok
        reach = np.sum(np.abs(cross), axis=2) / gn
        nud = (gx * d[:, 1:2] - gy * d[:, 0:1]) / gn
        slack = np.where(ok, reach - np.abs(nud), np.inf)
    rin = np.min(slack, axis=1)
    scale = np.sqrt(np.max(np.sum((verts - zc[:, None, :]) ** 2, axis=2), axis=1))
    rin = np.where(np.isfinite(rin) & (rin > 1e-12 * scale), rin, 0.0)
    if not np.all(st.bounded):
        un = ~st.bounded
        sub = st.hs.rows(un)
        rin[un] = _inradius(sub, op[un], np.ones(int(un.sum())))
        vol = np.where(st.bounded, vol, np.inf)
        rout = np.where(st.bounded, rout, np.inf)
    return vol, rin, rout, verts, signs, edges


def _single_fast_2d(st: _Setup, i: int, verts, signs, edges, vol) -> Polytope:
    """The polygon at posture ``i`` from its vertex chain: the true corners, and one facet per run of parallel edges.

    A chain vertex is a corner when the edges into and out of it turn by more than ``RTOL`` (the sine of the angle,
    from the generators); zero generators give zero edges, which are skipped. Each facet's normal comes from the sum of
    its run's generators, so a facet that is short next to the polygon keeps its direction to full precision.
    """
    gen = st.zonotope[0][i]
    if not st.bounded[i]:
        raise SingularPostureError(f"the {st.measure} set is unbounded at posture {i}: the Jacobian loses rank")
    _check_full_dim(st, i, gen)
    flat = SingularPostureError(f"the {st.measure} set is flat at posture {i}: its edges turn at fewer than three "
                                "corners")
    V, S, W = verts[i], signs[i], edges[i]
    wn = np.sqrt(np.sum(W**2, axis=1))
    live = wn > 1e-14 * np.max(wn)  # zero generators
    V, S, W, wn = V[live], S[live], W[live], wn[live]
    W_in = W[np.arange(-1, len(W) - 1)]
    turn = (W_in[:, 0] * W[:, 1] - W_in[:, 1] * W[:, 0]) / (wn * wn[np.arange(-1, len(W) - 1)])
    corner = np.flatnonzero(turn > RTOL)  # vertex j starts edge j; a collinear one continues its run
    if len(corner) < 3:
        raise flat
    V, S = V[corner], S[corner]
    run = np.add.reduceat(np.roll(W, -corner[0], axis=0), corner - corner[0], axis=0)
    nrm = np.stack([run[:, 1], -run[:, 0]], axis=1) / np.sqrt(np.sum(run**2, axis=1))[:, None]
    H = np.concatenate([nrm, np.sum(nrm * V, axis=1)[:, None]], axis=1)
    return _finish(st.measure, V, H, st.op[i], st.center[i], _Rows(st.u_c + st.r * S), volume=float(vol[i]),
                   ordered=True)


#: A zonotope whose generators' smallest singular value is at most this times their largest is flat to working
#: precision: its exact hull and indices are not computed.
FLAT_RTOL = 1e-10


def _check_full_dim(st: _Setup, i: int, gen: np.ndarray) -> None:
    """Refuse a zonotope that is flat to working precision, saying how thin it is and why it can be."""
    s = np.linalg.svd(gen, compute_uv=False)
    if gen.shape[0] > gen.shape[1] or not s.size or s[0] == 0:
        raise SingularPostureError(f"the {st.measure} set is flat at posture {i}: its {gen.shape[1]} generators do "
                                   f"not span the {st.k}-D task space")
    if s[-1] <= FLAT_RTOL * s[0]:
        raise SingularPostureError(
            f"the {st.measure} set is flat at posture {i} to working precision: it is {s[-1] / s[0]:.1e} times as "
            f"wide as it is long (its generators' singular values; {FLAT_RTOL:g} or less is refused): the posture is "
            "this near a singularity, or the actuators drive too few task directions")


def _single_fast(st: _Setup, i: int, verts, signs, ok, vol) -> Polytope:
    gen, zc = (x[i] for x in st.zonotope)
    if not st.bounded[i]:
        raise SingularPostureError(f"the {st.measure} set is unbounded at posture {i}: the Jacobian loses rank")
    _check_full_dim(st, i, gen)
    V, S = verts[i][ok[i]], signs[i][ok[i]]
    scale = float(np.max(np.linalg.norm(V - zc, axis=1)))
    keep = _dedupe(V, 1e-9 * scale)
    V, S = V[keep], S[keep]
    H = st.hs.at(i)
    H = H[_dedupe(H[:, :-1], 1e-9)]
    return _finish(st.measure, V, H, st.op[i], st.center[i], _Rows(st.u_c + st.r * S), volume=float(vol[i]))


def _single_general(st: _Setup, i: int) -> Polytope:
    """The polytope at posture ``i`` by halfspace intersection (any k; every preimage and slab set)."""
    if not st.bounded[i]:
        raise SingularPostureError(f"the {st.measure} set is unbounded at posture {i}: the Jacobian loses rank")
    if st.kind == "zonotope":
        return _single_zonotope(st, i)
    if st.kind == "preimage":
        return _single_preimage(st, i)
    return _single_slabs(st, i)


def _single_zonotope(st: _Setup, i: int) -> Polytope:
    """A zonotope at posture ``i`` (any k) from both signs of its valid facet normals."""
    gen, zc = (x[i] for x in st.zonotope)
    _check_full_dim(st, i, gen)
    nu, valid, _ = zonotope_facet_normals(gen)
    nu = nu[valid]
    reach = np.sum(np.abs(nu @ gen), axis=1)
    nrm = np.concatenate([nu, -nu])
    off = np.concatenate([nu @ zc + reach, -(nu @ zc) + reach])
    verts = _hsi(nrm, off, zc)
    H = _irredundant(nrm, off, verts)
    return _finish(st.measure, verts, H, st.op[i], st.center[i], _realise_by_normal_cone(gen, zc, st.u_c, st.r))


def _single_preimage(st: _Setup, i: int) -> Polytope:
    """The MFE of a redundant arm at posture ``i``: the pulled-back halfspaces intersected from an interior point."""
    assert st.JT is not None and st.grav is not None
    H0 = st.hs.at(i)
    nrm, off = H0[:, :-1], H0[:, -1]
    if np.any(~np.any(nrm != 0, axis=1) & (off < 0)):
        raise ValueDomainError(
            f"the {st.measure} set is empty at posture {i}: the actuators cannot hold a joint direction that does "
            "not move the tip (against gravity)"
        )
    interior = None
    for cand in (st.center[i], st.op[i]):
        if np.min(off - nrm @ cand) > 1e-9 * max(1.0, float(np.max(np.abs(off)))):
            interior = cand
            break
    if interior is None:
        interior, rad = _chebyshev(nrm, off)
        if rad < 0:
            raise ValueDomainError(
                f"the {st.measure} set is empty at posture {i}: the actuators cannot hold the arm against gravity"
            )
        if rad <= 1e-12 * max(1.0, float(np.max(np.abs(off)))):  # as a zonotope without full rank: no volume
            raise SingularPostureError(f"the {st.measure} set is flat at posture {i}: the active actuators "
                                       "cannot hold it in every direction with room to spare")
    verts = _hsi(nrm, off, interior)
    H = _irredundant(nrm, off, verts)
    if H.shape[0] <= H0.shape[1] - 1:  # fewer rows than bound a k-D set: vertices closer than the offsets' rounding
        H = H0  # every valid row contains the set (some redundant): the inradius and containment stay exact
    lower = st.u_c - st.r
    upper = st.u_c + st.r
    return _finish(st.measure, verts, H, st.op[i], st.center[i],
                   _realise_preimage(st.A, st.JT[i], st.grav[i], lower, upper))


def _single_slabs(st: _Setup, i: int) -> Polytope:
    r"""The velocity set :math:`\{J\dot q : |A^T\dot q| \le v\}` at posture ``i`` (m != n)."""
    assert st.J is not None
    k = st.k
    A, v, J = st.A, st.r, st.J[i]
    n = A.shape[0]
    slabs = st.closed_form_rows
    if slabs is not None:
        if not slabs.valid[i].any():
            raise SingularPostureError(f"the velocity set is flat at posture {i}: the Jacobian loses rank")
        H0 = slabs.at(i)
        verts = _hsi(H0[:, :-1], H0[:, -1], np.zeros(k))
        H = _irredundant(H0[:, :-1], H0[:, -1], verts)
        qd = np.linalg.solve(J, verts.T).T
        return _finish(st.measure, verts, H, st.op[i], st.center[i], _Rows(qd @ A))
    an = np.linalg.norm(A, axis=0)
    nrm = np.concatenate([A.T / an[:, None], -A.T / an[:, None]])
    off = np.concatenate([v / an, v / an])
    qv = _hsi(nrm, off, np.zeros(n))
    X = qv @ J.T
    try:
        hull = ConvexHull(X)
    except QhullError as e:
        raise SingularPostureError(f"the velocity set is flat at posture {i}: the Jacobian loses rank") from e
    idx = hull.vertices
    Vx, Vq = X[idx], qv[idx]
    keep = _dedupe(Vx, 1e-9 * float(np.max(np.linalg.norm(Vx, axis=1))))
    Vx, Vq = Vx[keep], Vq[keep]
    eq = hull.equations  # [n, c] with n.x + c <= 0
    H = _irredundant(eq[:, :-1], -eq[:, -1], Vx)
    return _finish(st.measure, Vx, H, st.op[i], st.center[i], _Rows(Vq @ A))


def _check_measure(measure: str) -> str:
    if not isinstance(measure, str) or measure not in POLYTOPE_MEASURES:
        raise ValueDomainError(f"measure must be one of {list(POLYTOPE_MEASURES)}, got {short_repr(measure)}")
    return measure


def _check_method(method: str) -> str:
    if not isinstance(method, str) or method not in ("auto", "fast", "general"):
        raise ValueDomainError(f"method must be one of ['auto', 'fast', 'general'], got {short_repr(method)}")
    return method


#: Above this many facet candidates C(m, n - 1) the exact MFE of a redundant arm is not enumerated: "auto" hands it to
#: the iterative hull of :mod:`manipulability.section` (exact supports, no candidates; 0.3 s at m = 20 where the
#: enumeration takes about 100 s). It registers itself here when imported (it builds on this module; the package
#: imports it), through :func:`use_for_large_mfe`.
SECTION_ABOVE = 20_000
_large_mfe: Callable | None = None


def use_for_large_mfe(builder: Callable) -> None:
    """Register ``builder(data, actuation, measure="MFE") -> PolytopeBatch`` for the MFE of redundant arms with more
    than :data:`SECTION_ABOVE` facet candidates (called by :mod:`manipulability.section`)."""
    global _large_mfe
    _large_mfe = builder


def _is_large_mfe(data: PostureData, actuation: Actuation, measure: str) -> bool:
    k, n = data.J.shape[1], data.J.shape[2]
    return measure == "MFE" and k < n and comb(actuation.n_actuators, n - 1) > SECTION_ABOVE


#: The velocity set of a redundant arm (k < n, k >= 2) with at least this many actuators beyond its n joints is not
#: built by enumerating the vertices of the n-D joint-velocity polytope: "auto" hands it to the iterative hull of
#: :mod:`manipulability.section` (exact supports by a batched dual simplex on n x n bases). Measured at n = 7, k = 3
#: (random J and A, one posture, 2 shared cores): m = 9 0.08 s either way, m = 10 0.08 s vs 0.13 s, m = 20 0.07 s
#: vs 0.87 s, m = 30 0.13 s vs 3.9 s; m = 60 0.23 s (n = 10: 0.7 s) where the enumeration is out of reach.
VELOCITY_HULL_FROM = 3
_large_velocity: Callable | None = None


def use_for_large_velocity(builder: Callable) -> None:
    """Register ``builder(data, actuation, measure="velocity") -> PolytopeBatch`` for the velocity sets of redundant
    arms with at least :data:`VELOCITY_HULL_FROM` actuators beyond the joints (called by
    :mod:`manipulability.section`)."""
    global _large_velocity
    _large_velocity = builder


def _is_large_velocity(data: PostureData, actuation: Actuation, measure: str) -> bool:
    k, n = data.J.shape[1], data.J.shape[2]
    return (measure == "velocity" and 2 <= k < n and actuation.speed_limits is not None
            and actuation.n_actuators - n >= VELOCITY_HULL_FROM)


def polytopes_from_data(
    data: PostureData, actuation: Actuation, measure: str, *, payload_mass=None, method: str = "auto"
) -> PolytopeBatch:
    """:func:`capability_polytope` on precomputed posture data (always a batch; used by the optimiser).

    With :math:`A(q)` the set at posture ``i`` is that of the constant actuation :math:`A(q_i)`."""
    _check_method(method)
    _check_measure(measure)
    if varies(actuation):
        return split_postures(polytopes_from_data, data, actuation, measure, payload_mass=payload_mass, method=method)
    if method == "auto" and _large_mfe is not None and _is_large_mfe(data, actuation, measure):
        return _large_mfe(data, actuation, measure=measure)
    if method == "auto" and _large_velocity is not None and _is_large_velocity(data, actuation, measure):
        return _large_velocity(data, actuation, measure=measure)
    st = _setup(data, actuation, measure, payload_mass)
    fast_ok = st.kind == "zonotope" and st.k in (2, 3)
    if method == "fast" and not fast_ok:
        raise ValueDomainError(
            f"method='fast' needs a zonotope (DME, IME, square-arm MFE, or velocity with a square alignment) with "
            f"k = 2 or 3; got a {st.kind} set with k = {st.k}"
        )
    if fast_ok and method != "general" and st.k == 2:
        vol, rin, rout, verts, signs, edges = _fast_metrics_2d(st)
        chains = np.where(st.bounded[:, None, None], verts, np.nan)
        return PolytopeBatch(measure, vol, rin, rout, st.op, st.center,
                             lambda i: _single_fast_2d(st, i, verts, signs, edges, vol), vertex_chains=chains)
    if fast_ok and method != "general":
        vol, rin, rout, verts, signs, ok = _fast_metrics(st)
        return PolytopeBatch(measure, vol, rin, rout, st.op, st.center,
                             lambda i: _single_fast(st, i, verts, signs, ok, vol))
    N = st.N
    polys: dict[int, Polytope] = {}
    vol, rin, rout = np.empty(N), np.empty(N), np.empty(N)
    for i in range(N):
        if not st.bounded[i]:
            vol[i], rout[i] = np.inf, np.inf
            rin[i] = float(_inradius(st.hs.rows(slice(i, i + 1)), st.op[i:i + 1], np.ones(1))[0])
            continue
        try:
            p = _single_general(st, i)
        except SingularPostureError:
            vol[i], rin[i], rout[i] = 0.0, 0.0, np.nan
            continue
        polys[i] = p
        vol[i], rin[i], rout[i] = p.volume, p.inradius, p.circumradius

    def build(i: int) -> Polytope:
        if i in polys:
            return polys[i]
        return _single_general(st, i)  # raises the informative error

    return PolytopeBatch(measure, vol, rin, rout, st.op, st.center, build)


def capability_halfspaces(data: PostureData, actuation: Actuation, measure: str, *, payload_mass=None, maps=None):
    """Vectorised candidate halfspaces of the exact set (see :class:`Halfspaces`), or ``None`` where none exist in
    closed form (the velocity set of a redundant arm with more actuators than joints, a projection).

    ``maps`` optionally passes ``output_maps(data, actuation, measure, payload_mass)`` to avoid recomputing it.
    With :math:`A(q)` the rows of posture ``i`` are those of :math:`A(q_i)` (padded to a common count)."""
    _check_measure(measure)
    if varies(actuation):
        return split_postures(capability_halfspaces, data, actuation, measure, payload_mass=payload_mass, maps=maps)
    if measure == "velocity":
        return _setup_velocity(data, actuation).closed_form_rows
    A, u_c, r = actuation.alignment, actuation.centre, actuation.half_range
    kind, G, bias = maps if maps is not None else output_maps(data, actuation, measure, payload_mass)
    if kind == "image":
        return zonotope_halfspaces(bias + G @ (A @ u_c), G @ (A * r[None, :]))
    return preimage_halfspaces(G, (A @ u_c)[None, :] - bias, A * r[None, :])


def capability_polytope(
    arm: Arm,
    actuation: Actuation,
    q,
    *,
    measure: str,
    payload_mass: float | None = None,
    qdot=None,
    method: str = "auto",
) -> Polytope | PolytopeBatch:
    r"""The exact set of task-space outputs the actuators can produce at postures ``q``.

    .. math::
        P_{MFE} = \{F : J^T F = A u - G(q)\},\quad
        P_{DME,IME} = \{G_y A u + y_{bias}\},\quad
        P_{vel} = \{J\dot q : |A^T\dot q| \le v_{max}\},\qquad u_{lo} \le u \le u_{hi},

    the sets whose ellipsoidal approximations are eqs. (15)-(17) of the paper (with the output maps of
    :func:`~manipulability.ellipsoids.output_maps`: :math:`G_y = J M^{-1}` for the DME,
    :math:`M_p J (M + M_p J^T J)^{-1}` for the IME).

    Parameters
    ----------
    arm : any :class:`~manipulability.arms.Arm`.
    actuation : alignment ``A`` (n, m) or :math:`A(q)` (per-posture arrays or a moment-arm model: posture ``i`` uses
        :math:`A(q_i)`), limits (symmetric or ``(lower, upper)``), and ``speed_limits`` for ``measure="velocity"``.
    q : (N, n) or (n,) joint angles [rad].
    measure : "MFE", "DME", "IME" or "velocity".
    payload_mass : payload mass [kg] (IME only).
    qdot : joint velocities for the bias of the DME and IME (default at rest).
    method : "auto" (vectorised zonotope path for k = 2, 3 where it applies, halfspace intersection otherwise),
        "fast" or "general" (force one path; used by the tests to check that they agree).

    Returns
    -------
    Polytope for one posture ``(n,)``, PolytopeBatch for ``(N, n)``.
    """
    _check_measure(measure)
    data, mp, single = posture_call(arm, actuation, q, measure, payload_mass, qdot)
    batch = polytopes_from_data(data, actuation, measure, payload_mass=mp, method=method)
    return batch[0] if single else batch
