<!-- A game pad driving the robot without the GUI (gamepad_teleop), on the operator's
     machine or the robot's. Xbox 360 layout: hold LB (the dead-man), left stick drives,
     its click toggles arm mode (waist / shoulder), right stick Y the elbow (the neck
     with the right stick pressed), RT / RB the flippers, A / Y the gripper, B the
     headlight. README, "gamepad_teleop". -->
<launch>
  <arg name="ns" default="/" doc="the bridge's namespace (its cmd_vel, joint_velocity_cmd, ...)"/>
  <arg name="device" default="" doc="an evdev path; empty: the first pad found (hot-pluggable)"/>
  <arg name="max_linear" default="0.5"/>
  <arg name="max_angular" default="1.0"/>
  <group ns="$(arg ns)">
    <node pkg="servosila_engineer" type="gamepad_teleop" name="gamepad_teleop" output="screen">
      <param name="device" value="$(arg device)"/>
      <param name="max_linear" value="$(arg max_linear)"/>
      <param name="max_angular" value="$(arg max_angular)"/>
    </node>
  </group>
</launch>
