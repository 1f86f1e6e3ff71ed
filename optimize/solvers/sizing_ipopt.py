r"""Sizing with a torque-speed envelope and sized speed limits: CasADi + IPOPT from several exact starts, a best
local optimum.

The envelope :math:`|u_i|/L_i + |s_i|/V_i \le 1` with both the limit ``L`` and the speed limit ``V`` free is
bilinear, :math:`u V \le \upsilon L (V - |s|)`, so the problem is not convex. For a fixed ``V`` it is an LP
(:mod:`optimize.solvers.sizing_lp`), exact. This solver searches the scalar ``kappa`` of ``V = kappa x`` the largest
speed each actuator must reach, by golden section over ``log kappa`` in [0, log :data:`KAPPA_MAX`] (each step one
exact LP and a feasible design), and then lets IPOPT move ``L``, ``V`` and the forces together from the best one,
keeping IPOPT's point only if it is cheaper. The certificate is ``"local"``: the LPs solved, and how many came
within 0.1 % of the best cost (the optimum over ``kappa`` if the cost is unimodal in it; ``V`` need not be
proportional to the speeds at the true optimum, which IPOPT's polish may or may not reach). Velocity task sets are
not part of this formulation.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from manipulability.errors import SolverError

from ..sizing.problem import SizingProblem, sizing_problem
from ..solution import Certificate, Solution
from . import sizing_lp

NAME = "sizing_ipopt"
#: whether its answers carry a global certificate (multi-start IPOPT: a best local optimum)
GLOBAL = False
PROBLEM = SizingProblem

#: the speed factor's search interval [1, KAPPA_MAX] x the largest required actuator speed, and its steps
KAPPA_MAX = 20.0
GOLDEN_STEPS = 14
#: LP starts within this of the best cost count as reaching it
NEAR_RTOL = 1e-3


def supports(problem) -> str | None:
    """Why this solver cannot solve ``problem``, or ``None``: it takes the envelope with sized speed limits only."""
    if not isinstance(problem, SizingProblem):
        return "not a sizing problem"
    if not (problem.envelope and problem.sized_speeds):
        return "convex (no envelope with sized speed limits): sizing_lp solves it exactly"
    if problem.speeds:
        return "velocity task sets are not in the envelope NLP; size them in a problem without the envelope"
    if problem.posture_dependent:
        return ("moment arms that change with the posture are not in the envelope NLP yet; pin the speed limits "
                "with speed_bounds (lower == upper) to make it an LP (sizing_lp)")
    if problem.speed_floor is None:
        return "the envelope needs the trajectories' actuator speeds: set speed: true on a trajectory"
    return None


def solve(problem: SizingProblem, **_) -> Solution:
    """The best design of a golden-section search over the speed factor and of IPOPT from it (see the module
    docstring)."""
    floor = np.asarray(problem.speed_floor, dtype=float)
    base = np.where(floor > 0, floor, 1e-3 * max(float(floor.max(initial=0.0)), 1e-9))
    lo_s, hi_s = problem.speed_bounds
    runs: dict[float, Solution] = {}
    failed: list[str] = []

    def at(log_kappa: float) -> float:
        kappa = float(np.exp(log_kappa))
        V = np.maximum(np.clip(kappa * base, lo_s, hi_s), floor * (1 + 1e-9))
        try:
            lp = sizing_lp.solve(_pinned(problem, V))
        except (SolverError, ValueError) as e:
            failed.append(f"the LP at {kappa:.4g}x the speeds: {e}")
            return np.inf
        total = lp.value + float(problem.speed_cost @ V)  # the pinned LP does not count the speed limits' cost
        runs[kappa] = replace(lp, value=total, term_values=(total,))
        return total

    a, b = np.log(1.0 + 1e-3), np.log(KAPPA_MAX)
    ratio = (np.sqrt(5.0) - 1) / 2
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = at(c), at(d)
    for _step in range(GOLDEN_STEPS):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = at(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = at(d)
    if not runs:
        raise SolverError("no speed limits make the envelope sizing feasible: " + "; ".join(failed[:3]),
                          status="NoStart", solver=NAME)
    best = min(runs.values(), key=lambda r: r.value)
    polished = _Nlp(problem).run(best)
    if polished is not None and polished.value < best.value:
        best = polished
        cert = Certificate("local", starts=1, starts_at_best=1, failed_starts=tuple(failed))
    else:  # the best exact LP over the speed factor stands
        near = sum(1 for r in runs.values() if abs(r.value - best.value) <= NEAR_RTOL * abs(best.value))
        cert = Certificate("local", starts=len(runs) + len(failed), starts_at_best=near,
                           failed_starts=tuple(failed))
    best = replace(best, extras={**best.extras, "speed_factor_lps": len(runs)})
    return Solution(best.half_range, best.alignment_values, best.value, (best.value,), "optimal",
                    "IPOPT" if best.backend == NAME else "CLARABEL", NAME, best.iterations, cert, best.extras)


def _pinned(problem: SizingProblem, V: np.ndarray) -> SizingProblem:
    """The same problem with the speed limits pinned at ``V`` (an LP)."""
    return sizing_problem(problem.arm, problem.start, problem.requirements, cost=problem.cost,
                          speed_cost=problem.speed_cost, limit_bounds=problem.limit_bounds, speed_bounds=(V, V),
                          envelope=problem.envelope_mask, units=problem.limit_units or None)


class _Nlp:
    r"""The envelope NLP in scaled units (limits in units of the torque scale, speeds of the speed scale):
    variables ``x`` (limits), ``y`` (speed limits), ``sigma`` (the held demand scales, bounded at 0: their
    multipliers are the prices) and per force block the forces' null-space coordinates."""

    def __init__(self, problem: SizingProblem):
        self.problem = problem
        m, G = problem.n_actuators, len(problem.requirements)
        tau_s = problem.scale
        floor = np.asarray(problem.speed_floor, dtype=float)
        v_s = float(floor.max()) if floor.size and floor.max() > 0 else 1.0
        self.tau_s, self.v_s, self.m = tau_s, v_s, m
        A = problem.alignment
        pinv, null = np.linalg.pinv(A), sizing_lp._split_basis(A)[1]
        self.null = null
        x, y, sig = ca.SX.sym("x", m), ca.SX.sym("y", m), ca.SX.sym("sigma", G)
        self.z_syms, self.layout = [], []
        g, self.g_parts = [], []
        for rows in problem.facets:
            rhs = (rows.fixed + rows.demand) / tau_s + (rows.demand / tau_s) * sig[rows.requirement]
            g.append(rhs - ca.mtimes(ca.DM(rows.coeff), x))
            self.g_parts.append(("facet", rows.coeff.shape[0]))
        for blk in problem.forces:
            S, d = blk.fixed.shape[0], null.shape[1]
            z = ca.SX.sym("z", S * d)
            self.z_syms.append(z)
            self.layout.append((S, d))
            u_total = (blk.fixed + blk.demand) @ pinv.T / tau_s
            u_demand = blk.demand @ pinv.T / tau_s
            speeds = np.abs(_block_speeds(problem, blk)) * problem.envelope_mask / v_s  # (S, m); 0: no envelope
            U = ca.DM(u_total) + ca.DM(u_demand) * sig[blk.requirement]
            if d:
                U = U + ca.mtimes(ca.reshape(z, d, S).T, ca.DM(null.T))
            X = ca.repmat(x.T, S, 1)
            Y = ca.repmat(y.T, S, 1)
            up, lo = ca.DM(problem.upper_shape[None, :].repeat(S, 0)), ca.DM(problem.lower_shape[None, :].repeat(S, 0))
            Sd = ca.DM(speeds)
            g.append(ca.vec(U * Y - up * X * Y + up * X * Sd))     # u V <= up L (V - |s|)
            g.append(ca.vec(lo * X * Y - lo * X * Sd - U * Y))     # u V >= lo L (V - |s|)
            self.g_parts += [("hi", S * m), ("lo", S * m)]
            if blk.rms is not None:
                w = ca.DM(blk.weights)
                g.append(ca.mtimes((U * U).T, w) - ca.DM(blk.rms**2) * x * x)
                self.g_parts.append(("rms", m))
        g.append(ca.DM(floor / v_s) - y)
        self.g_parts.append(("floor", m))
        cost = ca.dot(ca.DM(problem.cost), x) + ca.dot(ca.DM(problem.speed_cost * v_s / tau_s), y)
        self.vars = ca.vertcat(x, y, sig, *self.z_syms)
        self.g = ca.vertcat(*g)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10,
                "ipopt.max_iter": 3000, "ipopt.mu_strategy": "adaptive", "ipopt.constr_viol_tol": 1e-10,
                "ipopt.bound_relax_factor": 0.0, "show_eval_warnings": False}
        self.solver = ca.nlpsol("sizing_envelope", "ipopt", {"x": self.vars, "f": cost, "g": self.g}, opts)  # type: ignore[arg-type]
        lo_b, hi_b = problem.limit_bounds
        slo, shi = problem.speed_bounds
        nz = sum(S * d for S, d in self.layout)
        self.lbx = np.concatenate([lo_b / tau_s, slo / v_s, np.zeros(G), np.full(nz, -np.inf)])
        self.ubx = np.concatenate([hi_b / tau_s, shi / v_s, np.zeros(G), np.full(nz, np.inf)])
        self.G = G

    def run(self, lp: Solution) -> Solution | None:
        """IPOPT from an LP solution; ``None`` where it does not converge or ends worse than the start."""
        p, m = self.problem, self.m
        x0 = np.asarray(lp.extras["limits"]) / self.tau_s
        y0 = np.asarray(lp.extras["speed_limits"]) / self.v_s
        zs = []
        A = p.alignment
        for blk, U in zip(p.forces, lp.extras["block_forces"]):
            u0 = (blk.fixed + blk.demand) @ np.linalg.pinv(A).T
            zs.append(((U - u0) @ self.null / self.tau_s).ravel() if self.null.shape[1] else np.zeros(0))
        start = np.concatenate([x0, y0, np.zeros(self.G), *zs])
        out = self.solver(x0=start, lbx=self.lbx, ubx=self.ubx, lbg=-np.inf, ubg=0.0)
        stats = self.solver.stats()
        if not stats.get("success", False):
            return None
        v = np.asarray(out["x"]).ravel()
        L = sizing_lp._snap(v[:m] * self.tau_s)
        V = sizing_lp._snap(v[m:2 * m] * self.v_s)
        cost = float(p.cost @ L + p.speed_cost @ V)
        if cost > lp.value * (1 + 1e-9):
            return None
        lam_g = np.asarray(out["lam_g"]).ravel() * self.tau_s
        lam_x = np.asarray(out["lam_x"]).ravel() * self.tau_s
        extras = dict(lp.extras)
        extras.update(limits=L, speed_limits=V, prices=-lam_x[2 * m:2 * m + self.G], **self._duals(lam_g),
                      block_forces=self._forces(v))
        half = L * (p.upper_shape - p.lower_shape) / 2
        return Solution(half, np.zeros(0), cost, (cost,), str(stats.get("return_status")), "IPOPT", NAME,
                        int(stats.get("iter_count", 0)), Certificate("local"), extras)

    def _duals(self, lam: np.ndarray) -> dict:
        facet, blocks, floor = [], [], None
        pos, current = 0, None
        for kind, size in self.g_parts:
            part = np.maximum(lam[pos:pos + size], 0.0)
            pos += size
            if kind == "facet":
                facet.append(part)
            elif kind == "hi":
                S = size // self.m
                current = [part.reshape(self.m, S).T]
                blocks.append(current)
            elif kind == "lo":
                current.append(part.reshape(self.m, size // self.m).T)  # type: ignore[union-attr]
            elif kind == "rms":
                current.append(part)  # type: ignore[union-attr]
            else:
                floor = part
        return dict(facet_duals=facet, block_duals=blocks, speed_duals=[], floor_dual=floor)

    def _forces(self, v: np.ndarray) -> list[np.ndarray]:
        p, m = self.problem, self.m
        pinv = np.linalg.pinv(p.alignment)
        pos = 2 * m + self.G
        out = []
        for blk, (S, d) in zip(p.forces, self.layout):
            U = (blk.fixed + blk.demand) @ pinv.T
            if d:
                U = U + (v[pos:pos + S * d].reshape(S, d) @ self.null.T) * self.tau_s
            pos += S * d
            out.append(U)
        return out


def _block_speeds(problem: SizingProblem, blk) -> np.ndarray:
    """The actuator speeds ``A^T qdot`` (S, m) [rad/s] at a trajectory block's samples."""
    req = problem.requirements[blk.requirement]
    return req.qdot @ problem.alignment
