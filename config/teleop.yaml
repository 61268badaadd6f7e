# teleop_bridge parameters (private). Units and ranges: docs/nodes/teleop_bridge.md.
robot_address: 10.42.0.1     # the robot's controller, from the lab's client code
robot_port: 10000
local_port: 10001
rate: 5.0                    # Hz, the stock clients' 200 ms period
cmd_timeout: 0.5             # s without cmd_vel -> zero speeds
link_timeout: 2.5            # s without telemetry -> link down: tracks and joints stop (stop_on_link_down)
linear_scale: 72021.73913    # API units per m/s (paper, Tables 4-5)
angular_scale: 24000.0       # API units per rad/s (paper, Tables 6-7)
min_linear: 0.2              # m/s floor for non-zero commands (paper); 0 disables
min_angular: 0.2             # rad/s floor for non-zero commands (paper); 0 disables
axis_linear: 1               # AXIS[1] < 0 drives forward
axis_angular: 0              # AXIS[0] < 0 turns left
invert_linear: true
invert_angular: true
control_frame_type: 1
telemetry_frame_type: 2
odom_frame: odom
base_frame: base_footprint    # REP 120: odom -> base_footprint (the URDF root, on the ground)
publish_tf: true
cmd_vel_transport: udp      # UDPROS first (a lost datagram costs one command), TCP fallback; tcp: TCP only
# The arm, the flippers, the gripper and the headlight (docs/nodes/teleop_bridge.md).
joint_timeout: 0.5           # s: each joint's and the gripper's own watchdog
sprocket_radius: 0.1         # m: the tracks' wheel angle in joint_states = travel / radius (approximate)
track_travel_per_count: 0.001  # m of track per telemetry position count (mock_robot: mm; unknown on the robot)
# Per joint: the lab's encoder ranges (counts at both ends and the angles there, in
# degrees), the axis units per rad/s, the sign (invert: a positive velocity, the
# angle growing, is a negative axis value; flippers: BUTTON[5] instead of AXIS[5] = 1)
# and the limit margin. units_per_rad_s and invert are not in the spec: these
# defaults are mock_robot's (6000 counts/s at full stick, counts growing with a
# negative axis); check them on the robot before relying on the limits.
joints:
  waist:    {count_min: 1000,  count_max: 65000, deg_at_min: -214.2, deg_at_max: 137.3, units_per_rad_s: 57000, invert: true,  margin_deg: 3.0}
  shoulder: {count_min: 40500, count_max: 64400, deg_at_min: -16.4,  deg_at_max: 114.2, units_per_rad_s: 57000, invert: true,  margin_deg: 3.0}
  elbow:    {count_min: 23500, count_max: 63000, deg_at_min: -216.9, deg_at_max: 0.0,   units_per_rad_s: 57000, invert: true,  margin_deg: 3.0}
  neck:     {count_min: 7900,  count_max: 42000, deg_at_min: 188.8,  deg_at_max: 0.0,   units_per_rad_s: 57000, invert: false, margin_deg: 3.0}
  flippers: {count_min: 1070,  count_max: 64300, deg_at_min: 230.0,  deg_at_max: -93.0, units_per_rad_s: 0.01,  invert: true,  margin_deg: 3.0}
# Safety (docs/safety.md). Only the ~release service releases the e-stop; a false on
# e_stop never does. The engaged state survives a restart of the bridge (~e_stop_latched).
e_stop_heartbeat_timeout: 0.0  # s; > 0: a station must publish false on e_stop every half of it, or the e-stop engages
stop_on_link_down: true        # no telemetry for link_timeout (or none yet): nothing moves until a new command
# joint_position_timeout: 2.5  # s: a joint whose position reading is older does not move (default: link_timeout)
flipper_speed: 0.535           # rad/s the flippers really move at (mock_robot's; their limit look-ahead uses it)
# Command sources, in twist_mux's format (a twist_mux config works unchanged): the
# highest priority that has published within its timeout owns the robot; the others
# are dropped and counted, never mixed. joint_topic / gripper_topic: that source's
# joint_velocity_cmd and gripper_cmd. The owner is on the latched active_source.
topics:
  - {name: gamepad,  topic: joy_vel, joint_topic: joy_joint_velocity_cmd, gripper_topic: joy_gripper_cmd, timeout: 0.5, priority: 100}
  - {name: gui,      topic: gui_vel, joint_topic: gui_joint_velocity_cmd, gripper_topic: gui_gripper_cmd, timeout: 0.5, priority: 90}
  - {name: autonomy, topic: cmd_vel, joint_topic: joint_velocity_cmd,     gripper_topic: gripper_cmd,     timeout: 0.5, priority: 10}
# Locks (std_msgs/Bool, true locks): each silences the sources below its priority,
# e.g. {name: pause, topic: pause_navigation, timeout: 0.0, priority: 50} pauses autonomy.
locks: []
