<!-- rviz with the robot model moving with joint_states, the bridge's odom and the
     cameras (rviz/servosila_engineer.rviz). robot_description comes from robot.launch
     on the robot's master; standalone=true loads it here (no robot needed for a look
     at the model).
     config:=stereo (rviz/stereo.rviz) shows the stereo cloud (/stereo/points2) and the
     left camera rectified. The default config has the cloud display too, off: a
     744x480 cloud is about 11 MB a frame, too much for the Wi-Fi link; on the
     operator's side run launch/stereo.launch on stream_client's images instead
     (docs/calibration.md). -->
<launch>
  <arg name="standalone" default="false" doc="true: load robot_description here"/>
  <param if="$(arg standalone)" name="robot_description"
         textfile="$(find servosila_engineer)/urdf/servosila_engineer.urdf"/>
  <arg name="config" default="servosila_engineer" doc="servosila_engineer or stereo (rviz/*.rviz)"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find servosila_engineer)/rviz/$(arg config).rviz"/>
</launch>
