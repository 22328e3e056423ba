<!-- The chain split across two machines: the camera (kinect_mapping/Capture in a manager of its own)
     on the robot, machine `robot`; depth_to_cloud, the odometry, the map and rviz here. Only the
     camera's images (and tf) cross the network, as plain serialized ROS topics; within each
     manager the nodelets still pass messages by pointer.

     roslaunch kinect_mapping split_machines.launch robot_address:=robot.local robot_user:=ubuntu \
         robot_env_loader:=/home/ubuntu/catkin_ws/devel/env.sh

     Before that:
     - kinect_mapping is built on both machines (the robot needs only the Capture nodelet);
     - this machine can `ssh robot_user@robot_address` without a password (ssh-copy-id), and the
       robot's host key is in ~/.ssh/known_hosts (roslaunch refuses unknown hosts; connect once
       with ssh to accept it);
     - each machine reaches the other by the name it announces: set ROS_IP (or ROS_HOSTNAME) on
       both, in the robot's env-loader too (`export ROS_IP=...` before its `exec "$@"`);
     - the master runs here (ROS_MASTER_URI=http://THIS_MACHINE:11311 for the robot).
     With robot_address:=localhost and your own user, the "robot" is this machine: a rehearsal
     of the split with no second machine; simulated:=true rehearses it with no camera. -->
<launch>
  <arg name="robot_address" doc="Host name or IP address of the robot, as this machine reaches it over ssh"/>
  <arg name="robot_user" default="$(optenv USER root)" doc="User to log in as on the robot (ssh, key-based)"/>
  <arg name="robot_env_loader" doc="Path, on the robot, of a script that sets up ROS and kinect_mapping and then runs its arguments: a catkin workspace's devel/env.sh, or /opt/ros/DISTRO/env.sh for an installed package"/>
  <arg name="robot_timeout" default="20" doc="Seconds roslaunch waits for the robot's processes to come up"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="backend" default="openni2" doc="Capture backend on the robot: openni2 | libfreenect"/>
  <arg name="device" default="first" doc="Capture device on the robot: first = the first; #N; a URI; a serial number; or a file.oni on the robot"/>
  <arg name="use_color" default="false" doc="Color the map (depth registered to color; twice the image traffic)"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view on this machine"/>
  <arg name="simulated" default="false" doc="Run the simulated camera (kinect_mapping/SimulatedCamera) on the robot instead of the capture: tries the split with no camera attached"/>

  <machine name="robot" address="$(arg robot_address)" user="$(arg robot_user)"
           env-loader="$(arg robot_env_loader)" timeout="$(arg robot_timeout)" default="never"/>

  <include file="$(find kinect_mapping)/launch/mapping.launch">
    <arg name="method" value="$(arg method)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="device" value="$(arg device)"/>
    <arg name="use_color" value="$(arg use_color)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="capture" value="$(eval not simulated)"/>
    <arg name="camera_manager" value="camera_manager"/>
    <arg name="camera_machine" value="robot"/>
  </include>
  <node if="$(arg simulated)" machine="robot" pkg="nodelet" type="nodelet" name="simulated_camera" ns="camera"
        args="load kinect_mapping/SimulatedCamera /camera/camera_manager"/>
</launch>
