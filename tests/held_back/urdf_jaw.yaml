name: urdf_jaw
model: urdf_jaw.urdf
base_body: gripper_base
family: prismatic
fingers:
  - joint: left_jaw_joint
    pads: "pad_[0-9]"
    label: left
  - joint: right_jaw_joint
    pads: "pad_[0-9]"
    label: right
