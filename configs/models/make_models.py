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

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
# body-fixed XYZ rotation of the joint frames that turns their z axis onto the joint axis
FRAME_ROTATION = {"x": (0.0, math.pi / 2, 0.0), "y": (-math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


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
