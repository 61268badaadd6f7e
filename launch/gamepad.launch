<!-- A game pad driving the robot without the GUI (gamepad_teleop), on the operator's
     machine or the robot's. Xbox 360 layout: hold LB (the dead-man), left stick drives,
     its click toggles arm mode (waist / shoulder), right stick Y the elbow (the neck
     with the right stick pressed), RT / RB the flippers, A / Y the gripper, B the
     headlight. After a mode switch or the dead-man press a stick moves nothing until it
     has been centred. It publishes on its own topics, joy_vel, joy_joint_velocity_cmd
     and joy_gripper_cmd, which the bridge arbitrates as the source "gamepad"
     (config/teleop.yaml, ~topics). docs/nodes/gamepad_teleop.md. -->
<launch>
  <arg name="ns" default="/" doc="the bridge's namespace (its joy_vel, joy_joint_velocity_cmd, ..., headlight_state)"/>
  <arg name="device" default="" doc="an evdev path; empty: the first pad found (hot-pluggable)"/>
  <arg name="max_linear" default="0.5"/>
  <arg name="max_angular" default="1.0"/>
  <arg name="arbitrated" default="true"
       doc="false: publish on cmd_vel, joint_velocity_cmd and gripper_cmd instead, for a bridge with no ~topics (the last writer wins there)"/>
  <group ns="$(arg ns)">
    <node pkg="servosila_engineer" type="gamepad_teleop" name="gamepad_teleop" output="screen">
      <param name="device" value="$(arg device)"/>
      <param name="max_linear" value="$(arg max_linear)"/>
      <param name="max_angular" value="$(arg max_angular)"/>
      <remap unless="$(arg arbitrated)" from="joy_vel" to="cmd_vel"/>
      <remap unless="$(arg arbitrated)" from="joy_joint_velocity_cmd" to="joint_velocity_cmd"/>
      <remap unless="$(arg arbitrated)" from="joy_gripper_cmd" to="gripper_cmd"/>
    </node>
  </group>
</launch>
