"""Shared output format of the benchmark scripts: a readable line and a machine-readable one.

Each benchmark times our code against a named baseline in the same process and calls :func:`record` once per
comparison; ``benchmarks/run_all.py`` collects the ``BENCH_RESULT`` lines into ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path
from typing import Callable

PREFIX = "BENCH_RESULT "


def peak_rss_mb() -> float:
    """The process's peak resident memory [MB] (VmHWM of /proc/self/status), NaN where unknown."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def median_time(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def record(*, comparison: str, ours: str, baseline: str, sizes: str, ratio: float, repeats: int,
           ours_s: float | None = None, baseline_s: float | None = None, agreement: str = "") -> None:
    """Print one comparison: ``ratio`` is baseline time / our time (> 1: we are faster)."""
    row = dict(comparison=comparison, ours=ours, baseline=baseline, sizes=sizes, ratio=float(ratio),
               repeats=int(repeats), ours_s=ours_s, baseline_s=baseline_s, agreement=agreement)
    t = "" if ours_s is None or baseline_s is None else f" ({baseline_s:.4g} s vs {ours_s:.4g} s)"
    print(f"{comparison}: {ours} vs {baseline} [{sizes}] -> {ratio:.1f}x{t}; median of {repeats}. {agreement}")
    print(PREFIX + json.dumps(row, sort_keys=True))
