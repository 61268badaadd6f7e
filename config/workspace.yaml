# The arm's workspace for collision checking (docs/collision.md): grasp_executor plans
# against it, the teleop bridge checks every joint command against it. The robot's own
# bodies come from the URDF's <collision> elements; this file adds the world.
#
# frame:           every pose here is in this URDF link (the arm chain's base)
# ground: {z: m}   the ground plane's height in frame (base_link is 0.1 m above it)
# objects:         boxes ({name, box: [x, y, z] sizes, xyz: centre, yaw: rad}),
#                  spheres (sphere: radius) or vertical cylinders (cylinder: [radius, length])
# support:         the surfaces objects are grasped from (MoveIt's support surface,
#                  with a margin): the fingers' links may come within clearance of
#                  them (the planner's approach and lift, and the live stop distance)
#                  and are slowed only from slowdown_distance, where everything else
#                  keeps ~clearance (0.02 m) and ~collision_stop_distance (0.03 m). A
#                  top grasp of a 2.5 cm box puts the fingertips 1.25 cm over the table.
# disabled_pairs:  link (or object) pairs never checked: the links a joint holds in
#                  contact, as an SRDF's "Adjacent" pairs. Bodies fixed to each other
#                  (the head, its cameras, the gripper) are never checked anyway.
frame: base_link
ground: {z: -0.1}
objects:
  # sim_camera's table (grasp_robot.launch; grasp::TablePose's defaults): its top at
  # z = 0, 0.30 m deep and 0.50 m wide, centred 0.44 m ahead. On a site without that
  # table, delete it: it only keeps the arm out of that space.
  - {name: table, box: [0.30, 0.50, 0.10], xyz: [0.44, 0.0, -0.05], yaw: 0.0}
support:
  surfaces: [table, ground]
  links: [gripper_link]
  clearance: 0.005
  slowdown_distance: 0.02
disabled_pairs:
  - [base_link, waist_link]         # the waist's turntable sits on the chassis
  - [waist_link, upper_arm_link]    # the shoulder
  - [upper_arm_link, forearm_link]  # the elbow
  - [forearm_link, head_link]       # the neck
  - [forearm_link, rear_link]       # the rear camera sits on the neck's housing
