<?xml version="1.0"?>
<package format="3">
  <name>kinect_mapping</name>
  <version>0.2.0</version>
  <description>
    Real-time 3D mapping of indoor scenes from a Kinect or any RGB-D camera: depth-to-cloud,
    downsampling, features, ICP / feature-based registration and a voxel map, as nodelets in one
    manager passing clouds without copies, on a ROS-free core library.
  </description>
  <maintainer email="dev@kinect-mapping.invalid">kinect_mapping developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <depend>pcl_ros</depend>
  <depend>pcl_conversions</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>rosbag</depend>
  <depend>message_filters</depend>
  <depend>tf2_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>
  <depend>libpcl-all-dev</depend>
  <depend>eigen</depend>
  <depend>libceres-dev</depend>
  <depend>libopenni2-dev</depend>
  <depend>libfreenect-dev</depend>
  <depend>libopencv-dev</depend>
  <depend>yaml-cpp</depend>

  <exec_depend>topic_tools</exec_depend>
  <exec_depend>rviz</exec_depend>
  <!-- The plots of evaluate_trajectory and plot_soak (nodes/plot_*). -->
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>rostest</test_depend>
  <!-- test_new_user runs the README's commands: rostopic, rosservice, tf_echo, dynparam. -->
  <test_depend>rostopic</test_depend>
  <test_depend>rosservice</test_depend>
  <test_depend>tf</test_depend>
  <test_depend>gtest</test_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
  </export>
</package>
