<!-- Mapping from a recorded bag: make demo's, simulate_bag's or record.launch's bag, a TUM RGB-D
     benchmark bag, one written by tum_to_bag, or any recording of a depth camera's topics, raw or
     compressed by image_transport (compressedDepth, and JPEG or PNG color). Plays
     on the simulated clock. The bag's depth image is found in it (see launch/includes/player.launch.xml):
     roslaunch kinect_mapping replay.launch bag:=output/simulated.bag -->
<launch>
  <arg name="bag" doc="Bag to play; a relative path is taken from the current directory"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp (fbr_icp for hand-held motion between far-apart frames)"/>
  <arg name="rate" default="1.0" doc="Playback rate (1 = recorded speed)"/>
  <arg name="start" default="0" doc="Seconds into the bag to start at"/>
  <arg name="loop" default="false" doc="Play the bag in a loop (time jumps back at every loop)"/>
  <arg name="pause" default="false" doc="Start paused (e.g. until the chain is up); resume with: rosservice call /player/pause_playback false"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view"/>
  <arg name="groundtruth" default="true" doc="With rviz: show the bag's ground truth (world -> camera_groundtruth on /tf, as tum_to_bag and simulate_bag write it) beside the estimate, aligned to it when both first appear"/>
  <arg name="namespace" default="mapping" doc="Namespace of the mapping chain's topics"/>
  <arg name="voxel_size" default="config" doc="Voxel size (m) of downsampling, features, registration, loop closure and the map; config = the config file's"/>
  <arg name="leaf_size" default="$(arg voxel_size)" doc="Former name of voxel_size, still read"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet (config/handheld.yaml: far-apart hand-held frames)"/>
  <arg name="depth_image" default="auto" doc="Depth image topic in the bag (16UC1 mm or 32FC1 m, or its .../compressedDepth); auto = found in the bag: /camera/depth/image_raw, /camera/depth/image (TUM), /camera/depth_registered/..., else the same with /compressedDepth"/>
  <arg name="depth_camera_info" default="auto" doc="camera_info of the depth image in the bag; auto = the one beside it"/>
  <arg name="rgb_image" default="auto" doc="Color image topic in the bag (or its .../compressed); auto = found in the bag: /camera/rgb/image_raw, /camera/rgb/image_color (TUM), ..., else the same with /compressed"/>
  <arg name="rgb_camera_info" default="auto" doc="camera_info of the color image in the bag; auto = the one beside it"/>
  <arg name="use_color" default="false" doc="Color the map from the bag's color image (white without it)"/>
  <arg name="depth_correction" default="config" doc="The recording camera's depth correction file (calibrate_depth); config = the config file's (none by default); none = no correction"/>
  <arg name="load_map" default="none" doc="Map file (.pcd / .ply) to continue mapping on; none = an empty map"/>
  <arg name="autosave_period" default="0" doc="Seconds between atomic saves of the map to autosave_path; 0 = off"/>
  <arg name="autosave_path" default="none" doc="Map file (.pcd / .ply) the autosave writes; none = no autosave"/>

  <param name="use_sim_time" value="true"/>
  <include file="$(find kinect_mapping)/launch/includes/player.launch.xml">
    <arg name="bag" value="$(arg bag)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="start" value="$(arg start)"/>
    <arg name="loop" value="$(arg loop)"/>
    <arg name="pause" value="$(arg pause)"/>
    <arg name="depth_image" value="$(arg depth_image)"/>
    <arg name="depth_camera_info" value="$(arg depth_camera_info)"/>
    <arg name="rgb_image" value="$(arg rgb_image)"/>
    <arg name="rgb_camera_info" value="$(arg rgb_camera_info)"/>
    <arg name="chain_depth_image" value="/camera/depth/image_raw"/>
    <arg name="chain_depth_camera_info" value="/camera/depth/camera_info"/>
    <arg name="chain_rgb_image" value="/camera/rgb/image_raw"/>
    <arg name="chain_rgb_camera_info" value="/camera/rgb/camera_info"/>
    <arg name="manager" value="/$(arg namespace)/mapping_manager"/>
  </include>
  <include file="$(find kinect_mapping)/launch/mapping.launch">
    <arg name="namespace" value="$(arg namespace)"/>
    <arg name="method" value="$(arg method)"/>
    <arg name="voxel_size" value="$(arg leaf_size)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="depth_image" value="/camera/depth/image_raw"/>
    <arg name="depth_camera_info" value="/camera/depth/camera_info"/>
    <arg name="rgb_image" value="/camera/rgb/image_raw"/>
    <arg name="use_color" value="$(arg use_color)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="capture" value="false"/>
    <arg name="depth_correction" value="$(arg depth_correction)"/>
    <arg name="load_map" value="$(arg load_map)"/>
    <arg name="autosave_period" value="$(arg autosave_period)"/>
    <arg name="autosave_path" value="$(arg autosave_path)"/>
  </include>
  <node if="$(eval arg('rviz') and arg('groundtruth'))" pkg="kinect_mapping" type="align_groundtruth" name="align_groundtruth">
    <param name="map_frame" value="map"/>
    <param name="camera_frame" value="camera_rgb_optical_frame"/>
  </node>
</launch>
