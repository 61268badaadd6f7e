# Stereo depth (issue 21): /stereo/disparity and /stereo/points2 with stereo_image_proc's
# names and parameters, the left and right frames paired by capture stamp within
# ~max_stereo_skew (src/ros/stereo_nodelets.cpp, launch/stereo.launch).

# ROS-free: the pairing of two streams by stamp (include/servosila_engineer/stereo).
# Static and position-independent: linked into the nodelets' shared library.
add_library(servosila_engineer_stereo STATIC src/stereo/stereo_pairing.cpp)
set_target_properties(servosila_engineer_stereo PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_stereo PRIVATE ${SERVOSILA_WARNINGS})
install(TARGETS servosila_engineer_stereo ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

# servosila_engineer/Disparity and servosila_engineer/PointCloud2, in the nodelets' library.
# stereo_image_proc's StereoProcessor (in ${catkin_LIBRARIES}) creates OpenCV's block
# matchers inline, hence calib3d.
target_sources(servosila_engineer_nodelets PRIVATE src/ros/stereo_nodelets.cpp)
target_include_directories(servosila_engineer_nodelets SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(servosila_engineer_nodelets servosila_engineer_stereo opencv_calib3d opencv_imgproc opencv_core)

if(CATKIN_ENABLE_TESTING)
  # (CMakeLists.txt's own tests find rostest again after this file: harmless.)
  #catkin_lint: ignore duplicate_find
  find_package(rostest REQUIRED)

  catkin_add_gtest(stereo_pairing_test test/unit/stereo_pairing_test.cpp)
  target_compile_options(stereo_pairing_test PRIVATE ${SERVOSILA_WARNINGS})
  target_link_libraries(stereo_pairing_test servosila_engineer_stereo ${GTEST_MAIN_LIBRARIES})

  # A synthetic rectified pair with known disparities through launch/stereo.launch: with
  # its own manager and image_proc's debayer (stereo.test), and loaded into a given
  # manager fed image_mono and image_color as the camera driver does (stereo_nodelet.test).
  add_rostest_gtest(stereo_rostest test/integration/stereo.test test/integration/stereo_rostest.cpp)
  target_compile_options(stereo_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_include_directories(stereo_rostest PRIVATE test/include)
  add_dependencies(stereo_rostest servosila_engineer_nodelets)
  target_link_libraries(stereo_rostest ${catkin_LIBRARIES})
  add_rostest(test/integration/stereo_nodelet.test DEPENDENCIES stereo_rostest)
endif()

if(CATKIN_ENABLE_TESTING)
  # Issue 30: the cloud's invalid pixels with the principal points apart.
  catkin_add_gtest(point_cloud_fill_test test/unit/point_cloud_fill_test.cpp)
  target_compile_options(point_cloud_fill_test PRIVATE ${SERVOSILA_WARNINGS})
  target_link_libraries(point_cloud_fill_test ${catkin_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
endif()
