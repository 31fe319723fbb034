<?xml version="1.0"?>
<!-- A small robot written with xacro (properties, a macro, arithmetic), for
     tests/test_robot_files.py: two wheels of radius 0.033 m, 0.160 m apart, a caster and
     a lidar frame `base_scan` -0.032 m behind the base centre. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="two_wheels">
  <xacro:property name="wheel_radius" value="0.033"/>
  <xacro:property name="wheel_separation" value="0.160"/>

  <xacro:macro name="box_inertia" params="m">
    <inertial><mass value="${m}"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </xacro:macro>

  <xacro:macro name="wheel" params="side y">
    <joint name="wheel_${side}_joint" type="continuous">
      <parent link="base_link"/>
      <child link="wheel_${side}_link"/>
      <origin xyz="0 ${y} ${wheel_radius - 0.010}" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
    </joint>
    <link name="wheel_${side}_link">
      <xacro:box_inertia m="0.03"/>
      <collision>
        <origin xyz="0 0 0" rpy="${pi/2} 0 0"/>
        <geometry><cylinder radius="${wheel_radius}" length="0.018"/></geometry>
      </collision>
    </link>
  </xacro:macro>

  <link name="base_footprint"><xacro:box_inertia m="0.001"/></link>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/><child link="base_link"/><origin xyz="0 0 0.010"/>
  </joint>
  <link name="base_link">
    <xacro:box_inertia m="0.8"/>
    <visual><geometry><mesh filename="package://test_robot_meshes/meshes/plate.obj"/></geometry></visual>
    <collision><origin xyz="-0.032 0 0.08"/><geometry><box size="0.14 0.14 0.14"/></geometry></collision>
  </link>
  <xacro:wheel side="left" y="${wheel_separation / 2}"/>
  <xacro:wheel side="right" y="${-wheel_separation / 2}"/>
  <joint name="caster_back_joint" type="fixed">
    <parent link="base_link"/><child link="caster_back_link"/><origin xyz="-0.081 0 0"/>
  </joint>
  <link name="caster_back_link">
    <xacro:box_inertia m="0.01"/>
    <collision><geometry><sphere radius="0.010"/></geometry></collision>
  </link>
  <joint name="scan_joint" type="fixed">
    <parent link="base_link"/><child link="base_scan"/><origin xyz="-0.032 0 0.172"/>
  </joint>
  <link name="base_scan"><xacro:box_inertia m="0.1"/></link>
</robot>
