<!-- The grasp part of scripts/demo: grasp_sim.launch, and grasp_demo putting random
     objects on the table and printing predicted against true grasps. -->
<launch>
  <arg name="objects" default="10"/>
  <arg name="seed" default="0" doc="0: from the clock"/>
  <arg name="nodelet" default="true"/>
  <include file="$(find servosila_engineer)/launch/grasp_sim.launch">
    <arg name="nodelet" value="$(arg nodelet)"/>
  </include>
  <node ns="grasp" pkg="servosila_engineer" type="grasp_demo" name="grasp_demo" output="screen" required="true">
    <param name="objects" value="$(arg objects)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
</launch>
