cmake_minimum_required(VERSION 3.10)
project(kinect_mapping)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# RelWithDebInfo defaults to -O2; registration inner loops gain from -O3 and are still debuggable.
string(REPLACE "-O2" "-O3" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

option(KINECT_MAPPING_WITH_OPEN3D "Build the benchmarks against Open3D when it is found" ON)

set(CATKIN_DEPS
  roscpp nodelet pluginlib pcl_ros pcl_conversions sensor_msgs geometry_msgs nav_msgs std_msgs
  std_srvs tf2 tf2_ros tf2_eigen rosbag message_filters)
find_package(catkin REQUIRED COMPONENTS ${CATKIN_DEPS} message_generation)
find_package(PCL 1.10 REQUIRED COMPONENTS common io filters features keypoints registration search
  kdtree sample_consensus)
find_package(Eigen3 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(PNG REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 libopenni2)

add_message_files(FILES Features.msg RegistrationStatus.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES kinect_mapping_core
  CATKIN_DEPENDS ${CATKIN_DEPS} message_runtime
  DEPENDS PCL EIGEN3)

# The ROS-free core: PCL, Eigen and OpenMP only.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
add_library(kinect_mapping_core ${CORE_SOURCES})
target_include_directories(kinect_mapping_core PUBLIC include ${EIGEN3_INCLUDE_DIRS})
target_include_directories(kinect_mapping_core SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(kinect_mapping_core PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(kinect_mapping_core PUBLIC ${PCL_LIBRARIES} OpenMP::OpenMP_CXX PNG::PNG)

include_directories(include ${catkin_INCLUDE_DIRS})

# One plugin library for all nodelets, one class per file.
file(GLOB NODELET_SOURCES CONFIGURE_DEPENDS src/nodelets/*.cpp)
if(NODELET_SOURCES)
  add_library(kinect_mapping_nodelets ${NODELET_SOURCES})
  target_link_libraries(kinect_mapping_nodelets kinect_mapping_core ${catkin_LIBRARIES})
  add_dependencies(kinect_mapping_nodelets ${PROJECT_NAME}_generate_messages_cpp)
  install(TARGETS kinect_mapping_nodelets LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
endif()

# Tools: one executable per file in src/tools/, named after the file.
set(OPEN3D_TOOLS bench_registration bench_fbr)
if(KINECT_MAPPING_WITH_OPEN3D)
  find_package(Open3D QUIET)
endif()
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS src/tools/*.cpp)
foreach(tool_source ${TOOL_SOURCES})
  get_filename_component(tool ${tool_source} NAME_WE)
  add_executable(${tool} ${tool_source})
  list(APPEND TOOL_TARGETS ${tool})
  target_link_libraries(${tool} kinect_mapping_core ${catkin_LIBRARIES})
  add_dependencies(${tool} ${PROJECT_NAME}_generate_messages_cpp)
  if(tool IN_LIST OPEN3D_TOOLS AND Open3D_FOUND)
    target_link_libraries(${tool} Open3D::Open3D)
    target_compile_definitions(${tool} PRIVATE KINECT_MAPPING_HAVE_OPEN3D)
  endif()
  install(TARGETS ${tool} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endforeach()

# map_bag and register_pair read --config FILE.yaml (src/tools/yaml_parameters.h).
target_link_libraries(map_bag yaml-cpp)
target_link_libraries(register_pair yaml-cpp)

install(TARGETS kinect_mapping_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch config rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Real captures live beside the checkout, never inside it.
  # The package folder may be a folder of links to the checkout (scripts/build.sh): find the
  # checkout through one of its files.
  get_filename_component(PACKAGE_XML_REALPATH ${PROJECT_SOURCE_DIR}/package.xml REALPATH)
  get_filename_component(SOURCE_REALPATH ${PACKAGE_XML_REALPATH} DIRECTORY)
  set(KINECT_MAPPING_DATA_DIR "${SOURCE_REALPATH}/../shared/data" CACHE PATH "Real sensor data for tests")
  get_filename_component(KINECT_MAPPING_DATA_DIR ${KINECT_MAPPING_DATA_DIR} ABSOLUTE)

  # One gtest binary per file, so a test of one algorithm rebuilds alone.
  file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS test/core/test_*.cpp)
  foreach(test_source ${CORE_TEST_SOURCES})
    get_filename_component(test_name ${test_source} NAME_WE)
    catkin_add_gtest(${test_name} ${test_source})
    target_link_libraries(${test_name} kinect_mapping_core)
    target_compile_definitions(${test_name} PRIVATE KINECT_MAPPING_DATA_DIR="${KINECT_MAPPING_DATA_DIR}")
  endforeach()

  find_package(rostest REQUIRED)
  file(GLOB ROSTEST_SOURCES CONFIGURE_DEPENDS test/rostest/*.cpp)
  foreach(test_source ${ROSTEST_SOURCES})
    get_filename_component(test_name ${test_source} NAME_WE)
    add_rostest_gtest(${test_name} test/rostest/${test_name}.test ${test_source})
    target_link_libraries(${test_name} kinect_mapping_core ${catkin_LIBRARIES})
    add_dependencies(${test_name} ${PROJECT_NAME}_generate_messages_cpp)
    target_compile_definitions(${test_name} PRIVATE KINECT_MAPPING_DATA_DIR="${KINECT_MAPPING_DATA_DIR}")
    # Rostests start the nodelets and run the tools.
    add_dependencies(${test_name} kinect_mapping_nodelets ${TOOL_TARGETS})
  endforeach()
endif()
