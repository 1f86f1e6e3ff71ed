"""A capability figure of a sized design draws the set it was sized for (a designer could not see the required
pinch box on the sized tendons' force sets). The overlay is the task set's vertices where the figure's posture is
one of the set's (to 0.01 deg: a posture typed from results.json), of the figure's measure, moved by a payload's
weight the set was sized holding (the figure's force set is without it); the sized set contains them (an LP of the
tensions), and a figure at another posture says where the sets are."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from optimize.cli import load_study, run_study
from optimize.study.figures import _required_set

STUDY = """
name: pinch
arm: {type: planar, lengths: [0.045, 0.025], masses: [0.012, 0.006], gravity: 9.81}
actuators:
  - {name: flexor, unit: N, joints: {joint1: -0.010, joint2: -0.007}, limit: {lower: 0, upper: 60}}
  - {name: extensor, unit: N, joints: {joint1: 0.008, joint2: 0.003}, limit: {lower: 0, upper: 25}}
  - {name: intrinsic, unit: N, joints: {joint1: -0.006, joint2: 0.003}, limit: {lower: 0, upper: 30}}
postures: {type: list, angles: [[-20, -40], [-30, -50]]}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - name: size
    kind: sizing
    candidates: [base]
    requirements:
      task_sets:
        - {name: press, measure: MFE, box: [3, 4]}
        - {name: held, measure: MFE, box: [1, 1], payload_mass: 0.05, postures: {type: list, angles: [[-30, -50]]}}
figures:
  - {kind: capability, name: sized, measure: MFE, posture: [-30, -50], designs: [sized_size_base]}
"""


def test_the_sized_designs_capability_figure_draws_the_box_it_was_sized_for(tmp_path):
    path = tmp_path / "pinch.yaml"
    path.write_text(STUDY)
    run = run_study(load_study(path))
    sized = next(d for d in run.designs if d.name == "sized_size_base")
    q = np.radians([-30.0, -50.0])
    G = run.study.arm.posture_data(q[None]).g_task
    V, note = _required_set(run, "size", "MFE", q, None, G)
    box = np.array([[x, y] for x in (-3, 3) for y in (-4, 4)], dtype=float)
    held = np.array([[x, y + 0.05 * 9.81] for x in (-1, 1) for y in (-1, 1)], dtype=float)  # + the payload's weight
    assert V is not None and len(V) == 2  # each set its own polygon, not one of their stacked vertices
    assert np.allclose(sorted(map(tuple, V[0])), sorted(map(tuple, box)))
    assert np.allclose(sorted(map(tuple, V[1])), sorted(map(tuple, held)))
    assert "0.05 kg payload's weight added" in note
    typed = np.radians([-30.004, -49.996])  # a posture typed with a few digits is the same posture
    assert all(np.allclose(a, b) for a, b in zip(_required_set(run, "size", "MFE", typed, None, G)[0], V))
    V_far, note_far = _required_set(run, "size", "MFE", np.radians([-10.0, -50.0]), None, G)
    assert V_far is None and "at other postures" in note_far
    assert _required_set(run, "size", "DME", q, None, G)[0] is None
    # each drawn vertex is a force the sized tensions give: A u - G = J^T f with 0 <= u <= their limits
    data = run.study.arm.posture_data(q[None])
    A, lo, hi = sized.actuation.alignment, sized.actuation.lower, sized.actuation.upper
    for f in np.vstack(V):
        res = linprog(np.zeros(3), A_eq=A, b_eq=data.gravity[0] + data.J[0].T @ f, bounds=list(zip(lo, hi)),
                      method="highs")
        assert res.status == 0, f
