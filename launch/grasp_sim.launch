<!-- The grasp pipeline against a simulated world: sim_camera renders the thesis's
     scene, grasp_estimator turns its images into gripper poses. Both are nodelets in
     one manager (frames pass without a copy), or plain nodes with nodelet:=false.
     Topics, in the namespace `ns`: image_raw, camera_info, grasp_truth (sim_camera);
     grasp_pose, grasp_descriptors, estimator/debug_image (grasp_estimator).
     The scene: args object/height/length/x/z/yaw, or the service camera/set_scene. -->
<launch>
  <arg name="ns" default="grasp"/>
  <arg name="nodelet" default="true"/>
  <arg name="manager" default="grasp_manager"/>
  <arg name="model" default="$(find servosila_engineer)/config/grasp_model.yaml"/>
  <arg name="rate" default="10"/>
  <arg name="object" default="box"/>
  <arg name="height" default="0.09"/>
  <arg name="length" default="0.12"/>
  <arg name="x" default="0.49"/>
  <arg name="z" default="0.5"/>
  <arg name="yaw" default="0"/>
  <arg name="gripper" default="false"/>
  <arg name="output_device" default=""/>

  <group ns="$(arg ns)">
    <node if="$(arg nodelet)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
    <node if="$(arg nodelet)" pkg="nodelet" type="nodelet" name="camera" required="true" output="screen"
          args="load servosila_engineer/SimCamera $(arg manager)">
      <param name="rate" value="$(arg rate)"/>
      <param name="object" value="$(arg object)"/>
      <param name="height" value="$(arg height)"/>
      <param name="length" value="$(arg length)"/>
      <param name="x" value="$(arg x)"/>
      <param name="z" value="$(arg z)"/>
      <param name="yaw" value="$(arg yaw)"/>
      <param name="gripper" value="$(arg gripper)"/>
      <param name="output_device" value="$(arg output_device)"/>
    </node>
    <node if="$(arg nodelet)" pkg="nodelet" type="nodelet" name="estimator" required="true" output="screen"
          args="load servosila_engineer/GraspEstimator $(arg manager)">
      <param name="model" value="$(arg model)"/>
    </node>

    <node unless="$(arg nodelet)" pkg="servosila_engineer" type="sim_camera" name="camera" required="true" output="screen">
      <param name="rate" value="$(arg rate)"/>
      <param name="object" value="$(arg object)"/>
      <param name="height" value="$(arg height)"/>
      <param name="length" value="$(arg length)"/>
      <param name="x" value="$(arg x)"/>
      <param name="z" value="$(arg z)"/>
      <param name="yaw" value="$(arg yaw)"/>
      <param name="gripper" value="$(arg gripper)"/>
      <param name="output_device" value="$(arg output_device)"/>
    </node>
    <node unless="$(arg nodelet)" pkg="servosila_engineer" type="grasp_estimator" name="estimator" required="true"
          output="screen">
      <param name="model" value="$(arg model)"/>
    </node>
  </group>
</launch>
