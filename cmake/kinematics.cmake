# The arm's kinematics (issue 22), ROS-free: the chain base_link -> gripper_tool_frame (or
# any tip below the neck, such as a camera's optical frame) read from the URDF with urdf
# and kdl_parser, our own forward kinematics and the analytic 4-DOF inverse (position +
# approach pitch) within the joint limits. No ROS runtime: urdf::Model::initString and
# kdl_parser::treeFromUrdfModel only parse. ik_bench compares the inverse with KDL's
# ChainIkSolverPos_NR_JL and ChainIkSolverPos_LMA.
# Issue 30: the collision model (URDF <collision> geometry, config/workspace.yaml) and
# its primitives' distances live here too: the planner and the bridge share them.
add_library(servosila_engineer_kinematics STATIC src/kinematics/arm_kinematics.cpp src/kinematics/collision.cpp
  src/kinematics/collision_model.cpp src/kinematics/collision_guard.cpp)
set_target_properties(servosila_engineer_kinematics PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_kinematics PRIVATE ${SERVOSILA_WARNINGS})
# orocos_kdl_INCLUDE_DIRS is /usr/include and Eigen's, which every target has already: PRIVATE
# (catkin_lint --strict refuses an external PUBLIC include path).
target_include_directories(servosila_engineer_kinematics SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(servosila_engineer_kinematics PUBLIC ${orocos_kdl_LIBRARIES} ${kdl_parser_LIBRARIES}
  ${urdf_LIBRARIES} ${YAML_CPP_LIBRARIES})

add_executable(ik_bench bench/ik_bench.cpp)
target_compile_options(ik_bench PRIVATE ${SERVOSILA_WARNINGS})
# The default --urdf: the package's own (an installed ik_bench needs --urdf where there is no source tree).
target_compile_definitions(ik_bench PRIVATE SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ik_bench servosila_engineer_kinematics)
install(TARGETS ik_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(arm_kinematics_test test/unit/arm_kinematics_test.cpp)
  target_compile_options(arm_kinematics_test PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(arm_kinematics_test PRIVATE
    SERVOSILA_ARM_URDF="${PROJECT_SOURCE_DIR}/urdf/servosila_engineer.urdf")
  target_link_libraries(arm_kinematics_test servosila_engineer_kinematics Threads::Threads ${GTEST_MAIN_LIBRARIES})
  catkin_add_gtest(collision_test test/unit/collision_test.cpp)
  target_compile_options(collision_test PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(collision_test PRIVATE SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(collision_test PRIVATE test/include)
  target_link_libraries(collision_test servosila_engineer_kinematics Threads::Threads ${GTEST_MAIN_LIBRARIES})
  catkin_add_gtest(collision_guard_test test/unit/collision_guard_test.cpp)
  target_compile_options(collision_guard_test PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(collision_guard_test PRIVATE SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(collision_guard_test PRIVATE test/include)
  target_link_libraries(collision_guard_test servosila_engineer_kinematics servosila_engineer_core Threads::Threads
    ${GTEST_MAIN_LIBRARIES})
endif()

# Issue 30: the collision model's speed (docs/collision.md quotes it).
add_executable(collision_bench bench/collision_bench.cpp)
target_compile_options(collision_bench PRIVATE ${SERVOSILA_WARNINGS})
target_compile_definitions(collision_bench PRIVATE SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(collision_bench servosila_engineer_kinematics servosila_engineer_core)
install(TARGETS collision_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
