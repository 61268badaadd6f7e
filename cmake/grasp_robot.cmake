# Issue 22: the grasp network for the robot's own front camera (docs/grasp.md, "the
# robot's view"). ROS-free.
#  - src/grasp/robot_view.cpp (the view's data, YAML, ground truth and renderer) goes
#    into both grasp libraries, so the ROS side can read a robot-view model;
#  - servosila_engineer_kinematics_native: the kinematics' sources built again with
#    the native flags, as servosila_engineer_grasp_native is of the grasp library.
#    grasp_sim and the grasp gtests are -march=native, and Eigen's alignment must be
#    the same in every object of a binary (a mix crashes);
#  - servosila_engineer_grasp_robot: the camera pose from the URDF at the observation
#    posture and the reachability of the ground-truth grasps (ArmChain, ArmIk).
foreach(lib servosila_engineer_grasp servosila_engineer_grasp_native)
  target_sources(${lib} PRIVATE src/grasp/robot_view.cpp)
endforeach()

get_target_property(SERVOSILA_KINEMATICS_SOURCES servosila_engineer_kinematics SOURCES)
get_target_property(SERVOSILA_KINEMATICS_LINKS servosila_engineer_kinematics LINK_LIBRARIES)
add_library(servosila_engineer_kinematics_native STATIC ${SERVOSILA_KINEMATICS_SOURCES})
set_target_properties(servosila_engineer_kinematics_native PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_kinematics_native PRIVATE ${SERVOSILA_WARNINGS})
target_include_directories(servosila_engineer_kinematics_native SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(servosila_engineer_kinematics_native PUBLIC ${SERVOSILA_KINEMATICS_LINKS})
if(SERVOSILA_NATIVE AND SERVOSILA_HAVE_MARCH_NATIVE)
  target_compile_options(servosila_engineer_kinematics_native PUBLIC ${SERVOSILA_NATIVE_FLAGS})
endif()

add_library(servosila_engineer_grasp_robot STATIC src/grasp/robot_kinematics.cpp)
set_target_properties(servosila_engineer_grasp_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(servosila_engineer_grasp_robot PRIVATE ${SERVOSILA_WARNINGS})
target_link_libraries(servosila_engineer_grasp_robot PUBLIC servosila_engineer_grasp_native
  servosila_engineer_kinematics_native)

# grasp_sim's robot-view commands; the default --urdf is the package's own.
target_link_libraries(grasp_sim servosila_engineer_grasp_robot)
target_compile_definitions(grasp_sim PRIVATE SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(grasp_robot_test test/unit/grasp_robot_test.cpp)
  target_compile_options(grasp_robot_test PRIVATE ${SERVOSILA_WARNINGS})
  target_compile_definitions(grasp_robot_test PRIVATE
    SERVOSILA_ARM_URDF="${PROJECT_SOURCE_DIR}/urdf/servosila_engineer.urdf"
    SERVOSILA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(grasp_robot_test servosila_engineer_grasp_robot ${GTEST_MAIN_LIBRARIES})
endif()
