cmake_minimum_required(VERSION 3.10)
project(servosila_engineer)
# scripts/ holds the developer commands (setup, test, demo), not ROS executables:
#catkin_lint: ignore uninstalled_script

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(catkin REQUIRED COMPONENTS
  camera_info_manager
  cv_bridge
  diagnostic_msgs
  diagnostic_updater
  dynamic_reconfigure
  geometry_msgs
  image_geometry
  image_transport
  kdl_parser
  message_generation
  nav_msgs
  nodelet
  pluginlib
  roscpp
  roslib
  sensor_msgs
  std_msgs
  std_srvs
  stereo_image_proc
  stereo_msgs
  tf2
  tf2_eigen
  tf2_geometry_msgs
  tf2_ros
  urdf
  visualization_msgs
)
find_package(orocos_kdl REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS calib3d core imgcodecs imgproc videoio)
find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Qt5 REQUIRED COMPONENTS Widgets Test)
# GStreamer and gst-rtsp-server for the camera streams (Debian: libgstreamer1.0-dev,
# libgstreamer-plugins-base1.0-dev, libgstrtspserver-1.0-dev; scripts/setup installs them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(GST REQUIRED IMPORTED_TARGET gstreamer-1.0 gstreamer-app-1.0 gstreamer-rtsp-server-1.0 gstreamer-sdp-1.0)
# GStreamer >= 1.20: the streamer's appsrc uses leaky-type and
# gst_app_src_get_current_level_buffers (both 1.20). Fail here, not with a compile error.
foreach(_gst_module gstreamer-1.0 gstreamer-app-1.0 gstreamer-rtsp-server-1.0)
  if("${GST_${_gst_module}_VERSION}" VERSION_LESS "1.20")
    message(FATAL_ERROR "${_gst_module} ${GST_${_gst_module}_VERSION} is too old: the RTSP streamer needs GStreamer "
                        ">= 1.20 (appsrc leaky-type, gst_app_src_get_current_level_buffers)")
  endif()
endforeach()
include_directories(SYSTEM ${EIGEN3_INCLUDE_DIRS})
# OSMesa (off-screen Mesa) and GLU for the grasp scene renderer.
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h)
find_library(OSMESA_LIBRARY OSMesa)
find_library(GLU_LIBRARY GLU)
if(NOT OSMESA_INCLUDE_DIR OR NOT OSMESA_LIBRARY OR NOT GLU_LIBRARY)
  message(FATAL_ERROR "OSMesa and GLU are needed (Debian: libosmesa6-dev libglu1-mesa-dev; scripts/setup installs them)")
endif()

add_message_files(FILES GraspDescriptors.msg MotorState.msg Telemetry.msg)
add_service_files(FILES Grasp.srv SetScene.srv)
generate_messages(DEPENDENCIES geometry_msgs std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES servosila_engineer_camera servosila_engineer_core servosila_engineer_image servosila_engineer_grasp servosila_engineer_grasp_ros
    servosila_engineer_ros servosila_engineer_stream
  CATKIN_DEPENDS
    camera_info_manager cv_bridge diagnostic_msgs diagnostic_updater dynamic_reconfigure geometry_msgs image_geometry image_transport kdl_parser
    message_runtime nav_msgs nodelet pluginlib
    roscpp roslib sensor_msgs std_msgs std_srvs stereo_image_proc stereo_msgs tf2 tf2_eigen tf2_geometry_msgs tf2_ros urdf visualization_msgs
  DEPENDS orocos_kdl
)

# Our own targets are warning-free; ROS headers are included as system headers.
set(SERVOSILA_WARNINGS -Wall -Wextra -Werror)
include_directories(include)
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})

# --- ROS-free core: protocol, transport, teleop logic, mock robot -------------------
add_library(servosila_engineer_core
  src/mock/mock_robot.cpp
  src/mock/mock_server.cpp
  src/protocol/packets.cpp
  src/protocol/si_conversion.cpp
  src/teleop/arm_controller.cpp
  src/teleop/command_mux.cpp
  src/teleop/estop_latch_file.cpp
  src/teleop/safety.cpp
  src/teleop/robot_state.cpp
  src/teleop/drive_controller.cpp
  src/teleop/evdev_gamepad.cpp
  src/teleop/gamepad.cpp
  src/transport/udp_socket.cpp
)
target_compile_options(servosila_engineer_core PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_core Threads::Threads)

# --- ROS-free camera core: V4L2 capture, replay, V4L2 output (the test producer) ---
add_library(servosila_engineer_camera
  src/camera/calibration.cpp
  src/camera/frame_code.cpp
  src/camera/pixel_format.cpp
  src/camera/replay_source.cpp
  src/camera/v4l2_capture.cpp
  src/camera/v4l2_output.cpp
)
target_compile_options(servosila_engineer_camera PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_camera ${YAML_CPP_LIBRARIES} Threads::Threads)

# --- ROS-free streaming core: H.264 over RTSP with capture stamps (GStreamer) ------------
add_library(servosila_engineer_stream
  src/stream/auth_file.cpp
  src/stream/frame_stamp.cpp
  src/stream/rtsp_streamer.cpp
  src/stream/stream_receiver.cpp
)
target_compile_options(servosila_engineer_stream PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_stream PUBLIC PkgConfig::GST Threads::Threads)

# --- ROS adapters ---------------------------------------------------------------------
# ROS-free: the grasp experiment's vision and learning, built twice:
#  - servosila_engineer_grasp, portable (x86-64 baseline): what the ROS nodes and
#    nodelets link, since they run on the robot and in the V4L2 test machine, whose
#    emulated CPU has no AVX-512;
#  - servosila_engineer_grasp_native, -march=native: what grasp_sim, grasp_bench and the
#    grasp gtests link. Eigen's products use the CPU's vector units only when told which
#    CPU it is (LM's J'J runs about 3x faster). The flag is PUBLIC, because Eigen's
#    alignment and kernels must be the same in every file of a binary that includes its
#    headers (a mix crashes): no binary links both. SERVOSILA_NATIVE=OFF makes the two
#    the same.
# ROS-free: camera frames to packed RGB and back (OpenCV), for the grasp pipeline and
# the GUI's views (which so link no grasp code to show an image).
add_library(servosila_engineer_image src/image/convert.cpp)
set_target_properties(servosila_engineer_image PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_image PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(servosila_engineer_image SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(servosila_engineer_image opencv_core opencv_imgproc)

set(SERVOSILA_GRASP_SOURCES
  src/grasp/datasets.cpp
  src/grasp/mlp.cpp
  src/grasp/model_file.cpp
  src/grasp/renderer.cpp
  src/grasp/scene.cpp
  src/grasp/vision.cpp
)
option(SERVOSILA_NATIVE "build grasp_sim, grasp_bench and the grasp gtests for this machine's CPU (-march=native)" ON)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native SERVOSILA_HAVE_MARCH_NATIVE)
foreach(lib servosila_engineer_grasp servosila_engineer_grasp_native)
  add_library(${lib} ${SERVOSILA_GRASP_SOURCES})
  target_compile_options(${lib} PRIVATE ${SERVOSILA_WARNINGS})
  target_include_directories(${lib} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(${lib} servosila_engineer_image ${YAML_CPP_LIBRARIES} ${OSMESA_LIBRARY} ${GLU_LIBRARY}
    Threads::Threads opencv_core opencv_imgproc)
endforeach()
# GCC 12 warns inside its own AVX-512 intrinsics as Eigen uses them (maybe-uninitialized,
# and array-bounds on a Vector4d copied into a VectorXd, on a CPU with AVX-512): known
# false positives. The same sources are built without -march=native too (the portable
# libraries), where both warnings stay errors.
set(SERVOSILA_NATIVE_FLAGS -march=native -Wno-maybe-uninitialized -Wno-array-bounds)
if(SERVOSILA_NATIVE AND SERVOSILA_HAVE_MARCH_NATIVE)
  target_compile_options(servosila_engineer_grasp_native PUBLIC ${SERVOSILA_NATIVE_FLAGS})
endif()

add_library(servosila_engineer_ros
  src/ros/camera_calibration_server.cpp
  src/ros/camera_controls.cpp
  src/ros/camera_driver.cpp
  src/ros/gamepad_teleop.cpp
  src/ros/stamp_board.cpp
  src/ros/camera_info_scaling.cpp
  src/ros/stream_client.cpp
  src/ros/teleop_bridge.cpp
  src/ros/teleop_bridge_params.cpp
  src/ros/video_streamer.cpp
)
target_compile_options(servosila_engineer_ros PRIVATE ${SERVOSILA_WARNINGS})
add_dependencies(servosila_engineer_ros ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
target_link_libraries(servosila_engineer_ros servosila_engineer_camera servosila_engineer_core servosila_engineer_stream
  servosila_engineer_image servosila_engineer_kinematics ${catkin_LIBRARIES})

# The grasp pipeline's ROS adapters (sim_camera, grasp_estimator).
add_library(servosila_engineer_grasp_ros
  src/ros/grasp_estimator.cpp
  src/ros/grasp_pose.cpp
  src/ros/sim_camera.cpp
)
target_compile_options(servosila_engineer_grasp_ros PRIVATE ${SERVOSILA_WARNINGS})
add_dependencies(servosila_engineer_grasp_ros ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
target_link_libraries(servosila_engineer_grasp_ros servosila_engineer_grasp servosila_engineer_camera ${catkin_LIBRARIES})

add_library(servosila_engineer_nodelets
  src/ros/adapter_nodelets.cpp
  src/ros/image_stats_nodelet.cpp
)
target_compile_options(servosila_engineer_nodelets PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_nodelets servosila_engineer_ros servosila_engineer_grasp_ros ${catkin_LIBRARIES})

# Stereo (disparity, cloud, pairing by capture stamp) and the rendered calibration rig.
include(cmake/stereo.cmake)
include(cmake/rig.cmake)
include(cmake/bench_stereo.cmake)

# --- executables ----------------------------------------------------------------------
add_executable(teleop_bridge_node src/nodes/teleop_bridge_node.cpp)
set_target_properties(teleop_bridge_node PROPERTIES OUTPUT_NAME teleop_bridge)
target_link_libraries(teleop_bridge_node servosila_engineer_ros ${catkin_LIBRARIES})

add_executable(gamepad_teleop_node src/nodes/gamepad_teleop_node.cpp)
set_target_properties(gamepad_teleop_node PROPERTIES OUTPUT_NAME gamepad_teleop)
target_link_libraries(gamepad_teleop_node servosila_engineer_ros ${catkin_LIBRARIES})

add_executable(square_drive_node src/nodes/square_drive_node.cpp)
set_target_properties(square_drive_node PROPERTIES OUTPUT_NAME square_drive)
add_dependencies(square_drive_node ${PROJECT_NAME}_generate_messages_cpp)
target_link_libraries(square_drive_node ${catkin_LIBRARIES})

add_executable(sim_camera_node src/nodes/sim_camera_node.cpp)
set_target_properties(sim_camera_node PROPERTIES OUTPUT_NAME sim_camera)
target_link_libraries(sim_camera_node servosila_engineer_grasp_ros ${catkin_LIBRARIES})
add_executable(grasp_estimator_node src/nodes/grasp_estimator_node.cpp)
set_target_properties(grasp_estimator_node PROPERTIES OUTPUT_NAME grasp_estimator)
target_link_libraries(grasp_estimator_node servosila_engineer_grasp_ros ${catkin_LIBRARIES})

add_executable(grasp_demo_node src/nodes/grasp_demo_node.cpp)
set_target_properties(grasp_demo_node PROPERTIES OUTPUT_NAME grasp_demo)
add_dependencies(grasp_demo_node ${PROJECT_NAME}_generate_messages_cpp)
target_link_libraries(grasp_demo_node servosila_engineer_grasp ${catkin_LIBRARIES})

add_executable(camera_node src/nodes/camera_node.cpp)
target_link_libraries(camera_node servosila_engineer_ros ${catkin_LIBRARIES})

add_executable(video_streamer_node src/nodes/video_streamer_node.cpp)
set_target_properties(video_streamer_node PROPERTIES OUTPUT_NAME video_streamer)
target_link_libraries(video_streamer_node servosila_engineer_ros ${catkin_LIBRARIES})
add_executable(stream_client_node src/nodes/stream_client_node.cpp)
set_target_properties(stream_client_node PROPERTIES OUTPUT_NAME stream_client)
target_link_libraries(stream_client_node servosila_engineer_ros ${catkin_LIBRARIES})

# ROS-free: the V4L2 test machine's frame producer.
add_executable(v4l2_test_producer src/nodes/v4l2_test_producer_main.cpp)
target_link_libraries(v4l2_test_producer servosila_engineer_camera)

# ROS-free: links the core only.
add_executable(mock_robot src/nodes/mock_robot_main.cpp)
target_link_libraries(mock_robot servosila_engineer_core)

# The operator's GUI: widgets and the driving logic ROS-free (servosila_engineer_gui,
# tested headless), the ROS side (RosLink) only in the teleop_gui executable.
# (The Qt headers are listed for AUTOMOC: they live under include/, apart from their sources.)
set(SERVOSILA_GUI_HEADERS include/servosila_engineer/gui)
add_library(servosila_engineer_gui STATIC
  src/gui/arm_input.cpp
  src/gui/camera_view.cpp ${SERVOSILA_GUI_HEADERS}/camera_view.h
  src/gui/drive_input.cpp
  src/gui/estop_station.cpp
  src/gui/frame_image.cpp
  src/gui/gamepad_feed.cpp ${SERVOSILA_GUI_HEADERS}/gamepad_feed.h
  src/gui/joystick_widget.cpp ${SERVOSILA_GUI_HEADERS}/joystick_widget.h
  src/gui/link_topics.cpp
  src/gui/main_window.cpp ${SERVOSILA_GUI_HEADERS}/main_window.h
  src/gui/rectifier.cpp
  src/gui/rtsp_feed.cpp ${SERVOSILA_GUI_HEADERS}/rtsp_feed.h
)
set_target_properties(servosila_engineer_gui PROPERTIES AUTOMOC ON POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_gui PRIVATE ${SERVOSILA_WARNINGS})
# The views fed over RTSP use the streaming core (ROS-free); the views' rectification
# OpenCV's calib3d.
target_link_libraries(servosila_engineer_gui Qt5::Widgets servosila_engineer_image servosila_engineer_stream
  servosila_engineer_core opencv_core opencv_imgproc opencv_calib3d)
add_library(servosila_engineer_gui_ros STATIC src/gui/ros_link.cpp ${SERVOSILA_GUI_HEADERS}/ros_link.h)
set_target_properties(servosila_engineer_gui_ros PROPERTIES AUTOMOC ON POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_gui_ros PRIVATE ${SERVOSILA_WARNINGS})
add_dependencies(servosila_engineer_gui_ros ${PROJECT_NAME}_generate_messages_cpp)
# (servosila_engineer_ros: scaledCameraInfo, which the rostest checks the GUI's scaling against)
target_link_libraries(servosila_engineer_gui_ros servosila_engineer_gui servosila_engineer_core servosila_engineer_ros
  ${catkin_LIBRARIES})
add_executable(teleop_gui src/gui/teleop_gui_main.cpp)
set_target_properties(teleop_gui PROPERTIES AUTOMOC ON)
target_compile_options(teleop_gui PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(teleop_gui servosila_engineer_gui_ros ${catkin_LIBRARIES})

# ROS-free: the grasp experiment's command-line tool, and its benchmark (bench/grasp).
add_library(servosila_engineer_grasp_plots STATIC src/tools/grasp_plots.cpp)
set_target_properties(servosila_engineer_grasp_plots PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_grasp_plots PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(servosila_engineer_grasp_plots SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_include_directories(servosila_engineer_grasp_plots INTERFACE src/tools)
target_link_libraries(servosila_engineer_grasp_plots ${OpenCV_LIBRARIES})
add_executable(grasp_sim src/tools/grasp_sim_main.cpp)
target_compile_options(grasp_sim PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(grasp_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(grasp_sim servosila_engineer_grasp_native servosila_engineer_grasp_plots ${OpenCV_LIBRARIES})
add_executable(grasp_bench bench/grasp_bench.cpp)
target_compile_options(grasp_bench PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(grasp_bench servosila_engineer_grasp_native servosila_engineer_grasp_plots)

# Benchmark (bench/run): plays the robot and measures the bridge.

# The camera benchmark's OpenCV baseline (bench/camera_bench).
add_executable(opencv_camera_baseline bench/opencv_camera_baseline.cpp)
target_compile_options(opencv_camera_baseline PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(opencv_camera_baseline SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(opencv_camera_baseline servosila_engineer_camera ${OpenCV_LIBRARIES} ${catkin_LIBRARIES})

# The camera benchmark's floor: a roscpp process that does nothing.
add_executable(roscpp_idle bench/roscpp_idle.cpp)
target_compile_options(roscpp_idle PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(roscpp_idle ${catkin_LIBRARIES})

# The zoom camera's loss study (bench/zoom_loss_study): a bare dequeue loop and a stall probe.
add_executable(v4l2_gap_probe bench/v4l2_gap_probe.cpp)
target_compile_options(v4l2_gap_probe PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(v4l2_gap_probe servosila_engineer_camera)

# The link test's operator side (test/link/run_link_test): cmd_vel from roscpp, video frame numbers.
add_executable(link_probe test/link/link_probe.cpp)
target_compile_options(link_probe PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(link_probe servosila_engineer_camera ${catkin_LIBRARIES})

add_executable(teleop_bench bench/teleop_bench.cpp)
target_link_libraries(teleop_bench servosila_engineer_core ${catkin_LIBRARIES})

# The streaming benchmark (bench/stream): our RTSP streamer against a bare gst-launch-1.0 pipeline.
add_executable(stream_bench bench/stream_bench.cpp)
target_compile_options(stream_bench PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(stream_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(stream_bench servosila_engineer_stream opencv_core opencv_imgproc opencv_imgcodecs)
install(TARGETS stream_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

foreach(t camera_node gamepad_teleop_node video_streamer_node stream_client_node grasp_demo_node grasp_estimator_node mock_robot sim_camera_node square_drive_node teleop_bench teleop_bridge_node
    v4l2_test_producer)
  target_compile_options(${t} PRIVATE ${SERVOSILA_WARNINGS})
endforeach()

# --- install --------------------------------------------------------------------------
install(TARGETS servosila_engineer_camera servosila_engineer_core servosila_engineer_image servosila_engineer_grasp servosila_engineer_grasp_native
  servosila_engineer_grasp_ros servosila_engineer_stream
  servosila_engineer_nodelets servosila_engineer_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION}
)
install(TARGETS camera_node video_streamer_node stream_client_node link_probe grasp_bench grasp_demo_node grasp_estimator_node teleop_gui grasp_sim mock_robot opencv_camera_baseline v4l2_gap_probe roscpp_idle sim_camera_node
  gamepad_teleop_node square_drive_node teleop_bench teleop_bridge_node
  v4l2_test_producer
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config launch rviz urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# --- tests ----------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  find_package(roslaunch REQUIRED)
  find_package(rosgraph_msgs REQUIRED)
  find_package(rostest REQUIRED)
  include_directories(SYSTEM ${rosgraph_msgs_INCLUDE_DIRS})
  include_directories(test/include)

  # Tier 1: ROS-free gtests, no roscore.
  catkin_add_gtest(protocol_test test/unit/protocol_test.cpp)
  target_compile_definitions(protocol_test PRIVATE SERVOSILA_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/test/data")
  target_link_libraries(protocol_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(si_conversion_test test/unit/si_conversion_test.cpp)
  target_link_libraries(si_conversion_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(drive_controller_test test/unit/drive_controller_test.cpp)
  target_link_libraries(drive_controller_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(arm_controller_test test/unit/arm_controller_test.cpp)
  target_link_libraries(arm_controller_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(safety_test test/unit/safety_test.cpp)
  target_link_libraries(safety_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(robot_state_test test/unit/robot_state_test.cpp)
  target_link_libraries(robot_state_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(gamepad_test test/unit/gamepad_test.cpp)
  target_link_libraries(gamepad_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(udp_mock_robot_test test/unit/udp_mock_robot_test.cpp)
  target_link_libraries(udp_mock_robot_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(camera_adapter_test test/unit/camera_adapter_test.cpp)
  target_link_libraries(camera_adapter_test servosila_engineer_ros ${catkin_LIBRARIES} ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(calibration_test test/unit/calibration_test.cpp)
  target_link_libraries(calibration_test servosila_engineer_camera ${GTEST_MAIN_LIBRARIES})
  catkin_add_gtest(camera_info_scaling_test test/unit/camera_info_scaling_test.cpp)
  target_link_libraries(camera_info_scaling_test servosila_engineer_ros ${OpenCV_LIBRARIES} ${catkin_LIBRARIES}
    ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(grasp_vision_test test/unit/grasp_vision_test.cpp)
  target_link_libraries(grasp_vision_test servosila_engineer_grasp_native ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(grasp_learning_test test/unit/grasp_learning_test.cpp)
  target_link_libraries(grasp_learning_test servosila_engineer_grasp_native ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(grasp_scene_test test/unit/grasp_scene_test.cpp)
  target_link_libraries(grasp_scene_test servosila_engineer_grasp_native ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(drive_input_test test/unit/drive_input_test.cpp)
  target_link_libraries(drive_input_test servosila_engineer_gui ${GTEST_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
  # The GUI's widgets, headless (Qt's offscreen platform), driven by QTest.
  catkin_add_gtest(teleop_gui_test test/unit/teleop_gui_test.cpp)
  target_link_libraries(teleop_gui_test servosila_engineer_gui Qt5::Test ${GTEST_LIBRARIES})

  catkin_add_gtest(stream_test test/unit/stream_test.cpp)
  target_link_libraries(stream_test servosila_engineer_stream ${GTEST_MAIN_LIBRARIES})

  catkin_add_gtest(camera_test test/unit/camera_test.cpp)
  target_link_libraries(camera_test servosila_engineer_camera ${GTEST_MAIN_LIBRARIES})

  # Tier 3: on real V4L2 devices, run inside scripts/v4l2-guest (skips elsewhere).
  catkin_add_executable_with_gtest(v4l2_capture_test test/v4l2/v4l2_capture_test.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(v4l2_capture_test servosila_engineer_camera ${GTEST_MAIN_LIBRARIES})
  add_dependencies(tests v4l2_capture_test)
  # The camera rostests (test/v4l2/camera_*.test), run by scripts/test in the guest.
  catkin_add_executable_with_gtest(camera_rostest test/v4l2/camera_rostest.cpp EXCLUDE_FROM_ALL)
  target_compile_definitions(camera_rostest PRIVATE SERVOSILA_PRODUCER_EXE="$<TARGET_FILE:v4l2_test_producer>")
  target_link_libraries(camera_rostest servosila_engineer_camera ${catkin_LIBRARIES})
  add_dependencies(camera_rostest camera_node servosila_engineer_nodelets v4l2_test_producer)
  add_dependencies(tests camera_rostest)

  catkin_add_executable_with_gtest(cameras_four_rostest test/v4l2/cameras_four_rostest.cpp EXCLUDE_FROM_ALL)
  target_compile_definitions(cameras_four_rostest PRIVATE SERVOSILA_PRODUCER_EXE="$<TARGET_FILE:v4l2_test_producer>")
  target_link_libraries(cameras_four_rostest servosila_engineer_camera ${catkin_LIBRARIES})
  add_dependencies(cameras_four_rostest servosila_engineer_nodelets v4l2_test_producer)
  add_dependencies(tests cameras_four_rostest)

  catkin_add_executable_with_gtest(camera_vivid_rostest test/v4l2/camera_vivid_rostest.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(camera_vivid_rostest servosila_engineer_camera ${catkin_LIBRARIES})
  add_dependencies(camera_vivid_rostest camera_node servosila_engineer_nodelets)
  add_dependencies(tests camera_vivid_rostest)

  # The game pad on a uinput device: the reader alone, and gamepad_teleop end to end.
  catkin_add_executable_with_gtest(evdev_gamepad_test test/v4l2/evdev_gamepad_test.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(evdev_gamepad_test servosila_engineer_core ${GTEST_MAIN_LIBRARIES})
  add_dependencies(tests evdev_gamepad_test)
  catkin_add_executable_with_gtest(gamepad_rostest test/v4l2/gamepad_rostest.cpp EXCLUDE_FROM_ALL)
  add_dependencies(gamepad_rostest gamepad_teleop_node teleop_bridge_node mock_robot
    ${PROJECT_NAME}_generate_messages_cpp)
  target_link_libraries(gamepad_rostest ${catkin_LIBRARIES})
  add_dependencies(tests gamepad_rostest)
  catkin_add_executable_with_gtest(gamepad_feed_test test/v4l2/gamepad_feed_test.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(gamepad_feed_test servosila_engineer_gui Qt5::Test ${GTEST_LIBRARIES})
  add_dependencies(tests gamepad_feed_test)

  foreach(t evdev_gamepad_test gamepad_feed_test gamepad_rostest stream_test camera_adapter_test camera_info_scaling_test camera_rostest drive_input_test teleop_gui_test grasp_learning_test grasp_scene_test grasp_vision_test camera_test camera_vivid_rostest cameras_four_rostest arm_controller_test safety_test robot_state_test gamepad_test drive_controller_test protocol_test si_conversion_test udp_mock_robot_test
      v4l2_capture_test)
    target_compile_options(${t} PRIVATE ${SERVOSILA_WARNINGS})
  endforeach()

  # Tier 2: rostests over real UDP on loopback, the bridge as node and as nodelet.
  add_rostest_gtest(teleop_bridge_rostest test/integration/teleop_bridge_node.test
    test/integration/teleop_bridge_test.cpp)
  target_compile_options(teleop_bridge_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(teleop_bridge_rostest PRIVATE
    SERVOSILA_BRIDGE_EXE="$<TARGET_FILE:teleop_bridge_node>")
  add_dependencies(teleop_bridge_rostest teleop_bridge_node mock_robot servosila_engineer_nodelets
    ${PROJECT_NAME}_generate_messages_cpp)
  target_link_libraries(teleop_bridge_rostest servosila_engineer_core ${catkin_LIBRARIES})
  add_rostest(test/integration/teleop_bridge_nodelet.test DEPENDENCIES teleop_bridge_rostest)
  add_rostest(test/integration/teleop_bridge_shutdown_node.test DEPENDENCIES teleop_bridge_rostest)
  add_rostest(test/integration/teleop_bridge_shutdown_nodelet.test DEPENDENCIES teleop_bridge_rostest)

  # The hazard table (docs/safety.md): the bridge's stop rules on mock_robot's motors.
  add_rostest_gtest(safety_rostest test/integration/safety_node.test test/integration/safety_rostest.cpp)
  target_compile_options(safety_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(safety_rostest PRIVATE SERVOSILA_BRIDGE_EXE="$<TARGET_FILE:teleop_bridge_node>"
    SERVOSILA_MOCK_EXE="$<TARGET_FILE:mock_robot>")
  add_dependencies(safety_rostest teleop_bridge_node mock_robot servosila_engineer_nodelets
    ${PROJECT_NAME}_generate_messages_cpp)
  target_link_libraries(safety_rostest ${catkin_LIBRARIES})
  add_rostest(test/integration/safety_nodelet.test DEPENDENCIES safety_rostest)

  # The grasp pipeline (launch/grasp_sim.launch) as nodes and as nodelets.
  add_rostest_gtest(grasp_sim_rostest test/integration/grasp_sim_node.test test/integration/grasp_sim_test.cpp)
  target_compile_options(grasp_sim_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(grasp_sim_rostest PRIVATE SERVOSILA_ESTIMATOR_EXE="$<TARGET_FILE:grasp_estimator_node>"
    SERVOSILA_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(grasp_sim_rostest grasp_estimator_node sim_camera_node servosila_engineer_nodelets
    ${PROJECT_NAME}_generate_messages_cpp)
  target_link_libraries(grasp_sim_rostest servosila_engineer_grasp ${catkin_LIBRARIES})
  add_rostest(test/integration/grasp_sim_nodelet.test DEPENDENCIES grasp_sim_rostest)

  # Camera -> video_streamer -> RTSP -> stream_client, as nodelets and as nodes.
  add_rostest_gtest(video_stream_rostest test/integration/video_stream_nodelet.test
    test/integration/video_stream_test.cpp)
  target_compile_options(video_stream_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(video_stream_rostest PRIVATE SERVOSILA_STREAMER_EXE="$<TARGET_FILE:video_streamer_node>")
  add_dependencies(video_stream_rostest video_streamer_node stream_client_node camera_node servosila_engineer_nodelets)
  target_link_libraries(video_stream_rostest ${catkin_LIBRARIES})
  add_rostest(test/integration/video_stream_node.test DEPENDENCIES video_stream_rostest)

  # Every encoding the camera driver publishes, through stock cv_bridge (replayed frames).
  add_rostest_gtest(camera_encodings_rostest test/integration/camera_encodings.test
    test/integration/camera_encodings_rostest.cpp)
  target_compile_options(camera_encodings_rostest PRIVATE ${SERVOSILA_WARNINGS})
  add_dependencies(camera_encodings_rostest servosila_engineer_nodelets)
  target_link_libraries(camera_encodings_rostest servosila_engineer_image ${catkin_LIBRARIES})

  # The camera's calibration: set_camera_info, the saved file, a restart, bad files.
  add_rostest_gtest(camera_calibration_rostest test/integration/camera_calibration.test
    test/integration/camera_calibration_rostest.cpp)
  target_compile_options(camera_calibration_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(camera_calibration_rostest PRIVATE SERVOSILA_CAMERA_EXE="$<TARGET_FILE:camera_node>")
  add_dependencies(camera_calibration_rostest camera_node)
  target_include_directories(camera_calibration_rostest SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(camera_calibration_rostest servosila_engineer_camera opencv_imgproc opencv_core ${catkin_LIBRARIES})

  # The rendered rig through the drivers: camera_calibration's calibrator committing to them.
  add_rostest(test/integration/rig_calibration.test DEPENDENCIES rig_render servosila_engineer_nodelets)

  # The GUI's ROS side against the real bridge and mock robot (offscreen Qt).
  add_rostest_gtest(teleop_gui_rostest test/integration/teleop_gui.test test/integration/teleop_gui_rostest.cpp)
  target_compile_options(teleop_gui_rostest PRIVATE ${SERVOSILA_WARNINGS})
  add_dependencies(teleop_gui_rostest teleop_bridge_node mock_robot teleop_gui)
  target_compile_definitions(teleop_gui_rostest PRIVATE SERVOSILA_GUI_EXE="$<TARGET_FILE:teleop_gui>")
  target_link_libraries(teleop_gui_rostest servosila_engineer_gui_ros Qt5::Test ${catkin_LIBRARIES})

  roslaunch_add_file_check(launch USE_TEST_DEPENDENCIES)
endif()

# Issue 22, the grasp on the arm: the kinematics (ROS-free) and its benchmark, the
# robot's view of the grasp scene, and grasp_executor.
include(cmake/kinematics.cmake)
include(cmake/grasp_robot.cmake)
include(cmake/grasp_executor.cmake)
# Issue 23 (the house, round 3): the operator side's stream checks, the hostile-image
# test over every sensor_msgs/Image consumer.
include(cmake/stream_client.cmake OPTIONAL)
include(cmake/hostile_images.cmake OPTIONAL)
