"""Benchmark: exact capability polytopes, ours against pycapacity on the same inputs in the same process.

Comparisons (median of ``REPEATS`` runs each; ratio = pycapacity time / our time):

1. The paper's arm (Table 1), case 2, over 200 postures (theta1 = 30 deg, theta2 over (0, pi)), 2-D MFE, DME, IME.
   * pycapacity: a loop of ``human.force_polytope(J, A, lower, upper, tol=1e-9)`` (MFE, iterative convex hull
     method) or ``human.acceleration_polytope(J, A, M, lower, upper)`` (DME; the IME as the acceleration polytope of
     :math:`M + M_p J^T J` scaled by :math:`M_p`), plus ``scipy.spatial.ConvexHull`` for the volume (w_v).
   * ours, two ways: ``capability_polytope(arm, act, q)`` giving the batch indices (volume, inradius, circumradius:
     what an optimiser needs), and the same plus every per-posture ``Polytope`` (vertices and facets, pycapacity's
     output) materialised.
2. pinocchio's sample 6-dof manipulator with 9 actuators (6 mono-, 3 bi-articular), 3-D tip force (redundant MFE:
   a section of the 6-D torque zonotope) and 3-D tip acceleration, over 50 random postures: the same pairs.

Agreement (printed): the largest relative volume difference and the largest Hausdorff distance between the vertex
sets (relative to the set's size) over all postures. The script stops with an error if they exceed 1e-8.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import median_time, record  # noqa: E402

import pycapacity.human as ph  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from manipulability import Actuation, PinocchioArm  # noqa: E402
from manipulability.paper import PAPER_PAYLOAD_MASS, case2, paper_arm, paper_sweep  # noqa: E402
from manipulability.polytopes import capability_polytope  # noqa: E402

REPEATS = 5
TOL_ICHM = 1e-9
MP = PAPER_PAYLOAD_MASS


def nine_actuators() -> np.ndarray:
    A = np.hstack([np.eye(6), np.zeros((6, 3))])
    A[[1, 3], 6] = [1.0, 0.8]
    A[[3, 4], 7] = [0.6, 0.5]
    A[[0, 2], 8] = [0.7, 0.9]
    return A


def pycapacity_loop(data, act, measure):
    """One pycapacity polytope per posture; returns (vertices list, volumes)."""
    A, lo, hi = act.alignment, act.lower, act.upper
    verts, vols = [], []
    for J, M in zip(data.J, data.M):
        if measure == "MFE":
            p = ph.force_polytope(J, A, lo, hi, TOL_ICHM)
            V = np.asarray(p.vertices).T
        elif measure == "DME":
            V = np.asarray(ph.acceleration_polytope(J, A, M, lo, hi).vertices).T
        else:  # IME: F_e = Mp J (M + Mp J^T J)^-1 A u
            V = MP * np.asarray(ph.acceleration_polytope(J, A, M + MP * J.T @ J, lo, hi).vertices).T
        h = ConvexHull(V)
        verts.append(V[h.vertices])
        vols.append(h.volume)
    return verts, np.array(vols)


def ours_indices(arm, act, q, measure):
    b = capability_polytope(arm, act, q, measure=measure, payload_mass=MP if measure == "IME" else None)
    return b.volume, b.inradius, b.circumradius


def ours_chains(arm, act, q, measure):
    b = capability_polytope(arm, act, q, measure=measure, payload_mass=MP if measure == "IME" else None)
    return b.volume, b.vertex_chains


def ours_full(arm, act, q, measure):
    b = capability_polytope(arm, act, q, measure=measure, payload_mass=MP if measure == "IME" else None)
    return b, [p.vertices for p in b]


def hausdorff(A, B) -> float:
    D = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=-1)
    return float(max(D.min(axis=1).max(), D.min(axis=0).max()))


def compare(label, arm, act, q, measure, sizes) -> list[float]:
    data = arm.posture_data(q)
    their_v, their_vol = pycapacity_loop(data, act, measure)
    batch, our_v = ours_full(arm, act, q, measure)
    vol_err = float(np.max(np.abs(batch.volume / their_vol - 1.0)))
    h_err = max(hausdorff(a, b) / np.max(np.linalg.norm(a, axis=1)) for a, b in zip(our_v, their_v))
    if not (vol_err < 1e-8 and h_err < 1e-8):
        raise SystemExit(f"{label} {measure}: ours and pycapacity disagree (volume {vol_err:.3g}, vertices {h_err:.3g})")
    agreement = f"max rel. volume diff {vol_err:.1e}, max Hausdorff/size {h_err:.1e}"
    t_base = median_time(lambda: pycapacity_loop(data, act, measure), repeats=REPEATS)
    base = ("pycapacity human.force_polytope (ICHM, tol 1e-9)" if measure == "MFE" else
            "pycapacity human.acceleration_polytope (HPSM)") + " loop + ConvexHull volume"
    variants = [("capability_polytope batch (volume, inradius, circumradius)", ours_indices),
                ("capability_polytope batch + every Polytope (vertices, facets)", ours_full)]
    if batch.vertex_chains is not None:  # the vectorised 2-D path: vertices of the whole batch in one go
        chain_err = max(hausdorff(c, b) / np.max(np.linalg.norm(b, axis=1))
                        for c, b in zip(batch.vertex_chains, their_v))
        if not chain_err < 1e-8:
            raise SystemExit(f"{label} {measure}: vertex chains and pycapacity disagree ({chain_err:.3g})")
        variants.insert(1, ("capability_polytope batch volumes + vertex chains (N, 2m, 2)", ours_chains))
    ratios = []
    for what, fn in variants:
        t = median_time(lambda: fn(arm, act, q, measure), repeats=REPEATS)
        ratios.append(t_base / t)
        record(comparison=f"{label}: {measure} polytopes", ours=what, baseline=base, sizes=sizes, ratio=t_base / t,
               repeats=REPEATS, ours_s=t, baseline_s=t_base, agreement=agreement)
    return ratios


def main() -> int:
    import pinocchio as pin

    print(f"ours vs pycapacity, same inputs, same process; median of {REPEATS} repeats")
    ratios = {}
    arm, act, q = paper_arm(), case2(), paper_sweep(200)
    for measure in ("MFE", "DME", "IME"):
        ratios[("paper", measure)] = compare("paper arm, case 2", arm, act, q, measure, "N=200, n=k=2, m=3")
    arm6 = PinocchioArm(pin.buildSampleModelManipulator(), "effector_body", task="position", gravity=[0, 0, 0])
    act6 = Actuation(nine_actuators(), np.linspace(0.5, 1.5, 9))
    q6 = np.random.default_rng(0).uniform(-1.0, 1.0, (50, 6))
    for measure in ("MFE", "DME"):
        ratios[("6dof", measure)] = compare("6-dof arm, 9 actuators", arm6, act6, q6, measure, "N=50, n=6, k=3, m=9")
    paper = [r[0] for k, r in ratios.items() if k[0] == "paper"]
    chains = [r[1] for k, r in ratios.items() if k[0] == "paper"]
    print(f"2-D batch (paper arm): smallest ratio over MFE/DME/IME {min(paper):.0f}x for the indices, "
          f"{min(chains):.0f}x for volumes and vertex sets")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
