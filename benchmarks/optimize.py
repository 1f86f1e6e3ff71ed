"""Benchmark: the convex design back end against scipy's SLSQP with finite differences.

The problem is the paper's split problem: the arm of Table 1, theta1 = 30 deg, theta2 swept over (0, pi), the limits
of the shoulder, elbow and bi-articular actuators free on a total output of 2, starting from case 2. Both solvers
maximise the same objective from the same start in the same process; SLSQP evaluates it with the analysis library
(``optimize.evaluate.objective_value``: the paper ellipsoid or the exact polytopes) and finite-difference gradients.
Ours is ``optimize_design`` end to end (validation, singular check, solve, certificate, the start's and the
conventional arm's values; ``evaluate=False``), which takes the fast certified path of ``optimize.fast_convex``
(Newton with a Frank-Wolfe bound for the smooth mean, Kelley cutting planes with a Clarabel master for the polytope
LP and the worst case). The cvxpy + Clarabel formulation (``solver="cvxpy"``) is timed too, for reference.

Printed: for each objective at 1,000 postures the time ratio (SLSQP / ours) and the objective each reached, the same
for the cvxpy formulation, then the scaling of our time from 100 to 10,000 postures (median of repeats) with SLSQP at
the same sizes. Run: ``python benchmarks/optimize.py`` (``--quick`` for fewer sizes and repeats).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

# This script is named like the package it benchmarks: take its own folder off the path before importing ``optimize``
# and load the shared report helpers by file.
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.modules.pop("optimize", None)
_spec = importlib.util.spec_from_file_location("_bench_report", HERE / "_report.py")
_report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_report)
median_time, record = _report.median_time, _report.record

from manipulability.paper import PAPER_C_COMP, case2, paper_arm, paper_sweep  # noqa: E402
from optimize.api import optimize_design  # noqa: E402
from optimize.design_space import DesignSpace  # noqa: E402
from optimize.evaluate import objective_value  # noqa: E402
from optimize.objectives import Objective  # noqa: E402

OBJECTIVES = {
    "MFE ellipsoid w_m mean": Objective("MFE", "w_m", "ellipsoid", "mean", c_comp=PAPER_C_COMP),
    "MFE ellipsoid w_m min": Objective("MFE", "w_m", "ellipsoid", "min", c_comp=PAPER_C_COMP),
    "MFE polytope w_m mean": Objective("MFE", "w_m", "polytope", "mean"),
}


def ours(arm, space, obj, data, solver="auto"):
    """``optimize_design`` end to end (validation, singular check, convex solve, evaluated value and references)."""
    res = optimize_design(arm, space, data, obj, evaluate=False, solver=solver)
    assert res.certificate.kind == "global"
    return res.half_range


def slsqp(arm, space, obj, data):
    """scipy SLSQP, finite-difference gradients, on the evaluated objective; r > 0 (the ellipsoid needs it)."""
    f0 = objective_value(obj, arm, data, space.start)

    def f(r):
        try:
            return -objective_value(obj, arm, data, space.actuation(np.maximum(r, 1e-9))) / f0
        except ValueError:
            return 1e3

    res = minimize(f, space.start.half_range, method="SLSQP", bounds=[(1e-6, None)] * 3,
                   constraints=[{"type": "eq", "fun": lambda r: r.sum() - space.budget}],
                   options=dict(ftol=1e-12, maxiter=500))
    return np.maximum(res.x, 1e-9), res.nfev


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else 5
    arm = paper_arm()
    space = DesignSpace(case2(), budget=2.0)
    print(__doc__.split("\n\n")[1])
    data = arm.posture_data(paper_sweep(1000))
    fast_repeats = 5 * repeats  # ours takes milliseconds: more repeats for a steadier median
    for name, obj in OBJECTIVES.items():
        t_base = median_time(lambda: slsqp(arm, space, obj, data), repeats=max(1, repeats // 2), warmup=0)
        r_base, nfev = slsqp(arm, space, obj, data)
        v_base = objective_value(obj, arm, data, space.actuation(r_base))
        for solver, label, reps in (("auto", "optimize_design, convex back end (fast certified path)", fast_repeats),
                                    ("cvxpy", "optimize_design(solver='cvxpy'), cvxpy + Clarabel", repeats)):
            t_ours = median_time(lambda: ours(arm, space, obj, data, solver), repeats=reps)
            v_ours = objective_value(obj, arm, data, space.actuation(ours(arm, space, obj, data, solver)))
            agreement = (f"objective ours {v_ours:.10g} vs SLSQP {v_base:.10g} (ours - SLSQP = "
                         f"{v_ours - v_base:+.2e}); SLSQP used {nfev} evaluations")
            what = "" if solver == "auto" else " (cvxpy formulation)"
            record(comparison=f"paper split problem, {name}{what}", ours=label,
                   baseline="scipy SLSQP, finite differences", sizes="1000 postures, 3 limits",
                   ratio=t_base / t_ours, repeats=reps, ours_s=t_ours, baseline_s=t_base, agreement=agreement)
    sizes = [100, 1000, 10000] if args.quick else [100, 300, 1000, 3000, 10000]
    for name in OBJECTIVES:
        obj = OBJECTIVES[name]
        print(f"\nscaling, {name}: postures, ours [s], ours per posture [us], SLSQP [s], ratio, ours/SLSQP objective")
        prev = None
        for N in sizes:
            data = arm.posture_data(paper_sweep(N))
            t_ours = median_time(lambda: ours(arm, space, obj, data), repeats=fast_repeats)
            t_base = median_time(lambda: slsqp(arm, space, obj, data), repeats=1, warmup=0)
            v_ours = objective_value(obj, arm, data, space.actuation(ours(arm, space, obj, data)))
            v_base = objective_value(obj, arm, data, space.actuation(slsqp(arm, space, obj, data)[0]))
            growth = "" if prev is None else f", time x{t_ours / prev[1]:.2f} for postures x{N / prev[0]:.3g}"
            print(f"  {N:6d}  {t_ours:8.4f}  {1e6 * t_ours / N:8.1f}  {t_base:8.4f}  {t_base / t_ours:6.1f}x  "
                  f"{v_ours / v_base:.6f}{growth}")
            record(comparison=f"scaling, {name}", ours="convex back end (fast certified path)",
                   baseline="scipy SLSQP, finite differences", sizes=f"{N} postures", ratio=t_base / t_ours,
                   repeats=fast_repeats, ours_s=t_ours, baseline_s=t_base,
                   agreement=f"objective ratio ours/SLSQP {v_ours / v_base:.6f}")
            prev = (N, t_ours)
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    rc = main()
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")
    raise SystemExit(rc)
