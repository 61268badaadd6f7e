<!-- rviz with the robot model moving with joint_states, the bridge's odom and the
     cameras (rviz/servosila_engineer.rviz). robot_description comes from robot.launch
     on the robot's master; standalone=true loads it here (no robot needed for a look
     at the model). -->
<launch>
  <arg name="standalone" default="false" doc="true: load robot_description here"/>
  <param if="$(arg standalone)" name="robot_description"
         textfile="$(find servosila_engineer)/urdf/servosila_engineer.urdf"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find servosila_engineer)/rviz/servosila_engineer.rviz"/>
</launch>
