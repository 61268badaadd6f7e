# An open site (docs/collision.md): the ground and nothing else, for the teleop bridge
# on the robot (teleop.launch, robot.launch), where no table is known. The format is
# config/workspace.yaml's; copy that one to add the site's fixed objects. The robot's
# own bodies come from the URDF either way.
frame: base_link
ground: {z: -0.1}
support:
  surfaces: [ground]
  links: [gripper_link]
  clearance: 0.005
  slowdown_distance: 0.02
disabled_pairs:
  - [base_link, waist_link]         # the waist's turntable sits on the chassis
  - [waist_link, upper_arm_link]    # the shoulder
  - [upper_arm_link, forearm_link]  # the elbow
  - [forearm_link, head_link]       # the neck
  - [forearm_link, rear_link]       # the rear camera sits on the neck's housing
