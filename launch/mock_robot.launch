<!-- The mock robot: a simulated Servosila Engineer on UDP (no ROS inside). -->
<launch>
  <arg name="address" default="127.0.0.1"/>
  <arg name="port" default="10000"/>
  <arg name="telemetry_period" default="1.0" doc="s between telemetry packets"/>
  <arg name="watchdog" default="1.0" doc="s without control packets before all motors stop"/>
  <arg name="log" default="false" doc="print every decoded control packet"/>
  <arg name="log_flag" value="--log" if="$(arg log)"/>
  <arg name="log_flag" value="" unless="$(arg log)"/>
  <arg name="record_motors" default="" doc="a file to write what the motors do to, as CSV every 20 ms (mock_robot --record-motors)"/>
  <arg name="record_flag" value="--record-motors $(arg record_motors)" if="$(eval arg('record_motors') != '')"/>
  <arg name="record_flag" value="" unless="$(eval arg('record_motors') != '')"/>
  <node pkg="servosila_engineer" type="mock_robot" name="mock_robot" output="screen"
        args="--address $(arg address) --port $(arg port) --telemetry-period $(arg telemetry_period) --watchdog $(arg watchdog) $(arg log_flag) $(arg record_flag)"/>
</launch>
