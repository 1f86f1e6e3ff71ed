"""Determinism: the same study and seed give byte-identical ``results.json`` however they are run.

Two studies (a small planar one with seeded random postures, an IPOPT multistart problem, a Clarabel problem and
the exact polytopes; and the catalogue's URDF arm with inverse kinematics and random postures, reduced) are run

1. alone with ``actdesign run`` (in this process),
2. in a batch with ``--jobs 1`` and with ``--jobs 2`` (local worker processes),
3. on Dask: a ``dask.distributed.LocalCluster`` of two worker processes, its scheduler address passed to
   ``actdesign batch --scheduler``,

and their ``results.json`` (and ``indices.csv`` and ``report.md``) compared byte for byte. Run metadata (time, host,
process) must be in ``run.json``, never in ``results.json``.
"""

from __future__ import annotations

import json
import logging
import os
import platform
from pathlib import Path

import pytest
import yaml

from optimize.cli import EXIT_OK, main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

SMALL = {
    "name": "det_small",
    "seed": 7,
    "arm": {"type": "planar", "lengths": [1.0, 0.8], "masses": [1.0, 0.5],
            "joint_limits": {"joint1": [-90, 90], "joint2": [5, 175]}},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": 0.6, "bounds": [0, 2]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": 0.6, "bounds": [0, 2]}},
        {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": 0.8, "bounds": [0, 2]}},
    ],
    "postures": [{"type": "random", "count": 6}, {"type": "list", "angles": [[30, 60], [30, 120]]}],
    "evaluate": {"measures": ["MFE", "DME"], "representations": ["ellipsoid", "polytope"]},
    "optimize": [
        {"name": "nlp_w_v", "budget": 2, "objective": {"measure": "MFE", "index": "w_v", "c_comp": "sqrt(2)"},
         "solver": {"name": "nlp", "starts": 3}},
        {"name": "lp_w_m", "budget": 2, "objective": {"measure": "DME", "index": "w_m",
                                                     "representation": "polytope"}},
    ],
    "figures": [{"kind": "indices", "measure": "MFE"}],
}
STUDIES = ("det_small", "urdf_coupled_arm")
COMPARED = ("results.json", "indices.csv", "report.md")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from dask.distributed import Client, LocalCluster

    root = tmp_path_factory.mktemp("determinism")
    small = root / "det_small.yaml"
    small.write_text(yaml.safe_dump(SMALL, sort_keys=False))
    paths = [str(small), str(CONFIGS / "urdf_coupled_arm.yaml")]
    out = {}
    for p, name in zip(paths, STUDIES):
        assert main(["run", p, "--out", str(root / "alone" / name), "--reduced"]) == EXIT_OK
    out["alone"] = root / "alone"
    for jobs in (1, 2):
        dest = root / f"jobs{jobs}"
        assert main(["batch", *paths, "--out", str(dest), "--jobs", str(jobs), "--reduced"]) == EXIT_OK
        out[f"jobs{jobs}"] = dest
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        dest = root / "dask"
        assert main(["batch", *paths, "--out", str(dest), "--scheduler", cluster.scheduler_address,
                     "--reduced"]) == EXIT_OK
        n_workers = len(client.scheduler_info()["workers"])
        out["dask"] = dest
    assert n_workers == 2
    return out


@pytest.mark.parametrize("study", STUDIES)
@pytest.mark.parametrize("way", ["jobs1", "jobs2", "dask"])
@pytest.mark.parametrize("file", COMPARED)
def test_byte_identical(runs, study, way, file):
    ref = (runs["alone"] / study / file).read_bytes()
    got = (runs[way] / study / file).read_bytes()
    assert got == ref, f"{study}/{file} differs between actdesign run and {way}"


@pytest.mark.parametrize("study", STUDIES)
def test_run_metadata_lives_outside_results(runs, study):
    """``run.json`` holds time, host and worker details; ``results.json`` holds none of them."""
    host = platform.node()
    for way in ("alone", "jobs1", "jobs2", "dask"):
        folder = runs[way] / study
        results = (folder / "results.json").read_text(encoding="utf-8")
        meta = json.loads((folder / "run.json").read_text(encoding="utf-8"))
        assert {"finished_utc", "host", "wall_time_s"} <= set(meta), sorted(meta)
        doc = json.loads(results)
        assert doc["study"]["content_hash"] == meta["content_hash"]
        for word in ("finished_utc", "wall_time", "worker_pid", "worker_host", "solve_time", str(Path.cwd())):
            assert word not in results, f"{word!r} in {way}/{study}/results.json"
        if len(host) >= 4:
            assert f'"{host}"' not in results
    # metadata really differs between runs (it is where the volatile numbers went)
    metas = [json.loads((runs[w] / study / "run.json").read_text()) for w in ("alone", "jobs1", "jobs2", "dask")]
    assert len({m["wall_time_s"] for m in metas}) > 1
    # batches and Dask ran the study in other processes than this one
    assert all(m.get("worker_pid") not in (None, os.getpid()) for m in metas[1:])


def test_the_runs_did_work(runs):
    """The compared results are real: optima from both back ends, exact polytopes, random postures."""
    doc = json.loads((runs["alone"] / "det_small" / "results.json").read_text())
    probs = {p["name"]: p for p in doc["problems"]}
    assert probs["nlp_w_v"]["result"]["solver"] == "IPOPT"
    assert probs["lp_w_m"]["result"]["solver"] == "CUTTING-PLANE/CLARABEL"
    assert "polytope" in doc["indices"]["conventional"]["MFE"]
    assert doc["postures"]["count"] >= 4
    summary = (runs["dask"] / "summary.csv").read_text()
    assert summary.count("done") >= 2 and "failed" not in summary
