# Issue 23: the operator side never passes on a damaged frame or a stamp that goes
# backwards (stream::FrameGate in stream_receiver.h), ROS-free.
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(frame_gate_test test/unit/frame_gate_test.cpp)
  target_compile_options(frame_gate_test PRIVATE ${SERVOSILA_WARNINGS})
  target_link_libraries(frame_gate_test servosila_engineer_stream ${GTEST_MAIN_LIBRARIES})
endif()
if(CATKIN_ENABLE_TESTING)
  # Over RTSP on loopback with packets lost after the jitter buffer (GStreamer, no ROS).
  catkin_add_gtest(frame_gate_stream_test test/unit/frame_gate_stream_test.cpp)
  target_compile_options(frame_gate_stream_test PRIVATE ${SERVOSILA_WARNINGS})
  target_link_libraries(frame_gate_stream_test servosila_engineer_stream servosila_engineer_camera
    ${GTEST_MAIN_LIBRARIES})
endif()
