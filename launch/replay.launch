<!-- Mapping from a recorded bag: a TUM RGB-D benchmark bag, one written by tum_to_bag, or a
     recording of the camera topics. Plays on the simulated clock. -->
<launch>
  <arg name="bag" doc="Path of the bag to play"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="rate" default="1.0" doc="Playback rate (1 = recorded speed)"/>
  <arg name="start" default="0" doc="Seconds into the bag to start at"/>
  <arg name="loop" default="false" doc="Play the bag in a loop (time jumps back at every loop)"/>
  <arg name="pause" default="false" doc="Start paused (e.g. until the chain is up); resume with: rosservice call /player/pause_playback false"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view"/>
  <arg name="groundtruth" default="true" doc="With rviz: show the bag's ground truth (world -> camera_groundtruth on /tf, as tum_to_bag and simulate_bag write it) beside the estimate, aligned to it when both first appear"/>
  <arg name="namespace" default="mapping" doc="Namespace of the mapping chain's topics"/>
  <arg name="leaf_size" default="" doc="Voxel size (m) for downsampling, features and registration; empty = config's"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet"/>
  <arg name="depth_image" default="/camera/depth/image" doc="Depth image topic in the bag (TUM bags: /camera/depth/image)"/>
  <arg name="depth_camera_info" default="/camera/depth/camera_info" doc="camera_info of the depth image in the bag"/>
  <arg name="rgb_image" default="/camera/rgb/image_color" doc="Color image topic in the bag"/>
  <arg name="use_color" default="false" doc="Color the map from rgb_image"/>

  <param name="use_sim_time" value="true"/>
  <!-- $(eval) must be a whole attribute, so the optional flags are args of their own. -->
  <arg name="loop_flag" value="$(eval '--loop' if arg('loop') else '')"/>
  <arg name="pause_flag" value="$(eval '--pause' if arg('pause') else '')"/>
  <node pkg="rosbag" type="play" name="player" required="false"
        args="--clock --quiet -r $(arg rate) -s $(arg start) $(arg loop_flag) $(arg pause_flag) $(arg bag)"/>

  <arg name="load_map" default="" doc="Map file (.pcd / .ply) to continue mapping on; empty = an empty map"/>
  <arg name="autosave_period" default="0" doc="Seconds between atomic saves of the map to autosave_path; 0 = off"/>
  <arg name="autosave_path" default="" doc="Map file (.pcd / .ply) the autosave writes"/>
  <include file="$(find kinect_mapping)/launch/mapping.launch">
    <arg name="namespace" value="$(arg namespace)"/>
    <arg name="method" value="$(arg method)"/>
    <arg name="leaf_size" value="$(arg leaf_size)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="depth_image" value="$(arg depth_image)"/>
    <arg name="depth_camera_info" value="$(arg depth_camera_info)"/>
    <arg name="rgb_image" value="$(arg rgb_image)"/>
    <arg name="use_color" value="$(arg use_color)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="capture" value="false"/>
    <arg name="load_map" value="$(arg load_map)"/>
    <arg name="autosave_period" value="$(arg autosave_period)"/>
    <arg name="autosave_path" value="$(arg autosave_path)"/>
  </include>
  <node if="$(eval arg('rviz') and arg('groundtruth'))" pkg="kinect_mapping" type="align_groundtruth" name="align_groundtruth">
    <param name="map_frame" value="map"/>
    <param name="camera_frame" value="camera_rgb_optical_frame"/>
  </node>
</launch>
