"""A DME task set's vertices are accelerations from rest, the arm holding its weight (the docs: "the vertex 0 is
holding still"). On a redundant arm zero tip acceleration does not hold the joints still: they can fall in the null
space of J while the tip stays put. A verifier found a sized 4-joint arm (cost 8.26 where holding needs 13.50) that
could hold still at none of its postures. The reference here is one LP of its own (scipy): limits L, and per posture
an effort u_v for each vertex, J M^-1 (A u_v - G) = v, and an effort u_h with A u_h = G, all within |u| <= L."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from manipulability import Actuation, PlanarArm
from optimize.sizing import TaskSetRequirement, box_vertices, size_actuators

A = np.array([[1.0, 0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 0.0, 1.0]])  # 3 joints, 5 drives
ARM = PlanarArm([0.4, 0.35, 0.25], [2.0, 1.2, 0.6], gravity=9.81)
Q = np.radians([[20, 40, -30], [-60, 70, 50], [45, -30, 80]])
V = box_vertices([1.5, 1.5])


def _reference(hold: bool) -> float:
    """min sum L over the DME vertices (and the holding rows when ``hold``), by one LP."""
    m = A.shape[1]
    data = ARM.posture_data(Q)
    blocks = [(np.linalg.solve(data.M[p].T, data.J[p].T).T @ A,  # J M^-1 A  (k, m)
               np.linalg.solve(data.M[p].T, data.J[p].T).T @ data.gravity[p], v) for p in range(len(Q)) for v in V]
    if hold:
        blocks += [(A, data.gravity[p], None) for p in range(len(Q))]
    nv = m + m * len(blocks)
    A_eq, b_eq, A_ub = [], [], []
    for b, (Gm, g, v) in enumerate(blocks):
        cols = slice(m + b * m, m + (b + 1) * m)
        for row in range(Gm.shape[0]):
            r = np.zeros(nv)
            r[cols] = Gm[row]
            A_eq.append(r)
            b_eq.append((0.0 if v is None else v[row]) + g[row])  # G u = v + g (DME), A u = G (hold)
        for j in range(m):  # |u_j| <= L_j
            for sign in (1.0, -1.0):
                r = np.zeros(nv)
                r[m + b * m + j], r[j] = sign, -1.0
                A_ub.append(r)
    c = np.zeros(nv)
    c[:m] = 1.0
    res = linprog(c, A_ub=np.array(A_ub), b_ub=np.zeros(len(A_ub)), A_eq=np.array(A_eq), b_eq=np.array(b_eq),
                  bounds=[(0, None)] * m + [(None, None)] * (nv - m), method="highs")
    assert res.status == 0
    return float(res.fun)


def test_a_dme_box_of_a_redundant_arm_is_sized_to_hold_the_arm_still():
    res = size_actuators(ARM, Actuation(A, np.ones(5)), TaskSetRequirement("DME", Q, V))
    with_hold, without = _reference(True), _reference(False)
    assert with_hold > without * 1.01  # the case needs the rows: holding still costs more than the tip alone
    assert res.cost == pytest.approx(with_hold, rel=1e-7)
    L = np.asarray(res.limits)
    data = ARM.posture_data(Q)
    for p in range(len(Q)):  # an effort within the sized limits holds the arm still at every posture
        held = linprog(np.zeros(5), A_eq=A, b_eq=data.gravity[p], bounds=[(-x, x) for x in L], method="highs")
        assert held.status == 0, p


def test_a_force_the_stretched_arm_takes_on_its_structure_is_not_called_zero():
    """A hostile tester's 2 N along a stretched, weightless arm (q = 0) needs no joint torque: the refusal said
    "every required output is 0". It now says what is so: the outputs need no joint torque there."""
    from optimize.sizing.problem import InfeasibleRequirement

    arm = PlanarArm([1.0, 1.0], [1.0, 0.5])
    assert np.allclose(arm.posture_data(np.zeros((1, 2))).J[0].T @ [2.0, 0.0], 0.0)  # J^T f = 0 along the arm
    with pytest.raises(InfeasibleRequirement, match="need no joint torque at these postures") as e:
        size_actuators(arm, Actuation(np.eye(2), np.ones(2)),
                       TaskSetRequirement("MFE", np.zeros((1, 2)), np.array([[2.0, 0.0]])))
    assert "every required output is 0" not in str(e.value)
    with pytest.raises(InfeasibleRequirement, match="every required output is 0"):
        size_actuators(arm, Actuation(np.eye(2), np.ones(2)),
                       TaskSetRequirement("MFE", np.radians([[30, 60]]), np.zeros((1, 2))))


def test_a_binding_hold_still_row_is_named_as_holding_not_as_a_vertex():
    """Two testers' case: a small DME box sized by holding the arm still alone was reported as binding at "vertex 0
    (-0.01, -0.01) m/s^2". The binding rows are the holding ones: named so, with no vertex, one per posture."""
    small = box_vertices([0.01, 0.01])
    res = size_actuators(ARM, Actuation(A, np.ones(5)), TaskSetRequirement("DME", Q, small, name="box"))
    assert res.binding and all(b.kind == "hold" and b.vertex is None for b in res.binding), res.binding
    assert all("holding the arm still" in b.where and "vertex" not in b.where for b in res.binding)
    assert len({b.sample for b in res.binding}) == len(res.binding)
    data = ARM.posture_data(Q)
    for b in res.binding:  # each named actuator is at its limit holding the arm there
        L = dict(zip(res.actuation.names, np.asarray(res.limits)))
        held = linprog(np.zeros(5), A_eq=A, b_eq=data.gravity[b.sample],
                       bounds=[(-L[a] * (1 - 1e-6), L[a] * (1 - 1e-6)) if a in b.actuators else (-L[a], L[a])
                               for a in res.actuation.names], method="highs")
        assert held.status != 0, b  # a little less of those limits and the arm cannot be held at that posture


def test_the_postures_at_rest_of_a_set_that_also_moves_are_held_still():
    """A set with a joint velocity at one posture (the arm moving there) and none at the others: its postures at rest
    are held still (an LP of the sized limits), where all or nothing was decided per set and none were."""
    qdot = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, -0.5, 0.8]])
    res = size_actuators(ARM, Actuation(A, np.ones(5)), TaskSetRequirement("DME", Q, V, qdot=qdot))
    L = np.asarray(res.limits)
    data = ARM.posture_data(Q)
    for p in (0, 1):
        held = linprog(np.zeros(5), A_eq=A, b_eq=data.gravity[p], bounds=[(-x, x) for x in L], method="highs")
        assert held.status == 0, p
    assert any(b.kind == "hold" for b in res.binding)
    assert all(b.sample in (0, 1) for b in res.binding if b.kind == "hold")  # the moving posture has none
    at_rest = size_actuators(ARM, Actuation(A, np.ones(5)), TaskSetRequirement("DME", Q[:2], V))
    assert res.cost >= at_rest.cost * (1 - 1e-7)
