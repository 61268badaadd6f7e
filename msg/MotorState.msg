# One motor slot of the Servosila Engineer telemetry packet, raw robot units.
# device_id: 2 gripper, 3 gripper_rotation, 4 elbow, 5 neck, 6 shoulder, 7 waist,
# 8 right_track, 9 left_track, 10 flippers (the lab's numbering).
uint8 device_id
uint8 state
uint8 mode
uint32 position          # encoder counts
int16 speed
int16 amps
uint16 status_bits
uint32 position_command
int16 speed_command
int16 amps_command
uint8 fault_detected
uint16 faults_counter
