# A decoded 275-byte Servosila Engineer telemetry packet.
# header.stamp is the time the datagram was received.
Header header
uint8 frame_type
uint64 tick
MotorState[] motors      # the valid slots only (the packet's "number of motors")
