<!-- The grasp on the arm, all on one machine (docs/nodes/grasp_executor.md, docs/grasp.md
     "the robot's view"): mock_robot, the teleop bridge and robot_state_publisher;
     sim_camera drawing the robot's front camera where tf has it (namespace `grasp`,
     its ~set_scene as in grasp_sim.launch, grasp_truth in base_link); grasp_estimator
     with the robot-view model; grasp_executor (~grasp, ~grasp_seen, ~home, ~cancel).
       roslaunch servosila_engineer grasp_robot.launch
       rosservice call /grasp_executor/home
       rosservice call /grasp_executor/grasp_seen
     The observation posture is one arg for the executor (~home) and the estimator
     (which refuses a model trained for another). -->
<launch>
  <arg name="telemetry_period" default="0.1" doc="s between the mock's telemetry packets (the robot's default is 1.0)"/>
  <arg name="robot_port" default="10000"/>
  <arg name="local_port" default="10001"/>
  <arg name="record_motors" default="" doc="mock_robot --record-motors FILE (tests)"/>
  <arg name="model" default="$(find servosila_engineer)/config/grasp_model_robot.yaml"/>
  <arg name="observation_posture" default="[0.0, 1.85, -1.5, 0.15]" doc="rad: waist, shoulder, elbow, neck"/>
  <arg name="rate" default="10" doc="Hz, sim_camera's frames"/>
  <arg name="object" default="box"/>
  <arg name="height" default="0.05"/>
  <arg name="length" default="0.07"/>
  <arg name="x" default="0.49"/>
  <arg name="z" default="0.5"/>
  <arg name="yaw" default="0"/>
  <arg name="workspace" default="$(find servosila_engineer)/config/workspace.yaml"
       doc="sim_camera's table and the ground, for the bridge's and the executor's collision checks"/>

  <include file="$(find servosila_engineer)/launch/mock_robot.launch">
    <arg name="port" value="$(arg robot_port)"/>
    <arg name="telemetry_period" value="$(arg telemetry_period)"/>
    <arg name="record_motors" value="$(arg record_motors)"/>
  </include>
  <include file="$(find servosila_engineer)/launch/teleop.launch">
    <arg name="robot_address" value="127.0.0.1"/>
    <arg name="robot_port" value="$(arg robot_port)"/>
    <arg name="local_port" value="$(arg local_port)"/>
    <arg name="workspace" value="$(arg workspace)"/>
  </include>
  <param name="robot_description" textfile="$(find servosila_engineer)/urdf/servosila_engineer.urdf"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher"/>

  <group ns="grasp">
    <node pkg="nodelet" type="nodelet" name="grasp_manager" args="manager" output="screen"/>
    <node pkg="nodelet" type="nodelet" name="camera" required="true" output="screen"
          args="load servosila_engineer/SimCamera grasp_manager">
      <param name="view" value="robot"/>
      <param name="model" value="$(arg model)"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="object" value="$(arg object)"/>
      <param name="height" value="$(arg height)"/>
      <param name="length" value="$(arg length)"/>
      <param name="x" value="$(arg x)"/>
      <param name="z" value="$(arg z)"/>
      <param name="yaw" value="$(arg yaw)"/>
    </node>
    <node pkg="nodelet" type="nodelet" name="estimator" required="true" output="screen"
          args="load servosila_engineer/GraspEstimator grasp_manager">
      <param name="model" value="$(arg model)"/>
      <param name="frame" value="base_link"/>
      <rosparam param="observation_posture" subst_value="true">$(arg observation_posture)</rosparam>
    </node>
  </group>

  <node pkg="servosila_engineer" type="grasp_executor" name="grasp_executor" required="true" output="screen">
    <rosparam command="load" file="$(find servosila_engineer)/config/grasp_executor.yaml"/>
    <rosparam param="observation_posture" subst_value="true">$(arg observation_posture)</rosparam>
    <param name="workspace" value="$(arg workspace)"/>
    <remap from="grasp_pose" to="grasp/grasp_pose"/>
  </node>
</launch>
