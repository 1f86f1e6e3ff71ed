r"""Numerical edge cases, each with a stated policy: singular postures, zero limits and degenerate alignments, units,
and solvers that fail.

Policies (what actdesign promises; each test docstring restates the one it checks):

* **Singular postures.** Per posture nothing is refused: every result carries the Jacobian condition number and a
  posture is *singular* when it exceeds :data:`optimize.evaluate.SINGULAR_CONDITION` (1e8). Aggregates over postures
  (``optimize_design``, ``pareto_front``, ``compare_topologies``) refuse singular postures by default with a
  :class:`~manipulability.errors.SingularPostureError` naming them; ``singular="skip"`` drops them and reports their
  indices in ``DesignResult.skipped_postures``. A study notes them in its report and results.
* **Zero limits.** A zero limit is refused unless ``allow_zero=True`` (a failed or removed actuator); such an actuator
  contributes nothing, so every index equals that of the design without it. A failure that leaves a joint
  unactuated is an :class:`~manipulability.errors.UnactuatedJointError`.
* **Zero or nearly dependent alignment columns.** A zero column is accepted and contributes nothing (same indices as
  without it; an optimiser gives it no share). Nearly dependent columns give finite, exact answers (the volume is
  proportional to :math:`|\det A|`) whose tiny ``w_r`` is the flag; columns dependent to rounding are refused.
* **Units.** Lengths times :math:`\lambda`, masses times :math:`\mu`: forces scale by :math:`\mu\lambda`, accelerations
  by :math:`\lambda`; polytope indices scale like the ellipsoids' (see ``tests/test_units.py``) and an optimal split
  (shares of the budget) does not change.
* **Solver failures** are :class:`~manipulability.errors.SolverError` with the solver's own status; an inaccurate
  Clarabel answer is kept but reported in ``DesignResult.status`` (``is_optimal()`` is False); in a batch the study
  is marked failed (exit code 1) and the others complete.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
import yaml

from manipulability import Actuation, PlanarArm
from manipulability.ellipsoids import ellipsoid_indices
from manipulability.errors import SingularPostureError, SolverError, UnactuatedJointError, ValueDomainError
from manipulability.paper import BIARTICULAR_ALIGNMENT, PAPER_C_COMP, case1, case2, conventional, paper_arm
from manipulability.polytopes import capability_polytope
from optimize import api, convex, nlp
from optimize.cli import EXIT_FAILED, main
from optimize.design_space import DesignSpace
from optimize.evaluate import SINGULAR_CONDITION, jacobian_condition, singular_postures
from optimize.objectives import Objective

ARM = paper_arm()
TH1 = np.pi / 6


def _q(theta2) -> np.ndarray:
    theta2 = np.atleast_1d(np.asarray(theta2, dtype=float))
    return np.column_stack([np.full(theta2.size, TH1), theta2])


def _closed_form_condition(theta2, l1=1.0, l2=1.0) -> np.ndarray:
    r"""Condition number of the 2-link Jacobian from :math:`\sigma_1\sigma_2 = l_1 l_2|\sin\theta_2|` and
    :math:`\sigma_1^2+\sigma_2^2 = \|J\|_F^2 = l_1^2 + 2 l_2^2 + 2 l_1 l_2\cos\theta_2` (independent of theta1)."""
    fro2 = l1**2 + 2 * l2**2 + 2 * l1 * l2 * np.cos(theta2)
    det = l1 * l2 * np.abs(np.sin(theta2))
    disc = np.sqrt(np.maximum(fro2**2 - 4 * det**2, 0.0))
    s1, s2 = np.sqrt((fro2 + disc) / 2), np.sqrt(np.maximum((fro2 - disc) / 2, 0.0))
    with np.errstate(divide="ignore"):
        return np.where(s2 > 0, s1 / s2, np.inf)


# ====================================================================================================================
# Singular postures
# ====================================================================================================================
def test_condition_number_per_posture_matches_closed_form():
    """Per posture the condition number (optimiser and ellipsoid results) equals the closed form to 1e-9."""
    th2 = np.linspace(0.01, np.pi - 0.01, 41)
    ref = _closed_form_condition(th2)
    np.testing.assert_allclose(jacobian_condition(ARM.posture_data(_q(th2))), ref, rtol=1e-9)
    res = ellipsoid_indices(ARM, case2(), _q(th2), measure="MFE", c_comp=PAPER_C_COMP, check_fidelity=False)
    np.testing.assert_allclose(res.condition, ref, rtol=1e-9)


def test_singular_postures_detected_by_threshold():
    """theta2 = 0 and pi (and anything whose closed-form condition exceeds 1e8) are singular; others are not."""
    th2 = np.concatenate([[0.0, np.pi, 1e-12, np.pi - 1e-12], np.logspace(-11, -1, 41), [np.pi / 3]])
    ref = _closed_form_condition(th2)
    got = singular_postures(ARM.posture_data(_q(th2)))
    clear = (ref > 10 * SINGULAR_CONDITION) | (ref < SINGULAR_CONDITION / 10)  # away from the threshold band
    expected = np.flatnonzero(ref > SINGULAR_CONDITION)
    assert set(got[clear[got]]) == set(expected[clear[expected]])
    assert {0, 1, 2, 3} <= set(got) and th2.size - 1 not in set(got)


def test_per_posture_results_are_finite_or_inf_never_nan():
    """Per posture, singular postures give 0 or inf (an unbounded or flat set), never NaN, with the condition."""
    q = _q([0.0, np.pi, np.pi / 3])
    for measure, mp in (("MFE", None), ("DME", None), ("IME", 0.5)):
        r = ellipsoid_indices(ARM, case2(), q, measure=measure, c_comp=PAPER_C_COMP, payload_mass=mp,
                              check_fidelity=False)
        p = capability_polytope(ARM, case2(), q, measure=measure, payload_mass=mp).indices()
        for arr in (r.w_v, r.w_m, r.w_r, p.w_v, p.w_m, p.w_r):
            assert not np.any(np.isnan(arr)), (measure, arr)
        assert r.condition[0] > SINGULAR_CONDITION and r.condition[2] < 10
        assert r.w_r[0] <= 1e-12 and p.w_r[0] <= 1e-12  # a singular posture has no isotropy


QS = _q([0.0, 0.5, np.pi, 1.5, 2.5])  # postures 0 and 2 singular
SPACE = DesignSpace(case1(), budget=2.0, limit_bounds=(0, 2))
W_M = Objective("MFE", "w_m", c_comp=PAPER_C_COMP)  # convex (Clarabel)
W_V = Objective("MFE", "w_v", c_comp=PAPER_C_COMP)  # NLP (IPOPT)


@pytest.mark.parametrize("objective", [W_M, W_V], ids=["convex", "nlp"])
def test_optimiser_refuses_singular_postures_by_default(objective):
    """Default: a one-line SingularPostureError naming each singular posture, its angles and the way out."""
    with pytest.raises(SingularPostureError) as info:
        api.optimize_design(ARM, SPACE, QS, objective, starts=2)
    msg = str(info.value)
    assert "\n" not in msg
    assert "2 singular posture(s)" in msg and "#0 q=[0.523599, 0.0]" in msg and "#2 q=[0.523599, 3.141593]" in msg
    assert "singular='skip'" in msg


@pytest.mark.parametrize("objective", [W_M, W_V], ids=["convex", "nlp"])
def test_skip_drops_and_reports_singular_postures(objective):
    """singular='skip' drops postures 0 and 2, reports them, and gives the optimum of the clean postures."""
    res = api.optimize_design(ARM, SPACE, QS, objective, starts=2, singular="skip")
    clean = api.optimize_design(ARM, SPACE, QS[[1, 3, 4]], objective, starts=2)
    assert res.skipped_postures == (0, 2) and res.n_postures == 3
    assert clean.skipped_postures == ()
    np.testing.assert_allclose(res.half_range, clean.half_range, rtol=1e-7, atol=1e-9)
    assert res.value == pytest.approx(clean.value, rel=1e-9)
    assert np.isfinite(res.value) and res.is_optimal()


def test_pareto_and_topologies_refuse_or_skip_singular_postures():
    """The other aggregates follow the same policy."""
    with pytest.raises(SingularPostureError, match="#0 q="):
        api.pareto_front(ARM, SPACE, QS, W_M, Objective("DME", "w_m", c_comp=PAPER_C_COMP), n=2)
    cands = {"conventional": conventional(), "case1": case1()}
    with pytest.raises(SingularPostureError, match="#2 q="):
        api.compare_topologies(ARM, cands, QS, W_M, budget=2.0)
    front = api.pareto_front(ARM, SPACE, QS, W_M, Objective("DME", "w_m", c_comp=PAPER_C_COMP), n=2,
                             singular="skip")
    assert all(p.skipped_postures == (0, 2) for p in front.points)
    cmp = api.compare_topologies(ARM, cands, QS, W_M, budget=2.0, singular="skip")
    assert all(r.skipped_postures == (0, 2) for r in cmp.results)


def test_every_posture_singular_is_an_error_even_when_skipping():
    with pytest.raises(SingularPostureError, match="every posture is singular"):
        api.optimize_design(ARM, SPACE, _q([0.0, np.pi]), W_M, singular="skip")


def test_bad_singular_option():
    with pytest.raises(ValueDomainError, match="singular must be 'raise' or 'skip'"):
        api.optimize_design(ARM, SPACE, QS, W_M, singular="ignore")


SINGULAR_STUDY = {
    "name": "singular_sweep",
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": [
        {"name": "shoulder", "joints": {"joint1": 1}, "limit": {"value": 0.5, "bounds": [0, 2]}},
        {"name": "elbow", "joints": {"joint2": 1}, "limit": {"value": 0.5, "bounds": [0, 2]}},
        {"name": "bi", "joints": {"joint1": 1, "joint2": 1}, "limit": {"value": 1, "bounds": [0, 2]}},
    ],
    "postures": {"type": "list", "angles": [[30, 0], [30, 60], [30, 180]]},
    "evaluate": {"measures": ["MFE", "DME"], "representations": ["ellipsoid", "polytope"]},
}


def test_study_notes_singular_postures(tmp_path, capsys):
    """A study that only evaluates runs; its report and results name the singular postures, so the inf means and NaN
    ratios over them are never silent."""
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(SINGULAR_STUDY))
    assert main(["run", str(p), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    note = [n for n in doc["notes"] if "singular posture(s)" in n]
    assert len(note) == 1 and "#0 (30, 0 deg)" in note[0] and "#2 (30, 180 deg)" in note[0]
    # the infinite indices there are null in results.json, and a second note says so
    assert any("written as null" in n for n in doc["notes"]) and doc["undefined"]
    assert "singular posture" in (tmp_path / "out" / "report.md").read_text()


def test_study_with_a_problem_over_singular_postures_fails_cleanly(tmp_path, capfd):
    """An optimisation over singular postures is a failed problem: exit code 1, one line naming them (in degrees) and
    the study keys that drop them; the study is written with the failure in its report."""
    study = dict(SINGULAR_STUDY, optimize=[{"name": "p", "budget": 2, "objective": {"measure": "MFE",
                                                                                    "index": "w_m"}}])
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(study))
    capfd.readouterr()
    assert main(["run", str(p), "--out", str(tmp_path / "out"), "--no-figures"]) == EXIT_FAILED
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "problem p" in err and "singular posture" in err and "#0 (30, 0 deg); #2 (30, 180 deg)" in err
    assert "optimize[0].singular: skip" in err and "evaluate.singular: skip" in err
    assert "**Problem `p` failed**" in (tmp_path / "out" / "report.md").read_text()


# ====================================================================================================================
# Zero limits, zero and nearly dependent alignment columns
# ====================================================================================================================
Q_OK = _q(np.linspace(0.3, 2.8, 7))


def _all_indices(act: Actuation, c_comp: float = 1.0) -> dict:
    out = {}
    for measure, mp in (("MFE", None), ("DME", None), ("IME", 0.5)):
        e = ellipsoid_indices(ARM, act, Q_OK, measure=measure, c_comp=c_comp, payload_mass=mp, check_fidelity=False)
        p = capability_polytope(ARM, act, Q_OK, measure=measure, payload_mass=mp).indices()
        for w in ("w_v", "w_m", "w_r"):
            out[(measure, "ellipsoid", w)] = np.asarray(getattr(e, w))
            out[(measure, "polytope", w)] = np.asarray(getattr(p, w))
    return out


def _assert_same_indices(a: dict, b: dict, rtol=1e-9):
    for k in a:
        assert np.all(np.isfinite(a[k])), k
        np.testing.assert_allclose(a[k], b[k], rtol=rtol, atol=1e-12, err_msg=str(k))


def test_zero_limit_needs_allow_zero():
    """Policy: a zero limit is a clear error naming the actuator unless allow_zero=True."""
    with pytest.raises(ValueDomainError, match=r"actuator 3.*allow_zero=True"):
        Actuation(BIARTICULAR_ALIGNMENT, [0.5, 0.5, 0.0])
    with pytest.raises(ValueDomainError, match="zero range.*allow_zero"):
        Actuation(BIARTICULAR_ALIGNMENT, ([-1, -1, 0.0], [1, 1, 0.0]))
    with pytest.raises(ValueDomainError, match="all limits are zero"):
        Actuation(BIARTICULAR_ALIGNMENT, [0.0, 0.0, 0.0], allow_zero=True)


def test_zero_limit_actuator_contributes_nothing():
    """Policy: with allow_zero, a zero-limit actuator leaves every index (ellipsoid and polytope, MFE/DME/IME) equal
    to the design without it, finite, to 1e-9."""
    zero = Actuation(BIARTICULAR_ALIGNMENT, [0.5, 0.5, 0.0], allow_zero=True)
    without = Actuation(np.eye(2), [0.5, 0.5])
    _assert_same_indices(_all_indices(zero, PAPER_C_COMP), _all_indices(without, PAPER_C_COMP))


def test_failed_actuator():
    """Policy: a failed actuator (``with_failed``) is a zero-limit actuator; a failure that leaves a joint without
    any actuator is a clear UnactuatedJointError naming the joint."""
    failed = case2().with_failed("a1") if "a1" in case2().names else case2().with_failed(0)
    rest = Actuation(BIARTICULAR_ALIGNMENT[:, 1:], case2().half_range[1:])
    _assert_same_indices(_all_indices(failed), _all_indices(rest))
    with pytest.raises(UnactuatedJointError, match="joint 2 unactuated"):
        conventional().with_failed(1)


def test_zero_alignment_column_contributes_nothing():
    """Policy: a zero alignment column (an actuator wired to no joint) is accepted and changes no index."""
    A0 = np.column_stack([BIARTICULAR_ALIGNMENT[:, :2], np.zeros(2)])
    zero_col = Actuation(A0, [0.5, 0.5, 1.0])
    _assert_same_indices(_all_indices(zero_col), _all_indices(Actuation(np.eye(2), [0.5, 0.5])))


def test_zero_alignment_column_gets_no_share_of_the_budget():
    """Policy: an optimiser gives a zero column none of the budget (to 1e-6 of the budget) and reaches the optimum of
    the design without it."""
    A0 = np.column_stack([BIARTICULAR_ALIGNMENT, np.zeros(2)])
    start = Actuation(A0, [0.5, 0.5, 0.5, 0.5])
    res = api.optimize_design(ARM, DesignSpace(start, budget=2.0, limit_bounds=(0, 2)), Q_OK, W_M)
    ref = api.optimize_design(ARM, DesignSpace(case1(), budget=2.0, limit_bounds=(0, 2)), Q_OK, W_M)
    assert res.half_range[3] == pytest.approx(0.0, abs=2e-6)
    assert res.value == pytest.approx(ref.value, rel=1e-6)
    np.testing.assert_allclose(res.half_range[:3], ref.half_range, atol=1e-5)


@pytest.mark.parametrize("eps", [1e-2, 1e-5, 1e-8])
def test_nearly_dependent_columns_are_exact_and_flagged(eps):
    r"""Policy: nearly dependent columns give finite, exact indices: with :math:`A = [[1, 1], [0, \varepsilon]]` the
    MFE ellipsoid (c_comp = 1) and polytope volumes are :math:`\varepsilon L_1 L_2 / (l_1 l_2|\sin\theta_2|)` and
    :math:`4\varepsilon L_1 L_2 / (\pi l_1 l_2 |\sin\theta_2|)`, to 1e-6; the flag is ``w_r`` of order epsilon."""
    L = np.array([0.7, 1.3])
    act = Actuation(np.array([[1.0, 1.0], [0.0, eps]]), L)
    s2 = np.abs(np.sin(Q_OK[:, 1]))
    e = ellipsoid_indices(ARM, act, Q_OK, measure="MFE", c_comp=1.0, check_fidelity=False)
    p = capability_polytope(ARM, act, Q_OK, measure="MFE").indices()
    np.testing.assert_allclose(e.w_v, eps * L.prod() / s2, rtol=1e-6)
    np.testing.assert_allclose(p.w_v, 4 * eps * L.prod() / (np.pi * s2), rtol=1e-6)
    for arr in (e.w_v, e.w_m, e.w_r, p.w_v, p.w_m, p.w_r):
        assert np.all(np.isfinite(arr))
    assert np.all(e.w_r < 100 * eps) and np.all(p.w_r < 100 * eps)


def test_columns_dependent_to_rounding_are_refused():
    """Policy: below rounding (rank tolerance of numpy) the columns are dependent: UnactuatedJointError; in between,
    finite answers, never NaN."""
    with pytest.raises(UnactuatedJointError, match="rank 1 < 2"):
        Actuation(np.array([[1.0, 1.0], [0.0, 1e-17]]), [1.0, 1.0])
    for eps in np.logspace(-16, -9, 15):
        try:
            act = Actuation(np.array([[1.0, 1.0], [0.0, eps]]), [1.0, 1.0])
        except UnactuatedJointError:
            continue
        for measure in ("MFE", "DME"):
            e = ellipsoid_indices(ARM, act, Q_OK, measure=measure, check_fidelity=False)
            p = capability_polytope(ARM, act, Q_OK, measure=measure).indices()
            for arr in (e.w_v, e.w_m, e.w_r, p.w_v, p.w_m, p.w_r):
                assert not np.any(np.isnan(arr)), (eps, measure)


# ====================================================================================================================
# Units: polytopes and the optimal split
# ====================================================================================================================
LAM, MU = 1000.0, 1000.0  # m -> mm, kg -> g; a torque scales by MU*LAM^2, a force by MU*LAM, an acceleration by LAM


@pytest.mark.parametrize("measure, payload, factor", [("MFE", None, MU * LAM), ("DME", None, LAM),
                                                      ("IME", 0.5, MU * LAM)])
@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_polytope_indices_scale_with_units(measure, payload, factor, gravity):
    """The exact polytopes scale as the units say: w_v by factor^2 (k = 2), w_m by factor, w_r unchanged (1e-9)."""
    rng = np.random.default_rng(5)
    q = np.column_stack([rng.uniform(-1, 1, 12), rng.uniform(0.3, 2.8, 12)])
    qdot = rng.normal(size=(12, 2)) if measure != "MFE" else None
    limits = np.array([30.0, 25.0, 40.0])
    si = PlanarArm([1.0, 0.8], [1.0, 0.5], gravity=gravity)
    mm = PlanarArm([1000.0, 800.0], [1000.0, 500.0], gravity=gravity * LAM)
    p_si = capability_polytope(si, Actuation(BIARTICULAR_ALIGNMENT, limits), q, measure=measure,
                               payload_mass=payload, qdot=qdot)
    p_mm = capability_polytope(mm, Actuation(BIARTICULAR_ALIGNMENT, limits * MU * LAM**2), q, measure=measure,
                               payload_mass=None if payload is None else payload * MU, qdot=qdot)
    a, b = p_si.indices(), p_mm.indices()
    np.testing.assert_allclose(b.w_v, a.w_v * factor**2, rtol=1e-9)
    np.testing.assert_allclose(b.w_m, a.w_m * factor, rtol=1e-9, atol=1e-12 * factor)
    np.testing.assert_allclose(b.w_r, a.w_r, rtol=1e-9, atol=1e-12)


OBJECTIVES = {  # objective and the factor of its value: a force (mu*lam), an acceleration (lam) or a ratio (1)
    "ellipsoid_w_m_convex": (Objective("MFE", "w_m", c_comp=PAPER_C_COMP), lambda lam, mu: mu * lam),
    "polytope_w_m_lp": (Objective("MFE", "w_m", representation="polytope"), lambda lam, mu: mu * lam),
    "ellipsoid_w_r_nlp": (Objective("MFE", "w_r"), lambda lam, mu: 1.0),
    "dme_ellipsoid_w_m_convex": (Objective("DME", "w_m", c_comp=PAPER_C_COMP), lambda lam, mu: lam),
}
SCALES = {"mm_g": (1000.0, 1000.0), "micro": (1e-3, 1e-3)}  # (length, mass) factors from m and kg


@pytest.mark.parametrize("scale", list(SCALES))
@pytest.mark.parametrize("name", list(OBJECTIVES))
def test_optimal_split_is_invariant_under_units(name, scale):
    """The optimal shares of the budget are the same in metres/kilograms and in other units (1e-5), and the optimal
    value scales as its unit (mu*lambda for a force, lambda for an acceleration, 1 for w_r): the convex back end
    solves in half-ranges scaled by the budget, so an arm in millimetres and grams or a micro-arm (1 mm, 1 g in SI
    units) gives the same split as the SI arm."""
    objective, factor = OBJECTIVES[name]
    lam, mu = SCALES[scale]
    q = _q(np.linspace(0.4, 2.6, 6))
    si = PlanarArm([1.0, 0.8], [1.0, 0.5])
    other = PlanarArm([1.0 * lam, 0.8 * lam], [1.0 * mu, 0.5 * mu])
    t = mu * lam**2  # torque factor
    sp_si = DesignSpace(case1(), budget=2.0, limit_bounds=(0.0, 2.0))
    sp_o = DesignSpace(case1().with_limits(case1().half_range * t), budget=2.0 * t, limit_bounds=(0.0, 2.0 * t))
    r_si = api.optimize_design(si, sp_si, q, objective, starts=4, evaluate=False)
    r_o = api.optimize_design(other, sp_o, q, objective, starts=4, evaluate=False)
    np.testing.assert_allclose(r_o.half_range / (2.0 * t), r_si.half_range / 2.0, atol=1e-5)
    assert r_o.value == pytest.approx(r_si.value * factor(lam, mu), rel=1e-6)
    assert r_o.is_optimal() and r_si.solver == r_o.solver


def test_convex_answer_off_the_budget_is_refused():
    """Policy: a Clarabel answer that misses the budget by more than 1e-6 of it (possible far from unit scale, where
    its absolute tolerances dominate) is a SolverError naming the miss, never a silently wrong split. The check is
    exercised by solving a problem and then checking its answer against a budget with other weights (the answer
    meets its own budget, so it misses this one)."""
    import dataclasses

    space = DesignSpace(case1(), budget=2.0, limit_bounds=(0.0, 2.0))
    skewed = DesignSpace(case1(), budget=2.0, budget_weights=[1.0, 1.0, 1.5], limit_bounds=(0.0, 2.0))
    prob = convex.build_convex_problem(space, Objective("DME", "w_m", c_comp=PAPER_C_COMP), DATA)
    assert convex.solve_convex_problem(prob).half_range.sum() == pytest.approx(2.0, rel=1e-6)
    with pytest.raises(SolverError, match="misses the budget .* badly scaled") as info:
        convex.solve_convex_problem(dataclasses.replace(prob, space=skewed))
    assert info.value.solver == "CLARABEL"


# ====================================================================================================================
# Solver failures
# ====================================================================================================================
DATA = ARM.posture_data(_q(np.linspace(0.4, 2.6, 5)))


def test_ipopt_not_converging_is_a_solver_error_with_its_status():
    """IPOPT stopped after one iteration (``max_iter`` or the raw IPOPT option): SolverError with IPOPT's status."""
    for kw in (dict(max_iter=1), dict(ipopt_options={"ipopt.max_iter": 1})):
        prob = nlp.build_nlp_problem(SPACE, W_V, DATA, **kw)
        with pytest.raises(SolverError) as info:
            nlp.solve_nlp_problem(prob, starts=3)
        assert info.value.solver == "IPOPT"
        assert info.value.status == "Maximum_Iterations_Exceeded"
        assert "Maximum_Iterations_Exceeded" in str(info.value) and "3 starts" in str(info.value)


def test_optimize_design_passes_the_ipopt_status_on():
    with pytest.raises(SolverError) as info:
        api.optimize_design(ARM, SPACE, DATA, W_V, starts=2, max_iter=1)
    assert info.value.status == "Maximum_Iterations_Exceeded" and info.value.solver == "IPOPT"


def test_clarabel_failures_are_solver_errors_with_its_status():
    """Clarabel out of iterations, or infeasible (a budget beyond the bounds): SolverError with Clarabel's status."""
    prob = convex.build_convex_problem(SPACE, W_M, DATA)
    with pytest.raises(SolverError) as info:
        convex.solve_convex_problem(prob, max_iter=1)
    assert (info.value.solver, info.value.status) == ("CLARABEL", "MaxIterations")
    with pytest.raises(SolverError) as info:
        convex.solve_convex_problem(prob, budget=100.0)  # the bounds allow at most 6
    assert (info.value.solver, info.value.status) == ("CLARABEL", "PrimalInfeasible")
    assert "PrimalInfeasible" in str(info.value)
    ok = convex.solve_convex_problem(prob, budget=2.0)  # the same problem still solves afterwards
    assert ok.status == "optimal" and ok.half_range.sum() == pytest.approx(2.0, rel=1e-9)


class _AlmostSolved:
    """Clarabel's answer with its status replaced by ``AlmostSolved``: an inaccurate answer by construction."""

    def __init__(self, solution):
        self._solution = solution
        self.status = "AlmostSolved"

    def __getattr__(self, name):
        return getattr(self._solution, name)


@pytest.fixture
def inaccurate_clarabel(monkeypatch):
    """Every Clarabel solve through cvxpy reports ``AlmostSolved`` (whatever a release of Clarabel reaches)."""
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL

    real = CLARABEL.solve_via_data

    def almost(self, *args, **kwargs):
        return _AlmostSolved(real(self, *args, **kwargs))

    monkeypatch.setattr(CLARABEL, "solve_via_data", almost)


def test_clarabel_inaccurate_is_reported_in_the_result(caplog, monkeypatch, inaccurate_clarabel):
    """Policy: an inaccurate Clarabel answer (AlmostSolved, made so by the fixture at every try of the retry ladder)
    is kept, logged as a warning, and reported in ``DesignResult.status`` as ``optimal_inaccurate``;
    ``is_optimal()`` is False."""
    prob = convex.build_convex_problem(SPACE, W_M, DATA)
    with caplog.at_level(logging.WARNING, logger="optimize.convex"):
        sol = convex.solve_convex_problem(prob)
    assert (sol.status, sol.solver_status) == ("optimal_inaccurate", "AlmostSolved")
    assert any("optimal_inaccurate" in r.getMessage() for r in caplog.records)
    res = api.optimize_design(ARM, SPACE, DATA, W_M, solver="cvxpy")
    assert res.status == "optimal_inaccurate" and not res.is_optimal()
    assert res.solver == "CLARABEL"
    monkeypatch.undo()  # Clarabel as released
    good = api.optimize_design(ARM, SPACE, DATA, W_M)
    assert good.is_optimal()
    assert res.value == pytest.approx(good.value, rel=1e-3)  # inaccurate, not wrong


BATCH_BASE = {
    "arm": {"type": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 0.5]},
    "actuators": SINGULAR_STUDY["actuators"],
    "postures": {"type": "list", "angles": [[30, 60], [30, 90], [30, 120]]},
    "evaluate": {"measures": ["MFE"]},
}


def _write(folder: Path, name: str, **extra) -> Path:
    p = folder / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, **BATCH_BASE, **extra}))
    return p


def _assert_batch_partial_one(out: Path, err: str, failed: str, done: list[str], words: list[str]):
    """A study whose design problem failed is written and marked partial (one stderr line with the solver's words);
    the others are done."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1 and lines[0].startswith(f"actdesign: study {failed} partial: problem p failed"), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    summary = (out / "summary.csv").read_text()
    rows = {ln.split(",")[0]: ln for ln in summary.splitlines()[1:]}
    assert ",partial," in rows[failed] and all(w in rows[failed] for w in words[:1])
    assert "**Problem `p` failed**" in (out / failed / "report.md").read_text()
    for name in done:
        assert ",done," in rows[name]
        assert (out / name / "results.json").is_file()
    assert failed in (out / "summary.md").read_text()


def test_batch_marks_a_solver_failure_and_goes_on(tmp_path, capfd):
    """IPOPT failing (the study's ``solver.max_iter: 1``) in one study of a batch on Dask: that study is marked partial
    with IPOPT's status, exit code 1, and the others (one with a Clarabel problem, one evaluation only) complete."""
    from dask.distributed import LocalCluster

    bad = _write(tmp_path, "ipopt_fails", optimize=[
        {"name": "p", "budget": 2, "objective": {"measure": "MFE", "index": "w_v"},
         "solver": {"starts": 2, "max_iter": 1}}])
    good = _write(tmp_path, "clarabel_ok", optimize=[
        {"name": "p", "budget": 2, "objective": {"measure": "MFE", "index": "w_m"}}])
    plain = _write(tmp_path, "evaluate_only")
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        capfd.readouterr()
        code = main(["batch", str(bad), str(good), str(plain), "--out", str(out), "--scheduler",
                     cluster.scheduler_address])
        err = capfd.readouterr().err
    assert code == EXIT_FAILED
    _assert_batch_partial_one(out, err, "ipopt_fails", ["clarabel_ok", "evaluate_only"],
                             ["Maximum_Iterations_Exceeded", "IPOPT"])


def test_batch_of_processes_marks_a_failed_study_and_goes_on(tmp_path, capfd):
    """With local worker processes (--jobs 2): a study whose problem runs over singular postures is partial (exit code
    1, written with the failure reported, listed in the summary) and the other studies complete."""
    bad = _write(tmp_path, "singular_problem", postures={"type": "list", "angles": [[30, 0], [30, 90]]},
                 optimize=[{"name": "p", "budget": 2, "objective": {"measure": "MFE", "index": "w_m"}}])
    good = _write(tmp_path, "fine", optimize=[{"name": "p", "budget": 2,
                                               "objective": {"measure": "MFE", "index": "w_m"}}])
    plain = _write(tmp_path, "evaluate_only")
    out = tmp_path / "out"
    capfd.readouterr()
    code = main(["batch", str(bad), str(good), str(plain), "--out", str(out), "--jobs", "2"])
    err = capfd.readouterr().err
    assert code == EXIT_FAILED
    _assert_batch_partial_one(out, err, "singular_problem", ["fine", "evaluate_only"], ["singular posture"])
