"""Write the Panda hand SDFs (``panda_hand.sdf``: point pads; ``panda_hand_hydroelastic.sdf``:
compliant hydroelastic pads) from the numbers of Franka's description.

Every number below is copied from ``franka_ros/franka_description`` (Apache-2.0; the copy read
is ../shared/franka_ros_description) and cited by file and line in models/README_panda.md;
tests/test_models.py checks the written SDFs against the xacro and inertial.yaml themselves.
Run from the repository root after changing a number:

    .venv/bin/python models/franka_panda_hand/make_sdf.py
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).parent

# franka_hand.xacro
JOINT_Z = 0.0584  # panda_finger_joint1/2 <origin xyz="0 0 0.0584">
TRAVEL = 0.04  # <limit lower="0.0" upper="0.04">
VELOCITY = 0.2  # <limit velocity="0.2">
TCP_Z = 0.1034  # the macro's tcp_xyz default '0 0 0.1034'
#: The left finger's collision boxes: (name, xyz, roll, size); the right finger's are these
#: mirrored in y (y -> -y, roll -> -roll), as the xacro writes them.
FINGER_BOXES = (
    ("screw_mount", (0.0, 18.5e-3, 11e-3), 0.0, (22e-3, 15e-3, 20e-3)),
    ("carriage_sledge", (0.0, 6.8e-3, 2.2e-3), 0.0, (22e-3, 8.8e-3, 3.8e-3)),
    ("diagonal_finger", (0.0, 15.9e-3, 28.35e-3), math.pi / 6, (17.5e-3, 7e-3, 23.5e-3)),
)
#: "rubber tip with which to grasp"
TIP_XYZ = (0.0, 7.58e-3, 45.25e-3)
TIP_SIZE = (17.5e-3, 15.2e-3, 18.5e-3)

# inertial.yaml (identified by Gaz et al., see the file's header)
HAND_INERTIAL = ((-0.01, 0.0, 0.03), 0.73, (0.001, 0.0025, 0.0017))
FINGER_INERTIAL = (
    (0.0, 0.0, 0.0),
    0.015,
    (2.3749999999999997e-06, 2.3749999999999997e-06, 7.5e-07),
)

#: panda_finger_joint2 mimics panda_finger_joint1 (the xacro's <mimic>): Drake parses
#: drake:mimic into a coupler constraint (SAP), so the fingers move as one rack as on the real
#: hand; uncoupled, the two force-controlled fingers and the object slide together along the
#: closing axis when the hand shakes (15 mm measured, README_panda.md).
MIMIC = True

# Chosen here (models/README_panda.md says why)
EFFORT = 70.0  # Franka's data sheet: 70 N continuous grasping force
#: Joint damping [N s/m], measured (README_panda.md): the xacro's 0.3, a Gazebo setting, lets a
#: 15 g finger hit the object at metres per second (717 N peaks); 350 = 70 N / 0.2 m/s leaves a
#: finger too slow to follow an object turning into line with the pads; 30 held the cube from
#: all six directions at 1.08 f* (as did 10; 3 and 100 each dropped one side grasp).
DAMPING = 30.0
#: Point pads: a grid of spheres over the tip's inner face, their innermost points on it.
PAD_RADIUS = 1e-3
#: 5 x 5 over the 17.5 mm (x) by 18.5 mm (z) face. Finer than the first 3 x 3 because SAP's
#: regularised friction lets a held object creep at sigma w h F_t per contact point (F_t the
#: point's tangential load, sigma = 1e-3, w the Delassus estimate, h the step): spreading a
#: load over more points shrinks the creep, which on ACRONYM's table was most of the shake's
#: motion (README_panda.md, docs/simulation.md "Shake motion: where it comes from").
PAD_GRID = 5
#: The pad face's normal stiffness [N/m], shared by its spheres: the 3 x 3 grid's 9 x 2e5 N/m,
#: so the finer grid is the same face (a flat face squeezed at 70 N sinks 39 um either way).
PAD_FACE_STIFFNESS = 9 * 2e5
#: The rest of the tip box stands this far behind the pad face in the point-pad model, so that
#: only the spheres touch a flat face (a box-on-box point contact pivots, GUIDE section 4).
TIP_RECESS = 0.5e-3
#: Point-contact compliance of the pad spheres: the face's stiffness shared by the grid (the
#: 3 x 3 grid had the parallel jaw's 2e5 N/m per sphere, models/README_parallel_jaw_gripper.md)
#: and the parallel jaw's dissipation.
POINT_PAD = {
    "point_contact_stiffness": PAD_FACE_STIFFNESS / PAD_GRID**2,
    "hunt_crossley_dissipation": 20.0,
    "relaxation_time": 0.002,
}
#: Compliant hydroelastic tip (README_panda.md: rubber, 3 MPa; the dissipation as the points').
HYDRO_PAD = {
    "hydroelastic_modulus": 3e6,
    "hunt_crossley_dissipation": 20.0,
    "relaxation_time": 0.002,
}
#: Placeholder friction: the scene writes the object's mu on every finger geometry.
MU = 0.5


def _fmt(values) -> str:
    return " ".join(f"{v:.10g}" for v in values)


def _inertial(inertial) -> str:
    xyz, mass, (ixx, iyy, izz) = inertial
    return (
        f"      <inertial>\n        <pose>{_fmt(xyz)} 0 0 0</pose>\n        <mass>{mass:g}</mass>\n"
        f"        <inertia><ixx>{ixx:.10g}</ixx><iyy>{iyy:.10g}</iyy><izz>{izz:.10g}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n      </inertial>\n"
    )


def _properties(extra: dict, compliant: bool = False) -> str:
    lines = ["        <drake:proximity_properties>"]
    if compliant:
        lines.append("          <drake:compliant_hydroelastic/>")
    for key, value in extra.items():
        lines.append(f"          <drake:{key}>{value:g}</drake:{key}>")
    lines += [
        f"          <drake:mu_static>{MU:g}</drake:mu_static>",
        f"          <drake:mu_dynamic>{MU:g}</drake:mu_dynamic>",
        "        </drake:proximity_properties>",
    ]
    return "\n".join(lines) + "\n"


def _box(name, xyz, roll, size, properties="") -> str:
    pose = _fmt((*xyz, roll, 0.0, 0.0))
    geometry = f"<geometry><box><size>{_fmt(size)}</size></box></geometry>"
    return (
        f'      <collision name="{name}">\n        <pose>{pose}</pose>\n        {geometry}\n'
        f"{properties}      </collision>\n"
        f'      <visual name="{name}_visual">\n        <pose>{pose}</pose>\n        {geometry}\n'
        "        <material><diffuse>0.2 0.2 0.2 1</diffuse></material>\n      </visual>\n"
    )


def pad_points(side: float) -> list[tuple[float, float, float]]:
    """The pad spheres' centres in the finger frame (``side`` +1 left, -1 right)."""
    face_y = TIP_XYZ[1] - TIP_SIZE[1] / 2  # the tip's inner face (y of the left finger)
    half_x = TIP_SIZE[0] / 2 - PAD_RADIUS
    half_z = TIP_SIZE[2] / 2 - PAD_RADIUS
    steps = [-1.0 + 2.0 * k / (PAD_GRID - 1) for k in range(PAD_GRID)]
    return [
        (half_x * sx, side * (face_y + PAD_RADIUS), TIP_XYZ[2] + half_z * sz)
        for sz in steps
        for sx in steps
    ]


def _finger(name: str, side: float, pads: str) -> str:
    text = (
        f'    <link name="panda_{name}finger">\n'
        f'      <pose relative_to="panda_hand">0 0 {JOINT_Z:g} 0 0 0</pose>\n'
        + _inertial(FINGER_INERTIAL)
    )
    for box, xyz, roll, size in FINGER_BOXES:
        text += _box(box, (xyz[0], side * xyz[1], xyz[2]), side * roll, size)
    tip_y = side * TIP_XYZ[1]
    if pads == "points":
        recessed = (TIP_SIZE[0], TIP_SIZE[1] - TIP_RECESS, TIP_SIZE[2])
        centre = (0.0, side * (TIP_XYZ[1] + TIP_RECESS / 2), TIP_XYZ[2])
        text += _box("rubber_tip", centre, 0.0, recessed)
        for k, p in enumerate(pad_points(side)):
            text += (
                f'      <collision name="pad_{k}">\n        <pose>{_fmt(p)} 0 0 0</pose>\n'
                f"        <geometry><sphere><radius>{PAD_RADIUS:g}</radius></sphere></geometry>\n"
                + _properties(POINT_PAD)
                + "      </collision>\n"
            )
    else:
        props = _properties(HYDRO_PAD, compliant=True)
        text += _box("rubber_tip", (0.0, tip_y, TIP_XYZ[2]), 0.0, TIP_SIZE, props)
    return text + "    </link>\n"


def _joint(name: str, finger: str, axis_y: float, mimic: str = "") -> str:
    coupling = f'      <drake:mimic joint="{mimic}" multiplier="1" offset="0"/>\n' if mimic else ""
    return (
        f'    <joint name="{name}" type="prismatic">\n'
        "      <parent>panda_hand</parent>\n"
        f"      <child>panda_{finger}finger</child>\n" + coupling + ""
        "      <axis>\n"
        f'        <xyz expressed_in="panda_hand">0 {axis_y:g} 0</xyz>\n'
        f"        <limit><lower>0</lower><upper>{TRAVEL:g}</upper><effort>{EFFORT:g}</effort>"
        f"<velocity>{VELOCITY:g}</velocity></limit>\n"
        f"        <dynamics><damping>{DAMPING:g}</damping></dynamics>\n"
        "      </axis>\n    </joint>\n"
    )


def sdf(pads: str) -> str:
    """The SDF text of the hand with ``pads`` ("points" or "hydroelastic")."""
    palm = (
        '      <collision name="palm">\n        <geometry><mesh><drake:declare_convex/>'
        "<uri>hand.obj</uri></mesh></geometry>\n      </collision>\n"
        '      <visual name="palm_visual">\n        <geometry><mesh><uri>hand.obj</uri></mesh>'
        "</geometry>\n        <material><diffuse>0.9 0.9 0.9 1</diffuse></material>\n"
        "      </visual>\n"
    )
    return (
        '<?xml version="1.0"?>\n'
        "<!-- The Franka Panda hand from Franka's description (franka_ros franka_description,\n"
        "     Apache-2.0: LICENSE, NOTICE). Generated by make_sdf.py; every number's source is\n"
        f"     in models/README_panda.md. Pads: {pads}. -->\n"
        '<sdf version="1.9">\n'
        f'  <model name="panda_hand">\n'
        '    <link name="panda_hand">\n'
        "      <!-- H: the fingers extend along +z and close along y (left finger +y). -->\n"
        + _inertial(HAND_INERTIAL)
        + palm
        + "    </link>\n"
        f'    <frame name="panda_hand_tcp" attached_to="panda_hand">'
        f"<pose>0 0 {TCP_Z:g} 0 0 0</pose></frame>\n"
        + _finger("left", 1.0, pads)
        + _finger("right", -1.0, pads)
        + _joint("panda_finger_joint1", "left", 1.0)
        + _joint("panda_finger_joint2", "right", -1.0, "panda_finger_joint1" if MIMIC else "")
        + '    <drake:collision_filter_group name="hand_self">\n'
        "      <drake:member>panda_hand</drake:member>\n"
        "      <drake:member>panda_leftfinger</drake:member>\n"
        "      <drake:member>panda_rightfinger</drake:member>\n"
        "      <drake:ignored_collision_filter_group>hand_self"
        "</drake:ignored_collision_filter_group>\n"
        "    </drake:collision_filter_group>\n"
        "  </model>\n</sdf>\n"
    )


if __name__ == "__main__":
    for pads, filename in (
        ("points", "panda_hand.sdf"),
        ("hydroelastic", "panda_hand_hydroelastic.sdf"),
    ):
        (HERE / filename).write_text(sdf(pads))
        print(HERE / filename)
