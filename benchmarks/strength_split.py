"""Benchmark: a certified strength split at musculoskeletal scale by cutting planes with exact separation.

The problem: 7 joints, 30 actuators, the worst-case inradius of the MFE over 50 postures, the half-ranges free on
the budget ``sum r = 30`` (pull-only boxes ``[0, 2 r]`` and symmetric ``[-r, r]``). pycapacity's benchmark set-up
per posture: a random Jacobian ``J`` (3 x 7) and a random moment-arm matrix ``A`` (7 x 30), entries in [-1, 1], so
the alignment is posture-dependent (an ``Actuation`` of per-posture arrays, (50, 7, 30)). Solved by
:mod:`optimize.solvers.cutting_plane` through ``solvers.solve(problem)`` (``"auto"``: the enumerating solvers
decline it: C(30, 6) = 593,775 candidate facet pairs per posture, 59.4 million LP rows over 50 postures, 14.7 GB as
a dense matrix of 31 columns). Printed per case: solve time, master LPs, separations, rows, the certified gap and
the process' peak resident memory.

Baseline, measured in the same run where it still runs: the problem at 14 actuators with one constant A (7 x 14,
antagonist pairs) for all postures (the enumerating solvers take a constant alignment only; C(14, 6) = 3,003
facet pairs per posture, 300,300 rows) by the enumerating cvxpy + Clarabel LP (``solver="cvxpy"``, its constraint
generation over postures), against the cutting planes on the same problem: time ratio and the agreement of the
optima.

Usage: ``python benchmarks/strength_split.py [--postures 50] [--actuators 30]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import peak_rss_mb, record  # noqa: E402

from manipulability import Actuation  # noqa: E402
from manipulability.arms.base import Arm, PostureData  # noqa: E402
from optimize import solvers  # noqa: E402
from optimize.design_space import DesignSpace  # noqa: E402
from optimize.objectives import Objective  # noqa: E402
from optimize.problem import design_problem  # noqa: E402

JOINTS, TASK = 7, 3


class TableArm(Arm):
    """An arm given by its posture data (random Jacobians)."""

    def __init__(self, data: PostureData):
        self.data, self.n_joints, self.task_dim = data, data.J.shape[2], data.J.shape[1]
        self.joint_names = tuple(f"q{i}" for i in range(self.n_joints))

    def _compute(self, q, qdot):
        return self.data

    def forward_kinematics(self, q):
        raise NotImplementedError


def problem(m: int, postures: int, pull: bool, seed: int, per_posture: bool = True):
    """The design problem: random J (N, 3, 7) and A (N, 7, m) (``per_posture``; else antagonist pairs
    ``[B, -B]``, B (7, m/2), the same at every posture: few pull-only muscles with random moment arms do not pull
    every way, and the inradius about 0 is then 0 for every split), entries in [-1, 1]."""
    rng = np.random.default_rng(seed)
    J = rng.uniform(-1, 1, (postures, TASK, JOINTS))
    if per_posture:
        A = rng.uniform(-1, 1, (postures, JOINTS, m))
    else:
        B = rng.uniform(-1, 1, (JOINTS, m // 2))
        A = np.hstack([B, -B])
    z = np.zeros((postures, JOINTS))
    data = PostureData(z, z, J, np.tile(np.eye(JOINTS), (postures, 1, 1)), z, z, np.zeros((postures, TASK)),
                       np.zeros(TASK))
    limits = (np.zeros(m), np.full(m, 2.0)) if pull else np.ones(m)
    space = DesignSpace(Actuation(A, limits), budget=float(m))
    return design_problem(TableArm(data), space, data, Objective("MFE", "w_m", "polytope", "min"))


def solve(prob, solver="auto"):
    t0 = time.perf_counter()
    sol = solvers.solve(prob, solver)
    return sol, time.perf_counter() - t0


def run(m: int, postures: int, pull: bool) -> dict:
    prob = problem(m, postures, pull, seed=7 + m + int(pull))
    chain = [s.NAME for s in solvers.select(prob)]
    sol, dt = solve(prob)
    rows = postures * 2 * math.comb(m, JOINTS - 1)
    return dict(limits="pull-only" if pull else "symmetric", m=m, N=postures, chain=",".join(chain), seconds=dt,
                iterations=sol.iterations, separations=sol.extras.get("separations"), rows=sol.extras.get("rows"),
                value=sol.term_values[0], gap=sol.certificate.relative_gap, rss=peak_rss_mb(), dense_rows=rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--postures", type=int, default=50)
    ap.add_argument("--actuators", type=int, default=30)
    ap.add_argument("--baseline-actuators", type=int, default=14)
    args = ap.parse_args(argv)
    table = []
    for pull in (True, False):
        out = run(args.actuators, args.postures, pull)
        table.append(out)
        # the baseline where the enumeration still runs: cvxpy + Clarabel over every candidate, same problem family
        # (the enumerating solvers take a constant alignment only: one A for all postures here)
        small = problem(args.baseline_actuators, args.postures, pull, seed=7 + args.baseline_actuators + int(pull),
                        per_posture=False)
        ours, t_ours = solve(small, "cutting_plane")
        theirs, t_theirs = solve(small, "cvxpy")
        rel = abs(ours.term_values[0] - theirs.term_values[0]) / abs(theirs.term_values[0])
        record(comparison=f"strength split, MFE worst-case inradius, {out['limits']}",
               ours="cutting_plane (exact separation)", baseline="cvxpy + Clarabel LP over every candidate facet",
               sizes=f"n=7, k=3, m={args.baseline_actuators}, N={args.postures}", ratio=t_theirs / t_ours, repeats=1,
               ours_s=t_ours, baseline_s=t_theirs,
               agreement=f"optima {ours.term_values[0]:.10g} vs {theirs.term_values[0]:.10g} (rel. diff {rel:.1e}); "
                         f"at m={args.actuators}: {out['seconds']:.1f} s, {out['iterations']} master LPs, "
                         f"{out['rows']} rows (the enumeration: {out['dense_rows']:,}), relative gap "
                         f"{out['gap']:.1e}, peak RSS {out['rss']:.0f} MB; 2 cores shared with other jobs")
    print()
    print("| limits | m | postures | auto chain | solve s | master LPs | separations | rows | enumeration rows | "
          "worst-case inradius | relative gap | peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for t in table:
        print(f"| {t['limits']} | {t['m']} | {t['N']} | {t['chain']} | {t['seconds']:.1f} | {t['iterations']} | "
              f"{t['separations']} | {t['rows']} | {t['dense_rows']:,} | {t['value']:.8g} | {t['gap']:.1e} | "
              f"{t['rss']:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
