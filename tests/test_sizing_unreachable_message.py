"""A requirement the limit bounds cannot meet is refused on one line that names the actuators holding it back, in
their own units and in the terms of the sizing (the peak limit max(|lower|, |upper|), and its half-range), with the
share of the worst vertex the largest allowed limits reach.

Every number of the message is checked against a reference written here: per-sample LPs on the actuator forces
(scipy linprog: the smallest peak limit of one actuator with the others at their upper bounds, and the largest share
of a vertex the bounded forces give), and by sizing again with the bound the message names (it must then succeed,
and fail just below it), through the public API and through a study file."""

import re

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability.actuation import Actuation
from manipulability.arms.planar import PlanarArm
from manipulability.errors import ArgumentTypeError, ValueDomainError
from manipulability.moment_arms import LineActuators
from optimize.sizing import (
    InfeasibleRequirement,
    TaskSetRequirement,
    TrajectoryRequirement,
    box_vertices,
    size_actuators,
    sizing_problem,
)
from optimize.sizing.trajectory import minimum_jerk
from optimize.study import load_study

# the designer's finger: three joints, five pull-only tendons over pulleys (moment arms in m, tensions in N)
ARM = PlanarArm([0.045, 0.028, 0.022], [0.025, 0.012, 0.008], gravity=9.81)
NAMES = ["FDP", "FDS", "EDC", "intrinsic", "ORL"]
ALIGNMENT = np.array([[0.010, 0.010, -0.009, 0.007, -0.004],
                      [0.008, 0.008, -0.006, -0.005, 0.004],
                      [0.006, 0.000, -0.004, -0.004, -0.003]])
START = Actuation(ALIGNMENT, (np.zeros(5), np.full(5, 200.0)), names=NAMES)
POSTURES = np.radians([[20, 30, 20], [40, 50, 30], [10, 20, 10], [60, 70, 40]])
BOX = TaskSetRequirement("MFE", POSTURES, box_vertices([10.0, 10.0]), name="box10")
EDC = NAMES.index("EDC")
# the study's bounds [0, 400] and, for EDC, [0, 200] of the half-range: [0, 800] and [0, 400] of the peak F_max
HI = np.array([800.0, 800.0, 400.0, 800.0, 800.0])
TENDONS = ["N"] * 5

STUDY = """\
name: finger_bounded
arm: {type: planar, lengths: [0.045, 0.028, 0.022], masses: [0.025, 0.012, 0.008], gravity: 9.81}
actuators:
  - name: FDP
    joints: {joint1: 0.010, joint2: 0.008, joint3: 0.006}
    unit: N
    limit: {lower: 0, upper: 200, bounds: [0, 400]}
  - name: FDS
    joints: {joint1: 0.010, joint2: 0.008}
    unit: N
    limit: {lower: 0, upper: 200, bounds: [0, 400]}
  - name: EDC
    joints: {joint1: -0.009, joint2: -0.006, joint3: -0.004}
    unit: N
    limit: {lower: 0, upper: 200, bounds: [0, EDC_BOUND]}
  - name: intrinsic
    joints: {joint1: 0.007, joint2: -0.005, joint3: -0.004}
    unit: N
    limit: {lower: 0, upper: 200, bounds: [0, 400]}
  - name: ORL
    joints: {joint1: -0.004, joint2: 0.004, joint3: -0.003}
    unit: N
    limit: {lower: 0, upper: 200, bounds: [0, 400]}
designs:
  - {name: five_tendons, baseline: true}
postures: {type: list, angles: [[20, 30, 20], [40, 50, 30], [10, 20, 10], [60, 70, 40]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: fingertip
    kind: sizing
    candidates: [five_tendons]
    requirements:
      task_sets:
        - {name: box10, measure: MFE, box: [10, 10]}
"""

NUMBER = r"([0-9.]+(?:e[+-]?[0-9]+)?)"


def _refusal(lower, upper, requirement=BOX, start=START, units=TENDONS, arm=ARM) -> str:
    with pytest.raises(InfeasibleRequirement) as err:
        sizing_problem(arm, start, requirement, limit_bounds=(lower, upper), units=units)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{requirement.name}: no design within the limit bounds")
    return message


def _torques(requirement):
    """(postures (S, n), tip forces (S, 2), joint torques J^T f (S, n), holding torques G(q) (S, n)) per sample, in
    the order posture * K + vertex."""
    J, G, V = ARM.jacobian(requirement.postures), ARM.gravity_torque(requirement.postures), requirement.vertices
    K = V.shape[0]
    demand = np.einsum("pkn,vk->pvn", J, V).reshape(-1, J.shape[2])
    return np.repeat(requirement.postures, K, axis=0), np.tile(V, (J.shape[0], 1)), demand, np.repeat(G, K, axis=0)


def _threshold(j: int, upper: np.ndarray) -> float:
    """The smallest peak limit of actuator ``j`` (pull-only) with which the forces 0 <= u_i <= upper_i of the others
    give every sample's joint torques: the largest over the samples of min u_j (LP), inf if some sample needs more
    than the others can give whatever u_j."""
    _, _, demand, hold = _torques(BOX)
    c = np.zeros(5)
    c[j] = 1.0
    bounds = [(0.0, float(upper[i])) if i != j else (0.0, None) for i in range(5)]
    worst = 0.0
    for tau in demand + hold:
        res = linprog(c, A_eq=ALIGNMENT, b_eq=tau, bounds=bounds, method="highs")
        if res.status == 2:
            return np.inf
        assert res.status == 0
        worst = max(worst, float(res.x[j]))
    return worst


def _shares(upper: np.ndarray) -> np.ndarray:
    """The largest t with G(q) + t J^T f in the forces 0 <= u <= upper, per sample (LP)."""
    _, _, demand, hold = _torques(BOX)
    out = []
    for d, g in zip(demand, hold):
        c = np.zeros(6)
        c[5] = -1.0
        res = linprog(c, A_eq=np.column_stack([ALIGNMENT, -d]), b_eq=g,
                      bounds=[(0.0, float(u)) for u in upper] + [(None, None)], method="highs")
        assert res.status == 0
        out.append(float(res.x[5]))
    return np.array(out)


def _digits(text: str) -> tuple[float, float]:
    """(a printed number, one unit of its last digit)."""
    return float(text), 10.0 ** -(len(text.split(".")[1]) if "." in text else 0)


def _named(message: str, name: str) -> tuple[float, float]:
    """(the peak limit the message names for ``name``, one unit of its last printed digit)."""
    found = re.search(rf"{name}'s (?:peak limit )?at {NUMBER} N where", message)
    assert found, message
    return _digits(found.group(1))


def test_the_designers_finger_names_the_edc_its_peak_limit_in_newtons_and_the_share_reached():
    message = _refusal(np.zeros(5), HI)
    assert "N m" not in message and "along a facet" not in message
    assert "EDC's peak limit at" in message and "where its bounds allow 400 N (half-range" in message
    assert "where 200 N)" in message  # the half-range bound the study file writes for EDC
    assert message.endswith(", or a lower requirement")
    # only the EDC closes it alone: every other actuator has a sample it cannot give whatever its limit
    assert [n for n in NAMES if f"{n}'s" in message] == ["EDC"]
    others = [j for j in range(5) if j != EDC]
    assert all(_threshold(j, HI) == np.inf for j in others)

    need, ulp = _named(message, "EDC")
    reference = _threshold(EDC, HI)
    assert need - ulp < reference <= need  # the printed limit is the reference rounded up to its last digit

    half, ulp = _digits(re.search(rf"half-range {NUMBER} N where 200 N", message).group(1))
    assert half - ulp < reference / 2 <= half  # pull-only box [0, F]: half-range F / 2

    # the worst vertex and the share of it the largest allowed forces give there
    shares = _shares(HI)
    worst = int(np.argmin(shares))
    q, f, _, _ = _torques(BOX)
    p, k = divmod(worst, BOX.vertices.shape[0])
    deg = ", ".join(f"{v:.4g}" for v in np.degrees(q[worst]))
    assert f"at posture {p} ({deg} deg), vertex {k} ({f[worst][0]:.4g}, {f[worst][1]:.4g} N) " in message
    pct = float(re.search(rf"reach only {NUMBER} % of the vertex", message).group(1))
    assert pct <= 100 * shares[worst] < pct + 0.1 + 1e-9


def test_the_named_limit_suffices_and_just_below_it_does_not():
    need, ulp = _named(_refusal(np.zeros(5), HI), "EDC")
    raised = HI.copy()
    raised[EDC] = need * (1 + 1e-9)
    res = size_actuators(ARM, START, BOX, limit_bounds=(np.zeros(5), raised))
    assert res.limits[EDC] <= raised[EDC] * (1 + 1e-9)
    # the sized limits give every sample's torques (forces exist within the sized boxes)
    _, _, demand, hold = _torques(BOX)
    for tau in demand + hold:
        res_lp = linprog(np.zeros(5), A_eq=ALIGNMENT, b_eq=tau,
                         bounds=[(0.0, float(L) * (1 + 1e-7)) for L in res.limits], method="highs")
        assert res_lp.status == 0
    raised[EDC] = need - ulp
    with pytest.raises(InfeasibleRequirement, match="box10: .*EDC's peak limit at"):
        size_actuators(ARM, START, BOX, limit_bounds=(np.zeros(5), raised))


def test_two_actuators_that_each_close_it_alone_are_both_named_cheapest_first_and_each_suffices():
    upper = np.array([650.0, 4.0, 990.0, 110.0, 15.0])
    message = _refusal(np.zeros(5), upper)
    assert "(either alone)" in message
    named = [n for n in NAMES if f"{n}'s" in message]
    assert len(named) == 2
    raises = {}
    for name in named:
        j = NAMES.index(name)
        need, ulp = _named(message, name)
        reference = _threshold(j, upper)
        assert need - ulp < reference <= need
        raises[name] = reference - upper[j]
        enough = upper.copy()
        enough[j] = need * (1 + 1e-9)
        size_actuators(ARM, START, BOX, limit_bounds=(np.zeros(5), enough))  # succeeds
        enough[j] = need - ulp
        with pytest.raises(InfeasibleRequirement):
            size_actuators(ARM, START, BOX, limit_bounds=(np.zeros(5), enough))
    assert message.index(f"{min(raises, key=raises.get)}'s") < message.index(f"{max(raises, key=raises.get)}'s")
    # no other actuator closes it alone
    assert all(_threshold(j, upper) == np.inf for j in range(5) if NAMES[j] not in named)


def test_a_pinned_limit_is_called_pinned_and_pinning_it_at_the_named_value_works():
    lower = np.array([0.0, 0.0, 400.0, 0.0, 0.0])
    message = _refusal(lower, HI)
    assert "EDC's peak limit at" in message and "where it is pinned at 400 N" in message
    need, _ = _named(message, "EDC")
    lower[EDC] = need * (1 + 1e-9)
    res = size_actuators(ARM, START, BOX, limit_bounds=(lower, np.maximum(HI, lower)))
    np.testing.assert_allclose(res.limits[EDC], lower[EDC], rtol=1e-9)


def test_when_no_one_actuator_closes_it_the_message_says_which_must_rise_together():
    # joint torques, one actuator per joint (no gravity): the box needs both joints' torque beyond their bounds
    arm = PlanarArm([0.3, 0.25], [2.0, 1.2], gravity=0.0)
    start = Actuation(np.eye(2), np.ones(2), names=["shoulder", "elbow"])
    req = TaskSetRequirement("MFE", np.radians([30.0, 60.0]), box_vertices([10.0, 10.0]), name="box")
    message = _refusal(np.zeros(2), np.full(2, 0.5), req, start, None, arm)
    assert "raise those of shoulder, elbow together" in message
    # neither alone: the other joint needs more than 0.5 N m at some vertex (A = I: the torque is the actuator's)
    tau = req.vertices @ arm.jacobian(req.postures)[0]
    assert all(np.any(np.abs(tau[:, 1 - j]) > 0.5) for j in range(2))
    # the share of the worst vertex: the largest t with t |tau_j| <= 0.5 at both joints
    share = min(0.5 / np.max(np.abs(row)) for row in tau)
    pct = float(re.search(rf"reach only {NUMBER} % of the vertex", message).group(1))
    assert pct <= 100 * share < pct + 0.1 + 1e-9


def test_an_arm_too_heavy_to_hold_is_said_so_and_the_named_limit_still_suffices():
    arm = PlanarArm([0.3, 0.25], [2.0, 1.2], gravity=9.81)
    start = Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), np.ones(3), names=["shoulder", "elbow", "bi"])
    req = TaskSetRequirement("MFE", np.radians([30.0, 60.0]), box_vertices([10.0, 10.0]), name="box")
    upper = np.array([5.0, 0.5, 5.0])
    message = _refusal(np.zeros(3), upper, req, start, None, arm)
    assert "cannot even hold the fixed part there" in message
    # reference: no torques within the bounds give the arm's own weight G(q) (LP)
    G = arm.gravity_torque(req.postures)[0]
    lp = linprog(np.zeros(3), A_eq=start.alignment, b_eq=G, bounds=[(-u, u) for u in upper], method="highs")
    assert lp.status == 2
    need, ulp = _digits(re.search(rf"shoulder's peak limit at {NUMBER} N m", message).group(1))
    enough = upper.copy()
    enough[0] = need * (1 + 1e-9)
    size_actuators(arm, start, req, limit_bounds=(np.zeros(3), enough))
    enough[0] = need - ulp
    with pytest.raises(InfeasibleRequirement):
        size_actuators(arm, start, req, limit_bounds=(np.zeros(3), enough))


def test_units_follow_the_actuator_joint_torques_in_n_m_and_muscles_in_n_and_m_per_s():
    arm = PlanarArm([0.3, 0.25], [2.0, 1.2], gravity=0.0)
    req = TaskSetRequirement("MFE", np.radians([30.0, 60.0]), box_vertices([10.0, 10.0]), name="box")
    biarticular = Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), np.ones(3),
                            names=["shoulder", "elbow", "bi"])
    torque = _refusal(np.zeros(3), np.array([5.0, 5.0, 0.5]), req, biarticular, None, arm)
    assert re.search(r"where its bounds allow 5 N m", torque) and "half-range" not in torque
    muscles = LineActuators([
        ((0, (-0.05, 0.06)), (1, (0.12, 0.02))), ((0, (0.04, -0.07)), (1, (0.12, -0.02))),
        ((1, (0.15, 0.03)), (2, (0.04, 0.015))), ((1, (0.22, -0.03)), (2, (-0.03, -0.01))),
    ], names=["sf", "se", "ef", "ee"])
    pull = muscles.actuation(arm, (np.zeros(4), np.ones(4)))
    force = _refusal(np.zeros(4), np.array([50.0, 150.0, 100.0, 150.0]), req, pull, None, arm)
    assert "N m" not in force and re.search(r"sf's peak limit at [0-9.]+ N where its bounds allow 50 N \(half-range",
                                            force)
    move = TrajectoryRequirement.from_trajectory(minimum_jerk(np.radians([[20, 40], [60, 90]]), 0.5), speed=True,
                                                 name="move")
    with pytest.raises(InfeasibleRequirement, match=r"move: .* must move at [0-9.]+ m/s, above its largest allowed "
                                                    r"speed limit 0\.001 m/s"):
        sizing_problem(arm, pull, move, speed_bounds=(np.zeros(4), np.full(4, 1e-3)))
    with pytest.raises(InfeasibleRequirement, match=r"move: .* must move at [0-9.]+ rad/s, above its largest "
                                                    r"allowed speed limit 0\.001 rad/s"):
        sizing_problem(arm, biarticular, move, speed_bounds=(np.zeros(3), np.full(3, 1e-3)))
    # joints actuators that pull tendons: the caller names their unit (N; speeds in m/s)
    with pytest.raises(InfeasibleRequirement, match=r"m/s, above"):
        sizing_problem(arm, biarticular, move, speed_bounds=(np.zeros(3), np.full(3, 1e-3)),
                       units={"shoulder": "N", "elbow": "N", "bi": "N"})


@pytest.mark.parametrize("units, error, match", [
    (["N"] * 4, ArgumentTypeError, "units must be 5 units"),
    ({"FDQ": "N"}, ValueDomainError, "units names unknown actuator 'FDQ'"),
    (["N", "N", "kN", "N", "N"], ValueDomainError, "units must be 'N m' .* or 'N' .*, got 'kN'"),
])
def test_bad_units_are_refused_on_one_line(units, error, match):
    with pytest.raises(error, match=match):
        sizing_problem(ARM, START, BOX, units=units)


def test_the_study_file_the_designer_wrote_names_the_edc_and_its_half_range_bound(tmp_path):
    path = tmp_path / "finger_bounded.yaml"
    path.write_text(STUDY.replace("EDC_BOUND", "200"))
    rs = load_study(path)
    sp = next(p.sizing for p in rs.problems if p.sizing is not None)
    design = sp.candidates[0]
    with pytest.raises(InfeasibleRequirement) as err:
        sizing_problem(rs.arm, design.actuation, [r.requirement for r in sp.requirements], **sp.size_options(design))
    message = str(err.value)
    assert message.startswith("box10: ") and "EDC's peak limit at" in message
    # (the unit: the study names it once it passes its actuators' units, N here, to sizing_problem)
    found = re.search(rf"EDC's peak limit at .*?\(half-range {NUMBER} N(?: m)? where 200 N(?: m)?\)", message)
    assert found, message
    half, ulp = _digits(found.group(1))
    # the file's bounds are of the half-range: EDC's bound raised to the half-range the message names suffices
    path.write_text(STUDY.replace("EDC_BOUND", repr(half * (1 + 1e-9))))
    rs = load_study(path)
    sp = next(p.sizing for p in rs.problems if p.sizing is not None)
    design = sp.candidates[0]
    res = size_actuators(rs.arm, design.actuation, [r.requirement for r in sp.requirements],
                         **sp.size_options(design))
    assert res.limits[EDC] <= 2 * half * (1 + 1e-9)
    path.write_text(STUDY.replace("EDC_BOUND", repr(half - ulp)))
    rs = load_study(path)
    sp = next(p.sizing for p in rs.problems if p.sizing is not None)
    with pytest.raises(InfeasibleRequirement, match="box10: .*EDC's peak limit at"):
        sizing_problem(rs.arm, sp.candidates[0].actuation, [r.requirement for r in sp.requirements],
                       **sp.size_options(sp.candidates[0]))


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_a_requirement_of_no_output_is_refused_unless_the_arm_must_hold_its_weight(gravity):
    """``vertices: [[0, 0]]`` on a horizontal arm passed check and failed the run with "the largest half-range of
    the limits is 1.2e-25"; under gravity the same vertex asks the design to hold the arm, which is sized."""
    arm = PlanarArm([0.4, 0.3], [2.0, 1.0], gravity=gravity)
    start = Actuation(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]), np.ones(3))
    still = TaskSetRequirement("MFE", np.radians([[30, 60], [60, 30]]), np.zeros((1, 2)), name="still")
    if gravity == 0:
        with pytest.raises(InfeasibleRequirement, match="the requirements ask for no joint torque at any posture"):
            size_actuators(arm, start, [still])
        return
    problem = sizing_problem(arm, start, [still])  # holding the arm is a requirement: it is built
    assert problem.scale == pytest.approx(float(np.max(np.abs(arm.gravity_torque(still.postures)))), rel=1e-9)


def test_a_required_output_beyond_the_studys_range_is_refused_at_load(tmp_path):
    """``box: [1e12, 1]`` passed check and failed the run with "limits must have magnitudes at most 1e+12"."""
    path = tmp_path / "big.yaml"
    path.write_text(STUDY.replace("EDC_BOUND", "200").replace("box: [10, 10]", "box: [1e12, 1]"))
    with pytest.raises(Exception) as err:
        load_study(path)
    assert "task_sets[0].box[0]" in str(err.value) and "from 1e-06 to 1e+06" in str(err.value)


def test_run_names_the_study_file_in_its_refusal_as_check_does(tmp_path, capsys):
    """``check`` printed "actdesign: finger.yaml: optimize[0]...", ``run`` the same line without the file."""
    from optimize import cli

    path = tmp_path / "finger.yaml"
    path.write_text(STUDY.replace("EDC_BOUND", "200"))
    assert cli.main(["check", str(path)]) == 2
    checked = capsys.readouterr().err
    assert cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--quiet"]) == 2
    ran = capsys.readouterr().err
    assert checked.startswith(f"actdesign: {path}: optimize[0]") and ran.startswith(f"actdesign: {path}: optimize[0]")
    assert not (tmp_path / "out").exists()


def test_requirements_of_no_output_are_said_once_not_as_candidates_that_fail(tmp_path, capsys):
    """The zero-vertex refusal opened "no candidate meets the requirements: candidate a: ...; candidate b: ..."
    though every candidate meets a requirement of nothing."""
    from optimize import cli

    path = tmp_path / "nothing.yaml"
    text = STUDY.replace("EDC_BOUND", "200").replace("gravity: 9.81", "gravity: 0")
    text = text.replace("  - {name: five_tendons, baseline: true}",
                        "  - {name: five_tendons, baseline: true}\n  - {name: four, actuators: [FDP, EDC, intrinsic, ORL]}")
    text = text.replace("candidates: [five_tendons]", "candidates: [five_tendons, four]")
    path.write_text(text.replace("box: [10, 10]", "vertices: [[0, 0]]"))
    assert cli.main(["check", str(path)]) == 2
    message = capsys.readouterr().err
    assert "the requirements ask for no joint torque at any posture" in message
    assert "no candidate meets" not in message and message.count("ask for no joint torque") == 1


def test_a_candidate_whose_every_cost_weight_is_zero_is_refused(tmp_path):
    """Every cost 0 was accepted: "cost 0 cost units", ratios "n/a" and an arbitrary winner."""
    path = tmp_path / "free.yaml"
    zero = ", ".join(f"{a}: 0" for a in NAMES)
    path.write_text(STUDY.replace("EDC_BOUND", "400").replace("    kind: sizing\n", f"    kind: sizing\n    cost: {{{zero}}}\n"))
    with pytest.raises(Exception) as err:
        load_study(path)
    assert "optimize[0].cost" in str(err.value) and "has cost weight 0" in str(err.value)
    path.write_text(STUDY.replace("EDC_BOUND", "400").replace("    kind: sizing\n", "    kind: sizing\n    cost: {FDS: 0}\n"))
    load_study(path)  # one free actuator is a choice, not a refusal
