# The rendered calibration rig: see src/rig.
