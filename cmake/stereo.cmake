# Stereo processing: see src/stereo and src/ros/stereo_nodelets.cpp.
