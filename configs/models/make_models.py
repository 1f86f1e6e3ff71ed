"""Write the OpenSim arm models of this folder and their equivalent URDFs from one specification each.

Run with the ``osim`` extra installed (``pip install actdesign[osim]``)::

    python configs/models/make_models.py

Every model is a serial chain of pin joints. Body ``i`` has its frame at its proximal joint, with the axes of its
parent at ``q = 0``: its frame is ``T(offset_i) Rot(axis_i, q_i)`` in the parent's frame, in OpenSim (a ``PinJoint``
whose parent and child offset frames share the orientation that turns z onto ``axis_i``) and in the URDF (a revolute
joint with ``origin xyz = offset_i``, ``rpy = 0`` and ``axis = axis_i``). The inertial data (mass, centre of mass and
central inertia in the body frame) and the names are the same in both, so the two files describe one arm; the muscle
paths (``PathPoint`` s fixed on bodies, no wrapping) exist in the .osim only. Gravity is (0, -9.81, 0) in both.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent

# -- planar 2-joint arm (in the x-y plane, gravity along -y; x along each link at q = 0) ---------------------------

L1, L2 = 0.30, 0.25  # humerus, forearm [m]
M1, M2 = 2.0, 1.5  # [kg]

PLANAR = {
    "name": "planar_arm_6_muscles",
    "bodies": [
        # name, parent, offset in parent [m], axis, mass [kg], com [m], central inertia diag [kg m^2], range [rad]
        ("humerus", "ground", (0.0, 0.0, 0.0), "z", M1, (L1 / 2, 0, 0), (1e-12, M1 * L1**2 / 12, M1 * L1**2 / 12),
         "shoulder", (-0.5, 2.0)),
        ("forearm", "humerus", (L1, 0.0, 0.0), "z", M2, (L2 / 2, 0, 0), (1e-12, M2 * L2**2 / 12, M2 * L2**2 / 12),
         "elbow", (0.0, 2.4)),
    ],
    "tip": ("hand", "forearm", (L2, 0.0, 0.0)),
    "muscles": [
        # name, F_max [N], path [(body, (x, y, z))]
        ("shoulder_flexor", 800.0, [("ground", (-0.045, 0.04, 0.0)), ("humerus", (0.08, 0.01, 0.0))]),
        ("shoulder_extensor", 800.0, [("ground", (0.037, -0.047, 0.0)), ("humerus", (0.08, -0.01, 0.0))]),
        ("brachialis", 1000.0, [("humerus", (0.15, 0.02, 0.0)), ("forearm", (0.05, 0.015, 0.0))]),
        ("triceps_lateral", 700.0, [("humerus", (0.15, -0.02, 0.0)), ("humerus", (0.2, -0.017, 0.0)),
                                    ("forearm", (-0.0215, -0.0129, 0.0))]),
        ("biceps", 600.0, [("ground", (-0.05, 0.045, 0.0)), ("humerus", (0.08, 0.02, 0.0)),
                           ("forearm", (0.05, 0.02, 0.0))]),
        ("triceps_long", 700.0, [("ground", (0.04, -0.052, 0.0)), ("humerus", (0.08, -0.015, 0.0)),
                                 ("humerus", (0.2, -0.017, 0.0)), ("forearm", (-0.0215, -0.0129, 0.0))]),
    ],
}

# -- 7-joint right arm, hanging along -y at q = 0 (OpenSim axes: x forward, y up, z to the right) ---------------------
# Shoulder flexion (z), abduction (-x) and rotation (y) at the shoulder centre (the ground origin), elbow flexion (z),
# forearm pronation (y, the radius about the forearm axis), wrist flexion (z) and deviation (x). Points in each body's
# frame (origin at its proximal joint, axes of ground at q = 0) [m]; forces roughly after Holzbaur et al. (2005).
# Without wrapping surfaces or a moving scapula the lines of the shoulder muscles turn past their origins when the arm
# is raised far, so the coordinate ranges are a working region: the pull-only muscles span every joint direction
# (A(q) u = 0 with all u > 0 is feasible) at 299 of 300 random postures in it (the planar arm: at all).

_SMALL = (0.05, (0.0, 0.0, 0.0), (1e-5, 1e-5, 1e-5))  # the massless-ish links between coincident joint axes
ARM7 = {
    "name": "arm7_muscles",
    "bodies": [
        ("shoulder_link1", "ground", (0.0, 0.0, 0.0), "z", *_SMALL, "shoulder_flexion", (-0.3, 1.5)),
        ("shoulder_link2", "shoulder_link1", (0.0, 0.0, 0.0), "-x", *_SMALL, "shoulder_abduction", (0.0, 0.8)),
        ("humerus", "shoulder_link2", (0.0, 0.0, 0.0), "y", 2.0, (0.0, -0.15, 0.0), (0.015, 0.002, 0.015),
         "shoulder_rotation", (-0.8, 0.8)),
        ("ulna", "humerus", (0.0, -0.30, 0.0), "z", 0.8, (0.0, -0.12, 0.0), (0.004, 0.0005, 0.004),
         "elbow_flexion", (0.2, 2.2)),
        ("radius", "ulna", (0.0, 0.0, 0.0), "y", 0.4, (0.0, -0.12, 0.005), (0.002, 0.0002, 0.002),
         "pronation", (-1.0, 1.0)),
        ("proximal_row", "radius", (0.0, -0.25, 0.0), "z", *_SMALL, "wrist_flexion", (-0.8, 0.8)),
        ("hand", "proximal_row", (0.0, 0.0, 0.0), "x", 0.4, (0.0, -0.06, 0.0), (0.0005, 0.0001, 0.0005),
         "wrist_deviation", (-0.3, 0.3)),
    ],
    "tip": ("hand_point", "hand", (0.0, -0.08, 0.0)),
    "muscles": [
        ("delt_anterior", 1100.0, [("ground", (0.04, 0.02, 0.01)), ("humerus", (0.01, -0.13, 0.01))]),
        # over the top of the humeral head: a via point on shoulder_link1 (turns with flexion, not with abduction)
        ("delt_middle", 1100.0, [("ground", (0.0, 0.03, 0.04)), ("shoulder_link1", (0.0, 0.04, 0.015)),
                                 ("humerus", (0.005, -0.13, 0.02))]),
        ("delt_posterior", 950.0, [("ground", (-0.05, 0.02, 0.01)), ("humerus", (-0.025, -0.02, 0.01)),
                                   ("humerus", (0.0, -0.13, 0.01))]),
        ("supraspinatus", 500.0, [("ground", (-0.04, 0.03, -0.02)), ("humerus", (0.0, 0.01, 0.025))]),
        # the rotator cuff wraps the humeral head: a via point on shoulder_link2 (which turns with flexion and
        # abduction but not with rotation) keeps the sign of its rotation moment arm over the whole range
        ("infraspinatus", 900.0, [("ground", (-0.07, -0.02, -0.03)), ("shoulder_link2", (-0.0268, 0.0, -0.0134)),
                                  ("humerus", (-0.01, -0.005, 0.02))]),
        ("teres_minor", 350.0, [("ground", (-0.06, -0.06, -0.03)), ("shoulder_link2", (-0.0268, -0.02, -0.0134)),
                                ("humerus", (-0.01, -0.02, 0.02))]),
        ("subscapularis", 1000.0, [("ground", (-0.03, -0.03, -0.06)), ("shoulder_link2", (-0.0073, -0.01, -0.0291)),
                                   ("humerus", (0.02, -0.01, -0.005))]),
        ("teres_major", 400.0, [("ground", (-0.06, -0.10, -0.05)), ("humerus", (0.005, -0.05, -0.01))]),
        ("pec_major", 900.0, [("ground", (0.06, -0.05, -0.12)), ("humerus", (0.015, -0.06, 0.0))]),
        ("lat_dorsi", 800.0, [("ground", (-0.06, -0.15, -0.10)), ("humerus", (0.01, -0.05, -0.005))]),
        ("coracobrachialis", 250.0, [("ground", (0.03, 0.0, -0.02)), ("humerus", (0.005, -0.14, -0.005))]),
        ("biceps_long", 620.0, [("ground", (0.01, 0.02, 0.015)), ("humerus", (0.025, -0.05, 0.005)),
                                ("humerus", (0.025, -0.15, 0.0)), ("radius", (0.02, -0.05, 0.0))]),
        ("biceps_short", 440.0, [("ground", (0.03, 0.0, -0.02)), ("humerus", (0.025, -0.08, -0.005)),
                                 ("humerus", (0.022, -0.16, -0.005)), ("radius", (0.018, -0.05, -0.005))]),
        ("brachialis", 990.0, [("humerus", (0.02, -0.15, 0.0)), ("ulna", (0.015, -0.05, 0.0))]),
        ("brachioradialis", 260.0, [("humerus", (0.015, -0.22, 0.01)), ("radius", (0.02, -0.22, 0.01))]),
        ("triceps_long", 800.0, [("ground", (-0.02, -0.03, -0.01)), ("humerus", (-0.02, -0.05, 0.0)),
                                 ("humerus", (-0.017, -0.2, 0.0)), ("ulna", (-0.0129, 0.0215, 0.0))]),
        ("triceps_lateral", 620.0, [("humerus", (-0.015, -0.08, 0.005)), ("humerus", (-0.017, -0.2, 0.005)),
                                    ("ulna", (-0.0129, 0.0215, 0.005))]),
        ("triceps_medial", 620.0, [("humerus", (-0.012, -0.15, -0.005)), ("humerus", (-0.017, -0.2, -0.005)),
                                   ("ulna", (-0.0129, 0.0215, -0.005))]),
        ("anconeus", 350.0, [("humerus", (-0.005, -0.29, 0.02)), ("ulna", (-0.01, -0.03, 0.01))]),
        ("pronator_teres", 570.0, [("humerus", (0.01, -0.29, -0.02)), ("radius", (0.01, -0.12, 0.012))]),
        ("supinator", 480.0, [("ulna", (-0.01, -0.04, -0.01)), ("radius", (0.012, -0.06, 0.008))]),
        ("pronator_quadratus", 200.0, [("ulna", (-0.005, -0.22, -0.015)), ("radius", (0.012, -0.22, 0.005))]),
        ("flexor_carpi_radialis", 400.0, [("humerus", (0.01, -0.29, -0.022)), ("radius", (0.015, -0.24, 0.0)),
                                          ("hand", (0.012, -0.04, 0.01))]),
        ("flexor_carpi_ulnaris", 480.0, [("ulna", (0.0, -0.05, -0.015)), ("radius", (0.01, -0.24, -0.012)),
                                         ("hand", (0.01, -0.03, -0.015))]),
        ("extensor_carpi_radialis", 300.0, [("humerus", (-0.005, -0.27, 0.02)), ("radius", (-0.012, -0.24, 0.01)),
                                            ("hand", (-0.01, -0.04, 0.012))]),
        ("extensor_carpi_ulnaris", 280.0, [("ulna", (-0.01, -0.05, 0.0)), ("radius", (-0.012, -0.24, -0.01)),
                                           ("hand", (-0.01, -0.04, -0.015))]),
    ],
}

AXES = {"x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
# body-fixed XYZ rotation of the joint frames that turns their z axis onto the joint axis
FRAME_ROTATION = {"x": (0.0, math.pi / 2, 0.0), "-x": (0.0, -math.pi / 2, 0.0), "y": (-math.pi / 2, 0.0, 0.0),
                  "z": (0.0, 0.0, 0.0)}


def write_osim(spec: dict, path: Path) -> None:
    """Write the .osim model of ``spec``: pin joints, bodies, a tip frame and Thelen 2003 muscles whose optimal
    fibre length is 0.6 and tendon slack length 0.4 of the path length at the default posture."""
    import opensim as osim

    model = osim.Model()
    model.setName(spec["name"])
    model.setGravity(osim.Vec3(0, -9.81, 0))
    bodies = {"ground": model.getGround()}
    for name, parent, offset, axis, mass, com, inertia, joint, (lo, hi) in spec["bodies"]:
        body = osim.Body(name, mass, osim.Vec3(*com), osim.Inertia(*inertia))
        rot = osim.Vec3(*FRAME_ROTATION[axis])
        pin = osim.PinJoint(joint, bodies[parent], osim.Vec3(*offset), rot, body, osim.Vec3(0, 0, 0), rot)
        c = pin.updCoordinate()
        c.setName(joint)
        c.setRangeMin(lo)
        c.setRangeMax(hi)
        c.setDefaultValue(0.5 * (lo + hi) if not lo <= 0 <= hi else 0.0)
        c.setDefaultClamped(False)
        model.addBody(body)
        model.addJoint(pin)
        bodies[name] = body
    tip_name, tip_body, tip_offset = spec["tip"]
    tip = osim.PhysicalOffsetFrame(tip_name, bodies[tip_body], osim.Transform(osim.Vec3(*tip_offset)))
    bodies[tip_body].addComponent(tip)
    muscles = []
    for name, fmax, path_points in spec["muscles"]:
        muscle = osim.Thelen2003Muscle(name, fmax, 0.1, 0.1, 0.0)
        for k, (body, point) in enumerate(path_points):
            muscle.addNewPathPoint(f"{name}_p{k + 1}", bodies[body], osim.Vec3(*point))
        model.addForce(muscle)
        muscles.append(muscle)
    model.finalizeConnections()
    state = model.initSystem()
    for muscle in muscles:
        length = muscle.getLength(state)
        muscle.setOptimalFiberLength(0.6 * length)
        muscle.setTendonSlackLength(0.4 * length)
    model.finalizeConnections()
    model.initSystem()
    model.printToXML(str(path))


def write_urdf(spec: dict, path: Path) -> None:
    """Write the URDF of the rigid bodies of ``spec`` (no muscles): the same frames, inertias and names."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{spec["name"]}">',
             "  <!-- written by configs/models/make_models.py: the rigid bodies of the .osim model of the same name "
             "-->", '  <link name="ground"/>']
    for name, parent, offset, axis, mass, com, inertia, joint, (lo, hi) in spec["bodies"]:
        ixx, iyy, izz = (repr(float(v)) for v in inertia)
        lines += [
            f'  <link name="{name}">',
            f'    <inertial><origin xyz="{" ".join(repr(float(v)) for v in com)}"/><mass value="{mass!r}"/>',
            f'      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>',
            "  </link>",
            f'  <joint name="{joint}" type="revolute">',
            f'    <parent link="{parent}"/><child link="{name}"/>',
            f'    <origin xyz="{" ".join(repr(float(v)) for v in offset)}"/>'
            f'<axis xyz="{" ".join(repr(v) for v in AXES[axis])}"/>',
            f'    <limit lower="{lo!r}" upper="{hi!r}" effort="1000" velocity="20"/>',
            "  </joint>",
        ]
    tip_name, tip_body, tip_offset = spec["tip"]
    lines += [
        f'  <link name="{tip_name}"/>',
        f'  <joint name="{tip_name}_fixed" type="fixed">',
        f'    <parent link="{tip_body}"/><child link="{tip_name}"/>'
        f'<origin xyz="{" ".join(repr(float(v)) for v in tip_offset)}"/>',
        "  </joint>",
        "</robot>",
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_osim(PLANAR, HERE / "planar_arm_6_muscles.osim")
    write_urdf(PLANAR, HERE / "planar_arm.urdf")
    write_osim(ARM7, HERE / "arm7_muscles.osim")
    write_urdf(ARM7, HERE / "arm7.urdf")
