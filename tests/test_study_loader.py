"""The safe YAML loader: every hostile or broken file is refused with one line, in bounded time, naming the key."""

from __future__ import annotations

import sys

import pytest

from optimize.study.errors import StudyError
from optimize.study.loader import MAX_ALIASES, MAX_BYTES, MAX_DEPTH, parse_yaml, read_yaml

GOOD = """
arm: {type: planar, lengths: [1, 1], masses: [1, 0.5]}
actuators:
  - {name: a, joints: {joint1: 1}, limit: 1}
postures: {type: list, angles: [[30, 60]]}
"""


class _WorkExceeded(BaseException):
    """More function calls than the budget: the loader did unbounded work (raised through any except clause)."""


def _within_calls(budget: int, fn) -> int:
    """Run ``fn()`` counting the function calls it makes (Python and C); stop it with :class:`_WorkExceeded` past
    ``budget``, so a regression fails at once instead of hanging. Returns the number of calls."""
    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        if event in ("call", "c_call"):
            calls += 1
            if calls > budget:
                raise _WorkExceeded(f"more than {budget} calls")

    sys.setprofile(count)
    try:
        fn()
    finally:
        sys.setprofile(None)
    return calls


#: Calls the loader may make to refuse a hostile file: the refusals below take a few 10^4; the alias bomb expanded
#: would take 10^8 and more, the 100000 nested lists composed some 10^6.
CALL_BUDGET = 1_000_000


def _refused(text_or_bytes, tmp_path, match: str) -> StudyError:
    p = tmp_path / "s.yaml"
    if isinstance(text_or_bytes, bytes):
        p.write_bytes(text_or_bytes)
    else:
        p.write_text(text_or_bytes, encoding="utf-8")
    with pytest.raises(StudyError, match=match) as info:
        read_yaml(p)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert msg.startswith(str(p)), msg  # names the file
    return info.value


def test_good_file_gives_plain_data(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(GOOD)
    data = read_yaml(p)
    assert data["arm"]["lengths"] == [1, 1]
    assert data["postures"]["angles"] == [[30, 60]]


def test_dates_stay_strings():
    assert parse_yaml("name: 2024-01-01\n") == {"name": "2024-01-01"}


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("# only a comment\n", "empty"),
    ("- a\n- b\n", "mapping .* at the top level, got a list"),
    ("42\n", "at the top level, got a single value"),
    ("arm: [1, 2\n", "not valid YAML"),
    ("a: b: c\n", "not valid YAML"),
    ("arm: {type: planar\n", "not valid YAML"),
    ("a: 1\n---\nb: 2\n", "not valid YAML"),  # two documents
    ("\tarm: 1\n", "not valid YAML"),
])
def test_broken_yaml(tmp_path, text, match):
    _refused(text, tmp_path, match)


def test_duplicate_key_names_the_path(tmp_path):
    e = _refused("arm: {type: planar}\nactuators:\n  - name: a\n    name: b\n", tmp_path, "duplicate key")
    assert e.key == "actuators[0].name"
    assert "lines 3 and 4" in e.message


def test_duplicate_top_level_key(tmp_path):
    e = _refused("seed: 1\nseed: 2\n", tmp_path, "duplicate key")
    assert e.key == "seed"


@pytest.mark.parametrize("tag", ["!!python/object/apply:os.system", "!!python/object:os.system",
                                 "!!python/name:os.system", "!!python/module:os"])
def test_python_tags_refused_and_never_run(tmp_path, tag):
    marker = tmp_path / "pwned"
    text = f"name: {tag} [\"touch {marker}\"]\n"
    e = _refused(text, tmp_path, "never construct Python objects")
    assert e.key == "name"
    assert not marker.exists()


@pytest.mark.parametrize("text", ["a: !!binary aGVsbG8=\n", "a: !!set {x, y}\n", "a: !custom 3\n",
                                  "a: !!omap [x: 1]\n", "a: !!timestamp 2001-12-14\n"])
def test_other_tags_refused(tmp_path, text):
    _refused(text, tmp_path, "tag .* is not allowed")


def test_alias_bomb_fails_fast(tmp_path):
    # "billion laughs": 9 levels of 9 aliases each would expand to 9^9 strings
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, 10):
        refs = ",".join([f"*a{i - 1}"] * 9)
        lines.append(f"a{i}: &a{i} [{refs}]")
    assert _within_calls(CALL_BUDGET, lambda: _refused("\n".join(lines) + "\n", tmp_path, "alias")) < CALL_BUDGET


def test_few_aliases_under_budget_are_fine():
    data = parse_yaml("base: &l {value: 1, bounds: [0, 2]}\nx: *l\ny: *l\n")
    assert data["x"] == data["y"] == {"value": 1, "bounds": [0, 2]}


def test_expanded_size_cap(tmp_path):
    # few aliases, but each to a big list: refused by the expanded-size cap
    big = "[" + ",".join(["1"] * 5000) + "]"
    text = f"a: &a {big}\n" + "".join(f"b{i}: *a\n" for i in range(MAX_ALIASES - 10))
    _refused(text, tmp_path, "expands to more than")


def test_recursive_alias(tmp_path):
    _refused("a: &a [1, *a]\n", tmp_path, "recursive alias")


def test_deep_nesting(tmp_path):
    depth = MAX_DEPTH + 5
    _refused("a: " + "[" * depth + "]" * depth + "\n", tmp_path, "nested deeper")
    _refused("a: " + "{x: " * depth + "1" + "}" * depth + "\n", tmp_path, "nested deeper")


def test_very_deep_nesting_is_bounded(tmp_path):
    depth = 100_000
    text = "a: " + "[" * depth + "]" * depth + "\n"
    assert _within_calls(CALL_BUDGET, lambda: _refused(text, tmp_path, "nested")) < CALL_BUDGET


def test_size_cap_checked_before_parsing(tmp_path):
    p = tmp_path / "big.yaml"
    p.write_bytes(b"a: [" + b"1," * (MAX_BYTES // 2) + b"1]\n")
    with pytest.raises(StudyError, match=f"more than the limit of {MAX_BYTES} bytes"):
        read_yaml(p)


@pytest.mark.parametrize("raw, match", [
    (b"name: caf\xe9\n", "not UTF-8"),
    (b"\xff\xfe\x00a\x00:\x00 \x001\x00", "not UTF-8"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "not UTF-8|binary"),
    (b"a: 1\x00\n", "binary data"),
    (b"a: \x07bell\n", "not a text file"),
])
def test_binary_and_non_utf8(tmp_path, raw, match):
    _refused(raw, tmp_path, match)


def test_utf8_bom_is_accepted(tmp_path):
    p = tmp_path / "bom.yaml"
    p.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert "arm" in read_yaml(p)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(StudyError, match="no such file"):
        read_yaml(tmp_path / "nope.yaml")
    with pytest.raises(StudyError, match="is a folder"):
        read_yaml(tmp_path)


def test_non_string_key_refused_by_schema(tmp_path):
    from optimize.study.loader import validate_study

    data = parse_yaml(GOOD + "1: 2\n")
    with pytest.raises(StudyError, match="expected names as keys"):
        validate_study(data)


def test_complex_key_refused(tmp_path):
    _refused("? [a, b]\n: 1\n", tmp_path, "key must be a plain name")


def test_a_document_too_large_without_aliases_is_not_called_an_alias_bomb(tmp_path):
    """A hostile tester's 100000 postures written out (no alias) were refused as "through aliases; (alias bomb?)"."""
    e = _refused("name: big\npostures: {type: list, angles: [" + ", ".join(["[30, 60]"] * 70000) + "]}\n", tmp_path,
                 "more than")
    assert "alias" not in str(e) and "more than 200000 values (at postures.angles)" in str(e)
    assert "at most 20000 postures" in str(e)
