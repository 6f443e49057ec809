<?xml version="1.0"?>
<robot name="urdf_jaw" xmlns:drake="http://drake.mit.edu">
  <link name="gripper_base">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.4"/><inertia ixx="1.1e-4" iyy="3.2e-4" izz="3.2e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision name="palm"><origin xyz="0 0 0.02"/><geometry><box size="0.09 0.04 0.04"/></geometry></collision>
  </link>
  <link name="left_jaw">
    <inertial><origin xyz="0.009 0 0.085"/><mass value="0.03"/><inertia ixx="2.1e-5" iyy="2.1e-5" izz="1.8e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision name="pad_0"><origin xyz="0.0015 -0.008 0.108"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_1"><origin xyz="0.0015 0.008 0.108"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_2"><origin xyz="0.0015 -0.008 0.124"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_3"><origin xyz="0.0015 0.008 0.124"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_4"><origin xyz="0.0015 -0.008 0.14"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_5"><origin xyz="0.0015 0.008 0.14"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="jaw"><origin xyz="0.009 0 0.085"/><geometry><box size="0.012 0.024 0.09"/></geometry></collision>
  </link>
  <joint name="left_jaw_joint" type="prismatic">
    <parent link="gripper_base"/><child link="left_jaw"/>
    <origin xyz="0 0 0" rpy="0 0 1.5707963267948966"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.035" effort="120" velocity="0.1"/>
    <dynamics damping="50"/>
  </joint>
  <link name="right_jaw">
    <inertial><origin xyz="0.009 0 0.085"/><mass value="0.03"/><inertia ixx="2.1e-5" iyy="2.1e-5" izz="1.8e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision name="pad_0"><origin xyz="0.0015 -0.008 0.108"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_1"><origin xyz="0.0015 0.008 0.108"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_2"><origin xyz="0.0015 -0.008 0.124"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_3"><origin xyz="0.0015 0.008 0.124"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_4"><origin xyz="0.0015 -0.008 0.14"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="pad_5"><origin xyz="0.0015 0.008 0.14"/><geometry><sphere radius="0.0015"/></geometry><drake:proximity_properties><drake:point_contact_stiffness value="200000"/><drake:hunt_crossley_dissipation value="20"/></drake:proximity_properties></collision>
    <collision name="jaw"><origin xyz="0.009 0 0.085"/><geometry><box size="0.012 0.024 0.09"/></geometry></collision>
  </link>
  <joint name="right_jaw_joint" type="prismatic">
    <parent link="gripper_base"/><child link="right_jaw"/>
    <origin xyz="0 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.035" effort="120" velocity="0.1"/>
    <dynamics damping="50"/>
    <mimic joint="left_jaw_joint" multiplier="1" offset="0"/>
  </joint>
  <drake:collision_filter_group name="self">
    <drake:member link="gripper_base"/>
    <drake:member link="left_jaw"/>
    <drake:member link="right_jaw"/>
    <drake:ignored_collision_filter_group name="self"/>
  </drake:collision_filter_group>
  <transmission name="left_jaw_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_jaw_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_jaw_joint_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_jaw_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_jaw_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_jaw_joint_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
