"""Hostile arguments to every public constructor and function of the Python API (issue "Reliability 2").

Each call either returns finite results or raises one of the project's errors (a :class:`DesignError`, which is also
a ValueError, TypeError or RuntimeError) whose message names the argument at fault; it never returns NaN for finite
input, never raises an internal exception type (numpy, cvxpy, scipy, pinocchio) and never hangs (the whole test runs
under a deadline per example)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from manipulability import (
    Actuation,
    PinocchioArm,
    PlanarArm,
    capability_polytope,
    ellipsoid_indices,
    fidelity,
    max_volume_inscribed_ellipsoid,
    single_failures,
)
from manipulability.errors import DesignError, ValueDomainError
from manipulability.figures import fig_indices_vs_theta2, fig_output_regions, fig_shapes_along_arm, paper_cases
from manipulability.paper import PAPER_C_COMP, case1, case2, paper_arm
from optimize import DesignSpace, Objective, compare_topologies, evaluate_design, optimize_design, pareto_front

ARM = paper_arm()
ACT = case2()
Q = np.array([0.5, 1.2])
SPACE = DesignSpace(ACT, budget=2.0)
OBJ = Objective("MFE", "w_m", "polytope")
POLY = capability_polytope(ARM, ACT, Q, measure="MFE")
ELL = ellipsoid_indices(ARM, ACT, Q, measure="MFE", c_comp=PAPER_C_COMP)
SAMPLE = pin.buildSampleModelManipulator()

HOSTILE = [
    1 + 2j, np.array([1 + 1j, 2.0]), np.array([[1 + 0j, 0], [0, 1]]), float("nan"), float("inf"), -float("inf"),
    1e300, -1e300, 1e-300, 5e-324, 0.0, -1.0, "abc", "1.0", b"1", [[1.0, 2.0], [3.0]], [], np.empty((0, 2)),
    np.empty((0,)), None, True, object(), {"a": 1}, np.array([np.nan, 1.0]), np.array([1e308, 1e308]),
    np.zeros((2, 2, 2)), 10**400, -5, np.array(["a", "b"]),
]


def _finite(x) -> bool:
    """Every number reachable in a result is finite (dataclass fields, arrays, tuples)."""
    if isinstance(x, (float, np.floating)):
        return math.isfinite(x)
    if isinstance(x, np.ndarray) and x.dtype.kind in "fc":
        return bool(np.all(np.isfinite(x)))
    return True


def _check_fields(res) -> list[str]:
    bad = []
    for name in getattr(res, "__dataclass_fields__", {}):
        v = getattr(res, name)
        if not _finite(v):
            bad.append(name)
    return bad


def _call(fn, kwargs, arg):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = fn(**kwargs)
    except DesignError as e:
        msg = str(e)
        assert isinstance(e, (ValueError, TypeError, RuntimeError)), type(e)
        assert "\n" not in msg.strip(), msg
        assert len(msg) < 600, msg[:200]
        names = {arg, arg.replace("_", " ")} | ALIASES.get(arg, set())
        assert any(n in msg for n in names), f"{fn.__name__}({arg}=...): {msg!r} does not name {arg!r}"
        return
    except (TypeError, ValueError) as e:  # a built-in refusal is fine only if it is ours in disguise: it is not
        raise AssertionError(f"{fn.__name__}({arg}=...): {type(e).__module__}.{type(e).__name__}: {e}") from e
    bad = _check_fields(res)
    assert not bad, f"{fn.__name__}({arg}=...): non-finite {bad}"


ALIASES = {
    "q": {"posture", "q"},
    "limits": {"limit"},
    "alignment": {"alignment"},
    "lengths": {"length"},
    "masses": {"mass"},
    "objective_a": {"objective"},
    "objective_b": {"objective"},
}

TARGETS = {
    "Actuation": (Actuation, dict(alignment=ACT.alignment, limits=ACT.half_range)),
    "PlanarArm": (PlanarArm, dict(lengths=[1.0, 1.0], masses=[1.0, 0.5], gravity=0.0)),
    "ellipsoid_indices": (ellipsoid_indices, dict(arm=ARM, actuation=ACT, q=Q, measure="MFE", c_comp=PAPER_C_COMP)),
    "ellipsoid_indices_ime": (ellipsoid_indices, dict(arm=ARM, actuation=ACT, q=Q, measure="IME", payload_mass=0.5,
                                                       qdot=np.ones(2))),
    "capability_polytope": (capability_polytope, dict(arm=ARM, actuation=ACT, q=Q, measure="MFE")),
    "single_failures": (single_failures, dict(arm=ARM, actuation=ACT, q=Q, measure="MFE")),
    "DesignSpace": (DesignSpace, dict(start=ACT, budget=2.0)),
    "Objective": (Objective, dict(measure="MFE", index="w_m", representation="polytope", aggregate="mean")),
    "evaluate_design": (evaluate_design, dict(arm=ARM, actuation=ACT, postures=Q[None])),
    "optimize_design": (optimize_design, dict(arm=ARM, space=SPACE, postures=Q[None], objective=OBJ, starts=2, seed=0,
                                              max_iter=50, tol=1e-8)),
    "pareto_front": (pareto_front, dict(arm=ARM, space=SPACE, postures=Q[None], objective_a=OBJ,
                                        objective_b=Objective("MFE", "w_v", "polytope"), n=3, starts=2, seed=0,
                                        max_iter=50, tol=1e-8)),
    "compare_topologies": (compare_topologies, dict(arm=ARM, candidates={"c2": ACT, "c1": case1()},
                                                    postures=Q[None], objective=OBJ, budget=2.0, starts=2, seed=0,
                                                    max_iter=50, tol=1e-8)),
    "PinocchioArm": (PinocchioArm, dict(model=SAMPLE, tip_frame="effector_body", gravity=[0.0, 0.0, -9.81])),
    "fidelity": (fidelity, dict(ellipsoid=ELL, polytope=POLY, origin=None, tol=1e-9)),
    "max_volume_inscribed_ellipsoid": (max_volume_inscribed_ellipsoid, dict(polytope=POLY)),
    "DesignSpace_bounds": (DesignSpace, dict(start=ACT, budget=2.0, budget_weights=[1.0, 1.0, 1.0],
                                             limit_bounds=(0.0, 10.0))),
    "Objective_weights": (Objective, dict(measure="MFE", index="w_m", representation="polytope", aggregate="weighted",
                                          weights=[1.0], failures=False)),
    "Objective_support": (Objective, dict(measure="IME", index="support", representation="polytope",
                                          direction=[1.0, 0.0], payload_mass=0.5)),
    "Objective_c_comp": (Objective, dict(measure="MFE", index="w_v", representation="ellipsoid", c_comp=1.0)),
    "Actuation_names": (Actuation, dict(alignment=ACT.alignment, limits=ACT.half_range, names=["s", "e", "b"])),
    "fig_output_regions": (fig_output_regions, dict(arm=ARM, cases=paper_cases()[:1], q=Q, measure="MFE")),
    "fig_shapes_along_arm": (fig_shapes_along_arm, dict(arm=ARM, cases=paper_cases()[:1], theta2_deg=[60.0],
                                                        theta1_deg=30.0, measures=("MFE",), size=0.3)),
    "fig_indices_vs_theta2": (fig_indices_vs_theta2, dict(arm=ARM, cases=paper_cases()[:1], measure="MFE",
                                                          q=np.array([[0.5, 1.0], [0.5, 1.5]]))),
}
CASES = [(t, a) for t, (_, kw) in TARGETS.items() for a in kw]


@pytest.mark.parametrize("target,arg", CASES, ids=[f"{t}-{a}" for t, a in CASES])
@settings(max_examples=4 * len(HOSTILE), deadline=20000, suppress_health_check=list(HealthCheck))
@given(value=st.sampled_from(HOSTILE))
def test_hostile_argument(target, arg, value):
    fn, good = TARGETS[target]
    _call(fn, {**good, arg: value}, arg)


def test_the_cases_of_the_issue():
    """The Python API cases of issue "Reliability 2", each refused with the project's error naming the argument."""
    from manipulability.errors import ArgumentTypeError, ShapeError, ValueDomainError

    with pytest.raises(ArgumentTypeError, match="failures must be True or False, got str 'no'"):
        Objective("MFE", "w_m", "polytope", failures="no")
    with pytest.raises(ArgumentTypeError, match="limits must be real numbers, got complex"):
        Actuation(ACT.alignment, ACT.half_range + 0j)  # complex with a zero imaginary part is still refused
    with pytest.raises(ArgumentTypeError, match="alignment must be real numbers, got str"):
        Actuation([["1", "0"], ["0", "1"]], [1.0, 1.0])
    with pytest.raises(ShapeError, match="lengths must be a rectangular array"):
        PlanarArm([[1.0, 2.0], [3.0]], [1.0, 1.0])
    with pytest.raises(ShapeError, match="gravity of a planar arm must be a scalar"):
        PlanarArm([1.0, 1.0], [1.0, 1.0], gravity=[0.0, -9.81])
    with pytest.raises(ArgumentTypeError, match="gravity must be"):
        PlanarArm([1.0, 1.0], [1.0, 1.0], gravity=True)
    with pytest.raises(ShapeError, match=r"c_comp must be a positive number or a per-posture \(2,\) array"):
        ellipsoid_indices(ARM, ACT, np.stack([Q, Q]), measure="MFE", c_comp=np.ones(3))
    with pytest.raises(ShapeError, match=r"q must hold at least one posture.*got shape \(0, 2\)"):
        ellipsoid_indices(ARM, ACT, np.empty((0, 2)), measure="MFE")
    with pytest.raises(ShapeError, match="postures must hold at least one posture"):
        evaluate_design(ARM, ACT, np.empty((0, 2)))
    with pytest.raises(ValueDomainError, match=r"measure must be one of \['MFE', 'DME', 'IME'\], got 3"):
        ellipsoid_indices(ARM, ACT, Q, measure=3)
    with pytest.raises(ArgumentTypeError, match="weights must be"):
        Objective("MFE", "w_m", "polytope", aggregate="weighted", weights=[1 + 1j])


def test_evaluate_design_and_combined_objective_refuse_what_they_ignored():
    """An unknown representation was once evaluated as the polytope; a complex term weight crashed in a comparison."""
    from manipulability.errors import ArgumentTypeError, ValueDomainError
    from optimize import CombinedObjective

    with pytest.raises(ValueDomainError, match="unknown representation 'exact'"):
        evaluate_design(ARM, ACT, Q[None], representations=("exact",))
    with pytest.raises(ArgumentTypeError, match="combined objective weight must be a real number, got complex"):
        CombinedObjective(((OBJ, 1 + 1j),))


@pytest.mark.parametrize("names, words", [("abc", "sequence of 3 strings"), (["a", "b\n", "c"], "control characters"),
                                          ([1, 2, 3], "non-empty strings"), (["a", " b", "c"], "whitespace"),
                                          (["a", "", "c"], "non-empty")])
def test_actuator_names_are_strings_not_characters_of_one(names, words):
    """``names="abc"`` was split into the actuators 'a', 'b', 'c'; a name with a newline differed from one without."""
    from manipulability.errors import ArgumentTypeError

    with pytest.raises(ArgumentTypeError, match=words):
        Actuation(np.eye(2, 3) + [[0, 0, 1], [0, 0, 1]], [1.0, 1.0, 1.0], names=names)
    assert Actuation(np.eye(2, 3) + [[0, 0, 1], [0, 0, 1]], [1.0] * 3, names=np.array(["p", "q", "r"])).names == (
        "p", "q", "r")


def test_figure_functions_name_their_bad_arguments():
    """The figure functions validated nothing of their own: a complex posture or elbow angle reached numpy."""
    from manipulability.errors import ArgumentTypeError, ShapeError, ValueDomainError
    from manipulability.figures import fig_indices_vs_theta2, fig_output_regions, fig_shapes_along_arm, paper_cases

    cases = paper_cases()
    with pytest.raises(ArgumentTypeError, match="^q must be real numbers, got complex"):
        fig_output_regions(ARM, cases, [1j, 0.0], measure="MFE")
    with pytest.raises(ShapeError, match="^q must be one posture of 2 joint angles"):
        fig_output_regions(ARM, cases, [0.1, 0.2, 0.3], measure="MFE")
    with pytest.raises(ArgumentTypeError, match="^cases must be 1 to 12 Case objects"):
        fig_output_regions(ARM, "abc", [0.5, 1.2], measure="MFE")
    with pytest.raises(ArgumentTypeError, match="^theta2_deg must be real numbers"):
        fig_shapes_along_arm(ARM, cases, theta2_deg=[1j])
    with pytest.raises(ValueDomainError, match="^size must be"):
        fig_shapes_along_arm(ARM, cases, size=-1.0)
    with pytest.raises(ValueDomainError, match="^theta1_deg must be finite"):
        fig_shapes_along_arm(ARM, cases, theta1_deg=float("nan"))
    with pytest.raises(ArgumentTypeError, match="^cases must be"):
        fig_indices_vs_theta2(ARM, [], measure="MFE")


def test_an_optimum_without_an_ellipsoid_still_gets_its_result_and_says_why():
    """A redundant arm with asymmetric limits and no gravity: the worst-case exact force optimum has no paper
    ellipsoid (its ball of actuator torques cannot reach zero joint torque about the box's centre). optimize_design
    used to raise from the side evaluation after solving; now the evaluation marks that set unavailable, with the
    reason, and keeps the others."""
    arm = PlanarArm([0.6, 0.5, 0.3], [1.5, 1.0, 0.5], gravity=0.0)
    A = np.array([[1.0, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 0.5]])
    q = np.array([[0.3, 0.8, 0.6], [0.1, 1.2, -0.5], [0.7, 0.5, 0.9], [-0.2, 1.5, 0.4], [0.5, 0.9, -0.8]])
    hi = np.full(4, 50 / 6)
    space = DesignSpace(Actuation(A, (-0.2 * hi, hi)), budget=40.0, limit_bounds=(np.zeros(4), np.full(4, 40.0)))
    objective = Objective("MFE", "w_m", representation="polytope", aggregate="min")
    res = optimize_design(arm, space, q, objective)
    assert res.value == pytest.approx(optimize_design(arm, space, q, objective, evaluate=False).value, rel=1e-12)
    ev = res.evaluation
    assert ("MFE", "ellipsoid") in ev.unavailable and "static force set is empty" in ev.unavailable[("MFE",
                                                                                                      "ellipsoid")]
    with pytest.raises(ValueDomainError, match="MFE ellipsoid of this design is not available"):
        ev.get("MFE", "ellipsoid", "w_m")
    assert ev.get("MFE", "polytope", "w_m", "min") == pytest.approx(res.value, rel=1e-9)
    with pytest.raises(ValueDomainError, match="cannot hold"):
        ellipsoid_indices(arm, res.actuation, q, measure="MFE")


@pytest.mark.parametrize("direction", [[0.0, 0.0], [np.nan, 1.0], [np.inf, 1.0]])
def test_a_polytope_support_refuses_a_direction_it_cannot_normalise(direction):
    exact = capability_polytope(paper_arm(), case2(), np.radians([30.0, 60.0]), measure="MFE")
    with pytest.raises(ValueDomainError, match="direction must be finite and non-zero"):
        exact.support(direction)


def test_a_polytope_support_of_a_huge_direction_is_that_of_its_unit_vector():
    """[1e300, 1e300] overflowed the norm and gave 0; the support is the largest d . v over the vertices."""
    exact = capability_polytope(paper_arm(), case2(), np.radians([30.0, 60.0]), measure="MFE")
    unit = np.array([1.0, 1.0]) / np.sqrt(2)
    assert exact.support([1e300, 1e300]) == pytest.approx(float(np.max(exact.vertices @ unit)), rel=1e-12)
    assert exact.support([1e-300, 1e-300]) == pytest.approx(float(np.max(exact.vertices @ unit)), rel=1e-12)


def test_fidelity_refuses_an_ellipsoid_and_a_polytope_of_different_measures():
    q = np.radians([30.0, 60.0])
    dme = ellipsoid_indices(paper_arm(), case2(), q, measure="DME", c_comp=PAPER_C_COMP, check_fidelity=False)
    mfe = capability_polytope(paper_arm(), case2(), q, measure="MFE")
    with pytest.raises(ValueDomainError, match="ellipsoid is of the DME and the polytope of the MFE"):
        fidelity(dme, mfe)
    mvie = max_volume_inscribed_ellipsoid(mfe)  # an inscribed ellipsoid is of its polytope's measure
    assert fidelity(mvie, mfe).protrusion <= 1 + 1e-6  # inscribed: it touches the facets, no further


@pytest.mark.parametrize("limits, alignment, match", [
    (1e-100, 1.0, "largest half-range of the limits is 1e-100"),
    (1e13, 1.0, "limits must have magnitudes at most 1e"),
    (1.0, 1e200, "alignment coefficients must have magnitudes at most 1e"),
])
def test_an_actuation_refuses_magnitudes_its_indices_cannot_compute_with(limits, alignment, match):
    """Limits of 1e-100 gave w_m = 0 and w_v = NaN, coefficients of 1e200 an infinite w_m: refused instead."""
    A = alignment * np.array([[1.0, 0, 1], [0, 1, 1]])
    with pytest.raises(ValueDomainError, match=match):
        Actuation(A, np.full(3, limits))


def test_a_one_link_arm_gets_its_singular_sets_and_one_actuator_no_single_failures():
    """A 1-link planar arm's 2-D task has a rank-1 Jacobian: its polytope is refused as flat or unbounded (it was a
    numpy reshape error), and so are its ellipsoids, which had one semi-axis of two; failing the only actuator leaves
    nothing."""
    arm, act, q = PlanarArm([1.0], [1.0]), Actuation(np.eye(1), [1.0]), np.array([0.3])
    from manipulability.errors import SingularPostureError
    with pytest.raises(SingularPostureError):
        capability_polytope(arm, act, q, measure="MFE")
    with pytest.raises(SingularPostureError, match="the task has 2 dimensions and the arm 1 joints"):
        ellipsoid_indices(arm, act, q, measure="MFE")
    with pytest.raises(ValueDomainError, match="single failures need at least 2 actuators"):
        single_failures(arm, act, q, measure="MFE")


def test_a_task_of_more_dimensions_than_joints_has_no_ellipsoid():
    """A 3-joint URDF arm with the full 6-D task: the DME ellipsoid had 3 semi-axes of 6 and reported w_m = 1.7
    m/s^2 along directions the arm cannot accelerate in at all; now every posture is singular (condition inf) and
    the ellipsoid is refused, as the polytope is."""
    from pathlib import Path

    from manipulability.errors import SingularPostureError
    arm = PinocchioArm.from_urdf(Path(__file__).resolve().parents[1] / "configs/urdf/arm3.urdf", "tool", task="full")
    q = np.array([0.2, 0.5, 0.7])
    assert arm.posture_data(q[None]).condition[0] == np.inf
    for measure in ("DME", "MFE"):
        with pytest.raises(SingularPostureError, match="the task has 6 dimensions and the arm 3 joints"):
            ellipsoid_indices(arm, Actuation(np.eye(3), [1.0, 1.0, 1.0]), q, measure=measure)


def test_evaluate_design_with_an_alignment_of_the_wrong_rows_says_so_in_one_line():
    """A hostile tester's 3-row alignment on the 2-joint paper arm: evaluate_design raised numpy's "matmul: Input
    operand 1 has a mismatch in its core dimension" where optimize_design says what is wrong."""
    from manipulability.errors import ShapeError
    from manipulability.paper import paper_arm
    from optimize import evaluate_design

    with pytest.raises(ShapeError, match="alignment must have 2 rows") as err:
        evaluate_design(paper_arm(), Actuation(np.eye(3), [1.0, 1.0, 1.0]), np.radians([[30.0, 60.0]]))
    assert "\n" not in str(err.value)
