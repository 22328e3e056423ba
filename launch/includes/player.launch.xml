<!-- Plays a bag into the chain on the simulated clock (nodes/play_bag around rosbag play): the
     bag's depth image, color image and their camera_info, found in the bag unless named, are
     played on the chain's topics. A compressed bag (image_transport's compressedDepth and
     compressed topics, as record.launch compressed:=true writes) is played onto the chain's topics
     with those suffixes and decoded by kinect_mapping/DecompressImages in the chain's manager,
     which subscribes to them only while the chain subscribes to its raw images. The player is required: a bag that cannot be played ends the
     launch with the reason; once the bag has played to its end the player waits, so the chain
     keeps its map until Ctrl-C. -->
<launch>
  <arg name="bag" doc="Bag to play; a relative path is taken from the directory roslaunch runs in"/>
  <arg name="rate" default="1.0" doc="Playback rate (1 = recorded speed)"/>
  <arg name="start" default="0" doc="Seconds into the bag to start at"/>
  <arg name="loop" default="false" doc="Play the bag in a loop"/>
  <arg name="pause" default="false" doc="Start paused"/>
  <arg name="depth_image" default="auto" doc="The bag's depth image topic; auto = found in the bag"/>
  <arg name="depth_camera_info" default="auto" doc="The bag's depth camera_info; auto = beside its depth image"/>
  <arg name="rgb_image" default="auto" doc="The bag's color image topic; auto = found in the bag"/>
  <arg name="rgb_camera_info" default="auto" doc="The bag's color camera_info; auto = beside its color image"/>
  <arg name="chain_depth_image" doc="Depth image topic the chain subscribes to"/>
  <arg name="chain_depth_camera_info" doc="Depth camera_info topic the chain subscribes to"/>
  <arg name="chain_rgb_image" doc="Color image topic the chain subscribes to"/>
  <arg name="chain_rgb_camera_info" doc="Color camera_info topic beside chain_rgb_image"/>
  <arg name="manager" doc="The chain's nodelet manager (running), into which the decoder of compressed images loads"/>

  <arg name="loop_flag" value="$(eval '--loop' if loop else '')"/>
  <arg name="pause_flag" value="$(eval '--pause' if pause else '')"/>
  <node pkg="kinect_mapping" type="play_bag" name="player" required="true" output="screen"
        args="--bag $(arg bag)
              --depth-image $(arg depth_image) --depth-camera-info $(arg depth_camera_info)
              --rgb-image $(arg rgb_image) --rgb-camera-info $(arg rgb_camera_info)
              --chain-depth-image $(arg chain_depth_image) --chain-depth-camera-info $(arg chain_depth_camera_info)
              --chain-rgb-image $(arg chain_rgb_image) --chain-rgb-camera-info $(arg chain_rgb_camera_info)
              -- --clock --quiet -r $(arg rate) -s $(arg start) $(arg loop_flag) $(arg pause_flag)"/>
  <node pkg="nodelet" type="nodelet" name="decompress_images" args="load kinect_mapping/DecompressImages $(arg manager)">
    <param name="depth_image" value="$(arg chain_depth_image)"/>
    <param name="rgb_image" value="$(arg chain_rgb_image)"/>
  </node>
</launch>
