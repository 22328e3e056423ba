<!-- Records the camera's topics and tf to a bag that replay.launch and map_bag read:
     roslaunch kinect_mapping record.launch bag:=/path/run.bag  (Ctrl-C ends the recording).
     With capture:=true it also runs the camera (kinect_mapping/Capture in a manager of its own);
     by default it records whatever publishes /camera/... (mapping.launch, openni2_launch).
     With compressed:=true it records image_transport's compressed topics instead of the raw
     images: depth as .../image_raw/compressedDepth (lossless PNG of the millimetres) and color as
     .../image_raw/compressed (JPEG), encoded by kinect_mapping/CompressImages (in the capture's
     manager with capture:=true, else in a manager of its own); replay.launch and map_bag read them. -->
<launch>
  <arg name="bag" default="$(env HOME)/kinect_mapping.bag" doc="Path of the bag to write (rosbag may add the .active suffix while it records)"/>
  <arg name="camera" default="camera" doc="Namespace of the camera topics"/>
  <arg name="depth_registration" default="false" doc="Record depth_registered/ instead of depth/ (the camera registers depth to color)"/>
  <arg name="color" default="true" doc="Record the color image and its camera_info too"/>
  <arg name="capture" default="false" doc="Also start the camera here with kinect_mapping/Capture"/>
  <arg name="backend" default="openni2" doc="With capture: openni2 | libfreenect"/>
  <arg name="device" default="first" doc="With capture: first = the first device; #N; a URI; a serial; or file.oni"/>
  <arg name="split_size" default="0" doc="Start a new bag every this many MB (0 = one bag)"/>
  <arg name="compressed" default="false" doc="Record compressedDepth (PNG) and JPEG color instead of the raw images, a fifth of the size; encoded here by kinect_mapping/CompressImages"/>
  <arg name="jpeg_quality" default="90" doc="With compressed: JPEG quality of the color image (1-100)"/>


  <group if="$(arg capture)" ns="$(arg camera)">
    <include file="$(find kinect_mapping)/launch/includes/manager.launch.xml">
      <arg name="name" value="capture_manager"/>
    </include>
    <include file="$(find kinect_mapping)/launch/includes/capture.launch.xml">
      <arg name="manager" value="capture_manager"/>
      <arg name="backend" value="$(arg backend)"/>
      <arg name="device" value="$(eval '' if device in ('', 'first') else device)"/>
      <arg name="depth_registration" value="$(arg depth_registration)"/>
    </include>
  </group>
  <arg name="depth_topics" value="$(eval '/' + camera + ('/depth_registered' if depth_registration else '/depth'))"/>
  <arg name="encoder_manager" value="$(eval 'capture_manager' if capture else 'compress_manager')"/>
  <group if="$(arg compressed)" ns="$(arg camera)">
    <include unless="$(arg capture)" file="$(find kinect_mapping)/launch/includes/manager.launch.xml">
      <arg name="name" value="compress_manager"/>
      <arg name="num_worker_threads" value="2"/>
    </include>
    <node pkg="nodelet" type="nodelet" name="compress_images"
          args="load kinect_mapping/CompressImages $(arg encoder_manager)">
      <param name="depth_image" value="$(arg depth_topics)/image_raw"/>
      <param name="rgb_image" value="/$(arg camera)/rgb/image_raw"/>
      <param name="jpeg_quality" value="$(arg jpeg_quality)"/>
    </node>
  </group>
  <node pkg="rosbag" type="record" name="recorder" output="screen"
        args="$(eval ' '.join(['-O', bag] + (['--split', '--size=' + str(split_size)] if int(split_size) > 0 else []) + [depth_topics + '/image_raw' + ('/compressedDepth' if compressed else ''), depth_topics + '/camera_info'] + (['/' + camera + '/rgb/image_raw' + ('/compressed' if compressed else ''), '/' + camera + '/rgb/camera_info'] if color else []) + ['/tf', '/tf_static']))"/>
</launch>
