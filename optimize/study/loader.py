"""Reading study files safely: size cap, strict UTF-8, a YAML loader that builds only plain data.

YAML written by others is hostile until proven otherwise. :func:`read_yaml` therefore

* refuses files over :data:`MAX_BYTES` before parsing anything (and never reads more than that);
* decodes strictly as UTF-8 (a leading byte-order mark is allowed) and refuses binary data (NUL bytes);
* parses with a subclass of ``yaml.SafeLoader`` (no Python object tags: ``!!python/...`` is refused with a message
  that says so; any other non-standard tag too), with dates left as strings;
* supports merge keys (``<<: *base``, ``<<: [*a, *b]``; keys written beside them override the merged ones) and refuses
  a merge of anything but mappings with one line naming the line;
* refuses integers longer than :data:`MAX_INT_DIGITS` characters (naming the line);
* refuses duplicate keys (PyYAML silently keeps the last one), more than :data:`MAX_ALIASES` aliases, nesting deeper
  than :data:`MAX_DEPTH`, recursive aliases, and documents whose alias-expanded size exceeds :data:`MAX_NODES` nodes
  (a "billion laughs" file is rejected after composing a few hundred nodes, in bounded time and memory);
* requires one document whose top level is a mapping.

:func:`load_study` then validates the mapping with :class:`~optimize.study.schema.Study` and resolves it against the
arm (:func:`optimize.study.resolve.resolve_study`). Every failure is a :class:`~optimize.study.errors.StudyError`
naming the key path, one line per problem; validation reports every problem of the file at once (resolution, which
needs a valid file, every problem of the checks that do not build on each other).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from manipulability.errors import DesignError

from .errors import StudyError
from .resolve import ResolvedStudy, resolve_study
from .schema import Study, validation_problems

__all__ = ["MAX_BYTES", "MAX_ALIASES", "MAX_DEPTH", "MAX_NODES", "MAX_INT_DIGITS", "read_yaml", "parse_yaml",
           "validate_study", "load_study"]

log = logging.getLogger(__name__)

#: Largest study file accepted [bytes].
MAX_BYTES = 1 << 20
#: Most aliases (``*name``) one file may use.
MAX_ALIASES = 100
#: Deepest nesting of lists and mappings.
MAX_DEPTH = 32
#: Most nodes of the document once aliases are expanded.
MAX_NODES = 200_000
#: Most characters of an integer (Python refuses to read integers of more than 4300 digits; a study needs 13).
MAX_INT_DIGITS = 100

_CORE = "tag:yaml.org,2002:"
_ALLOWED_TAGS = {_CORE + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "merge")}


class _StudyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with budgets on aliases and depth; timestamps stay strings."""

    yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (_CORE + "timestamp", _CORE + "value")]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream):
        super().__init__(stream)
        self._n_aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._n_aliases += 1
            if self._n_aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise StudyError("", f"line {mark.line + 1}: more than {MAX_ALIASES} aliases (*name); refused to "
                                     "guard against alias bombs")
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise StudyError("", f"line {mark.line + 1}: lists and mappings nested deeper than {MAX_DEPTH} "
                                     "levels; a study needs far fewer")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _tag_text(tag: str) -> str:
    return "!!" + tag[len(_CORE):] if tag.startswith(_CORE) else tag


def _key_text(path: list) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + str(p)
    return out or "(top level)"


def _check_nodes(root: yaml.Node) -> None:
    """Walk the composed node graph once: tags, keys, duplicates, recursion and the alias-expanded size."""
    size: dict[int, int] = {}
    active: set[int] = set()
    shared = [False]
    # iterative post-order walk: (node, path, children_done)
    stack: list[tuple[yaml.Node, list, bool]] = [(root, [], False)]
    while stack:
        node, path, done = stack.pop()
        nid = id(node)
        if done:
            active.discard(nid)
            size[nid] = 1 + sum(size[id(k)] for k in _children(node))
            if size[nid] > MAX_NODES:
                where = _key_text(path)
                raise StudyError("", f"the document expands to more than {MAX_NODES} values through aliases; "
                                     "refused (alias bomb?)" if shared[0] else
                                 f"the document holds more than {MAX_NODES} values (at {where}); a study needs far "
                                 "fewer: a posture list holds at most 20000 postures, and a sweep, grid or random "
                                 "set describes many in a few lines")
            continue
        if nid in size:
            shared[0] = True  # a node reached twice: an alias
            continue
        if nid in active:
            raise StudyError(_key_text(path), "a recursive alias (a structure that contains itself) is not allowed")
        _check_tag(node, path)
        active.add(nid)
        stack.append((node, path, True))
        stack += _child_entries(node, path)


def _children(node: yaml.Node) -> list[yaml.Node]:
    """The nodes directly below ``node`` (keys and values of a mapping, items of a list)."""
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_tag(node: yaml.Node, path: list) -> None:
    """Only the plain YAML tags: a Python object tag, or any other, is refused naming its line."""
    tag = node.tag
    if tag == _CORE + "int" and isinstance(node, yaml.ScalarNode) and len(node.value) > MAX_INT_DIGITS:
        raise StudyError(_key_text(path), f"line {node.start_mark.line + 1}: an integer of {len(node.value)} "
                                          f"characters; a study's numbers have at most {MAX_INT_DIGITS} digits")
    if tag in _ALLOWED_TAGS:
        return
    line = node.start_mark.line + 1
    shown = _tag_text(tag)
    if "python/" in tag:
        raise StudyError(_key_text(path), f"line {line}: YAML tag {shown} is refused: study files are plain "
                                          "data and never construct Python objects")
    raise StudyError(_key_text(path), f"line {line}: YAML tag {shown} is not allowed; a study uses only "
                                      "plain numbers, strings, lists and mappings")


def _child_entries(node: yaml.Node, path: list) -> list[tuple[yaml.Node, list, bool]]:
    """The walk's entries for the children of ``node``, each with its key path; a mapping's keys must be plain
    scalars, each once (a merge key ``<<`` keeps its parent's path)."""
    if isinstance(node, yaml.SequenceNode):
        return [(item, path + [i], False) for i, item in enumerate(node.value)]
    if not isinstance(node, yaml.MappingNode):
        return []
    entries: list[tuple[yaml.Node, list, bool]] = []
    seen: dict[Any, int] = {}
    for key_node, value_node in node.value:
        if key_node.tag == _CORE + "merge":  # "<<: *base": the merged keys belong to this mapping's path
            entries += [(key_node, path, False), (value_node, path, False)]
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            raise StudyError(_key_text(path), f"line {key_node.start_mark.line + 1}: a key must be a plain "
                                              "name, got a list or mapping as a key")
        key = key_node.value
        if key in seen:
            raise StudyError(_key_text(path + [key]), f"duplicate key (lines {seen[key]} and "
                                                      f"{key_node.start_mark.line + 1}); each key may appear once")
        seen[key] = key_node.start_mark.line + 1
        entries += [(key_node, path, False), (value_node, path + [key], False)]
    return entries


def _yaml_error_text(e: yaml.YAMLError) -> str:
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or str(e)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    if isinstance(e, yaml.reader.ReaderError):
        return f"not a text file: control character U+{int(e.character):04X} at character {e.position} is not " \
               "allowed in YAML"
    if "for merging" in str(problem):
        context = getattr(e, "context_mark", None)
        line = f"line {context.line + 1}: " if context is not None else where
        found = str(problem).rsplit("found", 1)[-1].strip()
        return f"{line}a merge key (<<) takes a mapping or a list of mappings (e.g. <<: *base), got {found} ({where}" \
               f"the merged value)"
    if "could not determine a constructor" in str(e):
        return f"{where}this YAML tag is not allowed; a study uses only plain numbers, strings, lists and mappings"
    return f"{where}not valid YAML: {problem}"


def parse_yaml(text: str) -> dict:
    """Parse YAML text into plain data (dict/list/str/int/float/bool/None) with the checks of this module.

    Raises :class:`StudyError` (without a source; :func:`read_yaml` adds the file name).
    """
    if "\x00" in text:
        raise StudyError("", f"binary data (a NUL byte at character {text.index(chr(0))}); expected a YAML text file")
    try:
        loader = _StudyLoader(text)
    except yaml.YAMLError as e:
        raise StudyError("", _yaml_error_text(e)) from None
    try:
        node = loader.get_single_node()
        if node is None:
            raise StudyError("", "the file is empty; expected a YAML mapping of study keys (arm, actuators, "
                                 "postures, ...)")
        _check_nodes(node)
        data = loader.construct_document(node)
    except StudyError:
        raise
    except yaml.YAMLError as e:
        raise StudyError("", _yaml_error_text(e)) from None
    except RecursionError:
        raise StudyError("", f"lists and mappings nested too deeply; at most {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        what = "a list" if isinstance(data, list) else f"a single value ({type(data).__name__})"
        raise StudyError("", f"expected a mapping of study keys (arm, actuators, postures, ...) at the top level, "
                             f"got {what}")
    return data


def read_yaml(path: str | os.PathLike) -> dict:
    """Read and parse a study file with every safety check; errors name the file."""
    p = Path(path)
    source = str(path)
    try:
        if not p.exists():
            raise StudyError("", "no such file", source)
        if p.is_dir():
            raise StudyError("", "is a folder; expected a study file (.yaml)", source)
        if not p.is_file():
            raise StudyError("", "is not a regular file; expected a study file (.yaml)", source)
        st = p.stat()
        if st.st_size > MAX_BYTES:
            raise StudyError("", f"the file has {st.st_size} bytes, more than the limit of {MAX_BYTES} bytes "
                                 "for a study file", source)
        with open(p, "rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as e:
        raise StudyError("", f"cannot read the file: {e.strerror or e}", source) from None
    if len(raw) > MAX_BYTES:
        raise StudyError("", f"the file has more than the limit of {MAX_BYTES} bytes for a study file", source)
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8", errors="strict")
    except UnicodeDecodeError as e:
        raise StudyError("", f"not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); save the study as "
                             "UTF-8", source) from None
    try:
        return parse_yaml(text)
    except StudyError as e:
        raise e.with_source(source) from None


def validate_study(data: dict, source: str | None = None) -> Study:
    """Validate plain data as a :class:`Study`; every problem found goes into one :class:`StudyError` (one line
    per problem, :attr:`StudyError.problems`)."""
    try:
        return Study.model_validate(data)
    except ValidationError as e:
        raise StudyError.of(validation_problems(e), source) from None
    except RecursionError:
        raise StudyError("", f"lists and mappings nested too deeply; at most {MAX_DEPTH} levels", source) from None
    except (TypeError, AttributeError) as e:  # a validator met a shape it did not expect: still bad input
        log.debug("unexpected validation failure", exc_info=True)
        raise StudyError("", f"not a valid study ({type(e).__name__}: {' '.join(str(e).split())})", source) from None


def load_study(path: str | os.PathLike, *, reduced: bool = False) -> ResolvedStudy:
    """Read, validate and resolve a study file: everything a run needs, with every angle in radians.

    Parameters
    ----------
    path : the study file (YAML).
    reduced : shrink the study for quick checks (tests, smoke runs): at most a few postures per posture set, four
        multistarts, three pareto points. Recorded in the results and the content hash.

    Returns
    -------
    ResolvedStudy
        See :mod:`optimize.study.resolve`.

    Raises
    ------
    StudyError
        One line naming the file, the key path and what was expected.
    """
    data = read_yaml(path)
    study = validate_study(data, str(path))
    try:
        return resolve_study(study, source=Path(path), reduced=reduced)
    except StudyError as e:
        raise e.with_source(str(path)) from None
    except DesignError as e:  # resolution only reads and checks: whatever it refuses is bad input
        raise StudyError("", " ".join(str(e).split()), str(path)) from None
