# The Robotiq 2F-85 (robotiq_2f_85/robotiq_2f_85.sdf, robotiq_2f_85/README_robotiq_2f_85.md:
# every number of the model and its source in ROS-Industrial's BSD description) as a
# description file, loaded with `--hand models/robotiq_2f_85.yaml` (docs/hands.md "A hand as a
# description file"). The linkage family needs Python (hands/robotiq.py RobotiqHand): this file
# states what the model cannot say, the values of hands/robotiq.py LinkageSpec for the shipped
# hand, so that a copy describes another linkage gripper. Travel 0.0430 m per pad, 235 N per
# pad, the pads' centre 0.130324 m along +H_z: read from the SDF by the hand, the same as
# load_hand("robotiq_2f_85") (tests/test_hand_families.py compares them).
family: linkage
name: robotiq_2f_85
model: robotiq_2f_85/robotiq_2f_85.sdf
# The hand frame H: fingers along +H_z, closing along H_y (README "hand frame H").
base_body: robotiq_arg2f_base_link
# Per finger, the right one (+H_y) first as every parallel jaw lists its +y finger: the
# joint turning the side's crank, and the two bodies its ball constraint joins (the inner
# finger carries the pad; README "four-bar loops", the SDF's drake:ball_constraint).
sides:
  - [right_outer_knuckle_joint, right_inner_knuckle, right_inner_finger]
  - [finger_joint, left_inner_knuckle, left_inner_finger]
# Per finger, every link of its side (the inner finger first): a contact on any is that
# finger's (the SDF's links).
side_bodies:
  - [right_inner_finger, right_inner_knuckle, right_outer_finger, right_outer_knuckle]
  - [left_inner_finger, left_inner_knuckle, left_outer_finger, left_outer_knuckle]
# The one actuated joint (README "driving joint": the left outer knuckle, [0, 0.8] rad).
driving_joint: finger_joint
# Every linkage joint's angle per unit of the driving angle: the xacro's mimic multipliers
# (robotiq_arg2f_85_model_macro.xacro lines 146, 157, 190; README "The linkage").
joint_multipliers:
  finger_joint: 1.0
  right_outer_knuckle_joint: 1.0
  left_inner_knuckle_joint: 1.0
  right_inner_knuckle_joint: 1.0
  left_inner_finger_joint: -1.0
  right_inner_finger_joint: -1.0
# The pad spheres' name prefix: a 3 x 4 grid of 1 mm spheres per pad (README "pad contact").
pad_prefix: pad_
finger_labels: [right, left]
# Robotiq's published grip force of the 2F-85 [N]: the stand-in's squeeze range; its upper
# end is the SDF effort's per-pad force (README "effort of finger_joint").
grip_force_range: [20.0, 235.0]
