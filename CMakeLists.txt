cmake_minimum_required(VERSION 3.10)
project(kinect_mapping)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# RelWithDebInfo defaults to -O2 -g. Registration's inner loops gain from -O3. Line tables (-g1)
# give backtraces, perf and gdb their file:line; full debug info (-g) is a third of the compile
# time of this code's PCL templates (icp.cpp 25 s with -g, 16 s with -g1), and -O3 optimizes
# most local variables out anyway. A flags value of one's own is kept:
# -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O3 -g -DNDEBUG" for full debug info.
if(CMAKE_CXX_FLAGS_RELWITHDEBINFO STREQUAL "-O2 -g -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g1 -DNDEBUG")
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

option(KINECT_MAPPING_WITH_OPEN3D "Build the benchmarks against Open3D when it is found" ON)
# scripts/check_asan.sh builds with it (in build/asan) and runs the gtests and a nodelet rostest.
option(KINECT_MAPPING_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(KINECT_MAPPING_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Eigen takes glibc's malloc as 16-byte aligned unless it sees ASan, then aligns by hand (malloc
  # plus an offset). PCL's prebuilt libraries do not see ASan: a buffer allocated on one side and
  # freed on the other (a cloud's points) would be freed wrongly. ASan's malloc is 16-byte aligned
  # too (the libraries' code in the same process relies on it): tell Eigen so here as well.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
# gold links binaries this heavy in debug info (PCL, Open3D, ROS) many times faster than the
# default linker: 1.5 s instead of 25 s for bench_fbr, 0.8 s instead of 2.1 s for a test.
option(KINECT_MAPPING_WITH_GOLD "Link with gold where the compiler takes -fuse-ld=gold" ON)
if(KINECT_MAPPING_WITH_GOLD AND NOT CMAKE_VERSION VERSION_LESS 3.18)
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=gold KINECT_MAPPING_HAVE_GOLD)
  if(KINECT_MAPPING_HAVE_GOLD)
    add_link_options(-fuse-ld=gold)
  endif()
endif()
# compile_commands.json for clang-tidy (scripts/tidy.sh).
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(CATKIN_DEPS
  roscpp nodelet pluginlib pcl_ros pcl_conversions sensor_msgs geometry_msgs nav_msgs std_msgs
  std_srvs tf2 tf2_ros tf2_eigen tf2_msgs rosbag message_filters diagnostic_msgs diagnostic_updater
  dynamic_reconfigure cv_bridge image_transport)
find_package(catkin REQUIRED COMPONENTS ${CATKIN_DEPS} message_generation)
find_package(PCL 1.10 REQUIRED COMPONENTS common io filters features keypoints registration search surface
  kdtree sample_consensus)
find_package(Eigen3 REQUIRED)
# The pose graph's solver, behind pose_graph.cpp.
find_package(Ceres REQUIRED)
find_package(OpenMP REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs imgproc)
find_package(yaml-cpp REQUIRED)
find_package(PkgConfig REQUIRED)
# The tools read their flags with it (src/tools/command_line.h).
find_package(Boost REQUIRED COMPONENTS program_options)
pkg_check_modules(OPENNI2 libopenni2)

add_message_files(FILES Features.msg RegistrationStatus.msg)
add_service_files(FILES SaveMap.srv SaveTrajectory.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)
# Run-time parameters of the nodelets (dynamic_reconfigure); before catkin_package, as it requires.
generate_dynamic_reconfigure_options(cfg/DepthToCloud.cfg cfg/Downsample.cfg cfg/Odometry.cfg cfg/Features.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES kinect_mapping_core kinect_mapping_sim kinect_mapping_ros
  CATKIN_DEPENDS ${CATKIN_DEPS} message_runtime
  DEPENDS PCL EIGEN3)

# The ROS-free core: PCL, Eigen, OpenMP, and OpenCV behind image_io (its headers stay out of ours).
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS src/core/*.cpp)
add_library(kinect_mapping_core ${CORE_SOURCES})
target_include_directories(kinect_mapping_core PUBLIC include ${EIGEN3_INCLUDE_DIRS})
target_include_directories(kinect_mapping_core SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(kinect_mapping_core PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(kinect_mapping_core PUBLIC ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
target_link_libraries(kinect_mapping_core PRIVATE ${OpenCV_LIBS})
target_link_libraries(kinect_mapping_core PRIVATE Ceres::ceres)
# What nearly every core and simulator file includes through types.h, parsed once per library:
# PCL's point types alone are about 3 s of a typical 4 s file.
set(KINECT_MAPPING_CORE_HEADERS <pcl/point_types.h> <pcl/point_cloud.h> <Eigen/Core> <Eigen/Geometry>
  <Eigen/Eigenvalues> <algorithm> <cmath> <memory> <string> <vector>)
target_precompile_headers(kinect_mapping_core PRIVATE ${KINECT_MAPPING_CORE_HEADERS})

# The simulated Kinect (include/kinect_mapping/sim/, src/sim/): a room, a path through it and a
# sensor model rendering depth and color, for the demo, the benchmarks and the tests. ROS-free.
file(GLOB SIM_SOURCES CONFIGURE_DEPENDS src/sim/*.cpp)
add_library(kinect_mapping_sim ${SIM_SOURCES})
target_link_libraries(kinect_mapping_sim PUBLIC kinect_mapping_core)
target_precompile_headers(kinect_mapping_sim PRIVATE ${KINECT_MAPPING_CORE_HEADERS})

include_directories(include ${catkin_INCLUDE_DIRS})

# One plugin library for all nodelets, one class per file.
file(GLOB NODELET_SOURCES CONFIGURE_DEPENDS src/nodelets/*.cpp)
if(NODELET_SOURCES)
  add_library(kinect_mapping_nodelets ${NODELET_SOURCES})
  target_link_libraries(kinect_mapping_nodelets kinect_mapping_core kinect_mapping_sim ${catkin_LIBRARIES})
  # What every nodelet includes, parsed once (about a third of each file's compile time).
  target_precompile_headers(kinect_mapping_nodelets PRIVATE <ros/ros.h> <nodelet/nodelet.h> <pcl_ros/point_cloud.h>
    <dynamic_reconfigure/server.h> <diagnostic_updater/diagnostic_updater.h> <tf2_ros/transform_broadcaster.h>
    <sensor_msgs/Image.h> <mutex> <string> <vector>)
  add_dependencies(kinect_mapping_nodelets ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)
  install(TARGETS kinect_mapping_nodelets LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
endif()

# The ROS bridge (include/kinect_mapping/ros/, src/ros/): sensor_msgs images and camera_info as
# the core reads them (cv_bridge), and sensor_msgs/CompressedImage to and from Image on OpenCV
# (image_transport's compressed and compressedDepth), for the nodelets, the tools and their tests.
file(GLOB ROS_SOURCES CONFIGURE_DEPENDS src/ros/*.cpp)
add_library(kinect_mapping_ros ${ROS_SOURCES})
target_include_directories(kinect_mapping_ros SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(kinect_mapping_ros PRIVATE ${OpenCV_LIBS} PUBLIC kinect_mapping_core ${catkin_LIBRARIES})
target_link_libraries(kinect_mapping_nodelets kinect_mapping_ros)
install(TARGETS kinect_mapping_ros LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

# ---- Live capture (kinect_mapping/Capture) ----------------------------------------------------
# The ROS-free device layer: modes, calibration files and the factory always; the OpenNI2 backend
# (expected) and the libfreenect backend (optional, for a Kinect v1) when their libraries are found.
pkg_check_modules(FREENECT libfreenect)
find_library(OPENNI2_LIBRARY OpenNI2 HINTS ${OPENNI2_LIBRARY_DIRS})
add_library(kinect_mapping_capture src/capture/capture_device.cpp)
target_include_directories(kinect_mapping_capture PUBLIC include)
target_link_libraries(kinect_mapping_capture PRIVATE yaml-cpp)
if(OPENNI2_FOUND AND OPENNI2_LIBRARY)
  target_sources(kinect_mapping_capture PRIVATE src/capture/openni2_device.cpp)
  target_include_directories(kinect_mapping_capture SYSTEM PRIVATE ${OPENNI2_INCLUDE_DIRS})
  target_link_libraries(kinect_mapping_capture PRIVATE ${OPENNI2_LIBRARY})
  target_compile_definitions(kinect_mapping_capture PRIVATE KINECT_MAPPING_HAVE_OPENNI2)
else()
  message(WARNING "OpenNI2 (libopenni2-dev) not found: kinect_mapping/Capture has no openni2 backend")
endif()
if(FREENECT_FOUND)
  target_sources(kinect_mapping_capture PRIVATE src/capture/freenect_device.cpp)
  target_include_directories(kinect_mapping_capture SYSTEM PRIVATE ${FREENECT_INCLUDE_DIRS})
  target_link_libraries(kinect_mapping_capture PRIVATE ${FREENECT_LINK_LIBRARIES})
  target_compile_definitions(kinect_mapping_capture PRIVATE KINECT_MAPPING_HAVE_FREENECT)
else()
  message(STATUS "libfreenect (libfreenect-dev) not found: kinect_mapping/Capture has no libfreenect backend")
endif()
target_link_libraries(kinect_mapping_nodelets kinect_mapping_capture)
install(TARGETS kinect_mapping_capture LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
# ------------------------------------------------------------------------------------------------

# Tools: one executable per file in src/tools/, named after the file, with the parts in the
# folder of that name (src/tools/map_bag.cpp and src/tools/map_bag/*.cpp make map_bag).
set(OPEN3D_TOOLS bench_registration bench_fbr bench_accuracy)
if(KINECT_MAPPING_WITH_OPEN3D)
  find_package(Open3D QUIET)
endif()
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS src/tools/*.cpp)
# What most tools include, precompiled once for all of them.
add_library(kinect_mapping_tool_headers OBJECT cmake/precompiled_headers.cpp)
target_link_libraries(kinect_mapping_tool_headers kinect_mapping_ros ${catkin_LIBRARIES} Boost::program_options)
target_precompile_headers(kinect_mapping_tool_headers PRIVATE <ros/ros.h> <rosbag/bag.h> <rosbag/view.h>
  <tf2_eigen/tf2_eigen.h> <tf2_msgs/TFMessage.h> <sensor_msgs/Image.h> <pcl/point_types.h> <pcl/point_cloud.h>
  <pcl/io/pcd_io.h> <Eigen/Geometry> <boost/program_options.hpp> <algorithm> <fstream> <map> <sstream> <string>
  <vector>)
foreach(tool_source ${TOOL_SOURCES})
  get_filename_component(tool ${tool_source} NAME_WE)
  file(GLOB tool_parts CONFIGURE_DEPENDS src/tools/${tool}/*.cpp)
  add_executable(${tool} ${tool_source} ${tool_parts})
  target_link_libraries(${tool} kinect_mapping_ros kinect_mapping_sim ${catkin_LIBRARIES} Boost::program_options)
  add_dependencies(${tool} ${PROJECT_NAME}_generate_messages_cpp)
  if(tool IN_LIST OPEN3D_TOOLS AND Open3D_FOUND)
    target_link_libraries(${tool} Open3D::Open3D)
    target_compile_definitions(${tool} PRIVATE KINECT_MAPPING_HAVE_OPEN3D)
  else()
    # Not for Open3D's: it sets _GLIBCXX_USE_CXX11_ABI, which the header was compiled without.
    target_precompile_headers(${tool} REUSE_FROM kinect_mapping_tool_headers)
  endif()
  if(tool MATCHES "^bench_")
    # The benchmarks are for `make bench` (the `benchmarks` target), not for every build: no test
    # runs them, and leaving them out takes their Open3D and PCL templates off `make test`.
    set_target_properties(${tool} PROPERTIES EXCLUDE_FROM_ALL TRUE)
    list(APPEND BENCHMARK_TARGETS ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION} OPTIONAL)
  else()
    install(TARGETS ${tool} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
    list(APPEND TOOL_TARGETS ${tool})
  endif()
endforeach()
add_custom_target(benchmarks DEPENDS ${BENCHMARK_TARGETS})

# map_bag, register_pair and bench_accuracy read --config FILE.yaml (src/tools/yaml_parameters.h).
target_link_libraries(map_bag yaml-cpp)
target_link_libraries(register_pair yaml-cpp)
target_link_libraries(bench_accuracy yaml-cpp)
# render_map draws with OpenCV.
target_link_libraries(render_map ${OpenCV_LIBS})

install(TARGETS kinect_mapping_core kinect_mapping_sim
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch config rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# Python nodes, run with the interpreter catkin was configured with.
catkin_install_python(PROGRAMS nodes/play_bag nodes/plot_trajectory nodes/plot_soak nodes/plot_sensor_model DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # Real captures live beside the checkout, never inside it.
  # The package folder may be a folder of links to the checkout (scripts/build.sh): find the
  # checkout through one of its files.
  get_filename_component(PACKAGE_XML_REALPATH ${PROJECT_SOURCE_DIR}/package.xml REALPATH)
  get_filename_component(SOURCE_REALPATH ${PACKAGE_XML_REALPATH} DIRECTORY)
  set(KINECT_MAPPING_DATA_DIR "${SOURCE_REALPATH}/../shared/data" CACHE PATH "Real sensor data for tests")
  get_filename_component(KINECT_MAPPING_DATA_DIR ${KINECT_MAPPING_DATA_DIR} ABSOLUTE)

  # The tests' own code is light, the work is in the libraries (built -O3): at -O1, with line
  # tables only (-g1: backtraces and gdb's file:line) and one precompiled header of what most of
  # them include, they compile in half the time.
  add_library(kinect_mapping_test_headers OBJECT cmake/precompiled_headers.cpp)
  target_link_libraries(kinect_mapping_test_headers kinect_mapping_ros)
  target_compile_definitions(kinect_mapping_test_headers PRIVATE KINECT_MAPPING_DATA_DIR="${KINECT_MAPPING_DATA_DIR}"
    GTEST_HAS_PTHREAD=1)
  target_compile_options(kinect_mapping_test_headers PRIVATE -O1 -g1)
  target_precompile_headers(kinect_mapping_test_headers PRIVATE <gtest/gtest.h> <ros/ros.h> <Eigen/Geometry>
    <pcl/point_types.h> <pcl/point_cloud.h> <pcl/io/pcd_io.h> <nav_msgs/Odometry.h> <sensor_msgs/PointCloud2.h>
    <sensor_msgs/Image.h> <tf2_eigen/tf2_eigen.h> <tf2_ros/buffer.h> <tf2_ros/transform_listener.h> <filesystem>
    <fstream> <map> <mutex> <string> <vector>)
  function(kinect_mapping_test_options test_name)
    target_compile_definitions(${test_name} PRIVATE KINECT_MAPPING_DATA_DIR="${KINECT_MAPPING_DATA_DIR}")
    target_compile_options(${test_name} PRIVATE -O1 -g1)
    target_precompile_headers(${test_name} REUSE_FROM kinect_mapping_test_headers)
  endfunction()

  # One gtest binary per file, so a test of one algorithm rebuilds alone.
  file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS test/core/test_*.cpp)
  foreach(test_source ${CORE_TEST_SOURCES})
    get_filename_component(test_name ${test_source} NAME_WE)
    catkin_add_gtest(${test_name} ${test_source})
    target_link_libraries(${test_name} kinect_mapping_core kinect_mapping_sim)
    kinect_mapping_test_options(${test_name})
  endforeach()

  # ---- Capture tests: a fake Kinect as an OpenNI2 driver -------------------------------------
  # OpenNI2 (Debian's build) loads every lib*.so.0 in OpenNI2/Drivers beside the libOpenNI2.so.0
  # it was loaded from. A directory with a link to the real library and a Drivers folder holding
  # only the fake Kinect (and the player of .oni files), put first on LD_LIBRARY_PATH, makes a
  # process's OpenNI2 see the fake device alone.
  if(OPENNI2_FOUND AND OPENNI2_LIBRARY)
    set(FAKE_KINECT_OPENNI2_DIR ${CMAKE_CURRENT_BINARY_DIR}/fake_kinect_openni2)
    get_filename_component(OPENNI2_LIBRARY_REAL ${OPENNI2_LIBRARY} REALPATH)
    get_filename_component(OPENNI2_LIBRARY_DIR ${OPENNI2_LIBRARY_REAL} DIRECTORY)
    file(MAKE_DIRECTORY ${FAKE_KINECT_OPENNI2_DIR}/OpenNI2/Drivers)
    file(CREATE_LINK ${OPENNI2_LIBRARY_REAL} ${FAKE_KINECT_OPENNI2_DIR}/libOpenNI2.so.0 SYMBOLIC)
    file(CREATE_LINK ${OPENNI2_LIBRARY_DIR}/OpenNI2/Drivers/libOniFile.so.0
      ${FAKE_KINECT_OPENNI2_DIR}/OpenNI2/Drivers/libOniFile.so.0 SYMBOLIC)
    add_library(FakeKinect SHARED test/fixtures/fake_oni_driver/fake_kinect_driver.cpp)
    target_include_directories(FakeKinect SYSTEM PRIVATE ${OPENNI2_INCLUDE_DIRS})
    set_target_properties(FakeKinect PROPERTIES SUFFIX ".so.0"
      LIBRARY_OUTPUT_DIRECTORY ${FAKE_KINECT_OPENNI2_DIR}/OpenNI2/Drivers)
    find_package(Threads REQUIRED)
    target_link_libraries(FakeKinect Threads::Threads)
    # The nodelet executable, for the test's manager: <prefix>/lib/nodelet beside share/nodelet/cmake
    # (ROS packages) or lib/<arch>/cmake/nodelet (Debian).
    find_program(NODELET_EXECUTABLE nodelet NO_DEFAULT_PATH
      PATHS ${nodelet_DIR}/../../../lib/nodelet ${nodelet_DIR}/../../../nodelet /usr/lib/nodelet)
    set(FAKE_KINECT_DEFINITIONS FAKE_KINECT_OPENNI2_DIR="${FAKE_KINECT_OPENNI2_DIR}"
      NODELET_EXECUTABLE="${NODELET_EXECUTABLE}")
  endif()
  # ----------------------------------------------------------------------------------------------

  find_package(rostest REQUIRED)
  file(GLOB ROSTEST_SOURCES CONFIGURE_DEPENDS test/rostest/*.cpp)
  # Rostests whose test is a Python script beside them.
  add_rostest(test/rostest/test_new_user.test)
  # In name order: the two longest live chains (test_relocalization, test_soak) then never run at
  # the same time; together on two cores the odometry falls behind and loses track.
  foreach(test_source ${ROSTEST_SOURCES})
    get_filename_component(test_name ${test_source} NAME_WE)
    add_rostest_gtest(${test_name} test/rostest/${test_name}.test ${test_source})
    target_link_libraries(${test_name} kinect_mapping_ros kinect_mapping_sim ${catkin_LIBRARIES})
    add_dependencies(${test_name} ${PROJECT_NAME}_generate_messages_cpp)
    kinect_mapping_test_options(${test_name})
    # Rostests start the nodelets and run the tools.
    add_dependencies(${test_name} kinect_mapping_nodelets ${TOOL_TARGETS})
  endforeach()
  # test_chain's chain with odometry/readout_time set: the odometry subscribes to camera_info too.
  add_rostest(test/rostest/test_chain_rolling_shutter.test DEPENDENCIES test_chain)

  # test_tum_to_bag writes its datasets' images with OpenCV.
  target_link_libraries(test_tum_to_bag ${OpenCV_LIBS})

  # The codec's round trip, and the compressed bags of map_bag and replay.launch.
  foreach(test_name test_compressed_images test_compressed_bag)
    if(TARGET ${test_name})
      target_link_libraries(${test_name} kinect_mapping_ros)
    endif()
  endforeach()

  # The capture tests drive the device layer and OpenNI2 itself through the fake Kinect.
  foreach(test_name test_capture test_capture_device)
    if(TARGET ${test_name})
      target_link_libraries(${test_name} kinect_mapping_capture)
      if(TARGET FakeKinect)
        target_include_directories(${test_name} SYSTEM PRIVATE ${OPENNI2_INCLUDE_DIRS})
        target_link_libraries(${test_name} ${OPENNI2_LIBRARY})
        target_compile_definitions(${test_name} PRIVATE ${FAKE_KINECT_DEFINITIONS})
        add_dependencies(${test_name} FakeKinect)
      endif()
    endif()
  endforeach()
endif()
