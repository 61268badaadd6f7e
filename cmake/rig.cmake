# The rendered calibration rig (issue 21): cameras with known intrinsics and lens
# distortion, a checkerboard target and a textured room drawn with OSMesa (src/rig,
# ROS-free), the rig_render tool that writes their images and truth, and rig_test.
# test/calibration/calibrate_rendered.py calibrates rig_render's views with
# camera_calibration's own calibrator classes.
add_library(servosila_engineer_rig STATIC
  src/rig/rig_camera.cpp
  src/rig/rig_renderer.cpp
  src/rig/rig_scene.cpp
  src/rig/rig_views.cpp
)
set_target_properties(servosila_engineer_rig PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_rig PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(servosila_engineer_rig SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# The OSMesa context comes from the grasp renderer (servosila_engineer/grasp/renderer.h).
target_link_libraries(servosila_engineer_rig PUBLIC opencv_core opencv_imgproc opencv_calib3d
  PRIVATE servosila_engineer_grasp ${OSMESA_LIBRARY} ${GLU_LIBRARY})

add_executable(rig_render src/tools/rig_render_main.cpp)
target_compile_options(rig_render PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(rig_render servosila_engineer_rig opencv_imgcodecs)
install(TARGETS rig_render RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(rig_test test/unit/rig_test.cpp)
  target_compile_options(rig_test PRIVATE ${SERVOSILA_WARNINGS})
  target_link_libraries(rig_test servosila_engineer_rig opencv_imgcodecs ${GTEST_MAIN_LIBRARIES})
endif()
