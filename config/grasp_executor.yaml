# grasp_executor parameters (private). Reference: docs/nodes/grasp_executor.md.
base_frame: base_link
tool_frame: gripper_tool_frame        # the point between the fingertips; a grasp pose names it, its x axis the approach
source_name: autonomy                 # the bridge's source that joint_velocity_cmd / gripper_cmd are (active_source)
observation_posture: [0.0, 1.85, -1.5, 0.15]  # rad: waist, shoulder, elbow, neck (~home)
rate: 20.0                            # Hz: the control loop and its commands
limit_margin: 0.0873                  # rad (5 deg) inside every joint limit; the bridge stops joints at 3 deg
max_speed: 0.4                        # rad/s, the fastest joint of a move (the axis saturates at 0.575)
gain: 2.0                             # 1/s; lowered to 0.8 / (interval between readings) when they are rare
min_speed: 0.02                       # rad/s
settle_tolerance: 0.002               # rad: a stage ends within it, on a reading
goal_tolerance: 0.02                  # rad: a move succeeds only with every joint within it
elbow_neck_coupling: -1.0083          # rad of neck per rad of elbow on AXIS[4] (the lab's ranges: -188.8/34100 / 216.9/39500)
pregrasp_distance: 0.05               # m back along the approach
lift_distance: 0.05                   # m up after closing
min_x: 0.25                           # m: nearer targets (over the chassis, behind it) are refused
min_z: -0.1                           # m: the ground in base_link
max_joint_step: 1.0                   # rad: the largest joint change between the pre-grasp, grasp and lift
stall_time: 3.0                       # s: a joint whose readings come no closer while commanded fails the move
joint_states_timeout: 3.0             # s without a reading: abort
move_timeout: 60.0                    # s for one move
gripper_open_time: 1.5                # s of gripper_cmd +1 before the pre-grasp
gripper_close_time: 1.5               # s of gripper_cmd -1 at the grasp
grasp_pose_timeout: 2.0               # s: ~grasp_seen takes a grasp_pose no older
transform_timeout: 0.5                # s to wait for tf
