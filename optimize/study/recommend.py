r"""The "Recommendation" section of a report: per design problem, the design to build and what it is worth.

Written from the results document alone (``results.json``), like the rest of the report. For each problem:

* **optimize**: the optimum as built (limits with units, removed and nearly vanished actuators, the moment arms of
  the multi-joint actuators), its value, its gain over the start design, over the baseline as given and over the
  *fair* reference (the baseline's actuators optimised for the same objective on the same budget and bounds), the
  postures that bind a worst-case objective, what it loses on the other evaluated measures. A nearly vanished
  actuator that alone drives a joint stays (leaving it out leaves the joint without torque); an optimum of value 0
  is not a design to build (the objective chooses none); where the optimum cannot hold the arm, the budget is
  named only where larger limits can hold it, else the moment arms (the routing);
* **topologies**: the best topology with its split and its margin over the next; where it beats a topology with
  fewer actuators by only a small gain (:data:`NO_GAIN` to :data:`SMALL_GAIN`, the rule of an optimum against its
  fair reference), the headline and a "Small gain" line say that building the simpler one costs only that much;
  where every topology scores 0 none is ranked (a ratio 0 / 0 is no ranking);
* **sizing**: the cheapest candidate, its limits, what binds (or that nothing does: the limit bounds set every
  limit) and the prices of its requirements;
* **pareto**: the front's two ends and its balanced point (the largest :math:`\min_i \hat f_i`, with
  :math:`\hat f_i` each objective scaled to [0, 1] over the front), with their moment arms;
* a failed problem: its error and what to try.

Then, for every measure evaluated both as the ellipsoid and as the exact set, a warning where the two rank the designs
differently (and why the exact set is the one to trust).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from manipulability import vocabulary
from manipulability.holding import HOLD_RTOL, cone_residuals
from manipulability.vocabulary import DIMENSIONLESS, INDICES, LIMIT_UNIT, MEASURES
from optimize.sizing.result import PRICE_RTOL, SIZED_TO_ZERO_SHARE

__all__ = ["recommendation", "index_unit", "actuation_moment_arms", "at_bounds_text", "pareto_points", "failed_points",
           "sizing_limits_text", "binding_text", "NEARLY_VANISHED_SHARE", "RANKING_RTOL", "removed_mask", "share_basis",
           "certificate_word", "uncertified_text"]

#: Limits below this share of the total output are an optimiser's zero: the actuator has vanished (the share below
#: which sizing calls an actuator sized to zero, one value for both).
VANISHED_SHARE = SIZED_TO_ZERO_SHARE
#: An actuator below this share of its design's total output is flagged as nearly vanished (worth re-optimising
#: without it: one actuator fewer to build).
NEARLY_VANISHED_SHARE = 0.02
#: Two designs whose means differ by less than this relative amount tie (their order does not count as a ranking).
RANKING_RTOL = 0.01
#: An optimum within this fraction above the fair reference gains too little to call its extra actuators worth it
#: without a word: the recommendation says so.
SMALL_GAIN = 0.05
#: A gain over the fair reference below this is none at all ("no gain"), as is a loss within RANKING_RTOL.
NO_GAIN = 1e-3
#: A design loses on a measure where its mean is below this ratio to the baseline's.
LOSS_RATIO = 0.95


def removed_mask(half_ranges) -> list[bool]:
    """Which actuators of a design the optimiser removed: a half-range at most :data:`VANISHED_SHARE` of the sum of
    the half-ranges is an optimiser's zero (the rule of the report's "removed", for its tables and figures)."""
    values = [float(r) for r in half_ranges]
    floor = VANISHED_SHARE * max(sum(values), 1e-300)
    return [r <= floor for r in values]


def share_basis(d: dict) -> str:
    """What the ``share`` of each actuator of design document ``d`` is of: ``"budget"`` (the weighted budget, where
    the design has ``budget_weights``), ``"unit"`` (the total in each actuator's own unit, where forces [N] are
    beside torques [N m]) or ``"total"`` (the total output)."""
    if d.get("budget_weights"):
        return "budget"
    return "unit" if len({a.get("unit") for a in d["actuators"]} - {None}) > 1 else "total"


_TRUST = ("trust the exact set: it holds every output the actuator limits allow, while the ellipsoid of eq. (18) "
          "distributes the torques by the pseudo-inverse (and is scaled by c_comp), so with more actuators than joints "
          "it leaves out part of the set or reaches outside it")

def index_unit(measure: str, index: str, task_dim: int) -> str:
    """The unit of an index as the report writes it (:func:`manipulability.vocabulary.index_unit`; ``""`` for the
    dimensionless w_r and for what is not an index of a measure)."""
    if measure not in MEASURES or index not in INDICES:
        return ""
    unit = vocabulary.index_unit(measure, index, task_dim)
    return "" if unit == DIMENSIONLESS else unit


def _num(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{float(x):.{digits}g}"


def _with_unit(x: Any, unit: str, digits: int = 4) -> str:
    text = _num(x, digits)
    return f"{text} {unit}" if unit and text != "n/a" else text


def _times(x: Any) -> str:
    """``1.54×``; a ratio within 1 % of 1 keeps a fourth digit, so that 1.002× is not printed as 1×."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{float(x):.4g}×" if abs(float(x) - 1.0) < 0.01 else f"{float(x):.3g}×"


def _objective_parts(label: str) -> tuple[str, str, str, str]:
    """(measure, representation, index, aggregate) of an objective label ``MFE polytope w_m min``."""
    parts = label.split()
    if len(parts) < 4:
        return "", "", "", ""
    return parts[0], parts[1], parts[2], parts[3]


def _limits_text(d: dict, unit: str) -> tuple[str, list[str], list[str]]:
    """(kept limits, removed actuators, nearly vanished actuators) of a design document."""
    kept, removed, small = [], [], []
    of = " of the budget" if share_basis(d) == "budget" else ""  # weighted shares: of what the budget counts
    for a in d["actuators"]:
        if a["half_range"] <= 0:
            removed.append(a["name"])
            continue
        kept.append(f"{a['name']} {_limit_text(a, unit)} ({100 * a['share']:.1f} %{of})")
        if a["share"] < NEARLY_VANISHED_SHARE:
            small.append(f"{a['name']} ({100 * a['share']:.1f} %)")
    return ", ".join(kept), removed, small


def _limit_text(a: dict, unit: str) -> str:
    """``±0.06025 N m`` or ``[0, 60] N`` of an actuator document (its own unit where forces are beside torques)."""
    lim = f"±{_num(a['upper'])}" if a["lower"] == -a["upper"] else f"[{_num(a['lower'])}, {_num(a['upper'])}]"
    return f"{lim} {a.get('unit', unit)}"


def _sole_drivers(d: dict, faint: set[str]) -> dict[str, list[str]]:
    """The joints that only nearly vanished actuators (``faint``) drive among the actuators design document ``d``
    builds (a half-range above 0), joint -> those actuators: leaving them out leaves the joint with no actuator, so
    they are not to be dropped, however small."""
    built = [a for a in d["actuators"] if a["half_range"] > 0]
    out: dict[str, list[str]] = {}
    for joint in dict.fromkeys(j for a in built for j, c in a["joints"].items() if c != 0):
        drivers = [a["name"] for a in built if a["joints"].get(joint, 0) != 0]
        if drivers and set(drivers) <= faint:
            out[joint] = drivers
    return out


def _sole_text(d: dict, unit: str, sole: dict[str, list[str]], gravity: bool) -> str:
    """The line of :func:`_sole_drivers`: each such actuator stays, and what its small limit means."""
    parts = []
    for joint, names in sole.items():
        who = ", ".join(names)
        parts.append(f"{who} {'is the only actuator' if len(names) == 1 else 'are the only actuators'} of joint "
                     f"{joint}, so {'it stays' if len(names) == 1 else 'they stay (at least one of them)'}")
    by_name = {a["name"]: a for a in d["actuators"]}
    names = list(dict.fromkeys(n for v in sole.values() for n in v))
    one = len(names) == 1
    limits = ", ".join(("" if one else f"{n} ") + f"{_limit_text(by_name[n], unit)} ({100 * by_name[n]['share']:.1f} %)"
                       for n in names)
    return (f"- **Small but needed**: {'; '.join(parts)}: without {'it' if one else 'them'} the joint has no "
            f"actuator. {'Its' if one else 'Their'} small limit{'' if one else 's'}, {limits}, "
            f"{'is' if one else 'are'} what the objective"
            + (", and holding the arm against gravity," if gravity else "")
            + " needs at the sampled postures; postures not sampled may need more (sample the joint's range, or "
              "give the limit a lower bound).")


def _design_lines(d: dict, unit: str, label: str = "Limits", without: dict[str, Any] | None = None,
                  gravity: bool = False) -> list[str]:
    """The limits of design document ``d`` and what to do with its removed and nearly vanished actuators.

    ``without``: the designs compared further down, their words -> the names of the actuators each builds (a fair
    reference, a topology); where one of them is ``d`` without its nearly vanished actuators, the advice points to
    that comparison instead of asking for one. A nearly vanished actuator that is the only one of a joint
    (:func:`_sole_drivers`) is never advised away: it stays, and its line says why its limit is small (``gravity``:
    the arm has gravity, so the limit also holds it)."""
    limits, removed, small = _limits_text(d, unit)
    L = [f"- {label}: {limits}."]
    if d.get("total_outputs_by_unit") and not d.get("budget_weights"):  # the split trades N for N m one to one
        L.append("- **Its budget adds forces [N] and torques [N m] one to one** (no budget_weights): the split "
                 "trades 1 N of a cable or muscle for 1 N m of a motor; give budget_weights (e.g. a cable's moment "
                 "arm [m] as its weight, so that its force counts as the torque it gives) for a split that means "
                 "something.")
    if removed:
        L.append(f"- Removed by the optimiser (zero limit): {', '.join(removed)}: build the design without them.")
    faint = {a["name"] for a in d["actuators"] if 0 < a["half_range"] and a["share"] < NEARLY_VANISHED_SHARE}
    sole = _sole_drivers(d, faint) if small else {}
    needed = {n for v in sole.values() for n in v}
    small = [text for text, a in zip(small, [a for a in d["actuators"] if a["name"] in faint])
             if a["name"] not in needed]
    if sole:
        L.append(_sole_text(d, unit, sole, gravity))
    if small:
        what = {"budget": "the weighted budget", "unit": "the total in its unit",
                "total": "the total output"}[share_basis(d)]
        rest = {a["name"] for a in d["actuators"]} - set(removed) - (faint - needed)
        compared = next((name for name, acts in (without or {}).items() if set(acts) == rest), None)
        advice = (f"{compared}, below, is the design without {'them' if len(small) > 1 else 'it'}: compare there"
                  if compared else "consider a design without them (an optimize problem whose start design leaves "
                  "them out) and compare")
        L.append(f"- Nearly vanished (below {100 * NEARLY_VANISHED_SHARE:g} % of {what}): "
                 f"{', '.join(small)}; {advice}.")
    if d.get("posture_dependent"):  # the muscles' geometry, not a design choice: over the postures in results.json
        L.append("- Moment arms: A(q) of each actuator's path at every posture (their range over the postures is in "
                 "results.json).")
        return L
    arms = _coefficients_text([(a["name"], a["half_range"], list(a["joints"].items())) for a in d["actuators"]])
    if arms:
        L.append(f"- Moment arms of the multi-joint actuators: {arms}.")
    return L


def _mean(doc: dict, design: str, measure: str, rep: str, index: str) -> float | None:
    e = doc["indices"].get(design, {}).get(measure, {}).get(rep, {})
    return e.get(index, {}).get("mean") if "unavailable" not in e else None


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not b or not math.isfinite(a) or not math.isfinite(b):
        return None
    return a / b


def _losses(doc: dict, design: str) -> dict[str, list[str]]:
    """Per representation, the evaluated measures and indices on which ``design`` falls below the baseline."""
    ev = doc["study"]["definition"]["evaluate"]
    base = doc["baseline"]
    out: dict[str, list[str]] = {}
    for rep in ev["representations"]:
        out[rep] = []
        for measure in ev["measures"]:
            for index in ("w_v", "w_m", "w_r"):
                r = _ratio(_mean(doc, design, measure, rep, index), _mean(doc, base, measure, rep, index))
                if r is not None and r < LOSS_RATIO:
                    out[rep].append(f"{measure} {index} {_times(r)}")
    return out


def _losses_line(doc: dict, design: str) -> str:
    """What ``design`` loses against the baseline, by the exact set first (the one to trust)."""
    base = doc["baseline"]
    by = _losses(doc, design)
    names = {"polytope": "by the exact set", "ellipsoid": "by the ellipsoid"}
    parts = [f"{names[rep]}: {', '.join(v) if v else 'nothing'}" for rep, v in
             sorted(by.items(), key=lambda kv: kv[0] != "polytope")]
    if not any(by.values()):
        return (f"- Loses nothing against the baseline `{base}` on the evaluated measures (each mean at least "
                f"{LOSS_RATIO:g}× the baseline's).")
    return f"- Loses against the baseline `{base}` (means below {LOSS_RATIO:g}× its): " + "; ".join(parts) + "."


def _exact_check(doc: dict, design: str, measure: str, rep: str, index: str) -> list[str]:
    """A warning when an ellipsoid objective's verdict against the baseline flips by the exact set."""
    ev = doc["study"]["definition"]["evaluate"]
    if rep != "ellipsoid" or "polytope" not in ev["representations"] or measure not in ev["measures"]:
        return []
    base = doc["baseline"]
    by = {r: _ratio(_mean(doc, design, measure, r, index), _mean(doc, base, measure, r, index))
          for r in ("ellipsoid", "polytope")}
    if by["ellipsoid"] is None or by["polytope"] is None or (by["ellipsoid"] - 1) * (by["polytope"] - 1) >= 0:
        return []
    return [f"- **Check before building**: by the exact set this optimum's {measure} {index} is "
            f"{_times(by['polytope'])} the baseline `{base}`'s, by the ellipsoid {_times(by['ellipsoid'])}; the "
            f"verdict above rests on the ellipsoid: solve the problem again with representation: polytope and "
            f"{_TRUST}."]


def _certificate(c: Any) -> str:
    if not isinstance(c, dict):
        return ""
    if c.get("kind") == "global":
        return "certified global optimum" + (f" ({c['note']})" if c.get("note") else "")
    if c.get("kind") == "local":
        return local_certificate_text(c)
    return str(c.get("kind", ""))


def certificate_word(c: Any) -> str:
    """How sure a certificate document is, in one word as the report says it: ``"global"`` (a certified global
    optimum), ``"local"`` (a best local optimum of IPOPT's starts), ``"not certified"`` (no starts, a note: a search
    that could not certify, "best found, not certified"), or ``""`` where there is none."""
    if not isinstance(c, dict) or not c.get("kind"):
        return ""
    if c["kind"] == "local" and c.get("note") and not c.get("starts"):
        return "not certified"
    return str(c["kind"])


def uncertified_text(c: Any, value: Any) -> str:
    """A plain sentence for a "best found, not certified" certificate document (:func:`certificate_word`), or ``""``:
    that a better design may exist and, where the certificate gives the gap to the search's upper bound as data
    (``duality_gap``, the bound minus ``value``), by how many percent at most a design of the space beats it."""
    if certificate_word(c) != "not certified":
        return ""
    gap = c.get("duality_gap")
    if isinstance(gap, (int, float)) and math.isfinite(gap) and isinstance(value, (int, float)) and value > 0:
        return (f"no design of the space is more than {_num(100 * max(gap, 0.0) / value, 3)} % better than this one "
                "(the search's upper bound), but it is not proven the best")
    return ("a better design may exist: the optimiser could not prove this one the best (where the note names a bound "
            "the search left open, no design of this problem exceeds that bound)")


def local_certificate_text(c: dict, *, failed: bool = False) -> str:
    """A local certificate document in words: IPOPT's starts (``failed``: and how many failed), its note where it has
    one; a certificate of no starts with a note (a search that could not certify) is "best found, not certified"."""
    note = c.get("note")
    if certificate_word(c) == "not certified":
        return f"best found, not certified ({note})"
    n_failed = len(c.get("failed_starts") or []) if failed else 0
    extra = f", {n_failed} start{'s' if n_failed > 1 else ''} failed" if n_failed else ""
    return (f"best local optimum ({c.get('starts_at_best')} of {c.get('starts')} starts reached it{extra}"
            + (f"; {note})" if note else ")"))


def _gain(value: Any, other: Any, what: str, unit: str, why: str | None = None) -> str:
    """``1.2× the start design `x` (3.4 N)``, or why there is no ratio (the other value is 0 or not available)."""
    ratio = _ratio(value, other)
    if ratio is not None:
        return f"{_times(ratio)} {what} ({_with_unit(other, unit)})"
    if other is None:
        return f"no ratio to {what}" + (f" (not available: {why})" if why else "")
    return f"no ratio to {what}, whose value is {_with_unit(other, unit)}"


def _bound_lines(p: dict, d: dict, designs: dict) -> tuple[list[str], list[tuple[str, float]]]:
    """The lines of an optimum ``d`` on a bound of its design space and geared up over its start design, and the
    geared actuators (:func:`geared_up`)."""
    res = p["result"] if isinstance(p["result"], dict) else {}
    free = _free_actuators(p, d)  # a limit free at no loss is not held by its bound, whatever the bound
    held = [b for b in res.get("at_bounds") or [] if not (b.get("variable") == "limit" and b.get("actuator") in free)]
    bound = at_bounds_text(held, {a["name"]: a["lower"] for a in d["actuators"]},
                           {a["name"]: a.get("unit", d.get("limit_unit", LIMIT_UNIT)) for a in d["actuators"]})
    geared = geared_up({"alignment": d.get("alignment"), "names": [a["name"] for a in d["actuators"]],
                        "half_range": [a["half_range"] for a in d["actuators"]]}, designs.get(p.get("start")))
    L = []
    if bound:
        names = {n for n, _ in geared}
        shown = [b for b in held if not _removed_at_zero(b)]
        gearing = [b.get("variable") != "limit" and b.get("actuator") in names for b in shown]
        fixed = all(b.get("side") == "fixed" for b in shown)
        why = ("giving it bounds (limit.bounds or the problem's limit_bounds) may pay" if fixed else
               "widening that bound may pay" if not any(gearing) else
               f"widening {'it' if len(shown) == 1 else 'them'} would add more of the unpaid gearing below"
               if all(gearing) else "widening a limit's bound may pay, a geared coefficient's would add more of the "
               "unpaid gearing below")
        L.append(f"- **{'Held fixed' if fixed else 'On a bound'}**: {bound}; the design space, not the objective, "
                 f"stopped the optimum there: {why}.")
    if geared:
        L.append(f"- **Gearing the budget does not count**: {geared_text(geared, p['start'])}.")
    return L, geared


def _zero(value: Any) -> bool:
    """Whether an objective value is 0 or less: no design scores above 0 (a number, not a missing value)."""
    return isinstance(value, (int, float)) and math.isfinite(value) and value <= 0


def _optimize_headline(doc: dict, p: dict, d: dict, over: str, unit: str, fair: float | None) -> str:
    """The verdict of an optimize problem whose optimum is design document ``d``: what to build, or why nothing is
    to be built on the objective's word (a value of 0, postures the optimum cannot hold)."""
    res = p["result"] if isinstance(p["result"], dict) else {}
    ref = p.get("reference") or {}
    unheld = d.get("cannot_hold") or []
    zero = _zero(res.get("value"))
    head = f"**{p['objectives'][0]}** (problem `{p['name']}`)"
    if unheld and zero:
        return (f"{head}: **no design of this problem holds the arm at every posture.** The best {over} is 0 {unit}: "
                f"even the optimum `{d['name']}` cannot hold the arm against gravity at {_postures_text(doc, unheld)}. "
                f"{_hold_advice(doc, d, unheld)}; the split below is only the best of designs that each fail "
                "somewhere, not a design to build.")
    if fair is not None and fair < 1 - RANKING_RTOL:
        return (f"{head}: build the baseline `{ref['design']}`'s actuators with the fair reference's limits (below): "
                f"this problem's optimum `{d['name']}` reaches only {_times(fair)} of its value, so the extra "
                "actuators do not pay by this objective.")
    if zero:
        return _zero_value_text(doc, p, d, over, unit)
    if unheld:  # the objective does not see it (a support, an acceleration): the verdict must
        return (f"{head}: `{d['name']}` is the best by this objective, but **it cannot hold the arm against gravity** "
                f"at {_postures_text(doc, unheld)}: build it only if those postures need not be held"
                + (", else add an objective or a requirement that holds them." if _never_held(doc, d, unheld) == []
                   else ". " + _hold_advice(doc, d, unheld, "add an objective or a requirement that holds them") + "."))
    if fair is not None and _small_gain(fair) and _extra_actuators(d, ref.get("actuators") or {}):
        return (f"{head}: build `{d['name']}`, a small gain: {100 * (fair - 1):.1f} % over the fair reference, the "
                f"baseline `{ref['design']}`'s actuators with their own best split (below).")
    return f"{head}: build `{d['name']}`."


def _optimize_block(doc: dict, p: dict, designs: dict) -> list[str]:
    res = p["result"] if isinstance(p["result"], dict) else {}
    d = designs[p["optimum"][0]]
    measure, rep, index, aggregate = _objective_parts(p["objectives"][0])
    unit = index_unit(measure, index, int(doc["arm"]["task_dim"]))
    n = doc["postures"]["count"] - len(p.get("skipped_postures") or [])
    over = "worst case" if aggregate == "min" else aggregate
    ref = p.get("reference") or {}
    fair = _ratio(res.get("value"), ref.get("value"))
    L = [_optimize_headline(doc, p, d, over, unit, fair), ""]
    unheld = [] if _zero(res.get("value")) else d.get("cannot_hold") or []  # a headline of a 0 says the postures
    L += _design_lines(d, d.get("limit_unit", LIMIT_UNIT), f"Limits of `{d['name']}`",
                       {"the fair reference": ref["actuators"]} if "value" in ref else None, _has_gravity(doc))
    bound_lines, geared = _bound_lines(p, d, designs)
    L += bound_lines
    free_text = _free_ranges_text(p, d)
    unchecked = (p.get("optimal_ranges") or {}).get("unchecked")
    if unchecked:
        L.append(f"- Other optima: {unchecked}.")
    if free_text:
        L.append(f"- **Not the only optimum**: designs reach the same value (to 1e-6) with {free_text} (each range "
                 "on its own, the other limits adjusting on the budget): choose among them by cost, mass or size.")
    if unheld:
        L.append(_cannot_hold_line(doc, unheld))
    cert = _certificate(res.get("certificate"))
    about = about_drift(doc, measure, index)
    L.append(f"- Value: {_with_unit(res.get('value'), unit)} ({measure} {rep} {index}{about}, {over} over {n} postures)"
             + (f"; {cert}" if cert else "") + ".")
    plain = uncertified_text(res.get("certificate"), res.get("value"))
    if plain:
        L.append(f"- **Not certified**: {plain}.")
    gains = [_gain(res.get("value"), res.get("start_value"), f"the start design `{p['start']}`", unit)]
    if ref.get("design") and ref["design"] != p["start"]:
        gains.append(_gain(res.get("value"), ref.get("baseline_value"), f"the baseline `{ref['design']}` as given",
                           unit, ref.get("baseline_unavailable")))
    L.append("- Gain: " + "; ".join(gains) + ".")
    if "value" in ref:
        total = sum(ref["actuators"].values()) or 1.0
        split = ", ".join(f"{k} {_num(v) if v > VANISHED_SHARE * total else '0 (vanishes)'}"
                          for k, v in ref["actuators"].items())
        auto = bool((designs.get(ref["design"]) or {}).get("auto"))  # the conventional arm made for the study
        L.append(f"- Fair reference, the baseline `{ref['design']}`'s actuators optimised for the same objective on "
                 + ("the same budget (made for the comparison, they have no bounds of their own)" if auto else
                    "the same budget and bounds") + f": limits {split} "
                 f"{(designs.get(ref['design']) or d).get('limit_unit', LIMIT_UNIT)}, value "
                 f"{_with_unit(ref['value'], unit)}; the optimum is **{_times(fair)}** of it"
                 + (", part of it from the gearing above." if geared else "."))
        extra = _extra_actuators(d, ref["actuators"])
        named = f"{'s' if len(extra) > 1 else ''} {', '.join(f'`{a}`' for a in extra)}"
        if fair is not None and 1 - RANKING_RTOL <= fair < 1 + NO_GAIN and extra:
            L.append(f"- **No gain**: with the extra actuator{named} the optimum is "
                     + (f"{100 * (1 - fair):.2g} % below" if fair < 1 else f"within {100 * NO_GAIN:g} % of")
                     + " the fair reference: the baseline's actuators with the fair reference's limits do as well, "
                       "with fewer actuators to build.")
        elif fair is not None and _small_gain(fair) and extra:
            L.append(f"- **Small gain**: the extra actuator{named} add{'' if len(extra) > 1 else 's'} only "
                     f"{100 * (fair - 1):.1f} % over the fair reference; unless "
                     f"{'they cost' if len(extra) > 1 else 'it costs'} little to build, the baseline's actuators with "
                     "the fair reference's limits do nearly as well.")
    elif ref.get("unavailable"):
        L.append(f"- No fair reference (the baseline's actuators optimised on the same budget): "
                 f"{ref['unavailable']}.")
    if p.get("binding"):
        shown = "; ".join(f"#{b['index']} ({', '.join(_num(v, 3) for v in b['q_deg'])} deg, tip at "
                          f"({', '.join(_num(v, 3) for v in b['tip'])}) m)" for b in p["binding"])
        L.append(f"- Binding postures (where the worst case is attained): {shown}.")
    L += _exact_check(doc, d["name"], measure, rep, index)
    L.append(_losses_line(doc, d["name"]))
    return L + [""]


def _has_gravity(doc: dict) -> bool:
    """Whether the arm of a results document has gravity."""
    g = doc["arm"].get("gravity")
    return any(v != 0 for v in (g if isinstance(g, list) else [g or 0]))


def _failures(doc: dict, p: dict) -> bool:
    """Whether problem ``p``'s objective is the worst over single actuator failures (``failures: true``)."""
    spec: dict = next((o for o in doc["study"]["definition"].get("optimize") or [] if o.get("name") == p["name"]),
                      {})
    objective = spec.get("objective")
    if isinstance(objective, dict) and objective.get("failures"):
        return True
    return "worst-failure" in str((p.get("objectives") or [""])[0]).split()  # the label says it too


def _zero_value_text(doc: dict, p: dict, d: dict, over: str, unit: str) -> str:
    """The headline of an optimize problem whose optimum scores 0 (or less) by its objective: every design of the
    space does as badly as far as the search knows, so the objective chooses none and there is nothing to build on
    its word."""
    res = p["result"] if isinstance(p["result"], dict) else {}
    certified = certificate_word(res.get("certificate")) == "global"
    what = ("no design of this problem's space gets a value above 0 by this objective" if certified else
            "no design the optimiser found in this problem's space gets a value above 0 by this objective")
    measure, _, index, _ = _objective_parts(p["objectives"][0])
    if _failures(doc, p):
        why = (f": no split{'' if certified else ' it found'} keeps a non-zero {measure} {index} after every single "
               "actuator failure (the objective is the worst failure's)")
        todo = ("to tolerate the loss of any one actuator, add actuators so that the others can take over each "
                "one's torques, or leave failures out of the objective to choose the split")
    else:
        why = ""
        todo = ("check that the actuators can give what the objective measures (their moment arms, the routing, and "
                "for pull-only actuators whether they can pull each joint both ways), or choose another objective")
    return (f"**{p['objectives'][0]}** (problem `{p['name']}`): **{what}**{why}. The best {over} is 0 {unit}, so "
            f"the objective does not choose a design: `{d['name']}` below is one of the designs that all score 0, "
            f"not one to build. What to try: {todo}.")


def _never_held(doc: dict, d: dict, unheld: list) -> list | None:
    """The postures of ``unheld`` that no limits of design document ``d``'s actuators can hold
    (:func:`manipulability.holding.unholdable_postures`, where the design records them as
    ``cannot_hold_any_limits``); ``[]`` where some limits hold each of them (recorded so, or the actuators' signed
    moment arms reach every joint torque, :func:`_unreached_directions`, so that large enough limits give any
    gravity torque); ``None`` where it is not known (not recorded, and the moment arms miss some joint torques or
    vary with the posture: whether they reach the gravity torque depends on it, which results.json does not
    hold)."""
    if isinstance(d.get("cannot_hold_any_limits"), list):
        return [i for i in unheld if i in set(d["cannot_hold_any_limits"])]
    return [] if _unreached_directions(doc, d) == [] else None


def _unreached_directions(doc: dict, d: dict) -> list[str] | None:
    """The pure joint torques (``+joint1``, ``-joint3``) that no limits of design document ``d``'s actuators give:
    outside the cone of their moment arms, each pull-only actuator (lower limit at least 0) pulling one way
    (:func:`manipulability.holding.cone_residuals`); ``[]`` where they give every joint torque; ``None`` for moment
    arms that vary with the posture (the document has them only as ranges)."""
    A = d.get("alignment")
    joints = list(doc["arm"]["joints"])  # the rows of the alignment
    if A is None or d.get("posture_dependent") or len(A) != len(joints):
        return None
    n = len(joints)
    lower, upper = [a["lower"] for a in d["actuators"]], [a["upper"] for a in d["actuators"]]
    missing = cone_residuals(np.vstack([np.eye(n), -np.eye(n)]), np.asarray(A, dtype=float), lower, upper)
    return [f"{'+' if k < n else '-'}{joints[k % n]}" for k in range(2 * n) if missing[k] > HOLD_RTOL]


def _hold_advice(doc: dict, d: dict, unheld: list,
                 fix: str = "raise the budget or the bounds of the actuators that carry the weight") -> str:
    """What to do about the postures ``unheld`` where design document ``d`` cannot hold the arm: ``fix`` (more
    limits, a requirement) only where some limits of its actuators hold them (:func:`_never_held`); where none can,
    the moment arms (the routing) are what to change, not the budget. A sentence without its full stop."""
    never = _never_held(doc, d, unheld)
    if never == []:
        return (f"{fix[0].upper()}{fix[1:]}, or leave those postures out (some limits of these actuators hold each "
                "of them: their moment arms reach every joint torque)")
    if never:
        held = [i for i in unheld if i not in set(never)]
        shown = ", ".join(f"#{i}" for i in never[:5]) + (f" and {len(never) - 5} more" if len(never) > 5 else "")
        return (f"No limits of these actuators can hold the arm at {len(never)} of those postures ({shown}): the "
                "gravity torque there is out of their moment arms' reach with any limits (each pull-only actuator "
                "pulls one way), so no budget or bounds can; check the moment arms (the routing) or add an actuator "
                "that gives that torque" + (f"; at the other {len(held)}, {fix}" if held else ""))
    dirs = _unreached_directions(doc, d)
    if not dirs:  # moment arms A(q): their reach is not known from results.json
        return (f"{fix[0].upper()}{fix[1:]}, or leave those postures out; where larger limits do not hold them "
                "either, the moment arms do not reach the gravity torque there with any limits: check the routing")
    listed = ", ".join(dirs[:-1]) + " or " + dirs[-1] if len(dirs) > 1 else dirs[0]
    return ("Check the moment arms (the routing) before raising the budget: with any limits these actuators give no "
            f"pure {listed} torque (each pull-only actuator pulls one way), so the gravity torque at those postures "
            f"may be out of their reach, and then no budget or bounds can hold them; {fix} only where it is within "
            "their reach (or leave those postures out)")


def _small_gain(ratio: float) -> bool:
    """Whether ``ratio`` (a design's value over a simpler one's) is a small gain: at least :data:`NO_GAIN` and below
    :data:`SMALL_GAIN` above 1, one rule for an optimum against its fair reference and a topology against a simpler
    one."""
    return 1 + NO_GAIN <= ratio < 1 + SMALL_GAIN


def _extra_actuators(d: dict, others) -> list[str]:
    """The actuators of design document ``d`` built (above :data:`VANISHED_SHARE` of its total output) and not among
    ``others`` (names)."""
    return [a["name"] for a in d["actuators"] if a["name"] not in others
            and a["half_range"] > VANISHED_SHARE * max(d["total_output"], 1e-300)]


def _free_actuators(p: dict, d: dict) -> dict:
    """The actuators of an optimum that may move at no loss: ``{name: (lo, hi)}`` half-ranges of the problem's
    ``optimal_ranges`` wider than a thousandth of the largest half-range."""
    ranges = p.get("optimal_ranges") or {}
    wide = 1e-3 * max([a["half_range"] for a in d["actuators"]] + [1e-300])
    return {a: (v[0], v[1]) for a, v in ranges.items() if a != "unchecked" and v[1] - v[0] > wide}


def _free_ranges_text(p: dict, d: dict) -> str:
    """``shoulder from ±14.22 to ±19.83 N m, tendon from [0, 350] to [0, 365.5] N``: the no-loss ranges of
    :func:`_free_actuators` as limits (a box keeps its shape: its ends scale with its half-range), or ``""``."""
    by_name = {a["name"]: a for a in d["actuators"]}
    parts = []
    for name, (lo, hi) in _free_actuators(p, d).items():
        a = by_name.get(name)
        if a is None or a["half_range"] <= 0:
            continue
        unit = a.get("unit", d.get("limit_unit", LIMIT_UNIT))
        if a["lower"] == -a["upper"]:
            parts.append(f"{name} from ±{_num(lo)} to ±{_num(hi)} {unit}")
        else:
            lo_end, up_end = a["lower"] / a["half_range"], a["upper"] / a["half_range"]
            parts.append(f"{name} from [{_num(lo_end * lo)}, {_num(up_end * lo)}] to [{_num(lo_end * hi)}, "
                         f"{_num(up_end * hi)}] {unit}")
    return ", ".join(parts)


def _postures_text(doc: dict, index: list) -> str:
    """``3 of 25 postures (#0 (-60, 20, 0 deg); ...)``: the first five of ``index`` in the study's angles."""
    q = doc["postures"]["q_deg"]
    shown = "; ".join(f"#{i} ({', '.join(_num(v, 3) for v in q[i])} deg)" for i in index[:5])
    more = f" and {len(index) - 5} more" if len(index) > 5 else ""
    return f"{len(index)} of {len(q)} postures ({shown}{more})"


def _cannot_hold_line(doc: dict, index: list) -> str:
    return (f"- **Cannot hold the arm** against gravity at {_postures_text(doc, index)}: the exact force set's w_m "
            "and w_r are 0 there (an ellipsoid of the paper's may still show a size).")


def _topologies_block(doc: dict, p: dict, designs: dict) -> list[str]:
    res = p["result"] if isinstance(p["result"], dict) else {}
    ranking = res.get("ranking") or []
    values = res.get("values") or {}
    measure, _, index, _ = _objective_parts(p["objectives"][0])
    unit = index_unit(measure, index, int(doc["arm"]["task_dim"]))
    if not ranking:
        return []
    if not any(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values.values()):
        return _zero_topologies_block(doc, p, designs, unit)
    best = _fewest_of_the_tied(ranking, values, designs, p["name"])
    tied = [t for t in ranking if t != best and (r := _ratio(values.get(best), values.get(t))) is not None
            and abs(r - 1) <= RANKING_RTOL]
    d = designs.get(f"optimum_{p['name']}_{best}")
    simpler, extra = _simpler_topology(ranking, values, designs, p["name"], best)
    gain = _ratio(values.get(best), values.get(simpler)) if simpler else None
    if tied:
        verdict = (f"build topology `{best}`: it ties with {', '.join(f'`{t}`' for t in tied)} (within "
                   f"{100 * RANKING_RTOL:g} %) and has the fewest actuators to build")
    elif gain is not None:
        verdict = (f"build topology `{best}`, a small gain: {100 * (gain - 1):.1f} % over topology `{simpler}`, "
                   "which has fewer actuators (each topology with its own best split, below)")
    else:
        verdict = f"build topology `{best}`"
    L = [f"**{p['objectives'][0]}** (problem `{p['name']}`, topologies): {verdict}.", ""]
    if d:
        others = {f"topology `{t}`": [a["name"] for a in _topology_doc(designs, p["name"], t).get("actuators", [])]
                  for t in ranking if t != best}
        L += _design_lines(d, d.get("limit_unit", LIMIT_UNIT), without=others, gravity=_has_gravity(doc))
        if d.get("cannot_hold"):
            L.append(_cannot_hold_line(doc, d["cannot_hold"]))
    L.append(f"- Value: {_with_unit(values.get(best), unit)}" + "".join(
        f"; {_times(r)} `{other}` ({_with_unit(values.get(other), unit)})"
        if (r := _ratio(values.get(best), values.get(other))) is not None else
        f"; `{other}` {_with_unit(values.get(other), unit)} (no ratio)"
        for other in ranking if other != best) + ", each topology with its own optimal split on the same budget "
                                                 "and bounds.")
    if gain is not None:
        named = f"{'s' if len(extra) > 1 else ''} {', '.join(f'`{a}`' for a in extra)}"
        pct = f"{100 * (gain - 1):.1f} %"
        L.append(f"- **Small gain**: the extra actuator{named} add{'' if len(extra) > 1 else 's'} only {pct} over "
                 f"topology `{simpler}` ({_with_unit(values.get(simpler), unit)}): building `{simpler}`, with fewer "
                 f"actuators, costs only that {pct}; unless {'they cost' if len(extra) > 1 else 'it costs'} little to "
                 f"build, `{simpler}` with its own best split does nearly as well.")
    return L + [""]


def _zero_topologies_block(doc: dict, p: dict, designs: dict, unit: str) -> list[str]:
    """A topologies problem where no topology scores above 0: the objective ranks none above another (a ratio
    0 / 0 is no ranking), so there is nothing to build on its word; where a topology cannot hold the arm, what to
    change (:func:`_hold_advice`)."""
    res = p["result"] if isinstance(p["result"], dict) else {}
    ranking, values = res.get("ranking") or [], res.get("values") or {}
    L = [f"**{p['objectives'][0]}** (problem `{p['name']}`, topologies): **no topology gets a value above 0 by "
         f"this objective** (each with its own best split on the same budget and bounds), so the objective does not "
         "choose among them: none is to be built on its word.", "",
         "- Values: " + ", ".join(f"`{t}` {_with_unit(values.get(t), unit)}" for t in ranking) + "."]
    advice: dict[str, list[str]] = {}  # one line per advice, with the topologies it is for
    for t in ranking:
        d = _topology_doc(designs, p["name"], t)
        if d.get("cannot_hold"):
            L.append(f"- Topology `{t}` cannot hold the arm against gravity at {_postures_text(doc, d['cannot_hold'])}"
                     ".")
            advice.setdefault(_hold_advice(doc, d, d["cannot_hold"]), []).append(f"`{t}`")
    for text, names in advice.items():
        L.append(f"- What to do{' for ' + ', '.join(names) if len(advice) > 1 else ''}: {text[0].lower()}{text[1:]}.")
    if not advice:
        L.append("- What to try: check that the actuators can give what the objective measures (their moment arms, "
                 "the routing, and for pull-only actuators whether they can pull each joint both ways), or choose "
                 "another objective.")
    return L + [""]


def _simpler_topology(ranking: list, values: dict, designs: dict, problem: str, best: str) -> tuple[str | None, list]:
    """The topology with the fewest actuators (the first of the ranking among equals) that has fewer actuators than
    ``best`` and that ``best`` beats by only a small gain (:func:`_small_gain`, the rule of an optimum against its
    fair reference), with the actuators ``best`` builds that it lacks; ``(None, [])`` where there is none."""
    def doc(name: str) -> dict:
        return _topology_doc(designs, problem, name)

    d = doc(best)
    if not d:
        return None, []
    size = _topology_size(best, designs, problem)
    near = [t for t in ranking if _topology_size(t, designs, problem) < size
            and (r := _ratio(values.get(best), values.get(t))) is not None and _small_gain(r)
            and _extra_actuators(d, {a["name"] for a in doc(t).get("actuators", [])})]
    if not near:
        return None, []
    simpler = min(near, key=lambda t: (_topology_size(t, designs, problem), ranking.index(t)))
    return simpler, _extra_actuators(d, {a["name"] for a in doc(simpler)["actuators"]})


def _topology_doc(designs: dict, problem: str, name: str) -> dict:
    """The optimum document of topology ``name`` of a topologies problem (empty where it has none)."""
    return designs.get(f"optimum_{problem}_{name}") or {}


def _topology_size(name: str, designs: dict, problem: str) -> int:
    """How many actuators topology ``name`` declares (a huge number where its optimum is missing: never chosen as
    the one with fewer to build)."""
    return len(_topology_doc(designs, problem, name).get("actuators", [])) or 10 ** 6


def _fewest_of_the_tied(ranking: list, values: dict, designs: dict, problem: str) -> str:
    """The topology to build: the first of the ranking, unless topologies within :data:`RANKING_RTOL` of it have
    fewer actuators: then the one of those with the fewest (a topology whose extra actuator the optimiser removed
    ties with the one without it, which is what is built)."""
    top = values.get(ranking[0])
    tied = [t for t in ranking if (r := _ratio(top, values.get(t))) is not None and abs(r - 1) <= RANKING_RTOL]
    return min(tied or ranking[:1], key=lambda t: (_topology_size(t, designs, problem), ranking.index(t)))


def _balanced(front: list) -> int:
    """Index of the front point with the largest smaller normalised objective."""
    cols = list(zip(*front))
    lo = [min(c) for c in cols]
    span = [max(c) - min(c) or 1.0 for c in cols]
    return max(range(len(front)), key=lambda k: min((front[k][i] - lo[i]) / span[i] for i in range(len(cols))))


def actuation_moment_arms(act: dict, joints: list[str]) -> str:
    """The coefficients of the multi-joint actuators of an actuation document (``to_plain(Actuation)``):
    ``bi: 1.06·joint1 + 0.93·joint2``; ``""`` when every actuator spans one joint."""
    A = act["alignment"]
    if A is None:  # A(q): the paths' moment arms, not coefficients of the design
        return ""
    gone = removed_mask(act["half_range"])  # an optimiser's zero: a removed actuator
    return _coefficients_text([(name, 0.0 if gone[j] else act["half_range"][j],
                                [(joints[i], A[i][j]) for i in range(len(A)) if A[i][j] != 0])
                               for j, name in enumerate(act["names"])])


def _coefficients_text(actuators: list[tuple[str, float, list[tuple[str, float]]]]) -> str:
    """``name: c·joint + c·joint; ...`` of the kept actuators that span more than one joint, from
    ``(name, half-range, [(joint, coefficient)])``."""
    return "; ".join(f"{name}: " + " + ".join(f"{_num(c)}·{jn}" for jn, c in col)
                     for name, r, col in actuators if len(col) > 1 and r > 0)


def about_drift(doc: dict, measure: str, index: str) -> str:
    """`` about free fall`` where an index of an acceleration set is measured about the arm's drift under gravity
    (:func:`drift_words` of the results document's arm), else ``""``."""
    g = doc["arm"].get("gravity")
    return drift_words(any(v != 0 for v in (g if isinstance(g, list) else [g or 0])), measure, index)


def drift_words(gravity: bool, measure: str, index: str) -> str:
    """`` about free fall`` where an index of an acceleration set (DME, IME) is measured about the arm's drift under
    ``gravity``, not from rest (``w_m`` and ``w_r``; the volume ``w_v`` has no centre); else ``""``."""
    return " about free fall" if gravity and measure in ("DME", "IME") and index in ("w_m", "w_r") else ""


#: A kept actuator whose moment arms grew by more than this, relative, over its start design's is geared up.
GEARED_RTOL = 1e-6


def geared_up(act: dict, start: dict | None) -> list[tuple[str, float]]:
    """The kept actuators of an actuation document (``to_plain(Actuation)``) whose moment arms (the norm of their
    column of the alignment) grew over those of the start design ``start`` (a design document): ``[(name, ratio)]``.
    A longer moment arm gives more joint torque for the same actuator output, which a budget on actuator outputs
    does not count."""
    A, A0 = act.get("alignment"), (start or {}).get("alignment")
    names0 = [a["name"] for a in (start or {}).get("actuators") or []]
    if A is None or A0 is None:  # A(q): the paths' moment arms, not design variables
        return []
    gone = removed_mask(act["half_range"])  # an optimiser's zero: a removed actuator
    out = []
    for j, name in enumerate(act["names"]):
        if name not in names0 or gone[j]:
            continue
        j0 = names0.index(name)
        norm, norm0 = (math.sqrt(sum(row[c] ** 2 for row in M)) for M, c in ((A, j), (A0, j0)))
        if norm0 > 0 and norm > norm0 * (1 + GEARED_RTOL):
            out.append((name, norm / norm0))
    return out


def geared_text(geared: list, start: str) -> str:
    """``biart's moment arms are 1.5× those of the start design `mono_bi``` (``geared``: ``(name, ratio)`` pairs, or
    names for "longer than") and why that gain is not paid for."""
    names = [g if isinstance(g, str) else g[0] for g in geared]
    who = ", ".join(f"{g}'s moment arms are longer than" if isinstance(g, str) else
                    f"{g[0]}'s moment arms are {_num(g[1])}×" for g in geared)
    return (f"{who} those of the start design `{start}`: a longer moment arm gives more joint torque for the same "
            "actuator output, which the budget (a sum of actuator outputs) does not count; it costs speed, which "
            "this problem does not price. Part of the gain is this gearing: to compare designs at equal gearing, "
            f"fix the column norms (`fixed_column_norms: [{', '.join(names)}]`)")


def _removed_at_zero(b: dict) -> bool:
    """A limit at its lower bound 0: the optimum removed the actuator (said where removed actuators are listed); no
    bound to widen."""
    return b.get("variable") == "limit" and b.get("side") == "lower" and b.get("bound") == 0


def at_bounds_text(items: list, boxes: dict | None = None, units: dict | None = None, *,
                   removed: bool = False) -> str:
    """The design variables on a bound of the design space (``DesignResult.at_bounds`` as plain data). A limit's
    bound is on its half-range; for a one-sided box ``[lower, upper]`` of ``boxes`` (a pull-only muscle) it is said
    as one, ``brachialis limit at its lower bound (50 N half-range; upper limit 100 N)``, with the upper limit that
    bound gives. A limit at its lower bound 0 is left out (the optimum removed that actuator,
    which the texts of removed actuators say, and there is no bound to widen), unless ``removed``: then it is said
    as ``hamstring limit at its lower bound 0 (removed)``, for a table with a column of the bounds. ``units``
    (actuator -> unit) gives each limit its unit."""
    out = []
    for b in items or []:
        if _removed_at_zero(b):
            if removed:
                unit = f" {units[b['actuator']]}" if units and b.get("actuator") in units else ""
                out.append(f"{b.get('actuator')} limit at its lower bound 0{unit} (removed)")
            continue
        what = "limit" if b.get("variable") == "limit" else f"{b.get('joint_name')} coefficient"
        unit = f" {units[b['actuator']]}" if what == "limit" and units and b.get("actuator") in units else ""
        if b.get("side") == "fixed":  # pinned: it has no bounds to be on
            out.append(f"{b.get('actuator')} limit fixed at {_num(b.get('bound'))}{unit} (half-range; no bounds of its "
                       "own)")
            continue
        lower = (boxes or {}).get(b.get("actuator"))
        if what == "limit" and lower is not None and lower >= 0 and isinstance(b.get("bound"), (int, float)):
            # a one-sided box [lower, upper]: the bound is on its half-range, not on a limit the tables show
            out.append(f"{b.get('actuator')} limit at its {b.get('side')} bound ({_num(b['bound'])}{unit} half-range; "
                       f"upper limit {_num(lower + 2 * b['bound'])}{unit})")
            continue
        out.append(f"{b.get('actuator')} {what} at its {b.get('side')} bound {_num(b.get('bound'))}{unit}")
    return ", ".join(out)


def pareto_points(p: dict) -> list[dict]:
    """Each solved point of a Pareto problem document: its values, actuation document and variables on bounds."""
    result = p["result"] if isinstance(p.get("result"), dict) else {}
    points, indices = result.get("points") or [], result.get("indices") or []
    out = []
    for k, ((a, b), act) in enumerate(zip(p.get("front") or [], p.get("front_designs") or [])):
        extra = points[k] if k < len(points) and isinstance(points[k], dict) else {}
        number = int(indices[k]) + 1 if k < len(indices) else k + 1  # among the requested points, from 1
        out.append({"number": number, "a": a, "b": b, "actuation": act, "at_bounds": extra.get("at_bounds") or [],
                    "certificate": extra.get("certificate")})
    return out


def failed_points(p: dict) -> list[dict]:
    """The points of a Pareto problem document that did not solve (``ParetoFront.failed`` as plain data)."""
    result = p["result"] if isinstance(p.get("result"), dict) else {}
    return [f for f in result.get("failed") or [] if isinstance(f, dict)]


def _pareto_block(doc: dict, p: dict) -> list[str]:
    points = pareto_points(p)
    if not points:
        return []
    a_label, b_label = p["objectives"]
    task = int(doc["arm"]["task_dim"])
    joints = list(doc["arm"]["joints"])
    units = [index_unit(_objective_parts(lab)[0], _objective_parts(lab)[2], task)
             + about_drift(doc, _objective_parts(lab)[0], _objective_parts(lab)[2]) for lab in (a_label, b_label)]
    k = _balanced([(q["a"], q["b"]) for q in points])
    start = next((x for x in doc["designs"] if x["name"] == p.get("start")), None)
    all_geared: set[str] = set()
    L = [f"**{a_label} against {b_label}** (problem `{p['name']}`, Pareto front of {len(points)} points): no single "
         "design; choose along the front.", ""]
    for name, i in (("best first objective", 0), ("balanced", k), ("best second objective", len(points) - 1)):
        q = points[i]
        act = q["actuation"]
        shares = point_shares(doc, p, act)
        line = (f"- Point {q['number']} ({name}): {_with_unit(q['a'], units[0])}, {_with_unit(q['b'], units[1])}; "
                "limits "
                + ", ".join(f"{n} removed" if gone else f"{n} {100 * f:.1f} %"
                            for n, gone, f in zip(act["names"], removed_mask(act["half_range"]), shares)))
        arms = actuation_moment_arms(act, joints)
        if arms:
            line += f"; moment arms {arms}"
        bound = at_bounds_text(q["at_bounds"], dict(zip(act["names"], act.get("lower") or [])),
                               limit_units(doc, act["names"]))
        if bound:
            line += f"; **on a bound**: {bound}"
        geared = geared_up(act, start)
        if geared:
            line += "; **geared up**: " + ", ".join(f"{name}'s moment arms {_num(r)}× `{p['start']}`'s"
                                                    for name, r in geared)
            all_geared.update(name for name, _ in geared)
        L.append(line + ".")
    if any(at_bounds_text(q["at_bounds"]) for q in points):
        L.append("- A variable on a bound means the design space, not the objective, stopped the optimum there: "
                 "widening that bound may pay" + (" (a coefficient's would add more of the gearing below)."
                                                  if all_geared else "."))
    if all_geared:
        L.append(f"- **Gearing the budget does not count**: {geared_text(sorted(all_geared), p['start'])}.")
    kinds = [(q.get("certificate") or {}).get("kind") for q in points]
    notes = [(q.get("certificate") or {}).get("note") for q in points if (q.get("certificate") or {}).get("note")]
    if notes and "local" in kinds:
        L.append(f"- The points are not certified: {notes[0]}.")
    elif kinds and all(k == "global" for k in kinds):
        L.append("- Every point is a certified global optimum (convex), so the front is the true trade-off.")
    elif "local" in kinds:
        L.append(f"- {kinds.count('local')} of {len(points)} points are best local optima (multi-start IPOPT, no "
                 "certificate): a better design may exist at those bounds, and a point the next one dominates is a "
                 "sign of it; more starts (solver.starts) make it less likely.")
    for f in failed_points(p):
        L.append(f"- Point {int(f.get('index', -1)) + 1} (bound {_num(f.get('epsilon'))}) did not solve: "
                 f"{f.get('reason')}; "
                 f"what to try: {f.get('hint')}.")
    return L + [""]


# ----------------------------------------------------------------------------------------------------------------
# sizing problems
# ----------------------------------------------------------------------------------------------------------------
#: Binding requirements the recommendation lists per candidate at most.
MAX_BINDING_SHOWN = 5


def sizing_limits_text(c: dict) -> str:
    """``shoulder ±0.87 N m, elbow ±0.5 N m`` of a sized candidate (``[lower, upper]`` for a one-sided box; an
    actuator sized to zero is ``0 (not needed)``), with its speed limits where sized; a muscle's in N and m/s."""
    out = []
    for j, a in enumerate(c["actuators"]):
        L, lo, hi = c["limits"][a], c["lower"][j], c["upper"][j]
        if L <= VANISHED_SHARE * max(c["total_output"], 1e-300):
            out.append(f"{a} 0 (not needed)")
            continue
        text = f"±{_num(L)}" if abs(lo + hi) <= 1e-12 * max(abs(hi), 1.0) else f"[{_num(lo)}, {_num(hi)}]"
        speed = (c.get("speed_limits") or {}).get(a)
        unit = (c.get("units") or {}).get(a, c.get("limit_unit", LIMIT_UNIT))  # N m, or N for a muscle
        out.append(f"{a} {text} {unit}"
                   + (f" at ±{_num(speed)} {'m/s' if unit == 'N' else 'rad/s'}" if speed is not None else ""))
    return ", ".join(out)


def _ball_text(r: dict) -> str:
    """A ball requirement: met inside the ball (what that guarantees in every direction) or around it (what its
    corners ask)."""
    head = f"{r['measure']} ball of radius {_num(r['ball_radius'])} {r['unit']}"
    n, g, u = len(r["vertices"]), _num(r["guaranteed_radius"]), r["unit"]
    if r.get("ball_fit") == "outer":
        return (f"{head}, met as a set of {n} vertices around it, so at least {g} {u} in every direction (its "
                f"corners ask up to {_num(r['corner_radius'])} {u}, less with more directions)")
    return (f"{head} as its inscribed set of {n} vertices, which guarantees {g} {u} in every direction (raise its "
            "directions to come closer, or give it fit: outer to guarantee the radius)")


def _requirement_text(r: dict) -> str:
    """A requirement in a reader's words: ``tip_force_box (MFE set of 4 vertices [N] at 141 postures)``."""
    if r["kind"] == "task_set":
        what = (_ball_text(r) if r.get("ball_radius") is not None else
                f"{r['measure']} set of {len(r['vertices'])} vertices [{r['unit']}]")
        if r["measure"] == "DME":  # not the evaluated DME's reference (free fall)
            what += ", accelerations from rest"
        payload = f", payload {_num(r['payload_mass'])} kg" if r.get("payload_mass") else ""
        return f"`{r['name']}` ({what} at {r['count']} postures{payload})"
    extra = [f"{r['count']} samples" + (f" over {_num(r['duration'])} s" if r.get("duration") is not None else "")]
    if r.get("payload_mass"):
        extra.append(f"payload {_num(r['payload_mass'])} kg")
    if r.get("rms_ratio") is not None:
        extra.append(f"RMS at most {_num(r['rms_ratio'])} of the peak limit")
    if r.get("speed"):
        extra.append("actuator speeds sized")
    if r.get("wrench") is not None:
        extra.append(f"tip force {r['wrench']} N")
    return f"`{r['name']}` (trajectory, {', '.join(extra)})"


def binding_text(b: dict) -> str:
    """Where one requirement binds: ``tip_force_box at posture #12 (30, 95 deg), vertex #1 (1, -1) N: shoulder,
    elbow at their limits``."""
    where = []
    if b.get("t") is not None:
        where.append(f"t = {_num(b['t'])} s (sample #{b['sample']})")
    elif b.get("sample") is not None:
        where.append(f"posture #{b['sample']}")
    if b.get("q_deg") is not None:
        where.append(f"({', '.join(_num(v, 3) for v in b['q_deg'])} deg)")
    if b.get("vertex") is not None:
        size = max((abs(v) for v in b.get("output") or []), default=0.0)
        shown = [0.0 if abs(v) <= 1e-12 * size else v for v in b.get("output") or []]  # cos(pi/2) r is 0
        out = f" ({', '.join(_num(v, 3) for v in shown)}) {b.get('unit', '')}".rstrip() if shown else ""
        where.append(f"vertex #{b['vertex']}{out}")
    kind = {"peak": "peak force", "rms": "RMS rating over the whole trajectory", "speed": "speed",
            "hold": "holding the arm still, its weight at rest"}.get(b["kind"], b["kind"])
    acts = b.get("actuators") or []
    at = f"{', '.join(acts)} at {'its' if len(acts) == 1 else 'their'} limit" if acts else "no actuator named"
    return f"{b['requirement']} ({kind})" + (f" {' '.join(where)}" if where else "") + f": {at}"


def _price_lines(c: dict, unit: str, kinds: dict | None = None) -> list[str]:
    """What 1 % more of each requirement costs, dearest first; a price below a millionth of the cost is the solver's
    rounding of 0 (the requirement does not bind) and is left out. What is scaled is said (``kinds``: requirement
    name -> "task_set" or "trajectory"): a task set's vertices, a trajectory's torques beyond the arm's own weight
    (the weight is not scaled, so a heavier arm costs more than the price says)."""
    floor = PRICE_RTOL * abs(float(c.get("cost", 0.0)))
    out = []
    for name, p in sorted(c.get("prices", {}).items(), key=lambda kv: -kv[1]["one_percent"]):
        if abs(p["one_percent"]) <= floor:
            continue
        what = (kinds or {}).get(name)
        of = {"task_set": " of its largest required vertex", "trajectory": " of its largest joint torque beyond the "
              "arm's own weight: its motion, payload and wrench are scaled, the arm's weight is not"}.get(str(what), "")
        out.append(f"1 % more of `{name}` costs {_num(p['one_percent'])} {unit}"
                   + (f" ({_num(p['per_unit'])} {unit} per {p['unit']}{of})" if p.get("unit")
                      and p.get("per_unit") is not None else ""))
    return out


def _built(c: dict) -> int:
    """How many actuators a sized candidate document builds (those sized to 0 are not needed)."""
    return len(c["actuators"]) - len(c.get("not_needed") or [])


def _simpler_candidate(by_name: dict, ranking: list) -> str | None:
    """The cheapest candidate that builds fewer actuators than the cheapest one and costs less than
    :data:`SMALL_GAIN` more (from 1e-6: a tie goes to fewer actuators already), or ``None``: the cheapest one's
    saving over it is small, the rule of an optimum against its fair reference."""
    best = by_name[ranking[0]]
    for name in ranking[1:]:
        ratio = _ratio(by_name[name]["cost"], best["cost"])
        if ratio is not None and 1 + 1e-6 <= ratio < 1 + SMALL_GAIN and _built(by_name[name]) < _built(best):
            return name
    return None


def _sizing_block(doc: dict, p: dict) -> list[str]:
    res = p["result"] if isinstance(p["result"], dict) else {}
    by_name = {c["name"]: c for c in res.get("candidates", [])}
    ranking, unit = res.get("ranking") or [], res.get("cost_unit", LIMIT_UNIT)
    reqs = "; ".join(_requirement_text(r) for r in res.get("requirements", []))
    if not ranking:
        return [f"**Sizing** (problem `{p['name']}`): no candidate meets the requirements.", ""]
    best = by_name[ranking[0]]
    simpler = _simpler_candidate(by_name, ranking)
    saving = "" if simpler is None else (
        f", a small saving: {_num(100 * (1 - best['cost'] / by_name[simpler]['cost']), 3)} % less than `{simpler}`, "
        f"which builds fewer actuators (build `{simpler}` where the extra "
        f"{'actuator costs' if _built(by_name[simpler]) == _built(best) - 1 else 'actuators cost'} more than that "
        "to make and fit)")
    L = [f"**Sizing** (problem `{p['name']}`, the cheapest actuators that meet {reqs}): build `{best['name']}` with "
         f"{sizing_limits_text(best)}{saving}.", ""]
    lu = best.get("limit_unit", LIMIT_UNIT)  # N m (joint torques), N (muscle forces), "N or N m" when mixed
    groups = _unit_totals(best)
    one_sided = any(abs(lo + hi) > 1e-12 * max(abs(hi), 1.0) for lo, hi in zip(best["lower"], best["upper"]))
    total = ("total output " + " + ".join(f"{_num(t)} {u}" for u, t in groups.items())
             + f" (the sum{'s' if len(groups) > 1 else ''} of the peak limits"
             + (", per unit: forces and torques have no common total" if len(groups) > 1 else "")
             + ("; the designs table sums half-ranges, half the peak of a one-sided box" if one_sided else "") + ")")
    cost = f"cost {_num(best['cost'])} {unit}" if unit != lu else ""
    cert = _certificate(best.get("certificate"))
    gap = (best.get("certificate") or {}).get("duality_gap")
    L.append(f"- `{best['name']}`: {total}" + (f", {cost}" if cost else "") +
             (f"; {cert}" + (f" (duality gap {_num(gap, 2)})" if gap is not None else "") if cert else "") + ".")
    bounded = _sizing_bounds_text(best)
    if bounded:
        L.append(f"- Limits of `{best['name']}` on a limit bound: {bounded}.")
    for name in ranking[1:]:
        c, c_best = by_name[name], best["name"]
        ratio = _ratio(c["cost"], best["cost"])
        if ratio is not None and ratio < 1 + 1e-6:
            built = {n: _built(by_name[n]) for n in (name, c_best)}
            fewer = (built[c_best], len(best["actuators"])) < (built[name], len(c["actuators"]))
            L.append(f"- `{name}` costs the same ({_num(c['cost'])} {unit}, {sizing_limits_text(c)})"
                     + (f": `{best['name']}`, with fewer actuators to build, is preferred." if fewer else
                        f": it builds as many actuators as `{best['name']}`, so either will do."))
            continue
        mixed = len(groups) > 1 or len(_unit_totals(c)) > 1
        L.append(f"- Against `{name}`: total output "
                 + " + ".join(f"{_num(t)} {u}" for u, t in _unit_totals(c).items())
                 + (f", cost {_num(c['cost'])} {unit}" if unit != c.get("limit_unit", LIMIT_UNIT) else "")
                 + f" ({sizing_limits_text(c)}): `{name}` costs **{_times(ratio)}** `{best['name']}`'s, "
                   f"`{best['name']}` {_num(100 * (1 - 1 / ratio), 3) if ratio else 'n/a'} % less"
                 + ("." if mixed else f"; total-output ratio {name} / {best['name']} = "
                    f"{_num(_ratio(c['total_output'], best['total_output']), 4)}."))
    for name, c in by_name.items():
        if "infeasible" in c:
            L.append(f"- `{name}` cannot meet the requirements: {c['infeasible']}.")
    units = best.get("units") or {}
    of = {u: f"of the total in {u}" if len(groups) > 1 else "of the total output" for u in groups}
    few = [a for a, L in best["limits"].items()
           if VANISHED_SHARE * groups[units.get(a, lu)] < L < NEARLY_VANISHED_SHARE * groups[units.get(a, lu)]]
    sized = next((d for d in doc.get("designs", []) if d.get("name") == f"sized_{p['name']}_{best['name']}"), None)
    sole = _sole_drivers(sized, set(few)) if sized and few else {}  # the only actuators of a joint stay
    if sole:
        needed = {n for v in sole.values() for n in v}
        few = [a for a in few if a not in needed]
        L.append("- Small but needed: " + "; ".join(
            f"{', '.join(names)} {'is the only actuator' if len(names) == 1 else 'are the only actuators'} of joint "
            f"{joint}" for joint, names in sole.items()) + ": a candidate without "
            + ("it" if len(needed) == 1 else "them") + " could not move or hold that joint, whatever its limits.")
    small = [f"{a} ({100 * best['limits'][a] / groups[units.get(a, lu)]:.1f} % {of[units.get(a, lu)]})" for a in few]
    without = next((n for n in ranking[1:] if set(by_name[n]["actuators"]) == set(best["actuators"]) - set(few)),
                   None)  # a candidate of this problem already leaves them out
    them = "them" if len(small) > 1 else "it"
    more = _ratio(by_name[without]["cost"], best["cost"]) if without is not None else None
    if small and more is not None:
        L.append(f"- Nearly not needed: {', '.join(small)}; `{without}`, which leaves {them} out, costs "
                 f"{_num(100 * (more - 1), 2)} % more (above): build `{without}` instead where "
                 f"{' and '.join(few)} {'themselves' if len(few) > 1 else 'itself'} (drive, routing, mass) would cost "
                 "more than that.")
    elif small:
        L.append(f"- Nearly not needed: {', '.join(small)}; size the candidate without {them} (a design that "
                 f"leaves {them} out) and compare: {'actuators' if len(small) > 1 else 'one actuator'} fewer to "
                 "build.")
    contrib = ", ".join(f"{a} {100 * s:.1f} %" for a, s in best.get("contributions", {}).items())
    if contrib:
        L.append(f"- What each actuator of `{best['name']}` contributes to its cost: {contrib}.")
    shown = best.get("binding", [])[:MAX_BINDING_SHOWN]
    if shown:
        more = best.get("binding_count", len(shown)) - len(shown)
        L.append(f"- Binding requirements of `{best['name']}` (largest price first): " + "; ".join(
            binding_text(b) for b in shown) + (f"; and {more} more" if more > 0 else "") + ".")
    elif "binding" in best:
        L.append(_none_binds_text(best))
    prices = _price_lines(best, unit, {r.get("name"): r.get("kind") for r in res.get("requirements", [])})
    if prices:
        L.append(f"- Prices (what a stiffer requirement costs `{best['name']}`): " + "; ".join(prices) + ".")
    return L + [""]


def _none_binds_text(c: dict) -> str:
    """The line of a sized candidate no requirement binds (:attr:`optimize.sizing.SizingResult.binding` empty: every
    price the solver's rounding of 0 and no constraint tight): what sets its limits then."""
    on_bound = {b["actuator"] for b in c.get("at_bounds") or [] if b.get("side") == "lower"}
    on_bound |= set(c.get("not_needed") or [])  # sized to 0: at the bound 0
    prices = "each requirement's price is the solver's rounding of 0: a little more of any would not raise the cost"
    if set(c["actuators"]) <= on_bound:
        return (f"- No requirement binds `{c['name']}`: the limit bounds set every limit; the requirements hold with "
                f"margin ({prices}).")
    return f"- No requirement binds `{c['name']}` ({prices}, and no constraint with a dual is tight)."


def _sizing_bounds_text(c: dict) -> str:
    """The sized limits of candidate ``c`` held by a limit bound, and what that means: an upper bound costs (the
    requirements want more there), a lower bound sets the limit instead of the requirements."""
    units = c.get("units") or {}
    lu = c.get("limit_unit", LIMIT_UNIT)
    parts = []
    for b in c.get("at_bounds") or []:
        i = c["actuators"].index(b["actuator"])
        lo, hi = c["lower"][i], c["upper"][i]
        per_peak = (hi - lo) / 2 / max(abs(lo), abs(hi))  # half-range per peak: 1 for a symmetric limit
        unit = units.get(b["actuator"], lu)
        bound = f"{b['actuator']} at its {b['side']} bound {_num(b['bound'])} {unit}"
        if abs(per_peak - 1) > 1e-9:  # limit.bounds bound a box's half-range: say the bound in those terms too
            bound += f" peak ({_num(b['bound'] * per_peak)} {unit} half-range)"
        parts.append(bound + (": a wider bound can lower the cost" if b["side"] == "upper"
                              else ": the bound, not the requirements, sets it"))
    return "; ".join(parts)


def limit_units(doc: dict, names: list) -> dict[str, str]:
    """Actuator -> unit of its limit for ``names`` (N for a force, N m for a torque)."""
    own = actuator_units(doc)
    return {n: own.get(n, doc.get("limit_unit", LIMIT_UNIT)) for n in names}


def point_shares(doc: dict, p: dict, act: dict) -> list[float]:
    """The shares of a Pareto point's limits: of the problem's weighted budget where it has ``budget_weights``
    (as the optimum of an optimize problem), else of the total in each actuator's own unit."""
    spec: dict = next((o for o in doc["study"]["definition"].get("optimize") or [] if o.get("name") == p["name"]), {})
    weights = spec.get("budget_weights") or {}
    if not weights:
        return unit_shares(act["names"], act["half_range"], actuator_units(doc))
    spent = [weights.get(n, 1.0) * r for n, r in zip(act["names"], act["half_range"])]
    total = sum(spent)
    return [v / total if total > 0 else 0.0 for v in spent]


def actuator_units(doc: dict) -> dict[str, str]:
    """Actuator -> unit of its limit, where a study has forces [N] beside torques [N m] (the designs give them
    then); empty otherwise."""
    return {a["name"]: a["unit"] for d in doc.get("designs", []) for a in d["actuators"] if "unit" in a}


def unit_shares(names: list, half_ranges: list, units: dict[str, str]) -> list[float]:
    """Each half-range's share of the total of its own unit (of the whole total where every actuator has one)."""
    totals = unit_totals(dict(zip(names, half_ranges)), units, "")
    return [r / totals[units.get(n, "")] if totals[units.get(n, "")] > 0 else 0.0 for n, r in zip(names, half_ranges)]


def unit_totals(values: dict[str, float], units: dict[str, str], default: str) -> dict[str, float]:
    """The sum of ``values`` (actuator -> a limit) per unit (``{"N m": 38.7, "N": 607.8}`` for motors and a cable;
    one entry when every actuator has one unit, ``default`` where ``units`` has none): a share of a total that adds
    N and N m would mix units."""
    out: dict[str, float] = {}
    for a, v in values.items():
        out[units.get(a, default)] = out.get(units.get(a, default), 0.0) + float(v)
    return out


def _unit_totals(c: dict) -> dict[str, float]:
    """A sized candidate's sum of peak limits per unit (:func:`unit_totals`)."""
    lu = c.get("limit_unit", LIMIT_UNIT)
    return unit_totals(c["limits"], c.get("units") or {}, lu) or {lu: float(c.get("total_output", 0.0))}


def _disagreements(doc: dict) -> list[str]:
    """Where the ellipsoid and the exact set rank the designs differently (per measure and index)."""
    ev = doc["study"]["definition"]["evaluate"]
    if not {"ellipsoid", "polytope"} <= set(ev["representations"]):
        return []
    names = [d["name"] for d in doc["designs"]]
    sized = [d["name"] for d in doc["designs"] if d["kind"] == "optimum"]
    if doc["problems"] and all(p["kind"] == "sizing" for p in doc["problems"]):  # the references' limits are not
        names = sized  # the decision's: a sizing ignores them, so only the sized candidates are compared
    out = []
    for measure in ev["measures"]:
        for index in ("w_v", "w_m", "w_r"):
            means = {rep: {n: _mean(doc, n, measure, rep, index) for n in names} for rep in ("ellipsoid", "polytope")}
            swapped = []
            for i, a in enumerate(names):
                for b in names[i + 1:]:
                    ea, eb, pa, pb = (means["ellipsoid"][a], means["ellipsoid"][b], means["polytope"][a],
                                      means["polytope"][b])
                    if ea is None or eb is None or pa is None or pb is None:
                        continue
                    if _order(ea, eb) * _order(pa, pb) < 0:
                        swapped.append((a, b) if pa > pb else (b, a))
            if swapped:
                shown = "; ".join(f"`{w}` above `{v}` by the exact set, below by the ellipsoid" for w, v in swapped[:3])
                more = f" (and {len(swapped) - 3} more pairs)" if len(swapped) > 3 else ""
                out.append(f"- **{measure} {index}**: {shown}{more}.")
    if not out:
        return []
    return (["**Ellipsoid and exact set disagree.** The two representations rank these designs in opposite order; "
             f"{_TRUST}.", ""] + out + [""])


def _order(a: float, b: float) -> int:
    """+1, -1, or 0 when ``a`` and ``b`` tie within :data:`RANKING_RTOL`."""
    if abs(a - b) <= RANKING_RTOL * max(abs(a), abs(b)):
        return 0
    return 1 if a > b else -1


def recommendation(doc: dict) -> list[str]:
    """The "Recommendation" section (markdown lines) of a results document."""
    designs = {d["name"]: d for d in doc["designs"]}
    L = ["## Recommendation", ""]
    body: list[str] = []
    for p in doc["problems"]:
        if p.get("error"):
            body += [f"**Problem `{p['name']}` failed**: {p['error']}", "", f"- What to try: {p.get('hint')}.", ""]
        elif p["kind"] == "optimize":
            body += _optimize_block(doc, p, designs)
        elif p["kind"] == "topologies":
            body += _topologies_block(doc, p, designs)
        elif p["kind"] == "pareto":
            body += _pareto_block(doc, p)
        elif p["kind"] == "sizing":
            body += _sizing_block(doc, p)
    if not body:
        body = [_no_problem_text(doc), ""]
    return L + body + _disagreements(doc)


def _no_problem_text(doc: dict) -> str:
    """Without design problems: the reference design best on the most evaluated indices (exact set first)."""
    ev = doc["study"]["definition"]["evaluate"]
    rep = "polytope" if "polytope" in ev["representations"] else ev["representations"][0]
    names = [d["name"] for d in doc["designs"]]
    wins = {n: 0 for n in names}
    for measure in ev["measures"]:
        for index in ("w_v", "w_m", "w_r"):
            means = {n: _mean(doc, n, measure, rep, index) for n in names}
            known = {n: v for n, v in means.items() if v is not None}
            if known:
                wins[max(known, key=lambda n: known[n])] += 1
    best = max(names, key=lambda n: wins[n])
    total = len(ev["measures"]) * 3
    return (f"No design problem was solved; of the evaluated designs, `{best}` has the largest mean on {wins[best]} of "
            f"{total} indices ({rep}). Add an `optimize` problem to have a design chosen for you.")
