"""Rendering a study run: ``results.json`` (versioned, byte-deterministic), ``report.md``, ``indices.csv`` and the
figures (PNG + SVG).

``results.json`` holds every number of the report; the report is written from it, so the two never disagree.
It holds no time, host or path: those go to ``run.json`` (see :mod:`optimize.study.output`). The same study and
seed therefore give the same bytes whether run alone, in a batch, or on Dask.

Layout of ``results.json`` (schema ``actdesign.results/1``)::

    schema, study {name, title, description, content_hash, reduced, seed, file, definition},
    arm {type, joints, task_dim, ...}, postures {count, sets, q_deg, singular, skipped [{index, q_deg}]},
    designs [{name, kind, baseline, c_comp, total_output, actuators [{name, lower, upper, half_range, share,
              joints, unit (where forces are beside torques)}], total_outputs_by_unit (only then), alignment,
              cannot_hold [posture indices where its actuators cannot hold the arm against gravity; only where
              there are any], cannot_hold_any_limits [those of them where no limits of its actuators can: the
              gravity torque is out of their moment arms' reach; with cannot_hold]}],
    indices {design: {measure: {representation: {w_v|w_m|w_r: {mean, min, max, ratio, values}}}}},
    problems [{name, kind, objectives, start, solver, starts, seed, solver_options, singular,
               skipped_postures [{index, q_deg}], budget, optimum, candidates, result}], figures [paths], notes,
    undefined [paths of the values written as null because they are NaN or infinite; a note says so]
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from manipulability.errors import DesignError
from manipulability.holding import unholdable_postures
from optimize.sizing.requirements import hull_inradius

from .errors import printable
from .figures import render_figures
from .muscles import limit_unit
from .recommend import (
    VANISHED_SHARE,
    about_drift,
    actuation_moment_arms,
    actuator_units,
    at_bounds_text,
    failed_points,
    index_unit,
    limit_units,
    local_certificate_text,
    pareto_points,
    point_shares,
    recommendation,
    removed_mask,
    sizing_limits_text,
    unit_shares,
    unit_totals,
)
from .records import INDEX_NAMES, ProblemOutcome, StudyOutputs, StudyRun, skipped_postures
from .resolve import RESULTS_SCHEMA, Design, ResolvedStudy
from .serialize import dumps, fmt_float, null_non_finite, to_plain

__all__ = ["results_document", "finite_document", "render", "render_report", "render_csv", "RESULTS_SCHEMA"]

#: Fields of optimiser results that vary from run to run (kept out of results.json, written to run.json).
VOLATILE_FIELDS = frozenset({"time", "wall_time", "elapsed", "solve_time", "time_s", "timings"})
#: Fields of optimiser results not written at all (the problem itself, already in the study; per-posture arrays,
#: already in indices.csv).
OMITTED_FIELDS = frozenset({"objective", "space", "objective_a", "objective_b", "per_posture", "by_name"})


# ----------------------------------------------------------------------------------------------------------------
# results.json
# ----------------------------------------------------------------------------------------------------------------
def _design_doc(rs: ResolvedStudy, d: Design, kind: str, unheld: tuple[int, ...] = ()) -> dict:
    """One design of results.json. Posture-dependent moment arms :math:`A(q)` are summarised over the study's
    postures: each actuator's joints with their mean moment arm [m] and its range ``[min, max]`` over the postures;
    ``alignment`` is then ``None`` (there is no one matrix)."""
    act = d.actuation
    total = act.total_output
    w = np.ones(act.n_actuators) if d.budget_weights is None else np.asarray(d.budget_weights, dtype=float)
    spent = float(w @ act.half_range)  # the total output, or the weighted budget it spends
    if d.budget_weights is not None:  # a share of the weighted budget
        shares = list(w * act.half_range / spent) if spent > 0 else [0.0] * act.n_actuators
    else:  # of the total in the actuator's own unit (N beside N m)
        shares = unit_shares(list(act.names), [float(r) for r in act.half_range],
                             {a: limit_unit(rs.study, [a]) for a in act.names})
    joints = list(rs.arm.joint_names)
    varying = bool(getattr(act, "posture_dependent", False))
    A_q = np.asarray(act.alignments(rs.q)) if varying else None
    unit = limit_unit(rs.study, act.names)
    mixed = limit_unit(rs.study) == "N or N m"  # a study of forces and torques: each limit says its own unit
    acts = []
    for j, name in enumerate(act.names):
        col = A_q[:, :, j].mean(axis=0) if A_q is not None else act.alignment[:, j]
        spans = (np.max(np.abs(A_q[:, :, j]), axis=0) > 1e-12) if A_q is not None else col != 0
        acts.append({
            "name": name,
            "lower": float(act.lower[j]),
            "upper": float(act.upper[j]),
            "half_range": float(act.half_range[j]),
            "share": float(shares[j]),
            "joints": {joints[i]: float(col[i]) for i in range(len(col)) if spans[i]},
        })
        if mixed:
            acts[-1]["unit"] = limit_unit(rs.study, [name])
        if A_q is not None:
            acts[-1]["moment_arm_range"] = {joints[i]: [float(A_q[:, i, j].min()), float(A_q[:, i, j].max())]
                                            for i in range(len(col)) if spans[i]}
    c_comp = d.c_comp if isinstance(d.c_comp, str) else float(d.c_comp)
    doc = {"name": d.name, "kind": kind, "baseline": d.baseline, "auto": d.auto, "c_comp": c_comp,
           "total_output": float(total), "actuators": acts,
           "alignment": None if varying else act.alignment.tolist(), "posture_dependent": varying,
           "limit_unit": unit, "description": d.description}
    if mixed and len({limit_unit(rs.study, [a]) for a in act.names}) > 1:  # total_output adds N and N m: per unit
        doc["total_outputs_by_unit"] = unit_totals(dict(zip(act.names, act.half_range.tolist())),
                                                   {a: limit_unit(rs.study, [a]) for a in act.names}, "")
    if d.budget_weights is not None:  # the shares are of the weighted budget (only then, as for cannot_hold)
        doc["budget_weights"] = dict(zip(act.names, w.tolist()))
        doc["weighted_total"] = spent
    if unheld:  # only where it happens, so that the results of studies where every design holds stay as they were
        doc["cannot_hold"] = list(unheld)
        idx = np.asarray(unheld, dtype=int)
        try:  # of those, where no limits of these actuators hold the arm: the moment arms, not the budget, are at fault
            never = unholdable_postures(rs.arm.posture_data(rs.q[idx]), act)
            doc["cannot_hold_any_limits"] = [int(idx[i]) for i in never]
        except DesignError:  # the cone LP failed: the report then judges from the moment arms alone
            pass
    return doc


def _stats(values: np.ndarray, base: np.ndarray | None) -> dict:
    v = np.asarray(values, dtype=float)
    mean = float(np.mean(v))
    out = {"mean": mean, "min": float(np.min(v)), "max": float(np.max(v)), "values": v.tolist()}
    if base is not None:
        b = float(np.mean(base))
        out["ratio"] = mean / b if b != 0 and math.isfinite(b) and math.isfinite(mean) else float("nan")
    return out


def _arm_doc(rs: ResolvedStudy) -> dict:
    spec = rs.study.arm
    doc: dict[str, Any] = {"type": spec.type, "joints": list(rs.arm.joint_names), "task_dim": int(rs.arm.task_dim)}
    if spec.type == "planar":
        doc.update(lengths=list(spec.lengths), masses=list(spec.masses), gravity=spec.gravity)
    else:
        doc.update(tip_frame=spec.tip_frame, task=spec.task, gravity=list(spec.gravity),
                   file=Path(spec.path).name if spec.path else None, robot=spec.robot,
                   locked_joints=dict(spec.locked_joints or {}))
    return doc


def _skipped_doc(q: np.ndarray, index) -> list[dict]:
    """``[{index, q_deg}]`` of postures dropped as singular; ``index`` counts in the postures ``q`` (radians)."""
    return [{"index": int(i), "q_deg": np.rad2deg(q[int(i)]).tolist()} for i in index]


# ----------------------------------------------------------------------------------------------------------------
# sizing problems in results.json
# ----------------------------------------------------------------------------------------------------------------
#: Binding requirements of one candidate written to results.json at most (the largest prices first).
MAX_BINDING_WRITTEN = 20


def _requirement_doc(rs: ResolvedStudy, r) -> dict:
    """What one sizing requirement asks, in the file's units (degrees, metres, seconds)."""
    req = r.requirement
    doc: dict[str, Any] = {"name": r.name, "key": r.key, "kind": r.kind, "unit": r.unit,
                           "payload_mass": getattr(req, "payload_mass", None)}
    if r.kind == "task_set":
        doc.update(measure=req.measure, count=int(req.postures.shape[0]), vertices=np.asarray(req.vertices).tolist(),
                   q_deg=np.rad2deg(req.postures).tolist())
        if r.ball is not None:  # only a ball's, so that the other requirements keep their bytes
            v = np.asarray(req.vertices, dtype=float)
            doc.update(ball_radius=r.ball, guaranteed_radius=hull_inradius(v))
            if r.ball_fit == "outer":  # only then, so that an inner ball's requirement keeps its bytes
                doc.update(ball_fit="outer", corner_radius=float(np.linalg.norm(v, axis=1).max()))
    else:
        rho = req.rms_ratio
        doc.update(count=int(req.q.shape[0]), speed=bool(req.speed),
                   rms_ratio=None if rho is None else np.asarray(rho, dtype=float).tolist(),
                   wrench=None if req.wrench is None else np.asarray(req.wrench, dtype=float).tolist(),
                   times=None if r.times is None else np.asarray(r.times, dtype=float).tolist(),
                   duration=None if r.times is None else float(r.times[-1] - r.times[0]))
        if r.joint_waypoints is not None:  # a task-space path only, so that the other requirements keep their bytes
            doc.update(waypoints_q_deg=np.rad2deg(r.joint_waypoints).tolist(), ik_initial=r.ik_initial_from,
                       ik_initial_q_deg=None if r.ik_initial is None else np.rad2deg(r.ik_initial).tolist())
            if r.path == "straight":  # only then, so that a path straight in the joint angles keeps its bytes
                doc.update(path="straight")
    return doc


def _per_unit(sp, name: str, price) -> float:
    """What one more unit of a requirement costs: per unit of its size, the largest required vertex (the radius of
    a ball met inside it), except a ball met around it: per unit of the radius the study file gives (its corners are
    1 / cos(pi / n) further out)."""
    r = next((x for x in sp.requirements if x.name == name), None)
    if r is not None and r.ball is not None and r.ball_fit == "outer":
        return float(price.per_scale) / r.ball
    return float(price.per_unit)


def _binding_doc(rs: ResolvedStudy, plan, b, zero: frozenset = frozenset()) -> dict:
    """One binding requirement with where it binds: the posture [deg] and tip [m], the time [s] of a trajectory
    sample, the required vertex of a task set."""
    r = next((x for x in plan.sizing.requirements if x.name == b.requirement), None)
    doc: dict[str, Any] = {"requirement": b.requirement, "kind": b.kind,
                           "sample": None if b.sample is None else int(b.sample),
                           "vertex": None if b.vertex is None else int(b.vertex),
                           "actuators": [a for a in b.actuators if a not in zero],
                           "dual": float(b.dual)}
    if r is None:
        return doc
    doc["key"] = r.key
    q = r.requirement.postures if r.kind == "task_set" else r.requirement.q
    if b.sample is not None and 0 <= b.sample < q.shape[0]:
        doc["q_deg"] = np.rad2deg(q[b.sample]).tolist()
        doc["tip"] = np.atleast_1d(rs.arm.forward_kinematics(q[b.sample])).tolist()
    if r.kind == "trajectory" and r.times is not None and b.sample is not None and 0 <= b.sample < r.times.size:
        doc["t"] = float(r.times[b.sample])
    if r.kind == "task_set" and b.vertex is not None:
        doc["output"] = np.asarray(r.requirement.vertices)[b.vertex].tolist()
        doc["unit"] = r.unit
    return doc


def _sizing_at_bounds(names: list[str], limits: np.ndarray, bounds) -> list[dict]:
    """The sized limits that rest on a limit bound (a positive lower or a finite upper one), as
    ``{actuator, side, bound}``."""
    if bounds is None:
        return []
    out = []
    for a, L, lo, hi in zip(names, limits, *bounds):
        if np.isfinite(hi) and L >= hi * (1 - 1e-7):
            out.append({"actuator": a, "side": "upper", "bound": float(hi)})
        elif lo > 0 and L <= lo * (1 + 1e-7):
            out.append({"actuator": a, "side": "lower", "bound": float(lo)})
    return out


def _sizing_result_doc(run: StudyRun, plan, outcome: ProblemOutcome) -> dict:
    """results.json's ``result`` of a sizing problem: the requirements, each candidate's limits, cost, certificate,
    binding requirements and prices, and the ranking."""
    rs = run.study
    sp = plan.sizing
    so = outcome.sizing
    weighted = any(w != 1.0 for w in sp.cost.values()) or sp.sizes_speeds
    cost_unit = "cost units" if weighted else limit_unit(rs.study, {a for d in sp.candidates
                                                                    for a in d.actuation.names})
    candidates = []
    for d in sp.candidates:
        names = list(d.actuation.names)
        entry: dict[str, Any] = {"name": d.name, "design": f"sized_{plan.name}_{d.name}", "actuators": names,
                                 "description": d.description, "limit_unit": limit_unit(rs.study, names),
                                 "units": {a: limit_unit(rs.study, [a]) for a in names}}
        if d.name in so.infeasible:
            entry["infeasible"] = so.infeasible[d.name]
            candidates.append(entry)
            continue
        res = so.results[d.name]
        opts = sp.size_options(d)
        L = np.asarray(res.limits, dtype=float)
        zero = frozenset(a for a, v in zip(names, L) if v <= 1e-6 * max(float(L.sum()), 1e-300))
        c = np.asarray(opts["cost"], dtype=float)
        entry.update(
            limits=dict(zip(names, L.tolist())),
            speed_limits=None if res.speed_limits is None else dict(zip(names, np.asarray(res.speed_limits,
                                                                                          dtype=float).tolist())),
            lower=np.asarray(res.actuation.lower, dtype=float).tolist(),
            upper=np.asarray(res.actuation.upper, dtype=float).tolist(),
            cost=float(res.cost), total_output=float(L.sum()), cost_weights=dict(zip(names, c.tolist())),
            speed_cost_weights=(dict(zip(names, np.asarray(opts["speed_cost"], dtype=float).tolist()))
                                if "speed_cost" in opts else None),
            contributions=dict(so.contributions.get(d.name, {})),
            certificate=to_plain(res.certificate, skip=VOLATILE_FIELDS), status=str(res.status),
            solver=str(res.solver),
            binding=[_binding_doc(rs, plan, b, zero) for b in sorted(res.binding, key=lambda b: -abs(b.dual))
                     [:MAX_BINDING_WRITTEN]],
            binding_count=len(res.binding), not_needed=sorted(zero, key=names.index),
            prices={k: {"per_scale": float(v.per_scale), "per_unit": _per_unit(sp, k, v), "unit": str(v.unit),
                        "one_percent": 0.01 * float(v.per_scale)} for k, v in res.prices.items()})
        if len(set(entry["units"].values())) > 1:  # N beside N m: their plain sum mixes units
            entry["total_outputs_by_unit"] = unit_totals(entry["limits"], entry["units"], "")
        at = _sizing_at_bounds(names, L, opts.get("limit_bounds"))
        if at:  # only where a bound holds a limit, so that the results of unbounded studies keep their bytes
            entry["at_bounds"] = at
        candidates.append(entry)
    best = so.best
    costs = {n: float(so.results[n].cost) for n in so.ranking}
    totals = {n: float(np.sum(so.results[n].limits)) for n in so.ranking}
    baseline = next((d.name for d in sp.candidates if d.baseline), None)
    return {"requirements": [_requirement_doc(rs, r) for r in sp.requirements], "candidates": candidates,
            "ranking": list(so.ranking), "best": best, "cost_unit": cost_unit, "costs": costs,
            "total_outputs": totals, "baseline": baseline,
            "ratios": {n: costs[n] / costs[best] if best and costs[best] > 0 else float("nan") for n in costs},
            "envelope": sp.envelope, "sizes_speeds": sp.sizes_speeds}


def _problem_doc(run: StudyRun, outcome: ProblemOutcome) -> dict:
    rs = run.study
    plan = next(p for p in rs.problems if p.name == outcome.name)
    doc: dict[str, Any] = {
        "name": outcome.name,
        "kind": outcome.kind,
        "objectives": list(outcome.objectives),
        "start": plan.start.name,
        "solver": plan.solver,
        "starts": plan.starts,
        "seed": plan.seed,
        "solver_options": dict(plan.solver_options),
        "singular": plan.singular,
        "skipped_postures": _skipped_doc(rs.q, skipped_postures(outcome.result)),
        "budget": plan.budget,
        "optimum": [d.name for d in outcome.optimum],
        "candidates": [d.name for d in plan.topologies],
        "result": (_sizing_result_doc(run, plan, outcome) if outcome.kind == "sizing" and not outcome.failed else
                   to_plain(outcome.result, skip=VOLATILE_FIELDS | OMITTED_FIELDS)),
        "error": outcome.error or None,
        "hint": outcome.hint or None,
        "reference": outcome.reference,
        "binding": list(outcome.binding),
    }
    if outcome.optimal_ranges:  # only where the optimum is not unique, so that other results keep their bytes
        doc["optimal_ranges"] = outcome.optimal_ranges
    if outcome.front is not None:
        doc["front"] = np.asarray(outcome.front, dtype=float).tolist()
        doc["front_designs"] = [to_plain(a) for a in outcome.front_designs]
    return doc


def results_document(run: StudyRun, figure_paths=()) -> dict:
    """The content of ``results.json`` as plain data."""
    rs = run.study
    base_series = {}
    baseline = rs.baseline.name
    for s in run.series:
        if s.design == baseline:
            base_series[(s.measure, s.representation)] = s
    indices: dict = {}
    for s in run.series:
        b = base_series.get((s.measure, s.representation))
        entry = indices.setdefault(s.design, {}).setdefault(s.measure, {})
        if not s.available:
            entry[s.representation] = {"unavailable": s.unavailable}
            continue
        if b is not None and not b.available:
            b = None
        entry[s.representation] = {w: _stats(s.values(w), None if b is None else b.values(w)) for w in INDEX_NAMES}
    optimum_names = {d.name for o in run.outcomes for d in o.optimum}
    designs = [_design_doc(rs, d, "optimum" if d.name in optimum_names else "reference", run.unheld.get(d.name, ()))
               for d in run.designs]
    return {
        "schema": RESULTS_SCHEMA,
        "limit_unit": limit_unit(rs.study),
        "study": {
            "name": rs.name,
            "title": rs.study.title,
            "description": rs.study.description,
            "content_hash": rs.content_hash,
            "reduced": rs.reduced,
            "seed": rs.study.seed,
            "file": Path(rs.source).name if rs.source else None,
            "definition": rs.study.model_dump(mode="json"),
        },
        "arm": _arm_doc(rs),
        "postures": {
            "count": int(rs.q.shape[0]),
            "sets": [{"key": p.key, "type": p.kind, "count": int(p.q.shape[0])} for p in rs.posture_sets],
            "q_deg": np.rad2deg(rs.q).tolist(),
            "singular": rs.study.evaluate.singular,
            # dropped by evaluate.singular: skip; index counts in the postures as built, before dropping
            "skipped": [{"index": int(i), "q_deg": np.rad2deg(q).tolist()}
                        for i, q in zip(rs.skipped_index, rs.skipped_q)],
        },
        "baseline": baseline,
        "designs": designs,
        "indices": indices,
        "problems": [_problem_doc(run, o) for o in run.outcomes],
        "figures": list(figure_paths),
        "notes": list(run.notes),
    }


#: Paths of undefined values listed in the note of :func:`finite_document` (all are in ``undefined``).
_NOTE_PATHS = 3


def finite_document(doc: dict) -> dict:
    """``doc`` with every NaN and infinity written as ``null`` on purpose: their paths in ``undefined`` and a note
    that says how many there are and why (results.json never holds a NaN or Infinity token, and never one silently).

    A value is undefined where it is not a number: a ratio against a baseline whose mean is 0 (an exact set with no
    ball about its operating point inside it: w_m 0), an index at a singular posture kept by
    ``evaluate.singular: error``.
    """
    out, undefined = null_non_finite(doc)
    out["undefined"] = undefined
    if undefined:
        shown = ", ".join(undefined[:_NOTE_PATHS]) + (", ..." if len(undefined) > _NOTE_PATHS else "")
        out["notes"] = list(out.get("notes", [])) + [
            f"{len(undefined)} value(s) are undefined or infinite and are written as null (listed in results.json "
            f"under undefined; a ratio against a baseline whose mean is 0, or an index at a singular posture, is not "
            f"a number): {shown}"]
    return out


# ----------------------------------------------------------------------------------------------------------------
# indices.csv
# ----------------------------------------------------------------------------------------------------------------
def _csv_num(x: float) -> str:
    text = fmt_float(x)
    return text.strip('"')


def render_csv(run: StudyRun) -> str:
    """One row per posture, design, measure and representation with the three indices."""
    rs = run.study
    joints = list(rs.arm.joint_names)
    sets: list[str] = []
    for ps in rs.posture_sets:
        sets += [ps.key] * ps.q.shape[0]
    deg = np.rad2deg(rs.q)
    head = ["posture", "posture_set"] + [f"{j}_deg" for j in joints] + ["design", "measure", "representation",
                                                                         "w_v", "w_m", "w_r"]
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")  # a joint name with a comma or a quote is quoted, not a new column
    out.writerow(head)
    for s in run.series:
        for p in range(rs.q.shape[0]):
            row = [str(p), sets[p]] + [_csv_num(v) for v in deg[p]] + [s.design, s.measure, s.representation]
            row += [_csv_num(s.values(w)[p]) for w in INDEX_NAMES]
            out.writerow(row)
    return buf.getvalue()


# ----------------------------------------------------------------------------------------------------------------
# report.md
# ----------------------------------------------------------------------------------------------------------------
def _g(x, digits: int = 4) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def _unit(doc: dict) -> str:
    """The unit of the study's actuator limits: N m (joint torques), N (muscle and tendon forces) or both."""
    return str(doc.get("limit_unit", "N m"))


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _limit_text(a: dict) -> str:
    """An actuator's limit and its share of the total output; ``removed`` where the optimum removed it (as built)."""
    if a["lower"] == a["upper"] == 0:
        return "removed"
    unit = f" {a['unit']}" if "unit" in a else ""  # given per actuator where a study mixes N and N m
    if a["lower"] == -a["upper"]:
        return f"±{_g(a['upper'])}{unit} ({_pct(a['share'])})"
    return f"[{_g(a['lower'])}, {_g(a['upper'])}]{unit} ({_pct(a['share'])})"


def _alignment_text(doc: dict) -> str:
    if doc.get("posture_dependent"):
        return (f"A(q) of {len(doc['actuators'])} actuator paths, evaluated at each posture (moment arms over the "
                "postures in results.json)")
    floor = VANISHED_SHARE * max(doc["total_output"], 1e-300)
    kept = [a for a in doc["actuators"] if a["half_range"] > floor]
    removed = [a["name"] for a in doc["actuators"] if a["half_range"] <= floor]
    return "; ".join(f"{a['name']}: " + " + ".join(f"{_g(c)}·{j}" for j, c in a["joints"].items()) for a in kept) + (
        f" ({', '.join(removed)} removed)" if removed and kept else "")


def render_report(doc: dict, figure_paths=()) -> str:
    """``report.md`` from the results document (every number in it comes from ``doc``)."""
    definition = doc["study"]["definition"]
    L = _heading(doc) + recommendation(doc) + _asked(doc)
    if "designs" in definition["tables"]:
        L += _designs_table(doc)
    if "indices" in definition["tables"]:
        L += _indices_tables(doc)
    if doc["problems"] and "optimum" in definition["tables"]:
        L += ["## Optimal designs", ""]
        for p in doc["problems"]:
            L += _problem_section(doc, p)
    if doc.get("notes"):
        L += ["## Notes", ""] + [f"- {n}" for n in doc["notes"]] + [""]
    if figure_paths:
        L += ["## Figures", ""]
        for path in figure_paths:
            if path.endswith(".png"):
                L += [f"![{Path(path).stem}]({path})", ""]
    return "\n".join(L).rstrip() + "\n"


def _heading(doc: dict) -> list[str]:
    st = doc["study"]
    L = [f"# {st['title'] or st['name']}", ""]
    if st["description"]:
        L += [st["description"].strip(), ""]
    L.append(f"Study `{st['name']}`" + (f" from `{printable(st['file'])}`" if st["file"] else "") +
             f", content hash `{st['content_hash'][:16]}`, seed {st['seed']}" +
             (", **reduced run** (few postures and starts; numbers are indicative only)" if st["reduced"] else "") +
             ". Angles in degrees.")
    L.append("")
    return L


def _arm_text(arm: dict) -> str:
    if arm["type"] == "planar":
        return (f"- **Arm**: planar, {len(arm['joints'])} links of thin rods, lengths {arm['lengths']} m, masses "
                f"{arm['masses']} kg, "
                + ("gravity 0 (horizontal plane)" if arm["gravity"] == 0 else
                   f"gravity {_g(abs(arm['gravity']))} m/s² along {'-' if arm['gravity'] > 0 else '+'}y (vertical "
                   f"plane{', pointing up: the file gives a negative gravity' if arm['gravity'] < 0 else ''})")
                + "; joints "
                f"{', '.join(arm['joints'])}.")
    src = arm["file"] or f"example-robot-data {arm['robot']}"
    locked = arm.get("locked_joints") or {}
    held = (f"; locked (held and removed, deg or m): {', '.join(f'{j} at {_g(v)}' for j, v in locked.items())}"
            if locked else "")
    return (f"- **Arm**: URDF {src}, tip frame `{arm['tip_frame']}`, task {arm['task']} "
            f"({arm['task_dim']} rows), gravity {arm['gravity']} m/s²; joints {', '.join(arm['joints'])}{held}.")


def _actuator_asked(a: dict) -> str:
    """One actuator as the study file defines it: the joints it spans, or its path, table column or muscle."""
    name = f"`{a['name']}`"
    if a.get("joints"):
        return f"{name} spans " + " + ".join(f"{_g(c)}·{j}" for j, c in a["joints"].items())
    if a.get("line"):
        return f"{name} a line {a['line']['origin']['body']} → {a['line']['insertion']['body']}"
    if a.get("via_points"):
        return f"{name} a path " + " → ".join(str(p["body"]) for p in a["via_points"])
    ref = a.get("table") or a.get("osim") or {}
    column = ref.get("column") or ref.get("muscle")
    what = ("column" if a.get("table") else "muscle") + (f" `{column}`" if column and column != a["name"] else "")
    return f"{name} ({what} of {Path(str(ref.get('file'))).name})"


def _asked(doc: dict) -> list[str]:
    """The section "What was asked": arm, actuators, postures, measures and design problems."""
    definition = doc["study"]["definition"]
    L = ["## What was asked", "", _arm_text(doc["arm"])]
    L.append("- **Actuators**: " + "; ".join(_actuator_asked(a) for a in definition["actuators"]) + ".")
    L.append(f"- **Postures**: {doc['postures']['count']} in all: " + "; ".join(_postures_text_doc(doc)) + ".")
    if doc["postures"].get("skipped"):
        L.append(f"- **Singular postures skipped** (`evaluate.singular: skip`): {_skipped_text(doc['postures'])}; "
                 "every number below is over the other postures.")
    ev = definition["evaluate"]
    pm = f", payload {_g(ev['payload_mass'])} kg (IME)" if ev.get("payload_mass") else ""
    L.append(f"- **Measures**: {', '.join(ev['measures'])}{pm}; capability as "
             f"{' and '.join(ev['representations'])}"
             + (f"; under gravity the {' and '.join(m for m in ev['measures'] if m in ('DME', 'IME'))} w_m and w_r "
                "are measured about free fall (the tip acceleration with no actuator torque), not from rest: for what "
                "the arm can do at rest, read the MFE" if about_drift(doc, "DME", "w_m")
                and any(m in ("DME", "IME") for m in ev["measures"]) else "") + ".")
    if doc["problems"]:
        L.append("- **Design problems**: " + "; ".join(_problem_asked(p) for p in doc["problems"]) + ".")
    L.append("")
    return L


def _problem_asked(p: dict) -> str:
    """One design problem in the section "What was asked"."""
    if p["kind"] == "sizing":
        res = p["result"] if isinstance(p.get("result"), dict) else {}
        reqs = ", ".join(f"`{r['name']}`" for r in res.get("requirements", []))
        return (f"`{p['name']}` (sizing: the cheapest limits of {', '.join(f'`{c}`' for c in p['candidates'])} "
                f"that meet {reqs or 'the requirements'})")
    return (f"`{p['name']}` ({p['kind']}: maximise {' vs '.join(p['objectives'])}"
            + (f", total output {_g(p['budget'])}" if p["budget"] is not None else "") + ")")


def _indices_tables(doc: dict) -> list[str]:
    """The section "Indices": one table of means and ratios per measure and representation."""
    ev = doc["study"]["definition"]["evaluate"]
    falls = any(about_drift(doc, m, "w_m") for m in ev["measures"])  # some table is about free fall
    L = ["## Indices", "",
         f"Mean over the {doc['postures']['count']} postures of w_v (volume over the unit ball's, eq. 19: the "
         f"product of the semi-axes; the exact set's area over pi, volume over 4 pi/3), w_m (smallest semi-axis, "
         f"eq. 20; for the exact set, the radius of the largest ball about zero output inside it"
         f"{', or about free fall where a table says so' if falls else ''}) and w_r (isotropy, eq. 21); × is the "
         f"ratio to the baseline "
         f"`{doc['baseline']}`'s mean.", ""]
    for measure in ev["measures"]:
        for rep in ev["representations"]:
            k = int(doc["arm"]["task_dim"])
            head = " | ".join(f"{w}{f' [{u}]' if (u := index_unit(measure, w, k)) else ''} | ×" for w in INDEX_NAMES)
            about = " (w_m and w_r about free fall)" if about_drift(doc, measure, "w_m") else ""
            L += [f"**{measure}, {rep}**{about}", "", f"| design | {head} |", "|---|---|---|---|---|---|---|"]
            missing = []
            for d in doc["designs"]:
                e = doc["indices"][d["name"]][measure][rep]
                if "unavailable" in e:
                    missing.append(f"`{d['name']}`: {e['unavailable']}")
                    L.append(f"| {d['name']} | " + " | ".join(["n/a"] * 6) + " |")
                    continue
                cells = []
                for w in INDEX_NAMES:
                    cells += [_g(e[w]["mean"]), _g(e[w].get("ratio"), 3)]
                L.append(f"| {d['name']} | " + " | ".join(cells) + " |")
            L.append("")
            if missing:
                L += ["Not available: " + "; ".join(missing) + ".", ""]
    return L


def _designs_table(doc: dict) -> list[str]:
    L = ["## Designs", "",
         "Limits with their share of the design's total output (the sum of the half-ranges, the paper's budget"
         + ("; per unit where a design has forces [N] and torques [N m] both" if _unit(doc) == "N or N m" else "")
         + "), and the alignment (which joints each actuator drives, with its coefficient).", "",
         f"| design | c_comp | total output [{_unit(doc)}] | limits [{_unit(doc)}] (share of total) | alignment |",
         "|---|---|---|---|---|"]
    for d in doc["designs"]:
        mark = " (baseline)" if d["baseline"] else (" (optimum)" if d["kind"] == "optimum" else "")
        lim = ", ".join(f"{a['name']} {_limit_text(a)}" for a in d["actuators"])
        totals = unit_totals({a["name"]: a["half_range"] for a in d["actuators"]},
                             {a["name"]: a["unit"] for a in d["actuators"] if "unit" in a}, d["limit_unit"])
        total = _g(d["total_output"]) if len(totals) == 1 else " + ".join(f"{_g(t)} {u}" for u, t in totals.items())
        L.append(f"| {d['name']}{mark} | {_g(d['c_comp'])} | {total} | {lim} | {_alignment_text(d)} |")
    L.append("")
    return L


def _postures_text_doc(doc: dict) -> list[str]:
    out = []
    definition = doc["study"]["definition"]
    for spec, s in zip(definition["postures"], doc["postures"]["sets"]):
        n = s["count"]
        t = spec["type"]
        if t == "sweep":
            fixed = ", ".join(f"{j} = {_g(v)}" for j, v in spec["fixed"].items())
            out.append(f"{spec['sweep']['joint']} swept from {_g(spec['sweep']['start'])} to "
                       f"{_g(spec['sweep']['stop'])} deg ({n})" + (f" with {fixed} deg" if fixed else ""))
        elif t == "grid":
            out.append(f"grid over {', '.join(spec['axes'])} ({n})")
        elif t == "list":
            out.append(f"{n} listed postures")
        elif t == "random":
            out.append(f"{n} random postures")
        else:
            out.append(f"{n} task-space points by inverse kinematics")
    return out


def _skipped_text(doc: dict) -> str:
    """``#i (30, 0 deg), ...`` of ``doc["skipped"]`` (or of a problem's ``skipped_postures``)."""
    items = doc.get("skipped", doc.get("skipped_postures")) or []
    return ", ".join(f"#{s['index']} ({', '.join(_g(v) for v in s['q_deg'])} deg)" for s in items)


def _point_certificate(c) -> str:
    """A Pareto point's certificate in its table cell: a note shared by every point (why the front is not certified)
    is said once, in the recommendation, not in every row."""
    if isinstance(c, dict) and c.get("kind") == "local" and c.get("note") and not c.get("starts"):
        return "not certified (see the recommendation)"
    return _certificate_text(c)


def _certificate_text(c) -> str:
    if not isinstance(c, dict):
        return "-"
    if c.get("kind") == "global":
        how = c["note"] if c.get("note") else "convex"
        return f"global optimum ({how}; optimality gap {_g(c.get('duality_gap'), 2)})"
    if c.get("kind") == "local":
        return local_certificate_text(c, failed=True)
    return str(c.get("kind"))


def _split_text(d: dict) -> str:
    return ", ".join(f"{a['name']} {_limit_text(a)}" for a in d["actuators"])


def _result_rows(res: dict, unit: str, conventional: bool = True) -> list[str]:
    """The result table of a design problem; ``conventional`` False leaves out the comparison with the automatic
    conventional arm (one torque actuator per joint, the same total), which has no meaning beside forces (muscles,
    tendons)."""
    u = f" [{unit}]" if unit else ""
    if not conventional:
        return [
            f"| value{u} | start value{u} | × start | solver | status | iterations | certificate |",
            "|---|---|---|---|---|---|---|",
            f"| {_g(res.get('value'), 6)} | {_g(res.get('start_value'), 6)} | "
            f"{_g(res.get('improvement_over_start'), 4)} | {res.get('solver', '-')} | {res.get('status', '-')} | "
            f"{res.get('iterations', '-')} | {_certificate_text(res.get('certificate'))} |",
            "",
            "No comparison with a conventional arm (one joint-torque actuator per joint of the same total): forces "
            "[N] (muscles, tendons) and joint torques [N m] have no common total.",
        ]
    return [
        f"| value{u} | start value{u} | × start | equal-split value{u} | × equal split | solver | status | "
        "iterations | certificate |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {_g(res.get('value'), 6)} | {_g(res.get('start_value'), 6)} | {_g(res.get('improvement_over_start'), 4)} "
        f"| {_g(res.get('conventional_value'), 6)} | {_g(res.get('improvement_over_conventional'), 4)} | "
        f"{res.get('solver', '-')} | {res.get('status', '-')} | {res.get('iterations', '-')} | "
        f"{_certificate_text(res.get('certificate'))} |",
        "",
        CONVENTIONAL_NOTE,
    ]


#: What "× equal split" of a result table is measured against.
CONVENTIONAL_NOTE = ("× equal split: against the equal-split conventional arm, one joint-torque actuator per joint "
                     "with the problem's total output split equally between the joints (the paper's reference, not "
                     "optimised; not a design of the study's own).")


def _problem_section(doc: dict, p: dict) -> list[str]:
    L = [f"### {p['name']} ({p['kind']})", ""]
    if p["kind"] == "sizing":
        return L + _sizing_section(doc, p)
    L.append(f"Maximise {' and '.join(p['objectives'])}" +
             (f", starting from `{p['start']}`" if p["kind"] != "topologies" else "") +
             (f", total output {_g(p['budget'])}" if p["budget"] is not None else "") +
             f"; solver {p['solver']}, {p['starts']} starts, seed {p['seed']}" +
             "".join(f", {k} {_g(v)}" for k, v in sorted((p.get("solver_options") or {}).items())) + ".")
    L.append("")
    if p.get("skipped_postures"):
        L.append(f"Singular postures skipped in this problem (`singular: skip`): {_skipped_text(p)}.")
        L.append("")
    designs = {d["name"]: d for d in doc["designs"]}
    res = p["result"] if isinstance(p["result"], dict) else {}
    if p.get("error"):
        return L + [f"**Failed**: {p['error']}", "", f"What to try: {p.get('hint')}.", ""]
    if p["kind"] == "optimize":
        d = designs[p["optimum"][0]]
        L.append(f"Optimum `{d['name']}`: {_split_text(d)}; alignment {_alignment_text(d)}.")
        L.append("")
        measure, _, index, _ = p["objectives"][0].split()[:4]
        L += _result_rows(res, index_unit(measure, index, int(doc["arm"]["task_dim"])),
                          conventional=_unit(doc) == "N m")
    elif p["kind"] == "topologies":
        torques = _unit(doc) == "N m"  # beside forces [N] (muscles, tendons) a joint-torque arm means nothing
        L.append("| rank | topology | optimal split | value |" + (" × equal split |" if torques else "") +
                 " certificate |")
        L.append("|---|---|---|---|" + ("---|" if torques else "") + "---|")
        by_name = dict(zip(p["candidates"], res.get("results", [])))
        for k, name in enumerate(res.get("ranking", []), 1):
            r = by_name[name]
            d = designs.get(f"optimum_{p['name']}_{name}")
            L.append(f"| {k} | {name} | {_split_text(d) if d else '-'} | {_g(r.get('value'), 6)} | " +
                     (f"{_g(r.get('improvement_over_conventional'), 4)} | " if torques else "") +
                     f"{_certificate_text(r.get('certificate'))} |")
        L += ["", (CONVENTIONAL_NOTE + " " if torques else "") + "Each topology is ranked at its own optimal split "
              "on the same budget and bounds."]
    elif p["kind"] == "pareto":
        L += _pareto_table(doc, p)
    L.append("")
    return L


def _sizing_section(doc: dict, p: dict) -> list[str]:
    """The candidates of a sizing problem, cheapest first: limits, speed limits, total output, cost, ratio to the
    cheapest, certificate; then the requirements."""
    if p.get("error"):
        return [f"**Failed**: {p['error']}", "", f"What to try: {p.get('hint')}.", ""]
    res = p["result"] if isinstance(p["result"], dict) else {}
    unit = res.get("cost_unit", "N m")
    by_name = {c["name"]: c for c in res.get("candidates", [])}
    L = ["Each candidate's least-cost limits that meet every requirement (a convex program over the limits and the "
         "actuator forces of every posture and sample).", "",
         "| rank | candidate | limits | total output (sum of peak limits) | "
         f"cost [{unit}] | × cheapest | binding | certificate |",
         "|---|---|---|---|---|---|---|---|"]
    for k, name in enumerate(res.get("ranking", []), 1):
        c = by_name[name]
        totals = unit_totals(c["limits"], c.get("units") or {}, c.get("limit_unit", "N m"))
        L.append(f"| {k} | {name} | {sizing_limits_text(c)} | "
                 + " + ".join(f"{_g(t, 6)} {u}" for u, t in totals.items()) + f" | {_g(c['cost'], 6)} | "
                 f"{_g(res['ratios'].get(name), 4)} | {c.get('binding_count', 0)} | "
                 f"{_certificate_text(c.get('certificate'))} |")
    for name, c in by_name.items():
        if "infeasible" in c:
            L.append(f"| - | {name} | cannot meet the requirements: {c['infeasible']} | - | - | - | - | - |")
    L += ["", "Requirements:", ""]
    for r in res.get("requirements", []):
        L.append(f"- `{r['name']}` (`{r['key']}`): " + (
            f"{r['measure']}, {r['count']} postures, required set of {len(r['vertices'])} vertices [{r['unit']}]"
            + (f", holding a payload of {_g(r['payload_mass'])} kg (the evaluated {r['measure']} sets of this report "
               "are without it)" if r.get("payload_mass") and r["measure"] == "MFE" else
               f", payload {_g(r['payload_mass'])} kg" if r.get("payload_mass") else "")
            if r["kind"] == "task_set" else
            f"trajectory of {r['count']} samples" + (f" over {_g(r['duration'])} s" if r.get("duration") else "")
            + ((f", through {len(r['waypoints_q_deg'])} tip waypoints on straight lines (a minimum-jerk reach in "
                "task space)" if r.get("path") == "straight" else
                f", through {len(r['waypoints_q_deg'])} tip waypoints solved by inverse kinematics and minimum-jerk "
                "in joint angles between them (so the tip's path between waypoints is curved, not the straight hand "
                "path of a minimum-jerk reach in task space: path: straight)") if r.get("waypoints_q_deg") else "")
            + (f", payload {_g(r['payload_mass'])} kg" if r.get("payload_mass") else "")
            + (f", RMS ratio {_g(r['rms_ratio'])}" if r.get("rms_ratio") is not None else "")
            + (", speeds sized" if r.get("speed") else "")) + ".")
    return L + [""]


def _point_split_text(act: dict, shares: list[float], units: dict | None = None) -> str:
    """The limits of a front point's actuation as the designs table writes them (±u, a box [l, u], or removed where
    the optimiser's limit is a numerical zero), each with its share (:func:`~.recommend.point_shares`) and, where
    ``units`` gives forces beside torques, its unit."""
    parts = []
    for name, lower, upper, gone, f in zip(act["names"], act["lower"], act["upper"], removed_mask(act["half_range"]),
                                           shares):
        parts.append(f"{name} " + _limit_text({"lower": 0.0 if gone else lower, "upper": 0.0 if gone else upper,
                                               "share": f, **({"unit": units[name]} if units and name in units
                                                              else {})}))
    return ", ".join(parts)


def _pareto_table(doc: dict, p: dict) -> list[str]:
    """One row per solved front point: both objectives with units, the limits, the moment arms of the multi-joint
    actuators and the design variables on a bound; then the points that did not solve, with the solver's reason."""
    task, joints = int(doc["arm"]["task_dim"]), list(doc["arm"]["joints"])
    heads = []
    for label in p["objectives"]:
        measure, _, index, _ = label.split()[:4]
        unit = index_unit(measure, index, task)
        heads.append(f"{label}{f' [{unit}]' if unit else ''}{about_drift(doc, measure, index)}")
    L = [f"| point | {heads[0]} | {heads[1]} | limits [{_unit(doc)}] (share of total) | moment arms | on a bound "
         "| certificate |", "|---|---|---|---|---|---|---|"]
    for q in pareto_points(p):
        act = q["actuation"]
        split = _point_split_text(act, point_shares(doc, p, act), actuator_units(doc))
        bound = at_bounds_text(q["at_bounds"], dict(zip(act["names"], act.get("lower") or [])),
                               limit_units(doc, act["names"]), removed=True)
        L.append(f"| {q['number']} | {_g(q['a'], 6)} | {_g(q['b'], 6)} | {split} | "
                 f"{actuation_moment_arms(act, joints) or '-'} | {bound or '-'} | "
                 f"{_point_certificate(q['certificate'])} |")
    failed = failed_points(p)
    if failed:
        L += ["", f"{len(failed)} point(s) did not solve (the front keeps the others):", ""]
        L += [f"- point {int(f.get('index', -1)) + 1} (bound {_g(f.get('epsilon'), 6)}): {f.get('reason')}; what "
              f"to try: {f.get('hint')}" for f in failed]
    return L


# ----------------------------------------------------------------------------------------------------------------
def render(run: StudyRun, *, figures: bool = True) -> StudyOutputs:
    """Every output file of a run as bytes, and the run metadata."""
    files = render_figures(run) if figures else {}
    fig_paths = sorted(p for p in files)
    doc = finite_document(results_document(run, fig_paths))
    files["results.json"] = dumps(doc).encode()
    files["report.md"] = render_report(doc, fig_paths).encode()
    files["indices.csv"] = render_csv(run).encode()
    rs = run.study
    meta = {"study": rs.name, "content_hash": rs.content_hash, "timings_s": dict(run.timings),
            "failed_problems": [{"problem": o.name, "error": o.error, "hint": o.hint} for o in run.outcomes
                                if o.failed],
            "volatile": {o.name: to_plain({k: getattr(o.result, k) for k in VOLATILE_FIELDS
                                           if hasattr(o.result, k)}) for o in run.outcomes}}
    return StudyOutputs(rs.name, rs.content_hash, files, meta)
