<?xml version="1.0"?>
<package format="3">
  <name>servosila_engineer</name>
  <version>0.1.0</version>
  <description>
    Drivers and tools for the Servosila Engineer crawler robot: the UDP control and telemetry
    protocol, a cmd_vel teleop bridge with watchdog and dead-reckoned odometry, and a
    mock robot that speaks the same protocol.
  </description>
  <maintainer email="dev@servosila-engineer.invalid">servosila_engineer developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>camera_info_manager</depend>
  <depend>cv_bridge</depend>
  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>image_transport</depend>
  <depend>image_geometry</depend>
  <depend>stereo_msgs</depend>
  <depend>stereo_image_proc</depend>
  <depend>roscpp</depend>
  <depend>roslib</depend>
  <depend>qtbase5-dev</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>kdl_parser</depend>
  <depend>orocos_kdl</depend>
  <depend>urdf</depend>
  <depend>visualization_msgs</depend>
  <depend>gstreamer1.0</depend>
  <depend>gstreamer1.0-plugins-base</depend>
  <depend>libgstrtspserver-1.0-dev</depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>image_proc</exec_depend>
  <exec_depend>camera_calibration</exec_depend>
  <exec_depend>gstreamer1.0-plugins-good</exec_depend>
  <exec_depend>gstreamer1.0-plugins-bad</exec_depend>
  <exec_depend>gstreamer1.0-plugins-ugly</exec_depend>
  <exec_depend>gstreamer1.0-libav</exec_depend>

  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>roslaunch</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
