"""Pareto fronts that survive failed points (issue 12, case 3): a front over the free moment arms of the paper's
bi-articular actuator keeps every point that solved, names the points that did not with the solver's reason and a
hint, runs ``starts`` starts per point, reports its progress, and flags the design variables on their bounds."""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections import Counter

import numpy as np
import pytest

from manipulability.errors import ProtrusionWarning, SolverError
from manipulability.paper import PAPER_C_COMP, case1, case2, paper_arm
from optimize import api, nlp, progress
from optimize.design_space import DesignSpace
from optimize.evaluate import objective_value
from optimize.nlp import MultiStartError
from optimize.objectives import Objective
from optimize.result import AT_BOUND_RTOL, AtBound, FailedPoint, at_bounds
from optimize.solvers import ipopt

ARM = paper_arm()
MFE_WM = Objective("MFE", "w_m", c_comp=PAPER_C_COMP)
DME_WM = Objective("DME", "w_m", c_comp=PAPER_C_COMP)


def _postures(num: int) -> np.ndarray:
    """The issue's sweep: joint1 at 30 deg, joint2 from 5 to 175 deg."""
    return np.column_stack([np.full(num, np.radians(30.0)), np.radians(np.linspace(5.0, 175.0, num))])


def _space(norms: bool = False) -> DesignSpace:
    """Limits 2/3 each in [0, 2] on the budget 2, the bi-articular moment arms free in [0.2, 1.4] (optionally with
    the column's length held at sqrt(2))."""
    return DesignSpace(case1(), budget=2.0, limit_bounds=([0, 0, 0], [2, 2, 2]),
                       free_alignment={(0, "biarticular"): (0.2, 1.4), (1, "biarticular"): (0.2, 1.4)},
                       fixed_column_norms=["biarticular"] if norms else None)


def _recorded(fn):
    """``fn()`` with every progress report recorded: (its value, the steps)."""
    steps: list[progress.Step] = []
    with progress.listening(steps.append):
        out = fn()
    return out, steps


def _check_front(front, space, q, n: int) -> None:
    """Finite values, monotone within tolerance, each solved point meeting its bound by an independent evaluation,
    the fields consistent with each other."""
    p = len(front.points)
    assert front.values_a.shape == front.values_b.shape == front.epsilons.shape == front.indices.shape == (p,)
    assert front.all_epsilons.shape == (n,) and front.n_requested == n
    np.testing.assert_array_equal(front.all_epsilons[front.indices], front.epsilons)
    assert sorted(set(front.indices.tolist()) | {f.index for f in front.failed}) == list(range(n))
    assert np.all(np.isfinite(front.values))
    va, vb = front.values_a, front.values_b
    assert np.all(np.diff(va) <= 1e-6 * np.abs(va).max()), va  # f_a never improves as f_b's bound rises
    assert np.all(np.diff(front.epsilons) > 0)
    data = ARM.posture_data(q)
    for point, fa, fb, eps in zip(front.points, va, vb, front.epsilons):
        act = space.actuation(point.half_range, point.alignment_values)
        np.testing.assert_allclose(objective_value(MFE_WM, ARM, data, act), fa, rtol=1e-9)
        np.testing.assert_allclose(objective_value(DME_WM, ARM, data, act), fb, rtol=1e-9)
        assert fb >= eps * (1 - 1e-6)
        np.testing.assert_allclose(point.half_range.sum(), 2.0, rtol=1e-9)
        assert np.all((point.alignment_values >= 0.2 - 1e-9) & (point.alignment_values <= 1.4 + 1e-9))
    np.testing.assert_allclose(va[0], front.optimum_a.value, rtol=1e-9)
    if front.indices[-1] == n - 1:
        np.testing.assert_allclose(vb[-1], front.optimum_b.value, rtol=1e-6)


def _starts_per_label(steps) -> Counter:
    """How many starts finished per Pareto point (the label before ": start")."""
    return Counter(s.label.split(": start")[0] for s in steps if s.stage == "start" and s.done > 0)


@pytest.mark.parametrize("norms", [False, True], ids=["free", "fixed-norm"])
def test_issue_case_front_over_free_moment_arms(norms):
    """The issue's case (35 postures, 7 points, starts 4): the whole front solves (it failed whole, or took 7.6
    minutes with 16 starts), monotone, every point on its bound, 4 starts per point."""
    q, space = _postures(35), _space(norms)
    front, steps = _recorded(lambda: api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=7, starts=4))
    _check_front(front, space, q, 7)
    assert len(front.points) >= 5 and not front.failed and front.complete
    assert all(p.solver == "IPOPT" and p.certificate.starts == 4 for p in front.points)
    counts = _starts_per_label(steps)
    assert len(counts) == 8 and set(counts.values()) == {4}  # 7 points and the b end, 4 starts each
    # the trade-off the moment arms make: the force end puts both at the upper bound 1.4, the acceleration end
    # the elbow arm at its lower bound 0.2
    if not norms:
        assert [str(b) for b in front.points[0].at_bounds] == ["biarticular joint1 coefficient at its upper bound 1.4",
                                                               "biarticular joint2 coefficient at its upper bound 1.4"]
    assert "biarticular joint2 coefficient at its lower bound 0.2" in [str(b) for b in front.optimum_b.at_bounds]


def test_small_front_progress_and_starts():
    """A smaller twin of the issue's case: the progress reports name each point with its bound, end at 7 of 7, and
    count ``starts`` starts per point (the warm starts among them)."""
    q, space = _postures(9), _space()
    front, steps = _recorded(lambda: api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=7, starts=3))
    _check_front(front, space, q, 7)
    assert len(front.points) == 7
    points = [s for s in steps if s.stage == "pareto point"]
    assert all(s.total == 7 for s in points) and points[-1].done == 7
    assert points[0].label == "point 1/7, MFE ellipsoid w_m mean alone" and points[0].done == 0
    for i in range(1, 7):
        label = f"point {i + 1}/7, DME ellipsoid w_m mean >= {front.all_epsilons[i]:.6g}"
        done = [s for s in points if s.label == label]
        assert [s.done for s in done] == [i, i + 1] and done[-1].detail.startswith("solved")
    assert set(_starts_per_label(steps).values()) == {3}
    warm = [s for s in steps if s.stage == "start" and s.label.startswith("point 3/7") and "(warm)" in s.label]
    assert len(warm) == 2  # the previous point and the b end, then one design of the space
    for point in front.points:
        assert point.certificate.starts == 3


def test_one_start_per_point_is_the_warm_start():
    q, space = _postures(9), _space()
    front, steps = _recorded(lambda: api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=4, starts=1))
    assert len(front.points) == 4 and set(_starts_per_label(steps).values()) == {1}
    assert all(p.certificate.starts == 1 for p in front.points)


def test_nlp_starts_count_the_initial_designs():
    """solve_nlp_problem runs ``starts`` starts in all: the initial designs first, then designs of the space."""
    q, space = _postures(9), _space()
    prob = nlp.build_nlp_problem(space, MFE_WM, ARM.posture_data(q))
    initial = [(np.array([0.6, 0.6, 0.8]), np.array([1.0, 1.0]))] * 2
    for starts, n_warm in ((1, 1), (2, 2), (5, 2)):
        sol, steps = _recorded(functools.partial(nlp.solve_nlp_problem, prob, starts=starts, initial=initial,
                                                 label="x"))
        assert len(sol.starts) == starts
        np.testing.assert_array_equal(sol.starts[0].half_range0, initial[0][0])
        done = [s for s in steps if s.stage == "start" and s.done > 0]
        assert [s.done for s in done] == list(range(1, starts + 1)) and {s.total for s in done} == {starts}
        assert sum("(warm)" in s.label for s in done) == n_warm and done[0].label == f"x: start 1/{starts} (warm)"
    with pytest.raises(ValueError, match="starts must be an integer >= 1"):
        nlp.solve_nlp_problem(prob, starts=0)


def _failing_at(monkeypatch, bad_epsilons, *, forward_only: bool = False):
    """IPOPT failing (as from every start) at the given Pareto bounds; with ``forward_only`` only when it runs more
    than one start (the first sweep, not the retry from a neighbour)."""
    real = ipopt.solve
    calls = []

    def solve(problem, *, epsilon=None, starts=None, **kw):
        calls.append((epsilon, starts))
        if epsilon is not None and any(np.isclose(epsilon, e, rtol=1e-12) for e in bad_epsilons) and \
                not (forward_only and starts == 1):
            raise MultiStartError("IPOPT failed from all 2 starts: ['Infeasible_Problem_Detected']",
                                  ("Infeasible_Problem_Detected", "Infeasible_Problem_Detected"))
        return real(problem, epsilon=epsilon, starts=starts, **kw)

    monkeypatch.setattr(ipopt, "solve", solve)
    return calls


def _bounds(q, space, n):
    """The front's bounds, from a run without failures."""
    return api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=n, starts=2)


def test_a_failed_point_is_named_and_the_rest_of_the_front_kept(monkeypatch):
    q, space = _postures(9), _space()
    whole = _bounds(q, space, 6)
    _failing_at(monkeypatch, [whole.all_epsilons[2]])
    front, steps = _recorded(lambda: api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=6, starts=2))
    _check_front(front, space, q, 6)
    assert front.indices.tolist() == [0, 1, 3, 4, 5] and not front.complete
    (f,) = front.failed
    assert isinstance(f, FailedPoint) and f.index == 2 and f.epsilon == pytest.approx(whole.all_epsilons[2])
    assert f.reason == "IPOPT failed from all 2 starts: ['Infeasible_Problem_Detected']"
    assert f.statuses == ("Infeasible_Problem_Detected",) * 2
    assert "more starts (starts, now 2)" in f.hint and "fewer points" in f.hint and "free_alignment" in f.hint
    assert str(f).startswith("point 3 (bound ") and "(hint: more starts" in str(f)
    # the other points are those of the front without the failure
    np.testing.assert_allclose(front.values_a, whole.values_a[front.indices], rtol=1e-7)
    failed = [s for s in steps if s.stage == "pareto point" and s.detail.startswith("failed")]
    assert len(failed) >= 1 and failed[0].label.startswith("point 3/6,") and "Infeasible_Problem_Detected" in \
        failed[0].detail


def test_every_interior_point_failing_leaves_the_ends(monkeypatch):
    q, space = _postures(9), _space()
    whole = _bounds(q, space, 4)
    _failing_at(monkeypatch, whole.all_epsilons[1:])
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=4, starts=2)
    assert front.indices.tolist() == [0] and [f.index for f in front.failed] == [1, 2, 3]
    np.testing.assert_allclose(front.values_a, [whole.optimum_a.value], rtol=1e-9)
    np.testing.assert_allclose(front.optimum_b.value, whole.optimum_b.value, rtol=1e-9)


def test_a_point_failing_in_the_sweep_is_solved_from_its_neighbour(monkeypatch):
    """The retry after the sweep, from the next solved point's design (one more start), recovers the point."""
    q, space = _postures(9), _space()
    whole = _bounds(q, space, 5)
    calls = _failing_at(monkeypatch, [whole.all_epsilons[2]], forward_only=True)
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=2)
    assert front.complete and front.indices.tolist() == [0, 1, 2, 3, 4]
    np.testing.assert_allclose(front.values_a, whole.values_a, rtol=1e-7)
    assert sum(1 for e, s in calls if s == 1 and np.isclose(e, whole.all_epsilons[2])) == 1


def test_a_poorer_local_optimum_is_improved_from_its_neighbour(monkeypatch):
    """A point the sweep leaves at a poorer design (here: the b end's, which meets every bound) is beaten by its
    neighbour with a higher bound; the retry from that neighbour restores the front."""
    q, space = _postures(9), _space()
    whole = _bounds(q, space, 5)
    real = ipopt.solve

    def solve(problem, *, epsilon=None, starts=None, ends=None, **kw):
        if epsilon is not None and np.isclose(epsilon, whole.all_epsilons[2]) and starts != 1:
            terms = problem.evaluate(ends[1].half_range, ends[1].alignment_values)
            return dataclasses.replace(ends[1], value=terms[0], term_values=terms)  # f_a at the b end's design
        return real(problem, epsilon=epsilon, starts=starts, ends=ends, **kw)

    monkeypatch.setattr(ipopt, "solve", solve)
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=2)
    np.testing.assert_allclose(front.values_a, whole.values_a, rtol=1e-7)


def test_a_design_that_misses_its_bound_is_a_failed_point(monkeypatch):
    """A solver that reports success at a design below the bound (as IPOPT may at its acceptable level) does not
    put that design on the front."""
    q, space = _postures(9), _space()
    whole = _bounds(q, space, 5)
    real = ipopt.solve

    def solve(problem, *, epsilon=None, ends=None, **kw):
        if epsilon is not None and np.isclose(epsilon, whole.all_epsilons[3]):
            return ends[0]  # the a end (a solution of this problem): below every bound but the first
        return real(problem, epsilon=epsilon, ends=ends, **kw)

    monkeypatch.setattr(ipopt, "solve", solve)
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=2)
    (f,) = front.failed
    assert f.index == 3 and "below the bound" in f.reason and f.statuses == ("Solve_Succeeded",)
    assert front.indices.tolist() == [0, 1, 2, 4]


def test_an_end_that_fails_raises_naming_it():
    """Without its ends the front cannot be bounded: a SolverError naming the end, the solver's reason and a hint."""
    q, space = _postures(9), _space()
    with pytest.raises(SolverError, match=r"the end maximising MFE ellipsoid w_m mean alone \(objective a\) failed, "
                                          r"so the front cannot be bounded: IPOPT failed from all 3 starts") as info:
        api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=3, max_iter=2)
    assert info.value.status == "Maximum_Iterations_Exceeded" and info.value.solver == "IPOPT"
    assert "(hint: more iterations (max_iter, now 2)" in str(info.value) and "\n" not in str(info.value)


def test_a_real_infeasible_bound_is_reported_not_hidden(monkeypatch):
    """A bound above the optimum of b (no design meets it): IPOPT's own verdict, named, and the rest kept."""
    q, space = _postures(9), _space()
    real = api._epsilons

    def epsilons(lo, hi, n):
        eps = real(lo, hi, n)
        eps[2] = 1.5 * hi
        return eps

    monkeypatch.setattr(api, "_epsilons", epsilons)
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=2)
    (f,) = front.failed  # the retry from point 4 failed too: the failure of the sweep is kept
    assert f.index == 2 and "IPOPT failed from all 2 starts" in f.reason and len(f.statuses) == 2
    assert set(f.statuses) <= {"Infeasible_Problem_Detected", "Restoration_Failed", "Maximum_Iterations_Exceeded"}
    assert front.indices.tolist() == [0, 1, 3, 4]


# ---- design variables on their bounds ----------------------------------------------------------------------------

def _expected_at_bounds(space, r, a):
    """(variable, actuator index or (joint, actuator), side) of every variable within the tolerance of a bound."""
    out = []
    for j in range(space.n_actuators):
        for side, bound in (("lower", space.lower[j]), ("upper", space.upper[j])):
            if np.isfinite(bound) and abs(r[j] - bound) <= AT_BOUND_RTOL * space.total:
                out.append(("limit", space.start.names[j], None, side))
    for e, v in zip(space.free_alignment, a):
        for side, bound in (("lower", e.low), ("upper", e.high)):
            if abs(v - bound) <= AT_BOUND_RTOL * max(1.0, abs(e.low), abs(e.high)):
                out.append(("alignment", space.start.names[e.actuator], e.joint, side))
    return out


def test_at_bounds_of_front_points_match_the_design_space():
    q, space = _postures(9), _space()
    front = api.pareto_front(ARM, space, q, MFE_WM, DME_WM, n=5, starts=2)
    flagged = 0
    for p in front.points + (front.optimum_b,):
        got = [(b.variable, b.actuator, b.joint, b.side) for b in p.at_bounds]
        assert got == _expected_at_bounds(space, p.half_range, p.alignment_values)
        for b in p.at_bounds:
            assert b.variable == "alignment"  # no limit reaches 0 or 2 here
            e = next(e for e in space.free_alignment if e.joint == b.joint)
            assert b.bound == (e.low if b.side == "lower" else e.high) and b.value == pytest.approx(b.bound, abs=1e-5)
        flagged += len(got)
    assert flagged >= 4  # both ends sit on coefficient bounds
    assert front.at_bounds == tuple(p.at_bounds for p in front.points)


def test_at_bounds_of_limits_and_the_sentence():
    """A bounded split (the fast convex path): the limits held at their upper bound are flagged, the free one not."""
    space = DesignSpace(case2(), budget=2.0, limit_bounds=([0, 0, 0], [0.6, 0.6, 2]))
    res = api.optimize_design(ARM, space, _postures(9), MFE_WM, evaluate=False)
    assert res.solver == "NEWTON"  # unbounded, the optimum is about 0.69 / 0.62 / 0.69
    assert [str(b) for b in res.at_bounds] == ["shoulder limit at its upper bound 0.6",
                                               "elbow limit at its upper bound 0.6"]
    assert [(b.variable, b.actuator, b.joint, b.side) for b in res.at_bounds] == \
        _expected_at_bounds(space, res.half_range, res.alignment_values)
    assert res.at_bounds[0] == AtBound("limit", "shoulder", None, None, "upper", res.half_range[0], 0.6)
    # by hand: a coefficient at its lower bound, a limit at zero, joint names given or not
    free = _space()
    got = at_bounds(free, [0.0, 1.0, 1.0], [0.2, 1.0])
    assert [str(b) for b in got] == ["shoulder limit at its lower bound 0",
                                     "biarticular joint 0 coefficient at its lower bound 0.2"]
    got = at_bounds(free, [0.5, 0.5, 1.0], [0.9, 1.4 - 1e-9], ARM.joint_names)
    assert [str(b) for b in got] == ["biarticular joint2 coefficient at its upper bound 1.4"]
    assert at_bounds(free, [0.5, 0.5, 1.0], [1.0, 1.0]) == ()


# ---- the NLP's ellipsoid w_m --------------------------------------------------------------------------------------

@pytest.mark.parametrize("free", [True, False], ids=["free-alignment", "fixed-alignment"])
def test_w_m_ceiling_bounds_every_design(free):
    """The upper bound on w_m that keeps IPOPT's iterates bounded holds for random designs of the space (the
    library's ellipsoid indices, independently)."""
    from manipulability import ellipsoid_indices
    from optimize.nlp_terms import DesignSymbols, _ScaledShape

    q = _postures(17)
    space = _space() if free else DesignSpace(case2(), budget=2.0, limit_bounds=([0, 0, 0], [2, 2, 2]))
    data = ARM.posture_data(q)
    sym = DesignSymbols(space, data)
    rng = np.random.default_rng(3)
    for o in (MFE_WM, DME_WM):
        ceiling = _ScaledShape(sym, o).w_m_ceiling()
        assert np.all(np.isfinite(ceiling)) and ceiling.shape == (17,)
        worst = 0.0
        for _ in range(40):
            r = 2.0 * rng.dirichlet(np.full(3, 0.5))
            a = rng.uniform(0.2, 1.4, 2) if free else None
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ProtrusionWarning)  # sqrt(2) overstates the exact sets here
                w_m = ellipsoid_indices(ARM, space.actuation(r, a), q, measure=o.measure, c_comp=o.c_comp).w_m
            worst = max(worst, float(np.max(w_m / ceiling)))
        assert 0.05 < worst < 1.0, worst  # valid, and not absurdly loose
