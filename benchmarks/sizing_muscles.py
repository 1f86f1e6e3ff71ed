"""Benchmark: sizing many pull-only muscles for an RMS-rated trajectory, against the dense model in cvxpy.

The problem: a planar 3-link arm under gravity (0.40 / 0.35 / 0.20 m, 2.0 / 1.5 / 0.5 kg) with M pull-only
actuators (boxes ``[0, F_i]``; three mono-articular, the rest random multi-articular moment arms in [-5, 5] cm, about
60 % of the entries non-zero), sized at minimum total output for a minimum-jerk trajectory through three waypoints of
``T`` samples with every actuator's RMS force at most 0.5 of its peak. A wide null space: M - 3 free directions per
sample, the case of a musculoskeletal model.

* ours: ``size_actuators(arm, start, trajectory)``, end to end (inverse dynamics included), median of repeats.
* baseline: the dense model a user would write in cvxpy, vectorised: one ``(T, M)`` force variable, ``U A^T = tau``,
  ``0 <= U <= L`` at every sample, the weighted 2-norm of each column against ``0.5 L``, Clarabel at its defaults;
  handed the joint torques precomputed.
* agreement: the two optimal costs.

Usage: ``python benchmarks/sizing_muscles.py [--muscles 40] [--samples 200]``.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import cvxpy as cp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _report import median_time, record  # noqa: E402

from manipulability import Actuation, PlanarArm  # noqa: E402
from optimize.sizing import TrajectoryRequirement, size_actuators  # noqa: E402
from optimize.sizing.trajectory import minimum_jerk  # noqa: E402

RMS_RATIO = 0.5
ARM = PlanarArm([0.40, 0.35, 0.20], [2.0, 1.5, 0.5], gravity=9.81)
WAYPOINTS = np.radians([[10, 40, 20], [60, 80, -20], [100, 30, 10]])


def muscles(m: int, seed: int = 0) -> Actuation:
    rng = np.random.default_rng(seed)
    A = rng.uniform(-0.05, 0.05, (3, m)) * (rng.random((3, m)) < 0.6)
    A[:, :3] += np.eye(3) * 0.05
    return Actuation(A, (np.zeros(m), np.ones(m)))


def dense_cvxpy(A: np.ndarray, tau: np.ndarray, weights: np.ndarray) -> float:
    S, m = tau.shape[0], A.shape[1]
    L, U = cp.Variable(m, nonneg=True), cp.Variable((S, m))
    cons = [U @ A.T == tau, U >= 0, U <= np.ones((S, 1)) @ cp.reshape(L, (1, m), order="C"),
            cp.norm(cp.multiply(np.sqrt(weights)[:, None], U), 2, axis=0) <= RMS_RATIO * L]
    prob = cp.Problem(cp.Minimize(cp.sum(L)), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        prob.solve(solver="CLARABEL")
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SystemExit(f"the dense cvxpy model ended {prob.status}")
    return float(prob.value)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--muscles", type=int, default=40)
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    act = muscles(args.muscles)
    move = minimum_jerk(WAYPOINTS, [1.0, 0.8], samples=args.samples)
    req = TrajectoryRequirement.from_trajectory(move, rms_ratio=RMS_RATIO, name="move")
    tau = ARM.inverse_dynamics(req.q, req.qdot, req.qddot)
    ours = {}
    t_ours = median_time(lambda: ours.setdefault("cost", size_actuators(ARM, act, req).cost), args.repeats)
    base = {}
    t_base = median_time(lambda: base.setdefault("cost", dense_cvxpy(act.alignment, tau, req.weights())),
                         args.repeats)
    rel = abs(ours["cost"] - base["cost"]) / base["cost"]
    record(comparison="sizing, RMS-rated trajectory, many pull-only muscles", ours="size_actuators",
           baseline="dense cvxpy + Clarabel", sizes=f"{args.muscles} muscles, 3 joints, {tau.shape[0]} samples",
           ratio=t_base / t_ours, repeats=args.repeats, ours_s=t_ours, baseline_s=t_base,
           agreement=f"cost {ours['cost']:.10g} vs {base['cost']:.10g} (relative {rel:.1e})")
    return 0 if rel < 1e-6 else 1


if __name__ == "__main__":
    sys.exit(main())
