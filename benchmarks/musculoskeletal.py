"""Benchmark: the exact MFE of a redundant arm at musculoskeletal scale, ours against pycapacity in one process.

pycapacity's own benchmark set-up: per posture a random Jacobian ``J`` (3 x 7, entries in [-1, 1]) and a random
moment-arm matrix ``N`` (7 x m, entries in [-1, 1]); muscle forces in [0, 1] (pull only) or [-1, 1] (symmetric);
m = 20, 30, 50; ``POSTURES`` postures each. The same inputs go to

* ours: :func:`manipulability.section.section_polytope` (exact: iterative hull of exact supports, batched dual
  simplex), giving the Polytope (vertices, facets, volume, inradius);
* pycapacity: ``human.force_polytope(J, N, F_min, F_max, tol)`` at tol 1e-3 and at tol 1e-1 (iterative convex hull
  method, an inner approximation within ``tol``), then ``ConvexHull`` of its vertices for the volume;

timed per posture, interleaved (ours, pycapacity 1e-3, pycapacity 1e-1 on each posture in turn). The ratio is the
median pycapacity time over the median of ours (> 1: we are faster). Agreement: the volume ratio ours / pycapacity
(>= 1 as ours is exact and theirs inside it), our vertex count, the peak memory of one call (over the first three
postures, traced in a second, untimed call; tracemalloc counts Python and numpy allocations, not the buffers of the C
libraries, qhull's and GLPK's) and the process's peak resident memory so far.

Usage: ``python benchmarks/musculoskeletal.py [--postures N] [--sizes 20,30,50]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import record  # noqa: E402

import pycapacity.human as ph  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from manipulability.section import section_polytope  # noqa: E402

POSTURES = 20
SIZES = (20, 30, 50)
TOLS = (1e-3, 1e-1)


def timed(fn, memory: bool):
    """(result, seconds, peak traced bytes or 0) of one call; the memory is traced in a second, untimed call."""
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    if not memory:
        return out, dt, 0
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, dt, peak


def peak_rss_mb() -> float:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def run_case(m: int, lower: float, postures: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = np.full(m, lower), np.ones(m)
    ours_t, ours_mem, nverts, supports = [], [], [], []
    theirs: dict[float, dict[str, list[float]]] = {tol: {"t": [], "mem": [], "ratio": []} for tol in TOLS}
    for i in range(postures):
        J = rng.random((3, 7)) * 2 - 1
        N = rng.random((7, m)) * 2 - 1
        res, dt, peak = timed(lambda J=J, N=N: section_polytope(J.T, N, lo, hi), memory=i < 3)
        P = res.polytope
        ours_t.append(dt)
        ours_mem.append(peak)
        nverts.append(len(P.vertices))
        supports.append(res.supports)
        for tol in TOLS:
            def theirs_call(tol=tol, J=J, N=N):
                p = ph.force_polytope(J, N, lo, hi, tol)
                return ConvexHull(np.asarray(p.vertices).T).volume

            vol, dt, peak = timed(theirs_call, memory=i < 3)
            theirs[tol]["t"].append(dt)
            theirs[tol]["mem"].append(peak)
            theirs[tol]["ratio"].append(P.volume / vol)
    ours_med = statistics.median(ours_t)
    limits = "pull-only [0, 1]" if lower == 0 else "symmetric [-1, 1]"
    for tol in TOLS:
        th = theirs[tol]
        their_med = statistics.median(th["t"])
        vr = np.array(th["ratio"])
        agreement = (
            f"ours {ours_med:.3g} s vs pycapacity {their_med:.3g} s per posture; volume ratio ours/pycapacity "
            f"min {vr.min():.6f}, median {np.median(vr):.6f}; our vertices median {int(np.median(nverts))} "
            f"({int(np.median(supports))} exact supports); peak traced memory per call (first 3 postures) ours "
            f"{max(ours_mem) / 2**20:.1f} MB vs pycapacity {max(th['mem']) / 2**20:.1f} MB; process peak RSS "
            f"{peak_rss_mb():.0f} MB; 2 cores shared with other jobs"
        )
        record(comparison=f"musculoskeletal MFE, {limits}", ours="section_polytope (exact)",
               baseline=f"pycapacity human.force_polytope tol {tol:g} + ConvexHull volume",
               sizes=f"J 3x7, N 7x{m}, {postures} random postures", ratio=their_med / ours_med,
               repeats=postures, ours_s=ours_med, baseline_s=their_med, agreement=agreement)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--postures", type=int, default=POSTURES)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    args = ap.parse_args(argv)
    for m in (int(s) for s in args.sizes.split(",")):
        for lower in (0.0, -1.0):
            run_case(m, lower, args.postures, seed=1000 + m + int(lower))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
