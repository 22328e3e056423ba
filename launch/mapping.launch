<!-- Live mapping from an RGB-D camera: kinect_mapping's capture nodelet (kinect_mapping/Capture)
     runs the camera in the chain's manager and publishes /camera/...; with capture:=false another
     driver (openni2_launch, a bag) publishes those topics instead.
     camera_manager:=NAME runs the camera in a manager of its own, /camera/NAME (with
     camera_machine, on another machine: see split_machines.launch); its images then reach the
     chain serialized, as plain ROS topics. Zero-copy only holds within one manager. -->
<launch>
  <arg name="namespace" default="mapping" doc="Namespace of the mapping chain's topics"/>
  <arg name="manager" default="mapping_manager" doc="Name of the nodelet manager"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="voxel_size" default="config" doc="Voxel size (m) of downsampling, features, registration, loop closure and the map; config = the config file's"/>
  <arg name="leaf_size" default="$(arg voxel_size)" doc="Former name of voxel_size, still read"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet"/>
  <arg name="depth_image" default="auto" doc="Depth image topic (16UC1 mm or 32FC1 m); auto = the camera's: /camera/depth/image_raw, or /camera/depth_registered/image_raw with capture and depth_registration"/>
  <arg name="depth_camera_info" default="auto" doc="camera_info of the depth image; auto = the camera's, beside its depth image"/>
  <arg name="rgb_image" default="auto" doc="Color image registered to the depth image; auto = /camera/rgb/image_raw with capture, /camera/rgb/image_rect_color (openni2_launch) without"/>
  <arg name="use_color" default="false" doc="Color the map (needs depth registered to color)"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view"/>
  <arg name="base_frame" default="base_link" doc="Frame whose odometry is published (REP-105 base_link)"/>
  <arg name="publish_camera_tf" default="true" doc="Publish base_frame -> camera_link -> optical frames (false when a robot description does)"/>
  <arg name="base_to_camera" default="0 0 0 0 0 0" doc="'x y z yaw pitch roll' (m, rad) of camera_link in base_frame; the default makes the camera the base"/>
  <arg name="capture" default="true" doc="Run the camera with kinect_mapping/Capture in the chain's manager, publishing /camera/...; false = another driver publishes them"/>
  <arg name="backend" default="openni2" doc="Capture backend: openni2 (Xtion / PrimeSense, .oni files) | libfreenect (Kinect v1 with Debian's packages)"/>
  <arg name="device" default="first" doc="Capture device: first = the first; #N = the N-th; a device URI; a serial number; or a recording file.oni"/>
  <arg name="depth_registration" default="$(arg use_color)" doc="Capture: register depth to color (what use_color needs); depth then comes on /camera/depth_registered/"/>
  <arg name="camera_manager" default="none" doc="Run the camera in a nodelet manager of this name of its own, /camera/NAME (the capture, or simulation.launch's simulated camera, loads into it): its images reach the chain serialized; none = in the chain's manager, zero-copy"/>
  <arg name="camera_machine" default="default" doc="With camera_manager: machine (a &lt;machine&gt; tag of the including file, see split_machines.launch) to run the camera's manager and capture on; default = the default machine"/>

  <arg name="depth_correction" default="config" doc="This camera's depth correction file (calibrate_depth writes it from views of a flat wall); config = the config file's depth_to_cloud/depth_correction (none by default); none = no correction"/>
  <arg name="load_map" default="none" doc="Map file (.pcd / .ply, from ~save_map or the autosave) to continue mapping on; none = start from an empty map"/>
  <arg name="autosave_period" default="0" doc="Seconds between saves of the map to autosave_path (atomic: a crash loses at most this much); 0 = off"/>
  <arg name="autosave_path" default="none" doc="Map file (.pcd / .ply) the autosave writes; restart with load_map:=the same path; none = no autosave"/>

  <arg name="camera_depth" value="$(eval '/camera/depth_registered' if capture and depth_registration else '/camera/depth')"/>
  <arg name="depth_image_topic" value="$(eval depth_image if depth_image not in ('', 'auto') else camera_depth + '/image_raw')"/>
  <arg name="depth_camera_info_topic" value="$(eval depth_camera_info if depth_camera_info not in ('', 'auto') else camera_depth + '/camera_info')"/>
  <arg name="rgb_image_topic" value="$(eval rgb_image if rgb_image not in ('', 'auto') else ('/camera/rgb/image_raw' if capture else '/camera/rgb/image_rect_color'))"/>

  <group ns="$(arg namespace)">
    <include file="$(find kinect_mapping)/launch/includes/manager.launch.xml">
      <arg name="name" value="$(arg manager)"/>
    </include>
    <include file="$(find kinect_mapping)/launch/includes/pipeline.launch.xml">
      <arg name="manager" value="$(arg manager)"/>
      <arg name="method" value="$(arg method)"/>
      <arg name="voxel_size" value="$(eval '' if leaf_size in ('', 'config') else leaf_size)"/>
      <arg name="config" value="$(arg config)"/>
      <arg name="depth_image" value="$(arg depth_image_topic)"/>
      <arg name="depth_camera_info" value="$(arg depth_camera_info_topic)"/>
      <arg name="rgb_image" value="$(arg rgb_image_topic)"/>
      <arg name="use_color" value="$(arg use_color)"/>
      <arg name="base_frame" value="$(arg base_frame)"/>
      <arg name="publish_camera_tf" value="$(arg publish_camera_tf)"/>
      <arg name="base_to_camera" value="$(arg base_to_camera)"/>
    </include>
    <param if="$(eval depth_correction != 'config')" name="depth_to_cloud/depth_correction" type="str" value="$(eval '' if depth_correction in ('', 'none') else depth_correction)"/>
    <param name="map_accumulator/load_map" type="str" value="$(eval '' if load_map in ('', 'none') else load_map)"/>
    <param name="map_accumulator/autosave_period" type="double" value="$(arg autosave_period)"/>
    <param name="map_accumulator/autosave_path" type="str" value="$(eval '' if autosave_path in ('', 'none') else autosave_path)"/>
  </group>
  <arg name="camera_manager_path" value="$(eval '/camera/' + camera_manager if camera_manager not in ('', 'none') else '/' + namespace + '/' + manager)"/>
  <include if="$(eval camera_manager not in ('', 'none'))" ns="camera" file="$(find kinect_mapping)/launch/includes/manager.launch.xml">
    <arg name="name" value="$(arg camera_manager)"/>
    <arg name="machine" value="$(eval '' if camera_machine in ('', 'default') else camera_machine)"/>
  </include>
  <include if="$(arg capture)" ns="camera" file="$(find kinect_mapping)/launch/includes/capture.launch.xml">
    <arg name="manager" value="$(arg camera_manager_path)"/>
    <arg name="machine" value="$(eval '' if camera_machine in ('', 'default') else camera_machine)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="device" value="$(eval '' if device in ('', 'first') else device)"/>
    <arg name="depth_registration" value="$(arg depth_registration)"/>
  </include>
  <include if="$(arg rviz)" file="$(find kinect_mapping)/launch/includes/rviz.launch.xml"/>
</launch>
