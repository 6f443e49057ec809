# The three-finger gripper (three_finger_gripper.sdf, README_three_finger_gripper.md: every
# number of the model and its source) as a description file, loaded with
# `--hand models/three_finger.yaml` (docs/hands.md "A hand as a description file"). The radial
# family needs Python (hands/radial.py RadialHand.from_model) and reads everything from the
# model: the fingers are its joints finger_<i>_joint (bodies finger_<i>), their axes, the
# 0.08 m travel, the 200 N effort, the 0.10 m finger length and the 6 mm fingertip spheres.
# The same hand as load_hand("three_finger") (tests/test_hand_families.py compares them).
family: radial
name: three_finger
model: three_finger_gripper.sdf
