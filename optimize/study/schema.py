r"""The schema of a study file (pydantic v2): what a study names and what each key means.

A study file is a YAML mapping (see ``configs/`` for examples)::

    name: paper_case1_vs_case2
    arm: {type: planar, lengths: [1, 1], masses: [1, 0.5]}
    actuators:
      - {name: shoulder, joints: {joint1: 1}, limit: {value: 0.5, bounds: [0, 2]}}
      - {name: elbow, joints: {joint2: 1}, limit: {value: 0.5, bounds: [0, 2]}}
      - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 1, bounds: [0, 2]}}
    designs: [...]          # reference designs to evaluate side by side
    postures: {type: sweep, fixed: {joint1: 30}, sweep: {joint: joint2, start: 1, stop: 179, num: 179}}
    evaluate: {measures: [MFE, DME, IME], payload_mass: 0.5}
    optimize: [...]         # zero or more design problems
    figures: [...]

**Units.** Every angle in a study file is in **degrees** (postures, joint ranges, joint limits); the loader converts
them to radians once (:func:`optimize.study.loader.load_study`). Lengths are metres, masses kilograms, gravity
m/s^2, actuator limits in the actuator's own unit (N m for a joint torque, N for a muscle force times a moment arm in
metres folded into the coefficients).

The actuators define the columns of the alignment matrix of eq. (10)-(11): actuator ``j`` spanning joints ``i`` with
coefficients :math:`a_{ij}` gives :math:`\tau = A u`. A limit is symmetric (:math:`|u_j| \le L_j`), or a box
``lower <= u_j <= upper`` (a pull-only muscle has ``lower: 0``); ``bounds`` makes it free for the optimiser.

**Singular postures** (Jacobian condition number above 1e8: theta2 = 0 or 180 deg for a 2-link arm) make the DME and
IME maps blow up. ``evaluate.singular: error`` (default) keeps them in the evaluation with a note and fails any design
problem over them, naming them; ``evaluate.singular: skip`` drops them from the whole study, and
``optimize[i].singular: skip`` from one problem only (``singular="skip"`` of :mod:`optimize.api`). The report and
``results.json`` list what was skipped.

Validation happens in two steps: this module checks everything a file can say about itself (types, signs, crossed
limits, names that refer to other entries); :mod:`optimize.study.loader` then checks what needs the arm (joint and
frame names, joint counts, joint limits). Every error becomes one line naming the key path, e.g.
``actuators[2].limit: expected a positive number, got -1`` (:func:`format_validation_error`).
"""

from __future__ import annotations

import copy
import math
import re
from typing import Annotated, Any, Literal, NamedTuple, Sequence, Union, cast

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainValidator,
    TypeAdapter,
    ValidationError,
    ValidatorFunctionWrapHandler,
    model_validator,
)
from pydantic.json_schema import GenerateJsonSchema
from pydantic_core import InitErrorDetails, PydanticCustomError

from manipulability.arms.planar import MAX_LENGTH_SPREAD, MAX_MASS_SPREAD
from manipulability.vocabulary import (
    AGGREGATES,
    C_COMP_POLICIES,
    INDICES,
    MEASURES,
    REPRESENTATIONS,
    TORQUE_MEASURES,
    c_comp_reorders,
)

from .errors import StudyError

__all__ = [
    "Study",
    "PlanarArmSpec",
    "UrdfArmSpec",
    "ActuatorSpec",
    "PointSpec",
    "LineSpec",
    "TableRefSpec",
    "OsimRefSpec",
    "ACTUATOR_SOURCES",
    "LimitSpec",
    "DesignSpec",
    "SweepPostures",
    "GridPostures",
    "ListPostures",
    "RandomPostures",
    "TaskPointPostures",
    "AxisSpec",
    "EvaluateSpec",
    "ObjectiveSpec",
    "SolverSpec",
    "BallSpec",
    "TaskSetSpec",
    "TrajectorySpec",
    "RequirementsSpec",
    "ProblemSpec",
    "FigureSpec",
    "format_validation_error",
    "MAX_POSTURES",
    "MAX_MAGNITUDE",
    "RANGES",
    "Range",
    "MAX_CAPACITY_SPREAD",
    "MAX_LENGTH_SPREAD",
    "MAX_MASS_SPREAD",
    "SINGULAR_POLICIES",
    "SCHEMA_VERSION",
    "NAME_PATTERN",
    "StudySchemaGenerator",
    "json_schema",
    "validation_problems",
]

#: Version of the study-file schema (the ``version`` key).
SCHEMA_VERSION = 1
#: Most postures one study may ask for (all posture sets together).
MAX_POSTURES = 20_000
#: Largest magnitude of any number in a study (far beyond any physical arm in SI units, millimetres or grams).
MAX_MAGNITUDE = 1e12


class Range(NamedTuple):
    """The values a quantity of a study file may take: ``lo <= |x| <= hi`` in ``unit`` (``lo`` 0: zero allowed)."""

    lo: float
    hi: float
    unit: str
    what: str


#: The representable range of every physical quantity of a study file, in one place (docs/STUDY_RANGES.md lists
#: them). Wide enough for any real arm from a micro-manipulator to a crane; beyond them the computation loses its
#: precision (a 1e-300 m link makes the mass matrix singular, a 1e-9 limit beside a 1 N m one makes the paper's
#: ellipsoid infinitely long), so a file outside them is refused when it is loaded, naming the key and the range.
RANGES: dict[str, Range] = {
    "length": Range(1e-6, 1e3, "m", "a link length"),
    "mass": Range(1e-6, 1e6, "kg", "a mass"),
    "gravity": Range(0.0, 1e3, "m/s^2", "a gravitational acceleration"),
    "limit": Range(1e-6, 1e6, "", "an actuator limit"),
    "limit_bound": Range(0.0, 1e6, "", "a limit bound"),
    "speed_limit": Range(1e-6, 1e6, "", "an actuator speed limit"),
    "coefficient": Range(1e-6, 1e3, "", "an alignment coefficient (moment arm)"),
    "budget": Range(1e-6, 1e8, "", "a budget (total output)"),
    "budget_weight": Range(1e-3, 1e3, "", "a budget weight"),
    "c_comp": Range(1e-3, 1e3, "", "c_comp"),
    "weight": Range(0.0, 1e6, "", "a posture weight"),
    "requirement": Range(1e-6, 1e6, "", "a required output (N, m/s^2 or m/s)"),
}
#: Most an actuator's capacity (its limit's half-range times the length of its coefficient column) may differ from
#: another's in one design: beyond it the paper's ellipsoid (whose factor holds the inverse limits) loses its
#: precision, and at 1e8 its long axis becomes infinite.
MAX_CAPACITY_SPREAD = 1e6
_SIGNED = ("gravity", "coefficient")  # quantities whose sign is free: their range bounds the magnitude
#: Representations a design is evaluated with (the inscribed ellipsoid is an objective's representation only).
EVALUATE_REPRESENTATIONS = tuple(r for r in REPRESENTATIONS if r != "mvie")
#: What to do with singular postures (the study's words for optimize.api's singular="raise" / "skip").
SINGULAR_POLICIES = ("error", "skip")

#: What a name in a study is (a study, actuator, design, problem or figure name; a joint or frame name too).
NAME_PATTERN = re.compile(r"\A[A-Za-z_][A-Za-z0-9_.\-]{0,63}\Z")  # \Z: no trailing newline
_NUM = r"[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?"
_ATOM = rf"(?:{_NUM}|sqrt\(\s*(?:{_NUM})\s*\))"
_EXPR_RE = re.compile(rf"^\s*([+-]?)\s*({_ATOM})\s*(?:/\s*({_ATOM}))?\s*$")


# --------------------------------------------------------------------------------------------------------------------
# JSON Schema of what each check accepts (``actdesign schema``, docs/STUDY_FILE.md: :class:`StudySchemaGenerator`)
# --------------------------------------------------------------------------------------------------------------------
def _with_schema(check, schema):
    """Attach to ``check`` the JSON Schema of what it accepts: a dict, or a function of the schema pydantic
    generates for the checked type (a list's items, a model's reference)."""
    vars(check)["json_schema"] = schema
    return check


def _schema_of(check) -> Any:
    """The JSON Schema :func:`_with_schema` attached to ``check`` (``None`` when there is none)."""
    return getattr(check, "__dict__", {}).get("json_schema")


def _number_schema(title: str, lo: float = -MAX_MAGNITUDE, hi: float = MAX_MAGNITUDE) -> dict:
    """A number (``lo <= x <= hi``) or a number written as an expression (``2/3``, ``-sqrt(2)/2``)."""
    return {"title": title, "anyOf": [{"type": "number", "minimum": lo, "maximum": hi}, dict(_EXPRESSION_MARK)]}


#: Where a number may be written as text; :func:`json_schema` puts a reference to ``$defs/NumberExpression`` there
#: (pydantic resolves every ``$ref`` it meets while generating, so the reference is made afterwards).
_EXPRESSION_MARK = {"actdesign_expression": True}
#: A number written as text: a decimal, a fraction, a square root (what :func:`_to_real` reads besides numbers).
_EXPRESSION_SCHEMA = {"title": "number as text: 2/3, sqrt(2), -sqrt(3)/2, 1e-3", "type": "string",
                      "pattern": _EXPR_RE.pattern}


def _range_title(name: str, *, zero: bool = False, positive: bool = False) -> str:
    """``RANGES[name]`` in words, e.g. ``number from 1e-06 to 1000 m`` or ``number of magnitude ... (0 allowed)``."""
    r = RANGES[name]
    unit = f" {r.unit}" if r.unit else ""
    if positive or (r.lo == 0 and name not in _SIGNED):
        return f"number from {r.lo:g} to {r.hi:g}{unit}"
    size = f"magnitude at most {r.hi:g}{unit}" if r.lo == 0 else f"magnitude {r.lo:g} to {r.hi:g}{unit}"
    return f"number of {size}" + (", or 0" if zero and r.lo > 0 else "")


# --------------------------------------------------------------------------------------------------------------------
# Scalar types with one-line messages
# --------------------------------------------------------------------------------------------------------------------
def show(value: Any) -> str:
    """A short description of a value for an error message."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int) and value.bit_length() > 128:  # repr of a huge integer is slow, or refused
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    if isinstance(value, (int, float)):
        text = repr(value)
        return text if len(text) <= 40 else text[:37] + "..."
    if isinstance(value, str):
        text = repr(value)
        return text if len(text) <= 60 else text[:57] + "...'"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    return f"a {type(value).__name__}"


def _err(message: str) -> PydanticCustomError:
    return PydanticCustomError("actdesign", "{message}", {"message": message})


def _keyed(path: str, message: str) -> PydanticCustomError:
    """An error found by a whole-model check, with the key path below the model that is at fault."""
    return PydanticCustomError("actdesign_keyed", "{message}", {"path": path, "message": message})


def _atom(text: str) -> float:
    if text.startswith("sqrt"):
        return math.sqrt(float(text[text.index("(") + 1 : text.rindex(")")]))
    return float(text)


def _to_real(value: Any) -> float:
    if isinstance(value, bool):
        raise _err(f"expected a number, got {show(value)}")
    if isinstance(value, int):
        try:
            out = float(value)
        except OverflowError:
            raise _err(f"expected a finite number, got {show(value)}") from None
    elif isinstance(value, float):
        out = value
    elif isinstance(value, str):
        m = _EXPR_RE.match(value)
        if m is None:
            raise _err(f"expected a number (or a fraction like 2/3, or sqrt(2)), got {show(value)}")
        out = _atom(m.group(2))
        if m.group(3) is not None:
            den = _atom(m.group(3))
            if den == 0:
                raise _err(f"expected a number, got a division by zero in {show(value)}")
            out = out / den
        if m.group(1) == "-":
            out = -out
    else:
        raise _err(f"expected a number, got {show(value)}")
    if not math.isfinite(out):
        raise _err(f"expected a finite number, got {show(value)}")
    if abs(out) > MAX_MAGNITUDE:
        raise _err(f"expected a number of magnitude at most {MAX_MAGNITUDE:g} (check the units), got {show(value)}")
    return out


_with_schema(_to_real, _number_schema("number"))


def _positive(value: Any) -> float:
    out = _to_real(value)
    if out <= 0:
        raise _err(f"expected a positive number, got {show(value)}")
    return out


def _nonnegative(value: Any) -> float:
    out = _to_real(value)
    if out < 0:
        raise _err(f"expected a number >= 0, got {show(value)}")
    return out


def _nonzero(value: Any) -> float:
    out = _to_real(value)
    if out == 0:
        raise _err("expected a non-zero coefficient (leave the joint out instead), got 0")
    return _in_range("coefficient")(out)


_with_schema(_nonzero, _number_schema(_range_title("coefficient") + ", not 0", -RANGES["coefficient"].hi,
                                      RANGES["coefficient"].hi))


def _in_range(name: str, *, zero: bool = False):
    """A check of a number against ``RANGES[name]`` (its magnitude; a sign is the caller's to check). ``zero``: 0 is
    allowed besides the range (an alignment matrix entry, a free bound)."""
    r = RANGES[name]

    def check(value: Any) -> float:
        out = _to_real(value)
        size = abs(out)
        if (size == 0 and zero) or r.lo <= size <= r.hi:
            return out
        unit = f" {r.unit}" if r.unit else ""
        size_word = " in magnitude" if out < 0 or name in _SIGNED else ""
        raise _err(f"expected {r.what} from {r.lo:g} to {r.hi:g}{unit}{size_word} (the representable range of a "
                   f"study), got {show(value)}")

    return _with_schema(check, _number_schema(_range_title(name, zero=zero), -r.hi, r.hi))


def _positive_in(name: str):
    """A positive number within ``RANGES[name]``."""
    inside = _in_range(name)

    def check(value: Any) -> float:
        return inside(_positive(value))

    return _with_schema(check, _number_schema(_range_title(name, positive=True), RANGES[name].lo, RANGES[name].hi))


def _nonnegative_in(name: str):
    """A number >= 0 within ``RANGES[name]`` (0 allowed)."""
    inside = _in_range(name, zero=True)

    def check(value: Any) -> float:
        return inside(_nonnegative(value))

    r = RANGES[name]
    title = f"number from {r.lo:g} to {r.hi:g}" if r.lo == 0 else f"0, or a number from {r.lo:g} to {r.hi:g}"
    return _with_schema(check, _number_schema(title + (f" {r.unit}" if r.unit else ""), 0.0, r.hi))


def _bounded(lo: float, hi: float, unit: str):
    def check(value: Any) -> float:
        out = _to_real(value)
        if not lo <= out <= hi:
            raise _err(f"expected a number from {lo:g} to {hi:g}{' ' + unit if unit else ''}, got {show(value)}")
        return out

    return _with_schema(check, _number_schema(f"number from {lo:g} to {hi:g}{' ' + unit if unit else ''}", lo, hi))


def _int(lo: int, hi: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _err(f"expected an integer from {lo} to {hi}, got {show(value)}")
        if not lo <= value <= hi:
            raise _err(f"expected an integer from {lo} to {hi}, got {show(value)}")
        return value

    title = f"integer {lo}" if lo == hi else f"integer from {lo} to {hi}"
    return _with_schema(check, {"title": title, "type": "integer", "minimum": lo, "maximum": hi})


def _name(value: Any) -> str:
    if not isinstance(value, str):
        raise _err(f"expected a name (ASCII letters, digits, _ . -), got {show(value)}")
    if not NAME_PATTERN.match(value):
        hint = " (no leading or trailing spaces or newlines)" if value.strip() != value else ""
        raise _err(
            f"expected a name of at most 64 ASCII letters, digits, _ . - starting with a letter or _{hint}, got "
            f"{show(value)}"
        )
    return value


_with_schema(_name, {"title": "name", "type": "string", "pattern": "^" + NAME_PATTERN.pattern[2:-2] + "$"})


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise _err(f"expected a string, got {show(value)}")
    if len(value) > 10_000:
        raise _err(f"expected a string of at most 10000 characters, got {len(value)}")
    return value


_with_schema(_text, {"title": "text", "type": "string", "maxLength": 10_000})


def _bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise _err(f"expected true or false, got {show(value)}")
    return value


_with_schema(_bool, {"title": "true or false", "type": "boolean"})


def _pair(kind):
    def check(value: Any) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise _err(f"expected a pair [min, max], got {show(value)}")
        a, b = kind(value[0]), kind(value[1])
        if a > b:
            raise _err(f"expected [min, max] with min <= max, got [{value[0]}, {value[1]}] (crossed)")
        return [a, b]

    return _with_schema(check, _pair_schema(kind))


def _pair_schema(kind, strict: bool = False) -> dict:
    item = _schema_of(kind)
    return {"title": f"[min, max] (min {'<' if strict else '<='} max), each a {item['title']}", "type": "array",
            "items": item, "minItems": 2, "maxItems": 2}


def _strict_pair(value: Any) -> list[float]:
    a, b = _pair(_to_real)(value)
    if a == b:
        raise _err(f"expected [min, max] with min < max, got [{value[0]}, {value[1]}]")
    return [a, b]


_with_schema(_strict_pair, _pair_schema(_to_real, strict=True))


def _check_len(value, min_len: int, max_len: int, what: str):
    if len(value) < min_len:
        raise _err(f"expected at least {min_len} {what}, got {len(value)}")
    if len(value) > max_len:
        raise _err(f"expected at most {max_len} {what}, got {len(value)}")
    return value


def _list(max_len: int, *, min_len: int = 0, what: str = "items"):
    def check(value: Any) -> list:
        if not isinstance(value, list):
            raise _err(f"expected a list of {what}, got {show(value)}")
        return _check_len(value, min_len, max_len, what)

    return _with_schema(check, lambda inner: {**inner, "minItems": min_len, "maxItems": max_len}
                        if min_len else {**inner, "maxItems": max_len})


def _mapping(max_len: int, *, min_len: int = 0, what: str = "entries"):
    def check(value: Any) -> dict:
        if not isinstance(value, dict):
            raise _err(f"expected a mapping of {what}, got {show(value)}")
        for k in value:
            if not isinstance(k, str):
                raise _err(f"expected names as keys, got the key {show(k)}")
        return _check_len(value, min_len, max_len, what)

    return _with_schema(check, lambda inner: {**inner, "minProperties": min_len, "maxProperties": max_len}
                        if min_len else {**inner, "maxProperties": max_len})


def _choice(*choices: str):
    def check(value: Any) -> str:
        if not isinstance(value, str) or value not in choices:
            raise _err(f"expected one of {', '.join(choices)}, got {show(value)}")
        return value

    return _with_schema(check, {"type": "string", "enum": list(choices)})


def _c_comp(value: Any):
    if isinstance(value, str) and value.strip() in C_COMP_POLICIES:
        return value.strip()
    try:
        number = _positive(value)
    except PydanticCustomError:
        policies = ", ".join(C_COMP_POLICIES)
        raise _err(f"expected a positive number (e.g. sqrt(2)) or one of {policies}, got {show(value)}") from None
    return _in_range("c_comp")(number)


_with_schema(_c_comp, {"anyOf": [_number_schema(_range_title("c_comp", positive=True), RANGES["c_comp"].lo,
                                                RANGES["c_comp"].hi),
                                 {"type": "string", "enum": list(C_COMP_POLICIES)}]})


Real = Annotated[float, BeforeValidator(_to_real)]
CComp = Annotated[Union[float, str], PlainValidator(_c_comp)]
NonZeroReal = Annotated[float, BeforeValidator(_nonzero)]
Length = Annotated[float, BeforeValidator(_positive_in("length"))]
Mass = Annotated[float, BeforeValidator(_positive_in("mass"))]
Gravity = Annotated[float, BeforeValidator(_in_range("gravity", zero=True))]
LimitValue = Annotated[float, BeforeValidator(_positive_in("limit"))]
LimitEnd = Annotated[float, BeforeValidator(_in_range("limit", zero=True))]
SpeedLimit = Annotated[float, BeforeValidator(_positive_in("speed_limit"))]
Coefficient = Annotated[float, BeforeValidator(_in_range("coefficient"))]
Budget = Annotated[float, BeforeValidator(_positive_in("budget"))]
BudgetWeight = Annotated[float, BeforeValidator(_positive_in("budget_weight"))]
PositiveCComp = Annotated[float, BeforeValidator(_positive_in("c_comp"))]
Weight = Annotated[float, BeforeValidator(_nonnegative_in("weight"))]
Degrees = Annotated[float, BeforeValidator(_to_real)]
Name = Annotated[str, BeforeValidator(_name)]
Text = Annotated[str, BeforeValidator(_text)]
Flag = Annotated[bool, BeforeValidator(_bool)]
Seed = Annotated[int, BeforeValidator(_int(0, 2**32 - 1))]
Pair = Annotated[list[float], BeforeValidator(_pair(_to_real))]
DegreePair = Annotated[list[float], BeforeValidator(_strict_pair)]
BoundPair = Annotated[list[float], BeforeValidator(_pair(_nonnegative_in("limit_bound")))]
CoefficientPair = Annotated[list[float], BeforeValidator(_pair(_in_range("coefficient", zero=True)))]
Measure = Annotated[str, BeforeValidator(_choice(*TORQUE_MEASURES))]  # what a figure draws
Singular = Annotated[str, BeforeValidator(_choice(*SINGULAR_POLICIES))]


class StrictModel(BaseModel):
    """A mapping with a fixed set of keys: unknown keys are refused with the list of valid ones, together with every
    other problem of the mapping (pydantic reports each field's error; the whole-model checks report each problem
    they find, :func:`_raise_all`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=False)

    @model_validator(mode="wrap")
    @classmethod
    def _known_keys(cls, data: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        if not isinstance(data, dict):
            keys = ", ".join(cls.model_fields)
            raise _err(f"expected a mapping with keys {keys}; got {show(data)}")
        for key in data:
            if not isinstance(key, str):
                raise _err(f"expected names as keys, got the key {show(key)}")
        valid = ", ".join(cls.model_fields)
        unknown = [PydanticCustomError(  # the key as one part of the path, whatever characters it holds
            "actdesign_keyed", "{message}", {"path": "", "key": key, "message": f"unknown key; expected one of: "
                                                                               f"{valid}"})
            for key in data if key not in cls.model_fields]
        known = {k: v for k, v in data.items() if k in cls.model_fields} if unknown else data
        try:
            out = handler(known)
        except ValidationError as e:
            fields_failed = any(err["loc"] for err in e.errors())  # else only the whole-model checks failed
            later = cls._problems_despite(known) if fields_failed else []
            raise _merged(cls.__name__, data, e, unknown + later) from None
        if unknown:
            _raise_all(unknown, data)
        return out

    @classmethod
    def _problems_despite(cls, data: dict) -> list[PydanticCustomError]:
        """Problems the whole-model checks find in the parts of ``data`` that are valid, when other parts are not
        (the checks of a valid model run after its fields; without this a wrong number would hide a wrong name)."""
        return []


class _Given:
    """An invalid value seen by the whole-model checks of a :class:`_RawView`: present, and equal to anything."""

    def __eq__(self, other: object) -> bool:
        return True

    def __ne__(self, other: object) -> bool:
        return False

    __hash__ = object.__hash__


_GIVEN = _Given()


class _RawView:
    """A mapping's keys read as a model's attributes, before validation: a key not given is its field's default
    (None for the optional keys), ``model_fields_set`` the keys given. The whole-model checks that look at which
    keys are present run on it when some value is invalid; a check that needs a validated value tests its type."""

    def __init__(self, model: type[BaseModel], data: dict, **defaults: Any):
        self._data, self._defaults, self._fields = data, defaults, model.model_fields
        self.model_fields_set = set(data)

    def __getattr__(self, name: str) -> Any:
        if name in self._data:
            return self._valid(name, self._data[name])
        if name in self._defaults:
            return self._defaults[name]
        field = self._fields.get(name)
        if field is None:
            raise AttributeError(name)
        return None if field.is_required() else field.get_default(call_default_factory=True)

    def _valid(self, name: str, value: Any) -> Any:
        """A given key's value where it is valid on its own; else :data:`_GIVEN` (its own error is reported: it is
        given, so nothing says it is missing, and it equals anything, so no check compares with a value that is
        wrong)."""
        field = self._fields.get(name)
        if field is None:
            return value
        kind: Any = Annotated[(field.annotation, *field.metadata)] if field.metadata else field.annotation
        try:
            return TypeAdapter(kind).validate_python(value)
        except (ValidationError, TypeError, ValueError):
            return _GIVEN

    def _sizing_fits(self) -> list[PydanticCustomError]:  # what ProblemSpec._kind_problems calls on its self
        return ProblemSpec._sizing_fits(cast("ProblemSpec", self))


def _raise_all(errors: list[PydanticCustomError], data: Any) -> None:
    """Raise every error of a whole-model check at once (nothing when the list is empty)."""
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise ValidationError.from_exception_data(
            "Study", [InitErrorDetails(type=e, loc=(), input=data) for e in errors])


def _merged(title: str, data: Any, error: ValidationError, extra: list[PydanticCustomError]) -> ValidationError:
    """``error``'s problems and ``extra`` (at the model itself) as one ValidationError, which pydantic places below
    the model's own key path."""
    details = [InitErrorDetails(type=PydanticCustomError(d["type"], "{message}", {**(d.get("ctx") or {}),
                                                                                   "message": d["msg"]}),
                                loc=d["loc"], input=d["input"]) for d in error.errors(include_url=False)]
    details += [InitErrorDetails(type=e, loc=(), input=data) for e in extra]
    return ValidationError.from_exception_data(title, details)


# --------------------------------------------------------------------------------------------------------------------
# Arm
# --------------------------------------------------------------------------------------------------------------------
class PlanarArmSpec(StrictModel):
    """An n-link planar arm of uniform thin rods (the paper's arm: lengths [1, 1], masses [1, 0.5])."""

    type: Literal["planar"] = Field(description="planar: analytic arm of thin rods with joints joint1, joint2, ...")
    lengths: Annotated[list[Length], BeforeValidator(_list(32, min_len=1, what="link lengths"))] = Field(
        description="link lengths [m], one per link")
    masses: Annotated[list[Mass], BeforeValidator(_list(32, min_len=1, what="link masses"))] = Field(
        description="link masses [kg], one per link")
    gravity: Gravity = Field(0.0, description="gravitational acceleration along -y in the arm's plane [m/s^2]; "
                                           "0 is the paper's horizontal plane")
    joint_limits: Annotated[dict[str, DegreePair], BeforeValidator(_mapping(32, what="joint ranges"))] | None = Field(
        None, description="optional joint ranges in DEGREES, joint name -> [min, max] (random postures sample in them)")

    @model_validator(mode="after")
    def _same_length(self) -> "PlanarArmSpec":
        problems = []
        if len(self.masses) != len(self.lengths):
            problems.append(_keyed("masses", f"expected {len(self.lengths)} masses (one per link, as lengths), "
                                             f"got {len(self.masses)}"))
        for key, values, spread, unit in (("lengths", self.lengths, MAX_LENGTH_SPREAD, "m"),
                                          ("masses", self.masses, MAX_MASS_SPREAD, "kg")):
            if max(values) > spread * min(values):
                problems.append(_keyed(key, f"expected {key} within a factor of {spread:g} of each other (the "
                                            f"representable range of a study), got {min(values):g} to "
                                            f"{max(values):g} {unit}"))
        _raise_all(problems, self)
        return self


class UrdfArmSpec(StrictModel):
    """An arm read from a URDF file (or from the example-robot-data package) with pinocchio."""

    type: Literal["urdf"] = Field(description="urdf: any serial arm pinocchio can load")
    path: Text | None = Field(None, description="URDF file, relative to the study file; meshes are not needed")
    robot: Name | None = Field(None, description="example-robot-data robot name (e.g. panda); needs that package")
    tip_frame: Name = Field(description="frame whose motion is the task (a link or frame name of the URDF)")
    task: Annotated[str, BeforeValidator(_choice("planar", "position", "full"))] = Field(
        "position", description="task rows of the frame Jacobian: planar (x, y), position (x, y, z), full (6-D)")
    gravity: Annotated[list[Gravity], BeforeValidator(_list(3, min_len=3, what="components"))] = Field(
        default_factory=lambda: [0.0, 0.0, -9.81], description="gravity vector in the world frame [m/s^2]")
    locked_joints: Annotated[dict[str, Real], BeforeValidator(_mapping(32, min_len=1, what="locked joints"))] | None = (
        Field(None, description="joints held fixed and removed from the arm (a gripper's fingers, a joint braked in a "
                                "study): joint name -> value, DEGREES for a revolute joint, metres for a prismatic "
                                "one"))

    @model_validator(mode="after")
    def _one_source(self) -> "UrdfArmSpec":
        if (self.path is None) == (self.robot is None):
            raise _keyed("path", "expected exactly one of path (a URDF file) or robot (an example-robot-data name)")
        return self


def _arm_tag(value: Any) -> Any:
    if not isinstance(value, dict):
        raise _err(f"expected a mapping with type: planar or type: urdf, got {show(value)}")
    if not isinstance(value.get("type"), str) or value.get("type") not in ("planar", "urdf"):
        raise _keyed("type", f"expected planar or urdf, got {show(value.get('type'))}")
    return value


ArmSpec = Annotated[Union[PlanarArmSpec, UrdfArmSpec], Field(discriminator="type"), BeforeValidator(_arm_tag)]


# --------------------------------------------------------------------------------------------------------------------
# Actuators and designs
# --------------------------------------------------------------------------------------------------------------------
def _limit_input(value: Any) -> Any:
    if isinstance(value, dict):
        return value
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        return {"value": _positive_in("limit")(value)}  # checked here so that the error names the limit key itself
    raise _err(f"expected a positive number, or a mapping {{lower, upper}} or {{value, bounds}}, got {show(value)}")


class LimitSpec(StrictModel):
    """An actuator limit: symmetric ``|u| <= value`` or a box ``lower <= u <= upper``; with ``bounds`` it is free."""

    value: LimitValue | None = Field(None, description="symmetric limit |u| <= value")
    lower: LimitEnd | None = Field(None, description="lower limit of a box (0 for a pull-only muscle)")
    upper: LimitEnd | None = Field(None, description="upper limit of a box")
    bounds: BoundPair | None = Field(
        None, description="[min, max] within which an optimiser may move the limit (the symmetric value, or the "
                          "half-range of a box); without bounds the limit stays fixed")

    @model_validator(mode="after")
    def _consistent(self) -> "LimitSpec":
        box = self.lower is not None or self.upper is not None
        if self.value is None and not box:
            raise _keyed("value", "expected a symmetric limit value, or lower and upper")
        if self.value is not None and box:
            raise _keyed("value", "expected either value (symmetric) or lower/upper (a box), not both")
        if box:
            if self.lower is None or self.upper is None:
                raise _keyed("lower" if self.lower is None else "upper", "a box limit needs both lower and upper")
            if self.lower >= self.upper:
                raise _keyed("lower", f"expected lower < upper, got lower {self.lower:g} >= upper {self.upper:g} "
                                      "(crossed or empty limits)")
            r = RANGES["limit"]
            if self.half_range < r.lo:
                raise _keyed("lower", f"expected a box whose half-range (upper - lower) / 2 is at least {r.lo:g} (the "
                                      f"representable range of a study), got {self.half_range:g}")
        if self.bounds is not None:
            size = self.half_range
            lo, hi = self.bounds
            if hi <= 0:
                raise _keyed("bounds", f"expected a positive upper bound, got [{lo:g}, {hi:g}]")
            if not lo <= size <= hi:
                what = "limit" if self.value is not None else "half-range (upper - lower) / 2 of the box"
                raise _keyed("bounds", f"the {what} {size:g} lies outside its bounds [{lo:g}, {hi:g}]")
        return self

    @property
    def box(self) -> tuple[float, float]:
        """``(lower, upper)`` of the limit; ``(-value, value)`` for a symmetric one."""
        if self.value is not None:
            return -self.value, self.value
        if self.lower is None or self.upper is None:  # pragma: no cover - the validator admits no such limit
            raise StudyError("limit", "a box limit needs both lower and upper")
        return self.lower, self.upper

    @property
    def half_range(self) -> float:
        """Half the range of the limit: ``value`` for a symmetric limit, ``(upper - lower) / 2`` for a box."""
        if self.value is not None:
            return self.value
        lower, upper = self.box
        return 0.5 * (upper - lower)


_with_schema(_limit_input, lambda inner: {"anyOf": [_schema_of(_positive_in("limit")), inner]})
Limit = Annotated[LimitSpec, BeforeValidator(_limit_input)]


def _body(value: Any) -> int | str:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 0 <= value <= 32:
            raise _err(f"expected a link index from 0 (the base) to 32 or a frame name, got {show(value)}")
        return value
    if isinstance(value, str):
        return _name(value)
    raise _err(f"expected a link index (planar arm: 0 is the base, 1 .. n the links) or a frame name (URDF arm), "
               f"got {show(value)}")


_with_schema(_body, {"anyOf": [{"title": "link index from 0 (the base) to 32", "type": "integer", "minimum": 0,
                                "maximum": 32}, _schema_of(_name)]})
Body = Annotated[Union[int, str], PlainValidator(_body)]
Coordinate = Annotated[float, BeforeValidator(_bounded(-1e3, 1e3, "m"))]


class PointSpec(StrictModel):
    """A point fixed on a body of the arm: an attachment point (origin, insertion) or a via point of an actuator."""

    body: Body = Field(description="the body the point is fixed on: a link index of a planar arm (0 the base, 1 .. n "
                                   "the links) or a frame name of a URDF arm (a link or joint frame)")
    point: Annotated[list[Coordinate], BeforeValidator(_list(3, min_len=2, what="coordinates"))] = Field(
        description="coordinates [m] in the body's frame: (x, y) on a planar arm (origin at the link's proximal "
                    "joint, x along the link), (x, y, z) on a URDF arm")


class LineSpec(StrictModel):
    """A straight-line actuator (a muscle or a linear actuator) between a point on one body and a point on another."""

    origin: PointSpec = Field(description="the point where the actuator starts (the muscle's origin)")
    insertion: PointSpec = Field(description="the point where it ends (the muscle's insertion)")


class TableRefSpec(StrictModel):
    """An actuator whose moment arms are a column of a moment-arm table file (CSV or NPZ)."""

    file: Text = Field(description="the table file (.csv or .npz), relative to the study file; its postures are in "
                                   "radians and its moment arms in metres (formats in manipulability.moment_arms)")
    column: Name | None = Field(None, description="the actuator's name in the table (default: this actuator's name)")


class OsimRefSpec(StrictModel):
    """An actuator that is a muscle of an OpenSim model (needs the osim extra: pip install actdesign[osim])."""

    file: Text = Field(description="the .osim model, relative to the study file")
    muscle: Name | None = Field(None, description="the muscle's name in the model (default: this actuator's name)")


#: The keys that say where an actuator's moment arms come from (exactly one per actuator).
ACTUATOR_SOURCES = ("joints", "line", "via_points", "table", "osim")


class ActuatorSpec(StrictModel):
    r"""One actuator: a column of the alignment matrix ``A`` (constant, or ``A(q)`` from its path) and its limit.

    Exactly one of ``joints`` (constant moment arms: a pulley), ``line`` (a straight line between two attachment
    points), ``via_points`` (a path through points on bodies), ``table`` (a column of a moment-arm table file) or
    ``osim`` (a muscle of an OpenSim model) says where its moment arms come from. A path of length ``l(q)`` pulling
    with tension ``u`` [N] gives joint torques :math:`\tau = A(q) u` with :math:`A(q) = -\partial l/\partial q^T`
    [m], so the limit of a line, via-point, table or osim actuator is a force [N] (pull-only: ``{lower: 0, upper:
    F_max}``), that of a joints actuator a torque [N m] unless it says ``unit: N`` (a tendon over pulleys of fixed
    radii, its coefficients moment arms in m)."""

    name: Name = Field(description="unique actuator name")
    joints: Annotated[dict[str, NonZeroReal], BeforeValidator(_mapping(32, min_len=1, what="joints"))] | None = Field(
        None, description="constant moment arms: joints the actuator spans and its coefficient at each: joint name -> "
                          "coefficient; a mono-articular actuator spans one joint, a bi-articular one two")
    line: LineSpec | None = Field(None, description="a straight line between two attachment points {origin, "
                                                    "insertion}, each {body, point}: moment arms change with posture")
    via_points: Annotated[list[PointSpec], BeforeValidator(_list(32, min_len=2, what="points of a path (origin, via "
                                                                                     "points, insertion)"))] | None = (
        Field(None, description="a path of straight segments through at least 2 points {body, point} (origin, via "
                                "points, insertion): moment arms change with posture"))
    table: TableRefSpec | None = Field(None, description="moment arms from a table file {file, column} at the "
                                                         "table's postures")
    osim: OsimRefSpec | None = Field(None, description="a muscle of an OpenSim model {file, muscle}")
    limit: Limit | None = Field(None, description="limit: a positive number (symmetric), {lower, upper} (a box; "
                                                  "pull-only muscles have lower 0), and optional bounds [min, max] to "
                                                  "make it free; N m for a joints actuator, N for line, via_points, "
                                                  "table and osim; required except for osim, whose default is the "
                                                  "muscle's pull-only box [0, max isometric force]")
    unit: Annotated[str, BeforeValidator(_choice("N m", "N"))] | None = Field(
        None, description="what the actuator gives: N m (a torque; its joints coefficients are ratios, the default "
                          "of joints) or N (a force, a tendon or cable over pulleys: its joints coefficients are "
                          "moment arms in m; every line, via_points, table and osim actuator is one). A study with a "
                          "force actuator has no automatic conventional arm: forces and joint torques have no common "
                          "total",
        exclude_if=lambda v: v is None)  # left out of the dump when not given: the content hash of a study without it
    speed_limit: SpeedLimit | None = Field(None, description="actuator speed limit, |actuator speed| <= speed_limit "
                                                             "with actuator speed = A^T qdot (needed by the velocity "
                                                             "measure)")
    description: Text = Field("", description="free text shown in the report")

    @model_validator(mode="after")
    def _one_source(self) -> "ActuatorSpec":
        given = [k for k in ACTUATOR_SOURCES if getattr(self, k) is not None]
        expected = f"expected exactly one of {', '.join(ACTUATOR_SOURCES)} (where the moment arms come from)"
        if not given:
            raise _err(f"{expected}, got none")
        if len(given) > 1:
            raise _keyed(given[1], f"{expected}, got {' and '.join(given)}")
        if self.limit is None and self.osim is None:
            raise _keyed("limit", "missing required key (only an osim muscle takes its limit from the model)")
        if self.unit == "N m" and given[0] != "joints":
            raise _keyed("unit", f"an actuator along a path ({given[0]}) gives a force in N, got unit N m")
        return self

    @property
    def force(self) -> bool:
        """Whether the actuator gives a force [N] (a path, or joints with ``unit: N``), else a torque [N m]."""
        return self.unit == "N" or self.source != "joints"

    @property
    def source(self) -> str:
        """Where the moment arms come from: one of :data:`ACTUATOR_SOURCES`."""
        return next(k for k in ACTUATOR_SOURCES if getattr(self, k) is not None)

    @property
    def constant(self) -> bool:
        """Whether the moment arms are constant (``joints``), else they change with posture."""
        return self.joints is not None


def _alignment_input(value: Any) -> Any:
    if isinstance(value, list):
        if not 1 <= len(value) <= 32:
            raise _err(f"expected an alignment matrix with 1 to 32 rows (one per joint), got {len(value)} rows")
        width = None
        for i, row in enumerate(value):
            if not isinstance(row, list):
                raise _err(f"expected a matrix (a list of rows), row {i} is {show(row)}")
            if width is None:
                width = len(row)
            elif len(row) != width:
                raise _err(f"expected rows of equal length, row 0 has {width} entries and row {i} has {len(row)}")
        out = []
        for i, row in enumerate(value):
            try:
                out.append([_in_range("coefficient", zero=True)(x) for x in row])
            except PydanticCustomError as e:
                raise _keyed(f"[{i}]", e.message()) from None
        return out
    if isinstance(value, dict):
        _mapping(64, min_len=1, what="actuators")(value)
        columns = {}
        for a, col in value.items():
            if not isinstance(col, dict) or not col:
                raise _keyed(a, f"expected a mapping joint -> coefficient, got {show(col)}")
            _mapping(32, min_len=1, what="joints")(col)
            try:
                columns[a] = {j: _nonzero(c) for j, c in col.items()}
            except PydanticCustomError as e:
                bad = next(j for j, c in col.items() if not _ok(_nonzero, c))
                raise _keyed(f"{a}.{bad}", e.message()) from None
        return columns
    raise _err(f"expected a matrix (one row per joint) or a mapping actuator -> {{joint: coefficient}}, "
               f"got {show(value)}")


def _ok(check, value) -> bool:
    try:
        check(value)
        return True
    except PydanticCustomError:
        return False


_with_schema(_alignment_input, {"anyOf": [
    {"title": "matrix: one row per joint, one column per actuator of the design", "type": "array", "minItems": 1,
     "maxItems": 32, "items": {"type": "array", "items": _schema_of(_in_range("coefficient", zero=True))}},
    {"title": "actuator -> {joint: coefficient}", "type": "object", "minProperties": 1, "maxProperties": 64,
     "additionalProperties": {"type": "object", "minProperties": 1, "maxProperties": 32,
                              "additionalProperties": _schema_of(_nonzero)}}]})
AlignmentOverride = Annotated[Union[list[list[float]], dict[str, dict[str, float]]],
                              PlainValidator(_alignment_input)]


def _design_limit_input(value: Any) -> Any:
    spec = _limit_input(value)
    if spec.get("bounds") is not None:
        raise _err("a reference design has fixed limits: bounds belong to actuators[].limit or optimize[].limit_bounds")
    return spec


_with_schema(_design_limit_input, lambda inner: {"anyOf": [_schema_of(_positive_in("limit")), inner],
                                                  "description": "fixed: no bounds"})


class DesignSpec(StrictModel):
    """A reference design to evaluate: which actuators, their limits and coefficients, and ``c_comp``."""

    name: Name = Field(description="design name (conventional, case1, ...)")
    actuators: Annotated[list[Name], BeforeValidator(_list(64, min_len=1, what="actuator names"))] | None = Field(
        None, description="actuators this design has (default: all of the study's actuators)")
    limits: Annotated[dict[str, Annotated[LimitSpec, BeforeValidator(_design_limit_input)]],
                      BeforeValidator(_mapping(64, what="limits"))] | None = Field(
        None, description="limits of this design, actuator name -> limit (default: the actuators' limits); a number "
                          "is symmetric, [-number, number], so an actuator whose own limit is one-sided (a pull-only "
                          "box with lower >= 0, or push-only with upper <= 0) takes a box {lower, upper} here")
    alignment: AlignmentOverride | None = Field(
        None, description="other coefficients: a full matrix (one row per joint, one column per actuator of this "
                          "design) or actuator -> {joint: coefficient}")
    c_comp: CComp = Field(1.0, description="the paper's compensation factor c_comp (eq. 18; the paper uses sqrt(2) "
                                           "for its bi-articular cases), or a policy: inscribed (the paper's "
                                           "ellipsoid scaled per posture to fit the exact set) or mvie (the "
                                           "largest ellipsoid inscribed in the exact set)")
    baseline: Flag = Field(False, description="this is the conventional arm that ratios are taken against (at most "
                                              "one design; default: a design named conventional, else one made "
                                              "automatically with one actuator per joint and the same total output)")
    description: Text = Field("", description="free text shown in the report")


# --------------------------------------------------------------------------------------------------------------------
# Postures (angles in degrees)
# --------------------------------------------------------------------------------------------------------------------
class AxisSpec(StrictModel):
    """Evenly spaced joint angles in DEGREES: ``num`` values from ``start`` to ``stop`` inclusive."""

    joint: Name | None = Field(None, description="joint name (in a sweep)")
    start: Degrees = Field(description="first angle [deg]")
    stop: Degrees = Field(description="last angle [deg]")
    num: Annotated[int, BeforeValidator(_int(1, MAX_POSTURES))] = Field(description="number of angles")

    @model_validator(mode="after")
    def _distinct(self) -> "AxisSpec":
        if self.num > 1 and self.start == self.stop:  # num copies of one angle: every posture counted num times
            _raise_all([_keyed("num", f"{self.num} angles from {self.start:g} to {self.stop:g} deg are one angle "
                                      f"{self.num} times; give num: 1, or a stop other than the start")], self)
        return self


Fixed = Annotated[dict[str, Degrees], BeforeValidator(_mapping(32, what="joint angles"))]


class SweepPostures(StrictModel):
    """One joint swept, the others fixed (the paper's Figs. 7-9: theta1 = 30 deg, theta2 over (0, 180) deg)."""

    type: Literal["sweep"] = Field(description="sweep: one joint swept, the others fixed")
    fixed: Fixed = Field(default_factory=dict, description="joint name -> angle [deg] of every joint not swept")
    sweep: AxisSpec = Field(description="the swept joint and its range [deg]")


class GridPostures(StrictModel):
    """A full grid over several joints (others fixed)."""

    type: Literal["grid"] = Field(description="grid: every combination of evenly spaced angles of several joints")
    fixed: Fixed = Field(default_factory=dict, description="joint name -> angle [deg] of the joints not on the grid")
    axes: Annotated[dict[str, AxisSpec], BeforeValidator(_mapping(32, min_len=1, what="axes"))] = Field(
        description="joint name -> {start, stop, num} [deg]")


class ListPostures(StrictModel):
    """Explicit postures, one list of joint angles [deg] per posture, in the arm's joint order."""

    type: Literal["list"] = Field(description="list: postures written out")
    angles: Annotated[list[Annotated[list[Degrees], BeforeValidator(_list(32, min_len=1, what="joint angles"))]],
                      BeforeValidator(_list(MAX_POSTURES, min_len=1, what="postures"))] = Field(
        description="postures [deg], e.g. [[30, 60], [30, 90]]")


class RandomPostures(StrictModel):
    """Seeded uniform random postures within joint ranges."""

    type: Literal["random"] = Field(description="random: seeded uniform random postures")
    count: Annotated[int, BeforeValidator(_int(1, MAX_POSTURES))] = Field(description="number of postures")
    seed: Seed | None = Field(None, description="random seed (default: the study's seed)")
    ranges: Annotated[dict[str, DegreePair], BeforeValidator(_mapping(32, what="joint ranges"))] = Field(
        default_factory=dict, description="joint name -> [min, max] [deg] (default: the arm's joint limits)")
    fixed: Fixed = Field(default_factory=dict, description="joint name -> angle [deg] held fixed")


class TaskPointPostures(StrictModel):
    """Postures that put the tip on given task-space points, found by damped least-squares inverse kinematics."""

    type: Literal["task_points"] = Field(description="task_points: postures found by inverse kinematics for tip "
                                                     "positions")
    points: Annotated[list[Annotated[list[Real], BeforeValidator(_list(3, min_len=2, what="coordinates"))]],
                      BeforeValidator(_list(2000, min_len=1, what="points"))] = Field(
        description="tip positions [m], one per posture (2 coordinates for a planar task, 3 for position)")
    initial: Annotated[list[Degrees], BeforeValidator(_list(32, min_len=1, what="joint angles"))] | None = Field(
        None, description="initial guess [deg] for the first point (each next point starts from the last solution)")
    tolerance: Annotated[float, BeforeValidator(_bounded(1e-12, 0.1, "m"))] = Field(
        1e-6, description="position tolerance [m], from 1e-12 to 0.1")
    max_iterations: Annotated[int, BeforeValidator(_int(1, 10_000))] = Field(
        200, description="most inverse-kinematics steps per point (the study as a whole has a budget of 50,000)")
    damping: Annotated[float, BeforeValidator(_bounded(1e-9, 10.0, ""))] = Field(
        1e-2, description="damping of the least-squares step, from 1e-9 to 10")


_POSTURE_TYPES = {"sweep": SweepPostures, "grid": GridPostures, "list": ListPostures, "random": RandomPostures,
                  "task_points": TaskPointPostures}


def _posture_tag(value: Any) -> Any:
    if not isinstance(value, dict):
        raise _err(f"expected a mapping with a type ({', '.join(_POSTURE_TYPES)}), got {show(value)}")
    if not isinstance(value.get("type"), str) or value.get("type") not in _POSTURE_TYPES:
        raise PydanticCustomError("actdesign_keyed", "{message}", {
            "path": "type", "message": f"expected one of {', '.join(_POSTURE_TYPES)}, got {show(value.get('type'))}"})
    return value


PostureSpec = Annotated[
    Union[SweepPostures, GridPostures, ListPostures, RandomPostures, TaskPointPostures],
    Field(discriminator="type"), BeforeValidator(_posture_tag),
]


def _postures_input(value: Any) -> Any:
    if isinstance(value, dict):
        return [value]
    if isinstance(value, list):
        if not 1 <= len(value) <= 64:
            raise _err(f"expected 1 to 64 posture sets, got {len(value)}")
        return value
    raise _err(f"expected a posture set (a mapping with a type) or a list of them, got {show(value)}")


_with_schema(_postures_input, lambda inner: {"anyOf": [inner["items"], {**inner, "minItems": 1, "maxItems": 64}]})


# --------------------------------------------------------------------------------------------------------------------
# What to evaluate, optimise and draw
# --------------------------------------------------------------------------------------------------------------------
def _unique_list(choice):
    def check(value: Any) -> list:
        if not isinstance(value, list) or not value:
            raise _err(f"expected a non-empty list, got {show(value)}")
        out = [choice(v) for v in value]
        dup = [v for i, v in enumerate(out) if v in out[:i]]
        if dup:
            raise _err(f"expected each entry once, got {dup[0]} twice")
        return out

    return _with_schema(check, {"type": "array", "items": _schema_of(choice), "minItems": 1,
                                "uniqueItems": True})


class EvaluateSpec(StrictModel):
    """Which measures and capability representations every design is evaluated with."""

    measures: Annotated[list[str], BeforeValidator(_unique_list(_choice(*MEASURES)))] = Field(
        default_factory=lambda: list(TORQUE_MEASURES), description="MFE (tip force), DME (tip acceleration), IME "
                                                                 "(force on a held payload), velocity (tip velocity; "
                                                                 "needs every actuator's speed_limit)")
    representations: Annotated[list[str], BeforeValidator(_unique_list(_choice(*EVALUATE_REPRESENTATIONS)))] = Field(
        default_factory=lambda: ["ellipsoid"], description="ellipsoid (the paper's eq. 18) and/or polytope (the "
                                                           "exact capability set)")
    payload_mass: Mass | None = Field(None, description="payload mass [kg] for the IME")
    singular: Singular = Field(
        "error", description="singular postures (Jacobian condition number above 1e8, e.g. theta2 = 0 or 180 deg "
                             "for a 2-link arm): error (default: evaluated designs keep them, with a note, and a "
                             "design problem over them fails naming them) or skip (drop them from the whole study: "
                             "evaluation, design problems, figures; the report and results.json list them)")


def _same_but_scale(a: "ObjectiveSpec", b: "ObjectiveSpec") -> bool:
    """Whether two objectives rank every design alike: equal, or equal but for a ``c_comp`` that cannot change the
    order of their values (:meth:`optimize.objectives.Objective.ranks_as`: the isotropy ``w_r``; the ellipsoid's
    other indices scale by a factor of the design where gravity or a box off zero meets a redundant arm)."""
    if c_comp_reorders(a.representation, a.index):
        return a == b
    return a.model_copy(update={"c_comp": 1.0}) == b.model_copy(update={"c_comp": 1.0})


class ObjectiveSpec(StrictModel):
    """What an optimiser maximises: one index of one capability set, aggregated over the postures."""

    measure: Annotated[str, BeforeValidator(_choice(*MEASURES))] = Field(
        description="MFE, DME, IME, or velocity (tip velocity under the actuators' speed limits; polytope only)")
    index: Annotated[str, BeforeValidator(_choice(*INDICES))] = Field(
        description="w_v (volume), w_m (minimum output), w_r (isotropy), or support (largest output along "
                    "direction; polytope only). On an arm with more joints than task rows (redundant) the exact force "
                    "set is a section of the torque set, and of the MFE polytope only w_m is an objective; the "
                    "velocity measure needs a square arm, and the MFE ellipsoid of a redundant arm under gravity is "
                    "not an objective either (each can still be evaluated; check names what a problem cannot take)")
    representation: Annotated[str, BeforeValidator(_choice(*REPRESENTATIONS))] = Field(
        "ellipsoid", description="ellipsoid (the paper's eq. 18), mvie (largest ellipsoid inscribed in the exact set; "
                                 "w_v only), polytope (the exact capability set)")
    aggregate: Annotated[str, BeforeValidator(_choice(*AGGREGATES))] = Field(
        "mean", description="mean, min (worst posture), geomean, or weighted (weighted mean; needs weights)")
    c_comp: PositiveCComp = Field(1.0, description="compensation factor c_comp of the paper's ellipsoid while "
                                                   "optimising (eq. 18; representation: ellipsoid)")
    payload_mass: Mass | None = Field(None, description="payload mass [kg] (IME; default "
                                                                "evaluate.payload_mass)")
    weights: Annotated[list[Weight], BeforeValidator(_list(MAX_POSTURES, min_len=1, what="weights"))] | None = \
        Field(None, description="one weight per posture (default equal)")
    direction: Annotated[list[Real], BeforeValidator(_list(6, min_len=1, what="components"))] | None = Field(
        None, description="task direction of the support index, one component per task row (index: support)")
    failures: Flag = Field(False, description="judge each posture at its worst single-actuator failure: the "
                                              "objective is what remains when any one actuator fails (polytope)")

    @model_validator(mode="after")
    def _c_comp_of_the_ellipsoid(self) -> "ObjectiveSpec":
        if "c_comp" in self.model_fields_set and self.representation != "ellipsoid":
            raise _keyed("c_comp", f"c_comp scales the paper's ellipsoid (representation: ellipsoid); the "
                                   f"{self.representation} representation does not use it")
        return self


# --------------------------------------------------------------------------------------------------------------------
# Sizing (kind: sizing): requirements the actuators must meet, at least cost
# --------------------------------------------------------------------------------------------------------------------
#: Largest number of directions of a ball's polygon or polyhedron.
MAX_BALL_DIRECTIONS = 720
#: Most samples of one trajectory (a file or waypoints).
MAX_TRAJECTORY_SAMPLES = 100_000
#: The units of a required set, by measure (a box, vertices or a ball of the task set are in these units).
REQUIREMENT_UNITS = {"MFE": "N", "DME": "m/s^2", "IME": "N", "velocity": "m/s"}


class BallSpec(StrictModel):
    """A ball of required outputs, met as a regular polygon (2-D) or near-regular polyhedron (3-D) of ``directions``
    vertices: inside the ball (``fit: inner``, the default: the vertices on the sphere, a regular inner approximation,
    which guarantees radius cos(pi / directions) in every direction in 2-D) or around it (``fit: outer``: at least
    the radius in every direction; its corners ask up to radius / cos(pi / directions) in 2-D)."""

    radius: Annotated[float, BeforeValidator(_positive_in("requirement"))] = Field(
        description="radius, in the unit of the measure (N for MFE and IME, m/s^2 for DME, m/s for velocity)")
    directions: Annotated[int, BeforeValidator(_int(3, MAX_BALL_DIRECTIONS))] = Field(
        16, description="number of vertices of the polygon or polyhedron (more come closer to the ball)")
    fit: Annotated[str, BeforeValidator(_choice("inner", "outer"))] = Field(
        "inner", description="inner (the vertices on the sphere: their hull is inside the ball) or outer (the hull "
                             "holds the ball: the radius is guaranteed in every direction)")


class TaskSetSpec(StrictModel):
    """A set of task outputs the arm must be able to produce at every posture of a posture set."""

    name: Name | None = Field(None, description="requirement name (default: <measure>_<number>), named in the "
                                                "report's binding requirements and prices")
    measure: Annotated[str, BeforeValidator(_choice(*MEASURES))] = Field(
        description="MFE (tip forces [N] on the environment, while the arm holds its weight), DME (tip "
                    "accelerations [m/s^2] from rest, the arm holding its weight: the vertex 0 is holding still, "
                    "unlike the evaluated DME's w_m, measured from free fall), IME (forces [N] on a held payload; "
                    "needs payload_mass), velocity (tip velocities [m/s] against the actuators' speed limits, which "
                    "are then sized)")
    postures: Annotated[list[PostureSpec], BeforeValidator(_postures_input)] | None = Field(
        None, description="where the set is required: one posture set or a list of them, angles in DEGREES "
                          "(default: the study's postures)")
    box: Annotated[list[Annotated[float, BeforeValidator(_positive_in("requirement"))]],
                   BeforeValidator(_list(6, min_len=1, what="half-widths"))] | None = Field(
        None, description="the box |y_i| <= h_i: one half-width per task row, in the unit of the measure")
    vertices: Annotated[list[Annotated[list[Annotated[float, BeforeValidator(_bounded(-1e6, 1e6, ""))]],
                                       BeforeValidator(_list(6, min_len=1, what="coordinates"))]],
                        BeforeValidator(_list(4096, min_len=1, what="vertices"))] | None = Field(
        None, description="vertices of the required set (their convex hull), one per row, in the unit of the "
                          "measure")
    ball: BallSpec | None = Field(None, description="a ball of outputs {radius, directions}")
    payload_mass: Mass | None = Field(None, description="payload held at the tip [kg]: its weight for MFE, its "
                                                        "inertia for IME (required there)")

    @model_validator(mode="after")
    def _one_set(self) -> "TaskSetSpec":
        problems = []
        given = [k for k in ("box", "vertices", "ball") if getattr(self, k) is not None]
        if len(given) != 1:
            problems.append(_keyed("box", "expected exactly one of box, vertices or ball (the required set), got "
                                          + (", ".join(given) if given else "none")))
        if self.vertices is not None and len({len(v) for v in self.vertices}) > 1:
            problems.append(_keyed("vertices", "expected vertices with the same number of coordinates, got "
                                               f"{sorted({len(v) for v in self.vertices})}"))
        if self.measure == "IME" and self.payload_mass is None:
            problems.append(_keyed("payload_mass", "the IME needs a payload mass [kg]"))
        if self.measure in ("DME", "velocity") and self.payload_mass is not None:
            problems.append(_keyed("payload_mass", f"payload_mass is used by the MFE and the IME, not {self.measure}"))
        _raise_all(problems, self)
        return self


class TrajectorySpec(StrictModel):
    """A motion the arm must follow: joint samples from a CSV file, or a minimum-jerk path through waypoints."""

    name: Name | None = Field(None, description="requirement name (default: trajectory_<number>)")
    file: Text | None = Field(None, description="CSV file of samples, relative to the study file: a header line "
                                                "naming the columns q1..qn [rad], qdot1..qdotn [rad/s], qddot1..qddotn "
                                                "[rad/s^2] and optionally t [s], then one sample per line; # starts "
                                                "a comment (SI units and radians, unlike the study file)")
    waypoints: Annotated[list[Annotated[list[Real], BeforeValidator(_list(32, min_len=1, what="coordinates"))]],
                         BeforeValidator(_list(1000, min_len=2, what="waypoints"))] | None = Field(
        None, description="waypoints of a minimum-jerk path: joint angles in DEGREES (space: joint) or tip "
                          "positions in metres (space: task, reached by inverse kinematics); the arm is at rest at "
                          "every waypoint (each segment goes rest to rest), so a via point stops the motion there")
    space: Annotated[str, BeforeValidator(_choice("joint", "task"))] = Field(
        "joint", description="joint: waypoints are joint angles [deg]; task: tip positions [m], each solved by "
                             "inverse kinematics, and the path between them minimum-jerk in the joint angles (a "
                             "straight line in joint space: the tip's path is curved, not the straight hand path of "
                             "a minimum-jerk reach in task space, which path: straight gives)")
    path: Annotated[str, BeforeValidator(_choice("joint", "straight"))] = Field(
        "joint", description="space: task only: joint (minimum-jerk in the joint angles between the waypoints' "
                             "postures) or straight (the tip moves on the straight line between waypoints with the "
                             "minimum-jerk profile, Flash and Hogan's reach: each sample solved by inverse kinematics "
                             "from the sample before, joint velocities and accelerations from J^+; a line that passes "
                             "near a singularity or leaves the joint limits is refused, naming the time)",
        exclude_if=lambda v: v == "joint")  # left out of the dump by default: the content hash of a study without it
    initial: Annotated[list[Degrees], BeforeValidator(_list(32, min_len=1, what="joint angles"))] | None = Field(
        None, description="space: task only: initial guess [deg] of the inverse kinematics of the first waypoint, one "
                          "angle per joint within the joint limits (each next waypoint starts from the last "
                          "solution), which picks the branch, e.g. the knee bent forward or backward; default: the "
                          "initial of the task_points sets of the study's postures, when those that give one give the "
                          "same, else 0.1 rad on every joint (past the middle of a URDF joint's limits) and, where "
                          "that leaves arm.joint_limits, 0.1 rad past the middle of them. Every waypoint is solved "
                          "within the joint limits (arm.joint_limits, a URDF's limits); one with no posture there is "
                          "refused",
        exclude_if=lambda v: v is None)  # left out of the dump when not given: the content hash of a study without it
    durations: Annotated[list[Annotated[float, BeforeValidator(_bounded(1e-3, 1e4, "s"))]],
                         BeforeValidator(_list(999, min_len=1, what="durations"))] | None = Field(
        None, description="duration of each segment between waypoints [s], one fewer than the waypoints")
    samples: Annotated[int, BeforeValidator(_int(2, 10_000))] = Field(
        50, description="sample intervals per segment of a waypoint path (segments share their end samples: "
                        "samples x segments + 1 samples in all)")
    payload_mass: Mass | None = Field(None, description="payload carried at the tip [kg] (its weight and inertia)")
    wrench: Annotated[list[Real], BeforeValidator(_list(6, min_len=1, what="components"))] | None = Field(
        None, description="force the tip exerts on the environment [N], one component per task row, at every sample")
    rms_ratio: Annotated[float, BeforeValidator(_bounded(1e-3, 1.0, ""))] | None = Field(
        None, description="continuous rating: the RMS of each actuator's force over the trajectory at most this "
                          "share of its limit (e.g. 0.5; from 0.001 to 1); default: no RMS requirement")
    speed: Flag = Field(False, description="size the actuators' speed limits too: |actuator speed| = |a_i^T qdot| "
                                           "within the speed limit at every sample")

    @model_validator(mode="after")
    def _one_source(self) -> "TrajectorySpec":
        problems = []
        if (self.file is None) == (self.waypoints is None):
            problems.append(_keyed("file", "expected exactly one of file (a CSV of samples) or waypoints"))
        if self.waypoints is not None:
            if len({len(w) for w in self.waypoints}) > 1:
                problems.append(_keyed("waypoints", "expected waypoints with the same number of coordinates, got "
                                                    f"{sorted({len(w) for w in self.waypoints})}"))
            if self.durations is None:
                problems.append(_keyed("durations", "a waypoint path needs the duration of each segment [s]"))
            elif len(self.durations) != len(self.waypoints) - 1:
                problems.append(_keyed("durations", f"expected {len(self.waypoints) - 1} durations [s] (one per "
                                                    f"segment between {len(self.waypoints)} waypoints), got "
                                                    f"{len(self.durations)}"))
            elif len(self.durations) * self.samples > MAX_TRAJECTORY_SAMPLES:
                problems.append(_keyed("samples", f"{len(self.durations)} segments of {self.samples} samples are "
                                                  f"more than the limit of {MAX_TRAJECTORY_SAMPLES} samples"))
        if self.file is not None:
            for key in ("durations", "space", "initial", "path"):
                if key in self.model_fields_set:
                    problems.append(_keyed(key, f"{key} belongs to a waypoint path, not to a trajectory file"))
        if self.path == "straight" and self.file is None and self.space != "task":
            problems.append(_keyed("path", "path: straight is a straight tip path between tip waypoints (space: "
                                           "task); joint-space waypoints are joined in the joint angles"))
        if self.initial is not None and self.file is None and self.space != "task":
            problems.append(_keyed("initial", "initial is the inverse kinematics' initial guess of tip waypoints "
                                              "(space: task); joint-space waypoints are the joint angles themselves"))
        _raise_all(problems, self)
        return self


class RequirementsSpec(StrictModel):
    """What the sized actuators must do: task sets at postures and trajectories, all at once."""

    task_sets: Annotated[list[TaskSetSpec], BeforeValidator(_list(64, what="task sets"))] = Field(
        default_factory=list, description="required output sets at postures")
    trajectories: Annotated[list[TrajectorySpec], BeforeValidator(_list(64, what="trajectories"))] = Field(
        default_factory=list, description="required motions (peak force, RMS rating, speed)")

    @model_validator(mode="after")
    def _some(self) -> "RequirementsSpec":
        if not self.task_sets and not self.trajectories:
            raise _keyed("task_sets", "expected at least one requirement (a task set or a trajectory)")
        names = self.names()
        out = [_keyed(key, f"requirement name {n} is used twice; names must be unique")
               for k, (key, n) in enumerate(names) if n in [m for _, m in names[:k]]]
        _raise_all(out, self)
        return self

    def names(self) -> list[tuple[str, str]]:
        """``(key below requirements, name)`` of every requirement, task sets first (defaults filled in)."""
        out = [(f"task_sets[{j}].name", t.name or f"{t.measure}_{j + 1}") for j, t in enumerate(self.task_sets)]
        out += [(f"trajectories[{j}].name", t.name or f"trajectory_{j + 1}") for j, t in enumerate(self.trajectories)]
        return out

    @property
    def sizes_speeds(self) -> bool:
        """Whether the actuators' speed limits are sized too (a velocity task set or a trajectory with speed)."""
        return any(t.measure == "velocity" for t in self.task_sets) or any(t.speed for t in self.trajectories)


class SolverSpec(StrictModel):
    """Solver options of a design problem."""

    name: Annotated[str, BeforeValidator(_choice("auto", "convex", "cvxpy", "nlp"))] = Field(
        "auto", description="auto (convex when the problem is convex, else nonlinear), convex (the fast certified "
                            "path where it applies, else cvxpy + Clarabel), cvxpy (always cvxpy + Clarabel), nlp "
                            "(CasADi + IPOPT)")
    starts: Annotated[int, BeforeValidator(_int(1, 1000))] = Field(
        16, description="starts of the nonlinear solver (IPOPT) from different initial designs; the convex back end "
                        "needs none")
    seed: Seed | None = Field(None, description="seed of the multistarts (default: the study's seed)")
    max_iter: Annotated[int, BeforeValidator(_int(1, 100_000))] | None = Field(
        None, description="iteration limit of each solver run (IPOPT per start, Clarabel per solve, the fast convex "
                          "path's Newton steps or cutting planes); default: the back end's own")
    tol: Annotated[float, BeforeValidator(_bounded(1e-14, 1e-2, ""))] | None = Field(
        None, description="convergence tolerance of the back end (IPOPT tol, Clarabel gap and feasibility "
                          "tolerances, the fast convex path's relative gap), from 1e-14 to 1e-2; default: the back "
                          "end's own")


#: The kinds of design problem (``optimize[].kind``).
PROBLEM_KINDS = ("optimize", "pareto", "topologies", "sizing")
#: Keys of a design problem that only a sizing problem takes.
_SIZING_ONLY = ("requirements", "candidates", "cost", "speed_cost", "speed_bounds", "envelope")


class ProblemSpec(StrictModel):
    """A design problem: a design space around a start design, a budget and an objective (or several)."""

    name: Name = Field(description="unique problem name; its optimum is the design optimum_<name> (optimum_<name>_"
                                   "<design> for each topology of a topologies problem)")
    kind: Annotated[str, BeforeValidator(_choice(*PROBLEM_KINDS))] = Field(
        "optimize", description="optimize: maximise one objective; pareto: trace the front of two objectives; "
                                "topologies: the optimal split of each design named in topologies, side by side; "
                                "sizing: the cheapest limits with which each design named in candidates meets the "
                                "requirements, ranked by cost")
    start: Name | None = Field(None, description="design the search starts from (default: the actuators' limits)")
    budget: Budget | None = Field(
        None, description="total output, the sum of the actuators' half-ranges (each times its budget weight), "
                          "held fixed while the limits move (default: the start design's total, weighted the same "
                          "way, when any limit is free; in kind topologies the total the topologies share, and a "
                          "problem whose topologies' totals differ must give its budget)")
    budget_weights: Annotated[dict[str, BudgetWeight], BeforeValidator(_mapping(64, what="weights"))] | None = Field(
        None, description="actuator -> cost weight in the budget (default 1 each)")
    limit_bounds: Annotated[dict[str, BoundPair], BeforeValidator(_mapping(64, what="bounds"))] | None = Field(
        None, description="actuator -> [min, max] of its limit in this problem, replacing actuators[].limit.bounds "
                          "(default: those bounds); of the half-range, like those, also in kind sizing, where "
                          "the sized limit is the peak max(|lower|, |upper|) of the box (F_max of a pull-only "
                          "muscle) and the bounds are scaled to it (x2 for [0, F_max])")
    free_alignment: Annotated[dict[str, Annotated[dict[str, CoefficientPair],
                                                  BeforeValidator(_mapping(32, min_len=1))]],
                              BeforeValidator(_mapping(64, what="actuators"))] | None = Field(
        None, description="coefficients the optimiser may change: actuator -> {joint: [min, max]}")
    fixed_column_norms: Annotated[list[Name], BeforeValidator(_list(64, what="actuator names"))] | None = Field(
        None, description="actuators whose coefficient vector keeps its length when free")
    ties: Annotated[list[Annotated[list[Name], BeforeValidator(_list(64, min_len=2, what="actuator names"))]],
                    BeforeValidator(_list(64, what="ties"))] | None = Field(
        None, description="groups of actuators that keep equal limits")
    objective: ObjectiveSpec | None = Field(None, description="what to maximise (kind: optimize and topologies)")
    objectives: Annotated[list[ObjectiveSpec], BeforeValidator(_list(2, min_len=2, what="objectives"))] | None = \
        Field(None, description="two objectives (kind: pareto)")
    points: Annotated[int, BeforeValidator(_int(2, 200))] = Field(9, description="points on the pareto front")
    topologies: Annotated[list[Name], BeforeValidator(_list(64, min_len=2, what="design names"))] | None = Field(
        None, description="designs whose topologies are compared (kind: topologies), each with its optimal split")
    requirements: RequirementsSpec | None = Field(
        None, description="what the sized actuators must do (kind: sizing): task sets and trajectories")
    candidates: Annotated[list[Name], BeforeValidator(_list(64, min_len=1, what="design names"))] | None = Field(
        None, description="required by kind sizing: the names of the designs whose actuators are sized, each for "
                          "the same requirements; their limits are ignored except the shape of each box "
                          "(symmetric, pull-only); in a study without designs, name base (the actuators as given)")
    cost: Annotated[dict[str, Weight], BeforeValidator(_mapping(64, what="weights"))] | None = Field(
        None, description="actuator -> cost per unit of its limit [1/(N m)] (kind: sizing; default 1 each): the "
                          "total cost is the weighted sum of the limits")
    speed_cost: Annotated[dict[str, Weight], BeforeValidator(_mapping(64, what="weights"))] | None = Field(
        None, description="actuator -> cost per unit of its speed limit (kind: sizing, where speeds are sized; "
                          "default 1 each)")
    speed_bounds: Annotated[dict[str, BoundPair], BeforeValidator(_mapping(64, what="bounds"))] | None = Field(
        None, description="actuator -> [min, max] of its speed limit (kind: sizing, where speeds are sized)")
    envelope: Flag | Annotated[list[Name], Field(min_length=1, max_length=64)] = Field(
        False, description="kind sizing: a linear torque-speed envelope on the trajectories, |u|/L + |s|/V <= 1: "
                           "true for every actuator, or the names of the actuators whose type has one (needs a "
                           "trajectory with speed: true)")
    solver: SolverSpec = Field(default_factory=SolverSpec, description="solver options (default: every option's "
                                                                       "default)")
    singular: Singular | None = Field(
        None, description="singular postures in this problem only: error (fail naming them) or skip (drop them from "
                          "this problem; evaluated designs keep them); default: evaluate.singular")

    @model_validator(mode="after")
    def _kind_fits(self) -> "ProblemSpec":
        _raise_all(self._kind_problems(), self)
        return self

    @classmethod
    def _problems_despite(cls, data: dict) -> list[PydanticCustomError]:
        """The keys this kind of problem would ignore or lacks, when another key is invalid: each is a problem of
        its own (a wrong number hid a key of the wrong kind, and the file took another round of check)."""
        if data.get("kind", "optimize") not in PROBLEM_KINDS:
            return []
        return ProblemSpec._kind_problems(cast("ProblemSpec", _RawView(cls, data, kind="optimize")))

    def _kind_problems(self) -> list[PydanticCustomError]:
        """Every key this kind of problem lacks or would ignore (on a model, or on a :class:`_RawView`)."""
        problems = []
        if self.kind == "sizing":
            problems += self._sizing_fits()
        else:
            problems += [_keyed(k, f"{k} is only used by problems of kind sizing") for k in _SIZING_ONLY
                         if getattr(self, k) not in (None, False)]
        if self.kind in ("optimize", "topologies") and self.objective is None:
            problems.append(_keyed("objective", f"a problem of kind {self.kind} needs an objective "
                                                "{measure, index}"))
        if self.kind in ("optimize", "topologies") and self.objectives is not None:
            problems.append(_keyed("objectives", f"a problem of kind {self.kind} takes one objective, not "
                                                 "objectives"))
        if self.kind == "pareto" and self.objectives is None:
            problems.append(_keyed("objectives", "a pareto problem needs two objectives"))
        if self.kind == "pareto" and self.objective is not None:
            problems.append(_keyed("objective", "a pareto problem takes objectives (two), not objective"))
        if self.kind == "pareto" and isinstance(self.objectives, list) and len(self.objectives) == 2 \
                and all(isinstance(o, ObjectiveSpec) for o in self.objectives) and _same_but_scale(*self.objectives):
            problems.append(_keyed("objectives", "the two objectives are the same"
                                   + ("" if self.objectives[0] == self.objectives[1] else
                                      " but for c_comp, which does not change the order of their values")
                                   + ": the front is one point, repeated; give two objectives to trade off"))
        if self.kind == "topologies" and self.topologies is None:
            problems.append(_keyed("topologies", "a topologies problem needs the design names to compare"))
        if self.kind != "topologies" and self.topologies is not None:
            problems.append(_keyed("topologies", "topologies is only used by problems of kind topologies"))
        if self.kind != "pareto" and "points" in self.model_fields_set:
            problems.append(_keyed("points", "points is only used by problems of kind pareto (the points of its "
                                             "front)"))
        return problems

    def _sizing_fits(self) -> list[PydanticCustomError]:
        """A sizing problem has requirements and candidates, and none of the keys of a budget problem."""
        out = []
        if self.requirements is None:
            out.append(_keyed("requirements", "a sizing problem needs requirements (task_sets and/or trajectories)"))
        if self.candidates is None:
            out.append(_keyed("candidates", "a sizing problem needs the design names to size (candidates)"))
        out += [_keyed(k, f"a sizing problem finds the limits; {k} is not used (its keys: requirements, candidates, "
                          "cost, speed_cost, limit_bounds, speed_bounds, envelope, solver)")
                for k in ("budget", "budget_weights", "objective", "objectives", "topologies", "free_alignment",
                          "fixed_column_norms", "ties", "start") if getattr(self, k) is not None]
        if not isinstance(self.requirements, RequirementsSpec):  # missing, or invalid (its own errors)
            return out
        sizes_speeds = self.requirements.sizes_speeds
        if self.envelope is True and not any(t.speed for t in self.requirements.trajectories):
            out.append(_keyed("envelope", "a torque-speed envelope needs a trajectory with speed: true (the "
                                          "actuator speeds it bounds)"))
        for k in ("speed_cost", "speed_bounds"):
            if getattr(self, k) is not None and not sizes_speeds:
                out.append(_keyed(k, f"{k} needs sized speeds: a velocity task set or a trajectory with speed: "
                                     "true"))
        return out


#: Figures of a sizing problem (``problem`` names it; default: the study's first sizing problem).
SIZING_FIGURES = ("torques", "torque_speed", "binding")
FIGURE_KINDS = ("capability", "polytope3d", "postures", "indices", "pareto", "split") + SIZING_FIGURES


#: The figure kinds that read each optional key (the others would ignore it).
_FIGURE_KEYS = {"posture": ("capability", "polytope3d"), "postures": ("postures",),
                "designs": ("capability", "polytope3d", "postures", "indices"),
                "measure": ("capability", "polytope3d", "postures", "indices")}


class FigureSpec(StrictModel):
    """A figure of the report."""

    kind: Annotated[str, BeforeValidator(_choice(*FIGURE_KINDS))] = Field(
        description="capability (ellipsoids and exact sets at one posture, paper Figs. 3-5), polytope3d (the exact "
                    "3-D sets of a 3-D task at one posture, one panel per design, with the inradius ball and the "
                    "arm with the paths of its line and via-point actuators), postures (ellipsoid "
                    "shapes over postures, Fig. 6, a 2-link planar arm), indices (w_v, w_m, w_r over the posture "
                    "sweep, Figs. 7-9), pareto (a pareto front), split (optimal limits of each optimize and "
                    "topologies problem, of the first Pareto front where the study has only fronts, or of the "
                    "problem it names); of a sizing "
                    "problem: "
                    "torques (required against available force of each actuator over each trajectory's time), "
                    "torque_speed (operating points in the torque-speed plane with each actuator's limits), "
                    "binding (the binding postures in the workspace)")
    name: Name | None = Field(None, description="file name without extension (default from kind and measure)")
    measure: Measure | None = Field(None, description="the measure drawn (needed by capability, polytope3d and "
                                                      "indices figures; one of evaluate.measures)")
    designs: Annotated[list[Name], BeforeValidator(_list(64, min_len=1, what="design names"))] | None = Field(
        None, description="designs to draw: reference designs, optima (optimum_<problem>), sized candidates "
                          "(sized_<problem>_<candidate>) or conventional (default: all designs of the run; a "
                          "capability or postures figure draws at most 12 side by side, a polytope3d figure 6, and "
                          "names the others in its title)")
    posture: Annotated[list[Degrees], BeforeValidator(_list(32, min_len=1, what="joint angles"))] | None = Field(
        None, description="posture [deg] of a capability or polytope3d figure")
    postures: Annotated[list[Annotated[list[Degrees], BeforeValidator(_list(32, min_len=1))]],
                        BeforeValidator(_list(16, min_len=1, what="postures"))] | None = Field(
        None, description="postures [deg] of a postures figure (default: the paper's four): a planar 2-link arm "
                          "drawn along its elbow angle, so they share the first joint's angle (theta1)")
    problem: Name | None = Field(None, description="problem of a pareto figure; of a split figure (default: every "
                                                   "optimize and topologies problem); or of a sizing figure "
                                                   "(default: the first sizing problem)")
    trajectory: Name | None = Field(None, description="torques or torque_speed figure: the trajectory requirement "
                                                      "drawn (default: the problem's first)")
    unextended: Flag = Field(False, description="capability MFE figure: also draw the classical (unextended) MFE "
                                                "of the last design, without its multi-joint actuators and with "
                                                "their torque added to each joint (the paper's Fig. 3)")

    @model_validator(mode="after")
    def _needs(self) -> "FigureSpec":
        _raise_all(self._kind_problems(), self)
        return self

    @classmethod
    def _problems_despite(cls, data: dict) -> list[PydanticCustomError]:
        """The keys this kind of figure lacks or would ignore, when another key is invalid (as for problems)."""
        if data.get("kind") not in FIGURE_KINDS:
            return []
        return FigureSpec._kind_problems(cast("FigureSpec", _RawView(cls, data)))

    def _kind_problems(self) -> list[PydanticCustomError]:
        """Every key this kind of figure lacks or would ignore (on a model, or on a :class:`_RawView`)."""
        problems = []
        if self.kind in ("capability", "polytope3d", "indices") and self.measure is None:
            problems.append(_keyed("measure", f"{_article(self.kind)} {self.kind} figure needs a measure (MFE, DME "
                                              "or IME)"))
        if self.kind in ("capability", "polytope3d") and self.posture is None:
            problems.append(_keyed("posture", f"{_article(self.kind)} {self.kind} figure needs a posture [deg]"))
        if self.unextended and (self.kind != "capability" or self.measure != "MFE"):
            problems.append(_keyed("unextended", "unextended ellipses are drawn on a capability figure of the MFE "
                                                 "only"))
        if self.kind == "pareto" and self.problem is None:
            problems.append(_keyed("problem", "a pareto figure needs the name of a pareto problem"))
        if self.problem is not None and self.kind not in ("pareto", "split") + SIZING_FIGURES:
            problems.append(_keyed("problem", f"{_article(self.kind)} {self.kind} figure draws designs (designs: "
                                              "[...], optimum_<problem> for an optimum); problem names what a "
                                              "pareto, split or sizing figure draws"))
        for key, kinds in _FIGURE_KEYS.items():  # a key the figure would ignore
            if getattr(self, key) is not None and self.kind not in kinds:
                which = " and ".join(kinds) if len(kinds) < 3 else ", ".join(kinds[:-1]) + f" and {kinds[-1]}"
                problems.append(_keyed(key, f"{key} is used by {which} figures, not by "
                                            f"{_article(self.kind)} {self.kind} figure, which would ignore it"))
        if self.trajectory is not None and self.kind not in ("torques", "torque_speed"):
            problems.append(_keyed("trajectory", "trajectory names the motion a torques or torque_speed figure "
                                                 f"draws; a {self.kind} figure has none"))
        return problems

    @property
    def stem(self) -> str:
        """The file name of the figure without extension: ``name``, else kind, measure and problem joined by _."""
        if self.name is not None:
            return self.name
        parts = [self.kind] + ([self.measure.lower()] if self.measure else [])
        parts += [self.problem] if self.problem else []
        return "_".join(parts)


TABLES = ("designs", "indices", "optimum")


class Study(StrictModel):
    """A design study: an arm, its actuators, postures, reference designs, design problems, figures and tables."""

    version: Annotated[int, BeforeValidator(_int(1, SCHEMA_VERSION))] = Field(
        SCHEMA_VERSION, description="schema version of the study file")
    name: Name | None = Field(None, description="study name (default: the file name); names the output folder")
    title: Text | None = Field(None, description="title of the report (default: the name)")
    description: Text = Field("", description="free text shown in the report")
    seed: Seed = Field(0, description="seed of every random choice (random postures, multistarts)")
    arm: ArmSpec = Field(description="the arm: a planar arm of thin rods (type: planar) or a URDF (type: urdf)")
    actuators: Annotated[list[ActuatorSpec], BeforeValidator(_list(64, min_len=1, what="actuators"))] = Field(
        description="the actuators: each one a column of the alignment matrix A, with its limit")
    designs: Annotated[list[DesignSpec], BeforeValidator(_list(64, what="designs"))] = Field(
        default_factory=list, description="reference designs evaluated side by side (default: the actuators as "
                                          "given, named base, and the conventional arm of the same total output)")
    postures: Annotated[list[PostureSpec], BeforeValidator(_postures_input)] = Field(
        description="one posture set or a list of them (concatenated); all angles in DEGREES")
    evaluate: EvaluateSpec = Field(default_factory=EvaluateSpec, description="what every design is evaluated with")
    optimize: Annotated[list[ProblemSpec], BeforeValidator(_list(32, what="problems"))] = Field(
        default_factory=list, description="design problems, solved in order")
    figures: Annotated[list[FigureSpec], BeforeValidator(_list(64, what="figures"))] = Field(
        default_factory=list, description="figures of the report")
    tables: Annotated[list[str], BeforeValidator(_unique_list(_choice(*TABLES)))] = Field(
        default_factory=lambda: list(TABLES), description="tables of the report: designs, indices, optimum")

    @model_validator(mode="after")
    def _references(self) -> "Study":
        """Names that refer to other entries exist, names are unique, and the IME has its payload: every problem."""
        _raise_all(_reference_problems(_Refs.of_study(self), list(enumerate(self.designs)),
                                       list(enumerate(self.optimize)), list(enumerate(self.figures))), self)
        return self

    @classmethod
    def _problems_despite(cls, data: dict) -> list[PydanticCustomError]:
        """The reference checks over the entries that are valid, when others are not: a file with a wrong number
        and a wrong name reports both. Names are taken from the file as written, so an entry that is invalid for
        another reason still counts as existing (no error follows from another)."""
        designs = _valid_items(data.get("designs", []), DesignSpec)
        problems = _valid_items(data.get("optimize", []), ProblemSpec)
        figures = _valid_items(data.get("figures", []), FigureSpec)
        return _reference_problems(_Refs.of_data(data), designs, problems, figures)


class _Refs(NamedTuple):
    """What the reference checks read of a study: the names it defines, in the file's order (``None`` for an entry
    of an invalid file that has no name), and what it evaluates. In an invalid file a section that is missing
    (though required) or not a list is unknown (``actuator_names``, ``design_names`` or ``problems`` None), as is
    ``evaluate`` when it is not valid (``measures`` None): the checks that need them are left out, so that one
    mistake does not make every name that refers to it a second one."""

    actuator_names: list[str | None] | None
    design_names: list[str | None] | None
    baselines: list[bool]
    problems: list[tuple[str | None, Any, list[str]]] | None  # name, kind, topologies (or sizing candidates)
    measures: list[str] | None
    payload_mass: float | None

    @classmethod
    def of_study(cls, study: "Study") -> "_Refs":
        return cls([a.name for a in study.actuators], [d.name for d in study.designs],
                   [d.baseline for d in study.designs],
                   [(p.name, p.kind, list(p.topologies or p.candidates or [])) for p in study.optimize],
                   list(study.evaluate.measures), study.evaluate.payload_mass)

    @classmethod
    def of_data(cls, data: dict) -> "_Refs":
        def entries(key: str) -> list[dict] | None:
            value = data.get(key, None if cls._fields_required(key) else [])
            return [v if isinstance(v, dict) else {} for v in value] if isinstance(value, list) else None

        def names(key: str) -> list[str | None] | None:
            found = entries(key)
            return None if found is None else [v["name"] if isinstance(v.get("name"), str) else None for v in found]

        problem_entries, problem_names = entries("optimize"), names("optimize")
        problems = None if problem_entries is None or problem_names is None else [
            (name, p.get("kind", "optimize"),
             [t for t in p[which] if isinstance(t, str)] if isinstance(p.get(which := _designs_key(p)), list)
             else [])
            for name, p in zip(problem_names, problem_entries)]
        try:
            evaluate: EvaluateSpec | None = EvaluateSpec.model_validate(data.get("evaluate", {}))
        except ValidationError:
            evaluate = None
        return cls(names("actuators"), names("designs"), [d.get("baseline") is True for d in entries("designs") or []],
                   problems, list(evaluate.measures) if evaluate else None,
                   evaluate.payload_mass if evaluate else None)

    @staticmethod
    def _fields_required(key: str) -> bool:
        return Study.model_fields[key].is_required()


    @property
    def actuators(self) -> list[str]:
        """The actuator names (none when unknown)."""
        return [n for n in self.actuator_names or [] if n is not None]

    @property
    def designs(self) -> list[str]:
        """The reference design names (none when unknown)."""
        return [n for n in self.design_names or [] if n is not None]

    @property
    def named_problems(self) -> list[tuple[str, Any, list[str]]]:
        """``(name, kind, topologies)`` of the design problems that have a name (none when unknown)."""
        return [(name, kind, tops) for name, kind, tops in self.problems or [] if name is not None]


def _designs_key(p: dict) -> str:
    """The key of a problem entry that names designs: candidates for a sizing problem, else topologies."""
    return "candidates" if p.get("kind") == "sizing" else "topologies"


def _valid_items(value: Any, model: type[StrictModel]) -> list[tuple[int, Any]]:
    """``(index, validated entry)`` of the entries of a list that are valid on their own."""
    out = []
    for i, item in enumerate(value if isinstance(value, list) else []):
        try:
            out.append((i, model.model_validate(item)))
        except (ValidationError, TypeError, ValueError):
            continue
    return out


def _reference_problems(refs: _Refs, designs: list[tuple[int, "DesignSpec"]],
                        problems: list[tuple[int, "ProblemSpec"]],
                        figures: list[tuple[int, "FigureSpec"]]) -> list[PydanticCustomError]:
    """Every problem of the names that refer to other entries of a study, in the order of the file."""
    out: list[PydanticCustomError] = []
    out += _unique(refs.actuator_names or [], "actuators", "actuator")
    out += _unique(refs.design_names or [], "designs", "design")
    if sum(refs.baselines) > 1:
        i = [k for k, b in enumerate(refs.baselines) if b][1]
        out.append(_keyed(f"designs[{i}].baseline", "only one design can be the baseline"))
    if refs.actuator_names is not None:
        for i, d in designs:
            out += _check_design(d, f"designs[{i}]", refs.actuators)
    if refs.measures is not None and "IME" in refs.measures and refs.payload_mass is None:
        out.append(_keyed("evaluate.payload_mass", "the IME needs a payload mass [kg] (the measures evaluated, by "
                                                   "default MFE, DME and IME, include it: give evaluate.payload_mass "
                                                   "or list evaluate.measures without IME)"))
    if refs.payload_mass is not None and refs.measures is not None and "IME" not in refs.measures \
            and len(problems) == len(refs.problems or []) and not any(_uses_ime(p) for _, p in problems) \
            and not any(f.measure == "IME" for _, f in figures):
        out.append(_keyed("evaluate.payload_mass", "payload_mass is the IME's payload and nothing in the study uses "
                                                   "the IME (evaluate.measures, objectives, figures), so it would be "
                                                   "ignored; a sizing requirement takes its own payload_mass"))
    out += _unique([p[0] for p in refs.problems or []], "optimize", "problem")
    for i, p in problems:
        out += _check_problem(refs, p, f"optimize[{i}]")
    out += _check_figures(refs, figures)
    return out


def _uses_ime(p: "ProblemSpec") -> bool:
    """Whether a problem's objectives include the IME (whose payload defaults to evaluate.payload_mass)."""
    return any(o.measure == "IME" for o in ([p.objective] if p.objective is not None else []) + (p.objectives or []))


def _check_design(d: DesignSpec, key: str, names: list[str]) -> list[PydanticCustomError]:
    """A reference design names actuators of the study, once each, and sizes its alignment to them."""
    out = []
    own = d.actuators if d.actuators is not None else list(dict.fromkeys(names))  # a duplicate is reported once
    for j, a in enumerate(own):
        if a not in names:
            out.append(_keyed(f"{key}.actuators[{j}]", _unknown("actuator", a, names)))
    out += _unique(own, f"{key}.actuators", "actuator")
    for a in d.limits or {}:
        if a not in names:
            out.append(_keyed(f"{key}.limits.{a}", _unknown("actuator", a, names)))
        elif a not in own:
            out.append(_keyed(f"{key}.limits.{a}", f"actuator {a} is not one of this design's actuators "
                                                   f"({', '.join(own)})"))
    if isinstance(d.alignment, list):
        if any(len(row) != len(own) for row in d.alignment):
            out.append(_keyed(f"{key}.alignment", f"expected {len(own)} columns (one per actuator of the design: "
                                                  f"{', '.join(own)}), got {len(d.alignment[0])}"))
    elif isinstance(d.alignment, dict):
        for a in d.alignment:
            if a not in own:
                out.append(_keyed(f"{key}.alignment.{a}", _unknown("actuator", a, own)))
    return out


def _check_problem(refs: _Refs, p: ProblemSpec, key: str) -> list[PydanticCustomError]:
    """A design problem names designs and actuators of the study, and each IME objective has its payload."""
    out = []
    names = refs.actuators
    designs = list(refs.designs) or ["base"]  # a study without designs has one: the actuators as given, named base
    if refs.design_names is not None:
        if p.start is not None and p.start not in designs:
            out.append(_keyed(f"{key}.start", _unknown("design", p.start, designs)))
        for which in ("topologies", "candidates"):
            for j, t in enumerate(getattr(p, which) or []):
                if t not in designs:
                    out.append(_keyed(f"{key}.{which}[{j}]", _unknown("design", t, designs)))
        out += _unique(p.candidates or [], f"{key}.candidates", "candidate")
    if refs.actuator_names is not None:
        out += [_keyed(f"{key}.{where}", _unknown("actuator", a, names)) for where, a in _actuators_named(p)
                if a not in names]
    for j, o in enumerate([p.objective] if p.objective else (p.objectives or [])):
        where = f"{key}.objective" if p.objective else f"{key}.objectives[{j}]"
        if (o.measure == "IME" and o.payload_mass is None and refs.measures is not None
                and refs.payload_mass is None):
            out.append(_keyed(f"{where}.payload_mass", "the IME needs a payload mass [kg] (here or in "
                                                       "evaluate.payload_mass)"))
        if o.measure != "IME" and o.payload_mass is not None:
            out.append(_keyed(f"{where}.payload_mass", f"payload_mass is only used by the IME, not {o.measure}"))
    return out


def _actuators_named(p: ProblemSpec) -> list[tuple[str, str]]:
    """``(key below the problem, actuator name)`` of every actuator a design problem names."""
    named = [(f"{which}.{a}", a) for which in ("limit_bounds", "budget_weights", "free_alignment", "cost",
                                               "speed_cost", "speed_bounds")
             for a in getattr(p, which) or {}]
    named += [(f"fixed_column_norms[{j}]", a) for j, a in enumerate(p.fixed_column_norms or [])]
    named += [(f"ties[{j}][{k}]", a) for j, group in enumerate(p.ties or []) for k, a in enumerate(group)]
    return named


def _drawable(refs: _Refs) -> list[str]:
    """Names of the designs a figure may draw: the reference designs, the optima, and the automatic ones."""
    named = refs.named_problems
    drawable = list(refs.designs) + [f"optimum_{name}" for name, kind, _ in named if kind == "optimize"]
    drawable += [f"optimum_{name}_{t}" for name, kind, tops in named if kind == "topologies" for t in tops]
    drawable += [f"sized_{name}_{t}" for name, kind, tops in named if kind == "sizing" for t in tops]
    if not any(b or name == "conventional" for name, b in zip(refs.design_names or [], refs.baselines)):
        drawable.insert(0, "conventional")
    if not refs.designs:
        drawable.append("base")
    return drawable


def _check_figures(refs: _Refs, figures: list[tuple[int, "FigureSpec"]]) -> list[PydanticCustomError]:
    """A figure draws designs and problems of the study and an evaluated measure; no two share a file name."""
    out = []
    problems = [name for name, _, _ in refs.named_problems]
    kinds = {name: kind for name, kind, _ in refs.named_problems}
    drawable = _drawable(refs)
    stems: list[str] = []
    for i, f in figures:
        for j, name in enumerate(f.designs or [] if refs.design_names is not None and refs.problems is not None
                                 else []):
            if name not in drawable:
                out.append(_keyed(f"figures[{i}].designs[{j}]", _unknown("design", name, drawable)))
        if f.problem is not None and refs.problems is not None:
            if f.problem not in problems:
                out.append(_keyed(f"figures[{i}].problem", _unknown("problem", f.problem, problems)))
            elif f.kind == "pareto" and kinds[f.problem] != "pareto":
                out.append(_keyed(f"figures[{i}].problem", f"problem {f.problem} is of kind {kinds[f.problem]}, "
                                                           "not pareto"))
            elif f.kind in SIZING_FIGURES and kinds[f.problem] != "sizing":
                out.append(_keyed(f"figures[{i}].problem", f"problem {f.problem} is of kind {kinds[f.problem]}, "
                                                           f"not sizing (a {f.kind} figure draws a sizing problem)"))
        elif f.kind in SIZING_FIGURES and refs.problems is not None and "sizing" not in kinds.values():
            out.append(_keyed(f"figures[{i}].kind", f"a {f.kind} figure draws a sizing problem, and the study has "
                                                    "none (add one under optimize with kind: sizing)"))
        if (f.measure is not None and refs.measures is not None and f.measure not in refs.measures
                and f.kind != "pareto"):
            out.append(_keyed(f"figures[{i}].measure", f"measure {f.measure} is not evaluated (evaluate.measures "
                                                       f"is {', '.join(refs.measures)})"))
        if f.stem in stems:
            out.append(_keyed(f"figures[{i}].name", f"two figures would both be written as {f.stem}; give one a "
                                                    "name"))
        stems.append(f.stem)
    return out


def _unique(names: Sequence[str | None], key: str, what: str) -> list[PydanticCustomError]:
    out = []
    seen: set[str] = set()
    for i, n in enumerate(names):
        if n is None:
            continue
        if n in seen:
            out.append(_keyed(f"{key}[{i}].name" if what not in ("actuator", "candidate") or key == "actuators"
                              else f"{key}[{i}]",
                              f"{what} name {n} is used twice; names must be unique"))
        seen.add(n)
    return out


def _unknown(what: str, name: str, valid) -> str:
    valid = list(valid)
    shown = ", ".join(valid[:20]) + (", ..." if len(valid) > 20 else "")
    if what == "design" and name == "base":  # the default design, gone once a study lists its own
        return ("unknown design 'base': a study with designs has no base (the actuators as given exist as base only "
                f"in a study without designs); add {{name: base}} to designs, or name one of: {shown}")
    return f"unknown {what} {show(name)}; expected one of: {shown}" if valid else \
        f"unknown {what} {show(name)}; there are none"


# --------------------------------------------------------------------------------------------------------------------
# One-line messages from pydantic errors
# --------------------------------------------------------------------------------------------------------------------
def _loc_text(loc) -> str:
    parts = list(loc)
    # pydantic puts the tag of a discriminated union into the location (arm.planar.lengths): drop it
    if len(parts) >= 2 and parts[0] == "arm" and parts[1] in ("planar", "urdf"):
        del parts[1]
    if len(parts) >= 3 and parts[0] == "postures" and isinstance(parts[1], int) and parts[2] in _POSTURE_TYPES:
        del parts[2]
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif isinstance(part, str) and part.startswith("[") and part.endswith("]") and not part[1:-1].isdigit():
            continue  # "[key]" markers
        elif isinstance(part, str) and re.fullmatch(r"\[\d+\]", part):
            out += part
        else:
            out += ("." if out else "") + str(part)
    return out


_BUILTIN = {
    "missing": "missing required key",
    "extra_forbidden": "unknown key",
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "string_type": "expected a string",
    "bool_type": "expected true or false",
    "list_type": "expected a list",
    "dict_type": "expected a mapping",
    "model_type": "expected a mapping",
    "model_attributes_type": "expected a mapping",
    "finite_number": "expected a finite number",
}


def _problem(detail) -> tuple[str, str]:
    """One pydantic error as ``(key path, one-line message)``."""
    loc = list(detail["loc"])
    ctx = detail.get("ctx") or {}
    kind = detail["type"]
    if kind == "actdesign_keyed":
        loc += [p for p in re.split(r"\.|(?=\[)", ctx["path"]) if p]
        message = ctx["message"]
    elif kind == "actdesign":
        message = detail["msg"]
    elif kind in _BUILTIN:
        message = _BUILTIN[kind]
        if kind != "missing":
            message += f", got {show(detail.get('input'))}"
    else:
        message = f"{detail['msg']}, got {show(detail.get('input'))}"
    key = _loc_text(loc)
    if kind == "actdesign_keyed" and "key" in ctx:
        key += ("." if key else "") + str(ctx["key"])
    return key, " ".join(str(message).split())


def _file_order(key: str) -> tuple[int, int]:
    """Sort key of a problem: the top-level key's place in a study file, then the entry's index in it."""
    m = re.match(r"([A-Za-z_]+)(?:\[(\d+)\])?", key)
    fields = list(Study.model_fields)
    if m is None or m.group(1) not in fields:
        return (-1 if not key else len(fields), 0)
    return (fields.index(m.group(1)), int(m.group(2) or 0))


def validation_problems(error: ValidationError) -> list[tuple[str, str]]:
    """Every problem of a pydantic ``ValidationError`` as ``(key path, one-line message)``, in the order of a study
    file (top-level keys as :class:`Study` lists them, entries of a list by index), each once."""
    problems = list(dict.fromkeys(_problem(d) for d in error.errors(include_url=False)))
    return sorted(problems, key=lambda p: _file_order(p[0]))


def format_validation_error(error: ValidationError) -> tuple[str, str]:
    """The first problem of a pydantic ``ValidationError`` as ``(key path, one-line message)``; when there are
    several the message ends with ``(and N more)`` (:func:`validation_problems` gives them all)."""
    problems = validation_problems(error)
    key, message = problems[0]
    if len(problems) > 1:
        message += f" (and {len(problems) - 1} more)"
    return key, message


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


# --------------------------------------------------------------------------------------------------------------------
# The JSON Schema of a study file
# --------------------------------------------------------------------------------------------------------------------
#: The JSON Schema dialect of :func:`json_schema`.
JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


class StudySchemaGenerator(GenerateJsonSchema):
    """pydantic's JSON Schema generator, with what each of this module's checks accepts: the schema a check carries
    (:func:`_with_schema`: ranges, choices, list lengths, numbers written as ``2/3`` or ``sqrt(2)``) replaces or
    refines the one pydantic derives from the checked Python type."""

    def function_before_schema(self, schema):  # noqa: D102 - pydantic's hook
        return self._refined(schema, super().function_before_schema(schema))

    def function_plain_schema(self, schema):  # noqa: D102 - pydantic's hook
        given = _schema_of(schema["function"]["function"])
        if isinstance(given, dict):
            return copy.deepcopy(given)
        return super().function_plain_schema(schema)

    def dict_schema(self, schema):  # noqa: D102 - pydantic's hook
        out = super().dict_schema(schema)
        values = schema.get("values_schema")
        if values is not None and isinstance(out.get("additionalProperties"), dict):  # pydantic drops its title
            title = self.generate_inner(values).get("title")
            if title is not None:
                out["additionalProperties"] = {**out["additionalProperties"], "title": title}
        return out

    @staticmethod
    def _refined(schema, generated: dict) -> dict:
        given = _schema_of(schema["function"]["function"])
        if given is None:
            return generated
        return copy.deepcopy(given(generated) if callable(given) else given)


def json_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a study file, for editors and for ``actdesign schema``.

    It says what each key takes (types, choices, ranges, list lengths, defaults and descriptions); the loader checks
    more (names that refer to other entries, joint names of the arm, relative ranges), so a file the schema accepts
    may still be refused by ``actdesign check``, never the other way round.
    """
    out = {"$schema": JSON_SCHEMA_DIALECT, "$id": f"urn:actdesign:study:{SCHEMA_VERSION}",
           **Study.model_json_schema(schema_generator=StudySchemaGenerator)}
    out["title"] = "actdesign study file"
    out["$defs"]["NumberExpression"] = dict(_EXPRESSION_SCHEMA)
    return _with_expression_refs(out)


def _with_expression_refs(node: Any) -> Any:
    if node == _EXPRESSION_MARK:
        return {"$ref": "#/$defs/NumberExpression"}
    if isinstance(node, dict):
        return {k: _with_expression_refs(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_with_expression_refs(v) for v in node]
    return node
