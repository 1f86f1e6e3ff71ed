"""Fuzzing the ``actdesign`` command with hypothesis (in process, through :func:`optimize.cli.main`).

(a) Random *valid-looking* small studies (planar arms of 2-3 joints, 1-5 actuators spanning random joints, random
    limits, designs, postures, measures, representations and now and then a design problem), written as YAML and
    run: each completes (exit 0, a readable ``results.json``) or fails with one of our own errors: exit code 2 (bad
    input, :class:`~optimize.study.errors.StudyError`) or 1 (a :class:`~manipulability.errors.DesignError` while
    running: one line per failed design problem, the rest written), one line on stderr per problem, never a
    traceback, never a foreign exception (the CLI shows those as ``study failed (TypeName): ...``).
(b) Random mutations of valid study files that make them invalid (a required key deleted, a key duplicated, an
    unknown key added, a value of the wrong type, a NUL or non-UTF-8 byte, truncation inside a flow mapping, a
    duplicated actuator) are refused by ``actdesign check`` with exit code 2, one line per problem (a summary line
    first when there are several) naming a key or the file, nothing written; (c) free mutations (random byte
    edits, any key deleted) either pass or are refused with exit code 2, never a traceback.

Reproducible: ``derandomize=True``, no example database, no deadline. About 650 examples in all.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from optimize.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, main
from optimize.study.errors import MAX_LISTED

HERE = Path(__file__).parent
FUZZ = settings(deadline=None, print_blob=False,  # repeatable under make test: see conftest.py
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _assert_own_error(code: int, out: str, err: str, context: str):
    """Our own error on stderr, never a traceback: one line; or, for a file with several problems (exit 2), a
    summary line saying how many followed by one indented line per problem; or one line per failed design problem
    (exit 1)."""
    assert "Traceback" not in err and "Traceback" not in out, context
    assert err.endswith("\n"), f"{context}: stderr {err!r}"
    assert err.startswith("actdesign: "), err
    # a foreign exception (not a DesignError) is shown as "study failed (TypeName): ..."
    assert "study failed (" not in err, f"{context}: not one of our error types: {err!r}"
    lines = err.splitlines()
    if len(lines) == 1:
        return
    if code == EXIT_BAD_INPUT:
        many = re.search(r": (\d+) problems: ", lines[0])
        assert many, f"{context}: stderr {err!r}"
        n = int(many.group(1))
        assert len(lines) == 1 + min(n, MAX_LISTED) + (n > MAX_LISTED), f"{context}: stderr {err!r}"
        assert all(ln.startswith("  - ") for ln in lines[1:1 + min(n, MAX_LISTED)]), f"{context}: stderr {err!r}"
    else:
        assert all(ln.startswith("actdesign: problem ") and " failed: " in ln for ln in lines), \
            f"{context}: stderr {err!r}"


# ====================================================================================================================
# (a) random valid small studies
# ====================================================================================================================
def _num(draw, lo: float, hi: float):
    x = draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))
    return draw(st.sampled_from([x, round(x, 3), f"{round(x, 3)}"]))


@st.composite
def studies(draw) -> dict:
    n = draw(st.integers(2, 3))
    joints = [f"joint{i + 1}" for i in range(n)]
    arm = {"type": "planar", "lengths": [_num(draw, 0.2, 2.0) for _ in range(n)],
           "masses": [_num(draw, 0.1, 3.0) for _ in range(n)]}
    if draw(st.integers(0, 3)) == 0:
        arm["gravity"] = draw(st.sampled_from([0, 9.81, -3.5]))
    # mostly one mono-articular actuator per joint plus a few multi-articular ones; sometimes any spans at all
    mono = draw(st.integers(0, 3)) > 0
    m = n + draw(st.integers(0, 2)) if mono else draw(st.integers(1, 5))
    with_speed = draw(st.booleans())
    acts = []
    for j in range(m):
        if mono and j < n:
            span = [joints[j]]
        else:
            span = draw(st.lists(st.sampled_from(joints), min_size=1, max_size=n, unique=True))
        coeffs = {jn: draw(st.sampled_from([1, -1, 0.5, 2, "2/3", -0.8])) for jn in span}
        kind = draw(st.sampled_from(["value", "box", "free"]))
        v = draw(st.sampled_from([0.3, 0.5, 1, 2, 15]))
        if kind == "value":
            limit = v
        elif kind == "box":
            limit = {"lower": draw(st.sampled_from([0, -v, -0.5 * v])), "upper": v}
        else:
            limit = {"value": v, "bounds": [0, 2 * v]}
        a = {"name": f"act_{j}", "joints": coeffs, "limit": limit}
        if with_speed:
            a["speed_limit"] = draw(st.sampled_from([1, 2.5]))
        acts.append(a)
    names = [a["name"] for a in acts]
    kind = draw(st.sampled_from(["list", "sweep", "random", "grid"]))
    if kind == "list":
        postures = {"type": "list", "angles": draw(st.lists(
            st.lists(st.sampled_from([-120, -30, 0, 10, 45, 90, 135, 170]), min_size=n, max_size=n),
            min_size=1, max_size=3))}
    elif kind == "sweep":
        postures = {"type": "sweep", "fixed": {jn: 30 for jn in joints[1:] if jn != "joint2"} | {"joint1": 30},
                    "sweep": {"joint": "joint2", "start": draw(st.sampled_from([0, 5, 20])),
                              "stop": draw(st.sampled_from([90, 175, 180])), "num": draw(st.integers(1, 4))}}
        postures["fixed"].pop("joint2", None)
    elif kind == "random":
        postures = {"type": "random", "count": draw(st.integers(1, 4)), "seed": draw(st.integers(0, 9)),
                    "ranges": {jn: [-150, 150] for jn in joints}}
    else:
        postures = {"type": "grid", "fixed": {jn: 20 for jn in joints[2:]},
                    "axes": {"joint1": {"start": 0, "stop": 60, "num": 2},
                             "joint2": {"start": 30, "stop": 150, "num": draw(st.integers(1, 2))}}}
    measures = draw(st.lists(st.sampled_from(["MFE", "DME", "IME"] + (["velocity"] if with_speed else [])),
                             min_size=1, max_size=3, unique=True))
    evaluate = {"measures": measures,
                "representations": draw(st.lists(st.sampled_from(["ellipsoid", "polytope"]), min_size=1,
                                                 max_size=2, unique=True))}
    if "IME" in measures:
        evaluate["payload_mass"] = 0.5
    study = {"name": "fuzz", "seed": draw(st.integers(0, 3)), "arm": arm, "actuators": acts, "postures": postures,
             "evaluate": evaluate, "tables": ["designs", "indices", "optimum"]}
    designs = []
    for i in range(draw(st.integers(0, 2))):
        own = draw(st.lists(st.sampled_from(names), min_size=1, max_size=len(names), unique=True))
        if mono and draw(st.integers(0, 3)) > 0:  # mostly keep the joint actuators
            own = names[:n] + [a for a in own if a not in names[:n]]
        d = {"name": f"design_{i}", "actuators": own}
        d["c_comp"] = draw(st.sampled_from([1, "sqrt(2)", 1.2, "inscribed"]))
        designs.append(d)
    if "velocity" in measures:  # the automatic conventional arm has no speed limits: give a baseline that has
        designs.insert(0, {"name": "own_baseline", "baseline": True})
    if designs:
        study["designs"] = designs
    if draw(st.integers(0, 4)) == 0:  # a design problem now and then (tens of ms each)
        study["optimize"] = [{"name": "p", "objective": {
            "measure": draw(st.sampled_from(["MFE", "DME"])),
            "index": draw(st.sampled_from(["w_m", "w_v", "w_r"])),
            "representation": draw(st.sampled_from(["ellipsoid", "polytope"]))},
            "solver": {"starts": draw(st.integers(1, 2))}}]
    return study


@settings(FUZZ, max_examples=220)
@given(study=studies())
def test_random_valid_studies_run_or_fail_with_our_errors(study):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_text(yaml.safe_dump(study, sort_keys=False))
        out = Path(tmp) / "out"
        code, o, e = _cli(["run", str(path), "--out", str(out), "--no-figures"])
        context = yaml.safe_dump(study, default_flow_style=True, width=10_000)
        event(f"exit {code}" + (f": {e.split(': ', 2)[-1][:40]}" if code else ""))
        assert code in (EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT), (code, e, context)
        if code == EXIT_OK:
            assert e == "", e
            doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
            assert doc["study"]["name"] == "fuzz" and doc["postures"]["count"] >= 1
            assert (out / "report.md").is_file() and (out / "indices.csv").is_file()
        else:
            _assert_own_error(code, o, e, context)
            if code == EXIT_FAILED and out.exists() and any(out.iterdir()):  # failed design problems, the rest written
                run = json.loads((out / "run.json").read_text(encoding="utf-8"))
                assert len(run["failed_problems"]) == len(e.splitlines()) >= 1, context
            else:
                assert not out.exists() or not any(out.iterdir()), context


# ====================================================================================================================
# (b) mutations that make a valid file invalid, (c) free mutations
# ====================================================================================================================
SEEDS = {
    "small": (HERE / "bad_inputs" / "good_study.yaml").read_text(encoding="utf-8"),
    "rich": yaml.safe_dump({
        "name": "rich_seed",
        "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5], "gravity": 0.0},
        "actuators": [
            {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
            {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": "2/3", "bounds": [0, 2]}},
            {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": {"lower": -0.5, "upper": 0.8}},
        ],
        "designs": [{"name": "conventional", "actuators": ["shoulder", "elbow"],
                     "limits": {"shoulder": 1, "elbow": 1}, "baseline": True},
                    {"name": "case1", "c_comp": "sqrt(2)"}],
        "postures": {"type": "sweep", "fixed": {"joint1": 30},
                     "sweep": {"joint": "joint2", "start": 5, "stop": 175, "num": 4}},
        "evaluate": {"measures": ["MFE", "DME", "IME"], "payload_mass": 0.5},
        "optimize": [{"name": "split", "start": "case1", "budget": 2,
                      "objective": {"measure": "MFE", "index": "w_v", "c_comp": "sqrt(2)"},
                      "solver": {"starts": 2}}],
        "figures": [{"kind": "indices", "measure": "MFE"}],
    }, sort_keys=False),
}
REQUIRED = [("arm",), ("actuators",), ("postures",), ("arm", "type"), ("arm", "lengths"), ("arm", "masses"),
            ("actuators", 0, "name"), ("actuators", 0, "joints"), ("actuators", 1, "limit"), ("postures", "type")]


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    else:
        yield path, node


def _mappings(node, path=()):
    if isinstance(node, dict):
        yield path, node
        for k, v in node.items():
            yield from _mappings(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _mappings(v, path + (i,))


def _get(node, path):
    for p in path:
        node = node[p]
    return node


@st.composite
def invalid_mutants(draw) -> tuple[str, bytes]:
    seed = draw(st.sampled_from(sorted(SEEDS)))
    text = SEEDS[seed]
    data = yaml.safe_load(text)
    kind = draw(st.sampled_from(["delete_required", "duplicate_key", "unknown_key", "wrong_type", "bad_byte",
                                 "truncate_flow", "duplicate_actuator", "nan", "negative_limit"]))
    if kind == "delete_required":
        path = draw(st.sampled_from([p for p in REQUIRED if _has(data, p)]))
        del _get(data, path[:-1])[path[-1]]
        return f"{seed}:{kind}:{path}", yaml.safe_dump(data, sort_keys=False).encode()
    if kind == "duplicate_key":
        lines = text.splitlines(keepends=True)
        top = [i for i, ln in enumerate(lines) if ln[:1].isalpha() and ":" in ln]
        i = draw(st.sampled_from(top))
        j = i + 1
        while j < len(lines) and (lines[j].startswith(" ") or lines[j].startswith("-")):
            j += 1
        block = "".join(lines[i:j])
        return f"{seed}:{kind}:{lines[i].split(':')[0]}", (text + block).encode()
    if kind == "unknown_key":
        path, mapping = draw(st.sampled_from(list(_mappings(data))))
        mapping[draw(st.sampled_from(["zzz_unknown", "Lengths", "limits_", "typo"]))] = 1
        return f"{seed}:{kind}:{path}", yaml.safe_dump(data, sort_keys=False).encode()
    if kind == "wrong_type":
        path, value = draw(st.sampled_from(list(_leaves(data))))
        if isinstance(value, bool) or not isinstance(value, str):
            new = draw(st.sampled_from(["abc", [1, [2]], {"x": []}] + ([] if isinstance(value, bool) else [True])))
        else:
            new = draw(st.sampled_from([[1, [2]], {"x": []}]))
        _get(data, path[:-1])[path[-1]] = new
        return f"{seed}:{kind}:{path}={new!r}", yaml.safe_dump(data, sort_keys=False).encode()
    if kind == "bad_byte":
        raw = text.encode()
        pos = draw(st.integers(0, len(raw)))
        bad = draw(st.sampled_from([b"\x00", b"\xff", b"\xc3", b"\xfe\xfe", b"\x80abc"]))
        return f"{seed}:{kind}:{pos}:{bad!r}", raw[:pos] + bad + raw[pos:]
    if kind == "truncate_flow":
        text = SEEDS["small"]  # written in flow style
        spans = [(i + ln.index("{") + 1, i + ln.rindex("}")) for i, ln in _line_offsets(text)
                 if "{" in ln and "}" in ln and ln.index("{") < ln.rindex("}") - 1]
        a, b = draw(st.sampled_from(spans))
        pos = draw(st.integers(a, b - 1))
        return f"{seed}:{kind}:{pos}", text[:pos].encode()
    if kind == "duplicate_actuator":
        data["actuators"].append(dict(data["actuators"][draw(st.integers(0, len(data["actuators"]) - 1))]))
        return f"{seed}:{kind}", yaml.safe_dump(data, sort_keys=False).encode()
    if kind == "nan":
        path, _ = draw(st.sampled_from([(p, v) for p, v in _leaves(data)
                                        if isinstance(v, (int, float)) and not isinstance(v, bool)]))
        _get(data, path[:-1])[path[-1]] = draw(st.sampled_from([float("nan"), float("inf"), float("-inf")]))
        return f"{seed}:{kind}:{path}", yaml.safe_dump(data, sort_keys=False).encode()
    # negative_limit
    j = draw(st.integers(0, len(data["actuators"]) - 1))
    data["actuators"][j]["limit"] = draw(st.sampled_from([-1, 0, "-2/3", {"value": -1}, {"lower": 1, "upper": 0}]))
    return f"{seed}:{kind}:{j}", yaml.safe_dump(data, sort_keys=False).encode()


def _has(data, path) -> bool:
    try:
        _get(data, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def _line_offsets(text: str):
    off = 0
    for ln in text.splitlines(keepends=True):
        yield off, ln
        off += len(ln)


def _check(raw: bytes) -> tuple[int, str, str, bool]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mutant.yaml"
        path.write_bytes(raw)
        old = os.getcwd()
        os.chdir(tmp)
        try:
            code, o, e = _cli(["check", str(path)])
        finally:
            os.chdir(old)
        untouched = sorted(p.name for p in Path(tmp).iterdir()) == ["mutant.yaml"]
    return code, o, e, untouched


@settings(FUZZ, max_examples=280)
@given(mutant=invalid_mutants())
def test_invalid_mutations_are_refused_in_one_line(mutant):
    what, raw = mutant
    code, o, e, untouched = _check(raw)
    assert code == EXIT_BAD_INPUT, (what, code, e)
    _assert_own_error(code, o, e, what)
    assert untouched, what


@st.composite
def free_mutants(draw) -> tuple[str, bytes]:
    seed = draw(st.sampled_from(sorted(SEEDS)))
    raw = bytearray(SEEDS[seed].encode())
    edits = []
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "delete", "insert", "truncate", "drop_key"]))
        pos = draw(st.integers(0, max(0, len(raw) - 1)))
        if op == "flip" and raw:
            raw[pos] = draw(st.integers(0, 255))
        elif op == "delete" and raw:
            del raw[pos: pos + draw(st.integers(1, 20))]
        elif op == "insert":
            raw[pos:pos] = draw(st.binary(min_size=1, max_size=8))
        elif op == "truncate":
            del raw[pos:]
        elif op == "drop_key":
            try:
                data = yaml.safe_load(bytes(raw).decode())
                path, _ = draw(st.sampled_from(list(_leaves(data))))
                parent = _get(data, path[:-1])
                parent.pop(path[-1])
                raw = bytearray(yaml.safe_dump(data, sort_keys=False).encode())
            except Exception:  # noqa: BLE001 - the text is already broken: leave it
                pass
        edits.append(f"{op}@{pos}")
    return f"{seed}:{','.join(edits)}", bytes(raw)


@settings(FUZZ, max_examples=180)
@given(mutant=free_mutants())
def test_free_mutations_pass_or_are_refused_never_crash(mutant):
    what, raw = mutant
    code, o, e, untouched = _check(raw)
    assert untouched, what
    if code == EXIT_OK:
        assert e == "", (what, e)
    else:
        assert code == EXIT_BAD_INPUT, (what, code, e)
        _assert_own_error(code, o, e, what)
