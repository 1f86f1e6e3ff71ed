r"""Benchmark: the exact MFE of a redundant arm at musculoskeletal scale, ours against pycapacity in one process.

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

One untimed warm-up call first: the section's dual simplex is compiled by numba on its first use in a process
(about 9 s once; then loaded from its cache in ``__pycache__``, about 0.5 s).

With ``--velocity`` the same comparison for the velocity set :math:`\{J\dot q : |N^T\dot q| \le 1\}`: ours
:func:`manipulability.section.velocity_polytope` against pycapacity ``human.velocity_polytope(J, N, -1, 1, tol)``.

Usage: ``python benchmarks/musculoskeletal.py [--postures N] [--sizes 20,30,50] [--velocity]``.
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
import pycapacity.human as ph  # noqa: E402
from _report import peak_rss_mb, record  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from manipulability.section import section_polytope, velocity_polytope  # noqa: E402

POSTURES = 20
SIZES = (20, 30, 50)
TOLS = (1e-3, 1e-1)
#: the conditions of the run, appended to every row (``--note``)
NOTE = ""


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


def compare(label: str, ours_name: str, their_name: str, m: int, postures: int, cases, ours_fn, their_fn) -> None:
    """Time ``ours_fn(J, N) -> (Polytope, supports)`` against ``their_fn(J, N, tol) -> volume`` on each case in turn."""
    ours_t, ours_mem, nverts, supports = [], [], [], []
    theirs: dict[float, dict[str, list[float]]] = {tol: {"t": [], "mem": [], "ratio": []} for tol in TOLS}
    for i, (J, N) in enumerate(cases):
        (P, count), dt, peak = timed(lambda J=J, N=N: ours_fn(J, N), memory=i < 3)
        ours_t.append(dt)
        ours_mem.append(peak)
        nverts.append(len(P.vertices))
        supports.append(count)
        for tol in TOLS:
            vol, dt, peak = timed(lambda tol=tol, J=J, N=N: their_fn(J, N, tol), memory=i < 3)
            theirs[tol]["t"].append(dt)
            theirs[tol]["mem"].append(peak)
            theirs[tol]["ratio"].append(P.volume / vol)
    ours_med = statistics.median(ours_t)
    for tol in TOLS:
        th = theirs[tol]
        their_med = statistics.median(th["t"])
        vr = np.array(th["ratio"])
        agreement = (
            f"ours {ours_med:.3g} s vs pycapacity {their_med:.3g} s per posture; volume ratio ours/pycapacity "
            f"min {vr.min():.6f}, median {np.median(vr):.6f}; our vertices median {int(np.median(nverts))} "
            f"({int(np.median(supports))} exact supports); peak traced memory per call (first 3 postures) ours "
            f"{max(ours_mem) / 2**20:.1f} MB vs pycapacity {max(th['mem']) / 2**20:.1f} MB; process peak RSS "
            f"{peak_rss_mb():.0f} MB" + (f"; {NOTE}" if NOTE else "")
        )
        record(comparison=label, ours=ours_name, baseline=f"{their_name} tol {tol:g} + ConvexHull volume",
               sizes=f"J 3x7, N 7x{m}, {postures} random postures", ratio=their_med / ours_med,
               repeats=postures, ours_s=ours_med, baseline_s=their_med, agreement=agreement)


def _cases(m: int, postures: int, seed: int):
    rng = np.random.default_rng(seed)
    return [(rng.random((3, 7)) * 2 - 1, rng.random((7, m)) * 2 - 1) for _ in range(postures)]


def run_case(m: int, lower: float, postures: int, seed: int) -> None:
    """The MFE with forces in [lower, 1]."""
    lo, hi = np.full(m, lower), np.ones(m)

    def ours(J, N):
        res = section_polytope(J.T, N, lo, hi)
        return res.polytope, res.supports

    def theirs(J, N, tol):
        return ConvexHull(np.asarray(ph.force_polytope(J, N, lo, hi, tol).vertices).T).volume

    limits = "pull-only [0, 1]" if lower == 0 else "symmetric [-1, 1]"
    compare(f"musculoskeletal MFE, {limits}", "section_polytope (exact)", "pycapacity human.force_polytope", m,
            postures, _cases(m, postures, seed), ours, theirs)


def run_velocity_case(m: int, postures: int, seed: int) -> None:
    """The velocity set with muscle speeds in [-1, 1] (pycapacity: ``L = -N^T``, the same set)."""
    v = np.ones(m)

    def ours(J, N):
        res = velocity_polytope(J, N, v)
        return res.polytope, res.supports

    def theirs(J, N, tol):
        p = ph.velocity_polytope(J, N, dl_min=-v, dl_max=v, tol=tol)
        return ConvexHull(np.asarray(p.vertices).T).volume

    compare("musculoskeletal velocity, speeds [-1, 1]", "velocity_polytope (exact)",
            "pycapacity human.velocity_polytope", m, postures, _cases(m, postures, seed), ours, theirs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--postures", type=int, default=POSTURES)
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)))
    ap.add_argument("--velocity", action="store_true", help="the velocity set instead of the MFE")
    ap.add_argument("--note", default="", help="the conditions of the run, appended to every row")
    args = ap.parse_args(argv)
    global NOTE
    NOTE = args.note
    J, N = _cases(12, 1, 0)[0]  # warm-up, untimed: numba compiles the dual simplex (or loads its cache) on first use
    section_polytope(J.T, N, np.zeros(12), np.ones(12))
    for m in (int(s) for s in args.sizes.split(",")):
        if args.velocity:
            run_velocity_case(m, args.postures, seed=2000 + m)
            continue
        for lower in (0.0, -1.0):
            run_case(m, lower, args.postures, seed=1000 + m + int(lower))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
