# The Franka Panda hand (franka_panda_hand/panda_hand.sdf, README_panda.md: every number's
# source in franka_ros) as a description file, loaded with `--hand models/panda.yaml`
# (docs/hands.md "A hand as a description file"). Its geometry and limits are those of
# load_hand("panda") (tests/test_hand_description.py compares them): travel 0.04 m and
# 70 N per finger, the grasp centre 0.10365 m along +H_z, all read from the SDF. What the
# class adds and this file does not: the hydroelastic pad variant
# (load_hand("panda_hydroelastic")).
name: panda_description
model: franka_panda_hand/panda_hand.sdf
base_body: panda_hand
family: prismatic
fingers:
  # The point pads: 5 x 5 spheres of 1 mm on each rubber tip's inner face (pad_0 .. pad_24).
  - joint: panda_finger_joint1
    pads: "pad_[0-9]+"
    label: left
  - joint: panda_finger_joint2
    pads: "pad_[0-9]+"
    label: right
# The class' stand-in squeeze (hands/panda.py): 10-20 N, well inside the 70 N limit.
standin_squeeze_range: [10, 20]
# ACRONYM's gripper frame A in H: R_z(-90 deg), the same origin (hands/panda.py X_H_ACRONYM,
# where its source is given), so that `label --hand models/panda.yaml` reads ACRONYM files.
pose_conventions:
  acronym: [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
  # GraspGen's Franka frame: A's axes, its origin GraspGen's depth 0.10527314 m behind the
  # pads' centre (0.10365 m): z = 0.10365 - 0.10527314 (hands/panda.py GRASPGEN_DEPTH, where
  # its source is given; tests/test_hand_description.py keeps the two equal).
  graspgen: [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, -0.0016231399999999951], [0, 0, 0, 1]]
