<!-- The mapping chain as nodelets in one manager: depth image to cloud, downsample, features,
     odometry, map; and the static camera frames (camera_frames.launch.xml) unless
     publish_camera_tf is false. Topics are relative to the namespace that includes this file.
     depth_to_cloud_manager puts depth_to_cloud in another manager (e.g. the camera's): the
     chain is then split after it, its clouds serialized between the two processes. -->
<launch>
  <arg name="manager" doc="Name of the nodelet manager to load into (already running)"/>
  <arg name="depth_to_cloud_manager" default="$(arg manager)" doc="Manager of depth_to_cloud (already running); the default is the chain's"/>
  <arg name="depth_image" doc="Depth image topic (16UC1 mm or 32FC1 m)"/>
  <arg name="depth_camera_info" doc="camera_info of the depth image"/>
  <arg name="rgb_image" default="rgb/image" doc="Color image registered to the depth image (used with use_color)"/>
  <arg name="use_color" default="false" doc="Color the clouds and the map from rgb_image"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="voxel_size" default="" doc="Voxel size (m) of downsampling, features, registration, loop closure and the map; empty = the config file's"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet"/>
  <arg name="odom_frame" default="odom" doc="Frame of the odometry"/>
  <arg name="map_frame" default="map" doc="Frame of the map"/>
  <arg name="base_frame" default="base_link" doc="Frame whose odometry is published (REP-105 base_link)"/>
  <arg name="publish_camera_tf" default="true" doc="Publish base_frame -> camera_link -> optical frames (false when a robot description does)"/>
  <arg name="base_to_camera" default="0 0 0 0 0 0" doc="'x y z yaw pitch roll' (m, rad) of camera_link in base_frame; the default makes the camera the base"/>
  <arg name="bond" default="" doc="Pass --no-bond to keep nodelets alive when their loader dies"/>

  <rosparam command="load" file="$(arg config)"/>
  <param name="odometry/method" value="$(arg method)"/>
  <param name="odometry/odom_frame" value="$(arg odom_frame)"/>
  <param name="odometry/base_frame" value="$(arg base_frame)"/>
  <param name="map_accumulator/map_frame" value="$(arg map_frame)"/>
  <param name="depth_to_cloud/use_color" value="$(arg use_color)"/>
  <group if="$(eval arg('voxel_size') != '')">
    <param name="downsample/voxel_size" value="$(arg voxel_size)"/>
    <param name="features/voxel_size" value="$(arg voxel_size)"/>
    <param name="odometry/voxel_size" value="$(arg voxel_size)"/>
    <param name="map_accumulator/voxel_size" value="$(arg voxel_size)"/>
    <param name="map_accumulator/loop_closure/voxel_size" value="$(arg voxel_size)"/>
  </group>

  <include if="$(arg publish_camera_tf)" file="$(find kinect_mapping)/launch/includes/camera_frames.launch.xml">
    <arg name="base_frame" value="$(arg base_frame)"/>
    <arg name="base_to_camera" value="$(arg base_to_camera)"/>
  </include>

  <node pkg="nodelet" type="nodelet" name="depth_to_cloud" args="load kinect_mapping/DepthToCloud $(arg depth_to_cloud_manager) $(arg bond)">
    <remap from="depth/image" to="$(arg depth_image)"/>
    <remap from="depth/camera_info" to="$(arg depth_camera_info)"/>
    <remap from="rgb/image" to="$(arg rgb_image)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="downsample" args="load kinect_mapping/Downsample $(arg manager) $(arg bond)"/>
  <node pkg="nodelet" type="nodelet" name="features" args="load kinect_mapping/Features $(arg manager) $(arg bond)"/>
  <node pkg="nodelet" type="nodelet" name="odometry" args="load kinect_mapping/Odometry $(arg manager) $(arg bond)">
    <remap from="depth/camera_info" to="$(arg depth_camera_info)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="map_accumulator" args="load kinect_mapping/MapAccumulator $(arg manager) $(arg bond)"/>
</launch>
