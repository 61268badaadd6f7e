# teleop_bridge parameters (private). Units and ranges: README.md, "teleop_bridge".
robot_address: 10.42.0.1     # the robot's controller, from the lab's client code
robot_port: 10000
local_port: 10001
rate: 5.0                    # Hz, the stock clients' 200 ms period
cmd_timeout: 0.5             # s without cmd_vel -> zero speeds
link_timeout: 2.5            # s without telemetry -> link down (diagnostics error)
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
base_frame: base_link
publish_tf: true
cmd_vel_transport: udp      # UDPROS first (a lost datagram costs one command), TCP fallback; tcp: TCP only
# Optional joint calibration for joint_states (position = (counts - offset) * scale);
# without it joint_states carries raw encoder counts. Example, from the lab's code
# (about 182 counts per degree; elbow 63000 counts = 0 deg):
# calibration:
#   elbow: {offset: 63000, scale: 9.59e-5}
