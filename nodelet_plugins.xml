<library path="lib/libservosila_engineer_nodelets">
  <class name="servosila_engineer/TeleopBridge" type="servosila_engineer::TeleopBridgeNodelet"
         base_class_type="nodelet::Nodelet">
    <description>cmd_vel to Servosila Engineer UDP control packets; telemetry, joint_states, odom.</description>
  </class>
</library>
