"""Benchmark: one batched ``ellipsoid_indices`` call against a per-posture numpy loop written as a user would.

Both compute the paper's indices (w_v, w_m, w_r) of case 2 (bi-articular arm, c_comp = sqrt 2) for the paper's arm
at 100,000 random postures, for each measure (MFE, DME, IME), in the same process.

* ours: ``ellipsoid_indices(paper_arm(), case2(), q, measure=...)`` (one call; it also returns the centres, shapes,
  axes and condition numbers), timed as called by default and, where the function has it, also with
  ``check_fidelity=False`` (the default call also compares each ellipsoid with the exact capability polygon).
* baseline: a Python loop over postures with the analytic 2-link Jacobian and mass matrix, ``np.linalg.pinv`` for
  :math:`A^+` (once) and :math:`J^+` (per posture, eq. 16) and ``np.linalg.svd`` of
  :math:`c^{-1}L_{act}^{-1}A^+Q` (eq. 18). The loop is timed on the first ``LOOP_SUBSET`` postures and scaled
  linearly to the full size (a loop's cost is linear in its length); this is printed.

The two must agree (max relative difference printed, asserted below 1e-9) on the subset.
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import median_time, record  # noqa: E402

from manipulability import ellipsoid_indices  # noqa: E402
from manipulability.paper import PAPER_C_COMP, PAPER_PAYLOAD_MASS, case2, paper_arm  # noqa: E402

N_POSTURES = 100_000
LOOP_SUBSET = 5_000
REPEATS = 7


def user_loop(q: np.ndarray, measure: str) -> np.ndarray:
    """What a user would write: per posture J, M, Q, then the SVD of c^-1 L^-1 A^+ Q. Returns (N, 3) indices."""
    l1, l2, m1, m2 = 1.0, 1.0, 1.0, 0.5
    act = case2()
    c = PAPER_C_COMP
    mp = PAPER_PAYLOAD_MASS
    Aplus = np.linalg.pinv(act.alignment)
    W = np.diag(1.0 / act.half_range) @ Aplus / c
    out = np.empty((len(q), 3))
    for i in range(len(q)):
        q1, q2 = q[i]
        s1, s12 = np.sin(q1), np.sin(q1 + q2)
        c1, c12 = np.cos(q1), np.cos(q1 + q2)
        J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
        if measure == "MFE":
            Q = J.T
        else:
            cq2 = np.cos(q2)
            m11 = m1 * l1**2 / 3 + m2 * (l1**2 + l2**2 / 3 + l1 * l2 * cq2)
            m12 = m2 * (l2**2 / 3 + l1 * l2 * cq2 / 2)
            M = np.array([[m11, m12], [m12, m2 * l2**2 / 3]])
            Q = M @ np.linalg.pinv(J)
            if measure == "IME":
                Q = J.T + Q / mp
        s = np.linalg.svd(W @ Q, compute_uv=False)
        out[i] = (1.0 / np.prod(s), 1.0 / s[0], s[-1] / s[0])
    return out


def batched(arm, act, q: np.ndarray, measure: str, **options):
    return ellipsoid_indices(arm, act, q, measure=measure, c_comp=PAPER_C_COMP,
                             payload_mass=PAPER_PAYLOAD_MASS if measure == "IME" else None, **options)


def main() -> int:
    rng = np.random.default_rng(0)
    # random postures away from the exact singularities theta2 = 0, pi (where both sides return inf/0)
    q = np.column_stack([rng.uniform(-np.pi, np.pi, N_POSTURES), rng.uniform(0.02, np.pi - 0.02, N_POSTURES)])
    arm, act = paper_arm(), case2()
    print(f"postures: {N_POSTURES} (loop timed on the first {LOOP_SUBSET}, scaled x{N_POSTURES // LOOP_SUBSET}); "
          f"arm: 2-link paper arm, case 2 (3 actuators); median of {REPEATS} repeats")
    ratios = []
    for measure in ("MFE", "DME", "IME"):
        res = batched(arm, act, q, measure)
        ref = user_loop(q[:LOOP_SUBSET], measure)
        ours = np.column_stack([res.w_v, res.w_m, res.w_r])[:LOOP_SUBSET]
        err = float(np.max(np.abs(ours / ref - 1.0)))
        if not err < 1e-9:
            raise SystemExit(f"{measure}: batched and loop indices disagree, max relative difference {err:.3g}")
        t_loop = median_time(lambda: user_loop(q[:LOOP_SUBSET], measure), repeats=REPEATS) * (N_POSTURES / LOOP_SUBSET)
        variants = [("ellipsoid_indices (batched, one call, defaults)", {})]
        if "check_fidelity" in inspect.signature(ellipsoid_indices).parameters:
            variants.append(("ellipsoid_indices (batched, one call, check_fidelity=False)", {"check_fidelity": False}))
        for label, options in variants:
            t_ours = median_time(lambda: batched(arm, act, q, measure, **options), repeats=REPEATS)
            ratio = t_loop / t_ours
            ratios.append(ratio)
            record(comparison=f"{measure} indices over postures", ours=label,
                   baseline="per-posture numpy loop (analytic J, pinv, svd), timed on a subset and scaled",
                   sizes=f"N={N_POSTURES}, n=2, m=3, loop subset {LOOP_SUBSET}", ratio=ratio, repeats=REPEATS,
                   ours_s=t_ours, baseline_s=t_loop, agreement=f"max rel. diff {err:.1e} on w_v, w_m, w_r")
    print(f"smallest ratio over the measures and variants: {min(ratios):.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
