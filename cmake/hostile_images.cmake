# Issue 23: one table of hostile sensor_msgs/Image headers against every consumer of
# images in the package (test/unit/hostile_image_test.cpp): the RTSP streamer
# (RtspMount), the GUI's frame conversion (gui::FrameConverter), grasp_estimator's
# image entry (GraspImageInput) and ImageStats (ImageTopicStats). ROS-free: no roscore.
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(hostile_image_test test/unit/hostile_image_test.cpp)
  target_compile_options(hostile_image_test PRIVATE ${SERVOSILA_WARNINGS})
  # (servosila_engineer_nodelets: ImageTopicStats lives beside its nodelet;
  #  servosila_engineer_grasp_ros: GraspImageInput beside the estimator.)
  target_link_libraries(hostile_image_test servosila_engineer_stream servosila_engineer_gui
    servosila_engineer_grasp_ros servosila_engineer_nodelets servosila_engineer_image ${catkin_LIBRARIES}
    ${GTEST_MAIN_LIBRARIES})
endif()
