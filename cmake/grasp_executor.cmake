# grasp_executor (issue 22): the staged joint moves and the grasp plan (ROS-free, on
# the kinematics), the ROS adapter as a node and a nodelet, and their tests.
add_library(servosila_engineer_grasp_motion STATIC
  src/kinematics/grasp_plan.cpp
  src/kinematics/joint_motion.cpp
  src/kinematics/path_check.cpp
)
set_target_properties(servosila_engineer_grasp_motion PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_grasp_motion PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_grasp_motion PUBLIC servosila_engineer_kinematics)
install(TARGETS servosila_engineer_grasp_motion ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

add_library(servosila_engineer_grasp_executor STATIC src/ros/grasp_executor.cpp)
set_target_properties(servosila_engineer_grasp_executor PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_grasp_executor PRIVATE ${SERVOSILA_WARNINGS})
add_dependencies(servosila_engineer_grasp_executor ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
target_link_libraries(servosila_engineer_grasp_executor PUBLIC servosila_engineer_grasp_motion ${catkin_LIBRARIES})
install(TARGETS servosila_engineer_grasp_executor ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

target_sources(servosila_engineer_nodelets PRIVATE src/ros/grasp_executor_nodelet.cpp)
target_link_libraries(servosila_engineer_nodelets servosila_engineer_grasp_executor)

add_executable(grasp_executor_node src/nodes/grasp_executor_node.cpp)
set_target_properties(grasp_executor_node PROPERTIES OUTPUT_NAME grasp_executor)
target_compile_options(grasp_executor_node PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(grasp_executor_node servosila_engineer_grasp_executor ${catkin_LIBRARIES})
install(TARGETS grasp_executor_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(joint_motion_test test/unit/joint_motion_test.cpp)
  target_compile_options(joint_motion_test PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(joint_motion_test PRIVATE SERVOSILA_URDF="${PROJECT_SOURCE_DIR}/urdf/servosila_engineer.urdf")
  target_link_libraries(joint_motion_test servosila_engineer_grasp_motion ${GTEST_MAIN_LIBRARIES})
endif()

if(CATKIN_ENABLE_TESTING)
  # grasp_executor moving mock_robot's arm through the bridge, judged on the mock's motors.
  add_rostest_gtest(grasp_executor_rostest test/integration/grasp_executor.test
    test/integration/grasp_executor_rostest.cpp)
  target_compile_options(grasp_executor_rostest PRIVATE ${SERVOSILA_WARNINGS})
  add_dependencies(grasp_executor_rostest grasp_executor_node grasp_estimator_node teleop_bridge_node mock_robot)
  target_include_directories(grasp_executor_rostest PRIVATE test/include)
  target_compile_definitions(grasp_executor_rostest PRIVATE SERVOSILA_EXECUTOR_EXE="$<TARGET_FILE:grasp_executor_node>"
    SERVOSILA_ESTIMATOR_EXE="$<TARGET_FILE:grasp_estimator_node>" SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(grasp_executor_rostest ${orocos_kdl_LIBRARIES} ${catkin_LIBRARIES})
endif()

if(CATKIN_ENABLE_TESTING)
  # The same at the robot's default 1 Hz telemetry (two grasps).
  add_rostest(test/integration/grasp_executor_1hz.test DEPENDENCIES grasp_executor_rostest)
endif()

if(CATKIN_ENABLE_TESTING)
  # End to end (launch/grasp_robot.launch): the robot's view rendered, predicted, grasped.
  add_rostest_gtest(grasp_robot_rostest test/integration/grasp_robot.test test/integration/grasp_robot_rostest.cpp)
  target_compile_options(grasp_robot_rostest PRIVATE ${SERVOSILA_WARNINGS})
  target_include_directories(grasp_robot_rostest PRIVATE test/include)
  add_dependencies(grasp_robot_rostest grasp_executor_node teleop_bridge_node mock_robot servosila_engineer_nodelets)
  target_link_libraries(grasp_robot_rostest servosila_engineer_kinematics ${orocos_kdl_LIBRARIES} ${catkin_LIBRARIES})
endif()
