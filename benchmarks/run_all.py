"""Run every benchmark script in this folder and write benchmarks/RESULTS.md (one table of all comparisons)."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _report import PREFIX  # noqa: E402


def machine() -> str:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    return (f"{cpu or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, {platform.system()} {platform.release()}")


def main() -> int:
    scripts = sorted(p for p in HERE.glob("*.py") if not p.name.startswith("_") and p.name != "run_all.py")
    rows, failed = [], []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=HERE.parent,
                              env={**os.environ, "MPLBACKEND": "Agg"})
        sys.stdout.write(proc.stdout)
        if proc.returncode != 0:
            failed.append(script.name)
            sys.stderr.write(proc.stderr[-4000:])
        for line in proc.stdout.splitlines():
            if line.startswith(PREFIX):
                rows.append((script.name, json.loads(line[len(PREFIX):])))
    lines = [
        "# Benchmark results",
        "",
        f"Written by `make bench` (benchmarks/run_all.py) on {datetime.now(timezone.utc):%Y-%m-%d}.",
        f"Machine: {machine()}.",
        "",
        "Ratio = baseline time / our time, both measured in the same process; > 1 means actdesign is faster.",
        "",
        "| script | comparison | ours | baseline | sizes | median ratio | repeats | agreement |",
        "|---|---|---|---|---|---:|---:|---|",
    ]
    for name, r in rows:
        lines.append(f"| {name} | {r['comparison']} | {r['ours']} | {r['baseline']} | {r['sizes']} | "
                     f"{r['ratio']:.1f}x | {r['repeats']} | {r.get('agreement', '')} |")
    if failed:
        lines += ["", f"Failed scripts: {', '.join(failed)}"]
    (HERE / "RESULTS.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {HERE / 'RESULTS.md'} ({len(rows)} comparisons)")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
