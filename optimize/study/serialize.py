"""Byte-deterministic JSON for results files: sorted keys, fixed float formatting, no timestamps.

Floats are written with 12 significant digits (``format(x, ".12g")``), so the same numbers give the same bytes on
every run. JSON cannot hold NaN or infinity, and results.json never does: :func:`dumps` has ``allow_nan=False``
semantics (a non-finite float raises :class:`NonFiniteError` naming its path), and :func:`null_non_finite` is how a
writer says on purpose that a value is undefined (``null``, with the list of paths for a note).
:func:`to_plain` turns dataclasses, numpy arrays and :class:`~manipulability.Actuation` objects into plain data.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from manipulability.actuation import Actuation

__all__ = ["to_plain", "dumps", "fmt_float", "null_non_finite", "NonFiniteError", "FLOAT_DIGITS"]

FLOAT_DIGITS = 12


class NonFiniteError(ValueError):
    """A NaN or an infinity met by :func:`dumps` (JSON cannot hold it); ``path`` is where (``indices.a.MFE...``)."""

    def __init__(self, path: str, value: float):
        self.path = path
        super().__init__(f"results hold a non-finite value ({value}) at {path}; JSON cannot hold it")


def fmt_float(x: float) -> str:
    """A float as text with :data:`FLOAT_DIGITS` significant digits ("inf"/"nan" as quoted strings, for CSV files;
    :func:`dumps` refuses them)."""
    x = float(x)
    if math.isnan(x):
        return '"nan"'
    if math.isinf(x):
        return '"inf"' if x > 0 else '"-inf"'
    if x == 0:
        return "0.0"
    text = format(x, f".{FLOAT_DIGITS}g")
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text


def to_plain(obj: Any, *, skip: frozenset[str] = frozenset()) -> Any:
    """Plain JSON-able data (dict/list/str/int/float/bool/None) from results objects.

    ``skip`` names dataclass fields left out everywhere (e.g. wall-clock ``time``, kept out of results.json).
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return to_plain(obj.tolist(), skip=skip)
    if isinstance(obj, Actuation):
        varying = bool(getattr(obj, "posture_dependent", False))
        return {
            "names": list(obj.names),
            # A(q) has no one matrix: results.json summarises it per design over the study's postures (report.py)
            "alignment": None if varying else obj.alignment.tolist(),
            "lower": obj.lower.tolist(),
            "upper": obj.upper.tolist(),
            "half_range": obj.half_range.tolist(),
            "total_output": obj.total_output,
            "speed_limits": None if obj.speed_limits is None else obj.speed_limits.tolist(),
        }
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):  # a field marked omit_if_empty only where set
        return {f.name: to_plain(getattr(obj, f.name), skip=skip) for f in dataclasses.fields(obj)
                if f.name not in skip and not f.name.startswith("_")
                and not (f.metadata.get("omit_if_empty") and not getattr(obj, f.name))}
    if isinstance(obj, Mapping):
        return {_key(k): to_plain(v, skip=skip) for k, v in obj.items() if _key(k) not in skip}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v, skip=skip) for v in obj]
    if hasattr(obj, "label") and hasattr(obj, "measure"):  # an Objective-like object
        return {"label": obj.label}
    return repr(obj)


def _key(k) -> str:
    """Mapping keys as text; a tuple key ``("MFE", "ellipsoid", "w_v", "mean")`` becomes ``MFE/ellipsoid/w_v/mean``."""
    if isinstance(k, tuple):
        return "/".join(str(x) for x in k)
    return str(k)


def _path(path: str, part) -> str:
    return f"{path}[{part}]" if isinstance(part, int) else (f"{path}.{part}" if path else str(part))


def null_non_finite(obj: Any, path: str = "") -> tuple[Any, list[str]]:
    """Plain data with every NaN and infinity replaced by ``None``, and the paths of those values (in order)."""
    found: list[str] = []

    def walk(o: Any, where: str) -> Any:
        if isinstance(o, float) and not math.isfinite(o):
            found.append(where)
            return None
        if isinstance(o, dict):
            return {k: walk(v, _path(where, str(k))) for k, v in o.items()}
        if isinstance(o, list):
            return [walk(v, _path(where, i)) for i, v in enumerate(o)]
        return o

    return walk(obj, path), found


def _scalar(obj: Any, path: str) -> str:
    """JSON text of a scalar (``allow_nan=False``: a NaN or an infinity raises :class:`NonFiniteError`)."""
    if obj is None:
        return "null"
    if obj is True or obj is False:
        return "true" if obj else "false"
    if isinstance(obj, int):
        return str(obj)
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise NonFiniteError(path or "(top level)", obj)
        return fmt_float(obj)
    if isinstance(obj, str):
        return json.dumps(obj, ensure_ascii=False)
    raise TypeError(f"not plain data: {type(obj).__name__}")


def _write(obj: Any, out: list[str], indent: int, level: int, path: str = "") -> None:
    pad = " " * (indent * (level + 1))
    end = " " * (indent * level)
    if isinstance(obj, dict):
        if not obj:
            out.append("{}")
            return
        out.append("{\n")
        items = sorted(obj.items())
        for i, (k, v) in enumerate(items):
            out.append(f"{pad}{json.dumps(str(k), ensure_ascii=False)}: ")
            _write(v, out, indent, level + 1, _path(path, str(k)))
            out.append(",\n" if i < len(items) - 1 else "\n")
        out.append(end + "}")
    elif isinstance(obj, list):
        if not obj:
            out.append("[]")
            return
        if all(not isinstance(v, (dict, list)) for v in obj):  # numbers on one line
            out.append("[" + ", ".join(_scalar(v, _path(path, i)) for i, v in enumerate(obj)) + "]")
            return
        out.append("[\n")
        for i, v in enumerate(obj):
            out.append(pad)
            _write(v, out, indent, level + 1, _path(path, i))
            out.append(",\n" if i < len(obj) - 1 else "\n")
        out.append(end + "]")
    else:
        out.append(_scalar(obj, path))


def dumps(obj: Any, indent: int = 1) -> str:
    """Deterministic JSON text of plain data (see the module docstring), ending in a newline.

    Raises
    ------
    NonFiniteError
        when the data hold a NaN or an infinity (``allow_nan=False``; :func:`null_non_finite` first to write them as
        ``null`` on purpose).
    """
    out: list[str] = []
    _write(to_plain(obj), out, indent, 0)
    return "".join(out) + "\n"
