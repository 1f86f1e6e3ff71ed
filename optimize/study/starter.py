"""The starting study that ``actdesign init NAME`` writes: small, commented, and runnable as it is.

A two-link arm in a vertical plane (gravity along -y) with a shoulder, an elbow and a bi-articular actuator; the
conventional arm of the same total output as the reference; the elbow swept with the shoulder fixed; every design
evaluated as the paper's ellipsoid and as the exact capability set; one design problem (the split of the total
output that maximises the mean worst-direction tip force of the exact set, with bounds on each limit); and figures.
docs/STUDY_FILE.md shows it as its example.
"""

from __future__ import annotations

from string import Template

from .schema import NAME_PATTERN

__all__ = ["STARTER", "starter_study"]

#: The text of the starting study; ``$name`` is the study's name.
STARTER = Template("""\
# Question: how should a total actuator output of 40 N m be split between a shoulder, an elbow and a bi-articular
# actuator (spanning both joints) so that the tip of this arm can push as hard as possible in its weakest
# direction, while it holds itself against gravity, and how much does the bi-articular actuator add over the
# conventional arm (one actuator per joint) of the same total output?
#
# Written by `actdesign init`; run it with `actdesign run $name.yaml` (the report goes to results/$name/).
# Every key is documented in docs/STUDY_FILE.md; `actdesign schema` prints the JSON Schema for an editor.
# Angles are in degrees, lengths in m, masses in kg, torques in N m.
name: $name
title: "Splitting 40 N m between shoulder, elbow and a bi-articular actuator"
seed: 0

# A two-link arm of uniform thin rods in a vertical plane; joints are named joint1 (shoulder) and joint2 (elbow).
arm:
  type: planar
  lengths: [0.4, 0.3]        # [m]
  masses: [2.0, 1.2]         # [kg]
  gravity: 9.81              # [m/s^2] along -y; 0 for a horizontal plane (the paper's arm)

# Each actuator is a column of the alignment matrix A (joint torque = A u): the joints it spans and its moment
# arm (coefficient) at each. A limit is symmetric (|u| <= value) or a box {lower, upper}; `bounds` lets the
# optimiser move it within [min, max].
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 15, bounds: [5, 30]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 10, bounds: [2, 30]}}
  - {name: biarticular, joints: {joint1: 1, joint2: 1}, limit: {value: 15, bounds: [0, 30]}}

# Reference designs evaluated side by side. The baseline is what ratios are taken against.
designs:
  - name: conventional
    description: one actuator per joint, the same total output of 40 N m
    actuators: [shoulder, elbow]
    limits: {shoulder: 25, elbow: 15}
    baseline: true
  - name: with_biarticular
    description: the actuators' own limits, 15 / 10 / 15 N m

# Postures: the elbow swept from 10 to 170 deg with the shoulder at 30 deg (a grid, a list, random postures or
# task-space points are the other kinds).
postures:
  type: sweep
  fixed: {joint1: 30}
  sweep: {joint: joint2, start: 10, stop: 170, num: 33}

# What every design is evaluated with: the MFE (tip force) and the DME (tip acceleration), each as the paper's
# ellipsoid and as the exact capability set (polytope).
evaluate:
  measures: [MFE, DME]
  representations: [ellipsoid, polytope]

# One design problem: the limits move within their bounds, their sum stays at the budget, and the objective is
# the mean over the postures of the exact set's worst-direction tip force (w_m, in N). It is convex: the solver
# certifies the global optimum.
optimize:
  - name: best_split
    start: with_biarticular
    budget: 40
    limit_bounds: {biarticular: [0, 25]}
    objective: {measure: MFE, index: w_m, representation: polytope, aggregate: mean}

# Figures of the report (figures/*.png and .svg).
figures:
  - {kind: capability, name: force_region, measure: MFE, posture: [30, 90],
     designs: [conventional, with_biarticular, optimum_best_split]}
  - {kind: indices, name: force_indices, measure: MFE}
  - {kind: split, name: optimal_split}
""")


def starter_study(name: str) -> str:
    """The starting study named ``name`` (a study name: :data:`~optimize.study.schema.NAME_PATTERN`).

    Raises
    ------
    ValueError
        ``name`` is not a study name.
    """
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ValueError(f"expected a study name of at most 64 letters, digits, _ . - starting with a letter or _, "
                         f"got {name!r}")
    return STARTER.substitute(name=name)
