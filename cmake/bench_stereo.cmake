# The stereo benchmark (issue 21, bench/stereo): debayer + rectify per camera (our camera
# driver's conversions and image_proc/rectify's rectifyImage, image_proc::Processor, plain
# OpenCV remap) and disparity + cloud for the pair (stereo_image_proc::StereoProcessor),
# in one process on rig_render's frames. ${catkin_LIBRARIES} holds image_proc's and
# stereo_image_proc's libraries (stereo_image_proc exports image_proc) and
# camera_calibration_parsers (through camera_info_manager).
add_executable(stereo_bench bench/stereo_bench.cpp)
target_compile_options(stereo_bench PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(stereo_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(stereo_bench servosila_engineer_image ${catkin_LIBRARIES} opencv_calib3d opencv_imgcodecs
  opencv_imgproc opencv_core)
install(TARGETS stereo_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
