<!-- kinect_mapping/Capture loaded into a running manager: an RGB-D camera (or an .oni recording)
     on the topics of openni2_launch, relative to the namespace that includes this file:
     depth/image_raw (16UC1 mm), depth/camera_info, rgb/image_raw (rgb8), rgb/camera_info; with
     depth_registration the depth topics are depth_registered/..., as in openni2_launch. -->
<launch>
  <arg name="manager" doc="Nodelet manager to load into (already running), e.g. /mapping/mapping_manager"/>
  <arg name="backend" default="openni2" doc="openni2 (Xtion / PrimeSense through PS1080, any OpenNI2 device, .oni files) | libfreenect (Kinect v1 with Debian's packages)"/>
  <arg name="device" default="" doc="Empty = the first device; #N = the N-th (from 1); a device URI; a serial number; or a recording path ending in .oni"/>
  <arg name="depth_mode" default="640x480@30" doc="Depth resolution and rate, WIDTHxHEIGHT@FPS (e.g. 320x240@60)"/>
  <arg name="color_mode" default="640x480@30" doc="Color resolution and rate, WIDTHxHEIGHT@FPS"/>
  <arg name="depth_registration" default="false" doc="Register depth to the color camera (depth topics move to depth_registered/)"/>
  <arg name="skip_frames" default="0" doc="Publish one frame of every skip_frames + 1"/>
  <arg name="loop" default="true" doc=".oni playback: start again at the end"/>
  <arg name="playback_speed" default="1.0" doc=".oni playback: speed as a ratio of the recording's, 0 = as fast as frames can be read"/>
  <arg name="depth_camera_info_url" default="" doc="camera_calibration YAML of the depth camera (file:///path or /path); empty = the device's intrinsics"/>
  <arg name="rgb_camera_info_url" default="" doc="camera_calibration YAML of the color camera; empty = the device's intrinsics"/>
  <arg name="depth_frame_id" default="camera_depth_optical_frame" doc="frame_id of unregistered depth images"/>
  <arg name="rgb_frame_id" default="camera_rgb_optical_frame" doc="frame_id of color images and of registered depth"/>
  <arg name="bond" default="" doc="Pass --no-bond to keep the nodelet alive when its loader dies"/>
  <arg name="machine" default="" doc="Machine (a &lt;machine&gt; tag of the including file) to run the loader on, usually the manager's; empty = the default machine"/>

  <arg name="depth_namespace" value="$(eval 'depth_registered' if depth_registration else 'depth')"/>
  <node pkg="nodelet" type="nodelet" name="capture" args="load kinect_mapping/Capture $(arg manager) $(arg bond)"
        machine="$(arg machine)">
    <param name="backend" type="str" value="$(arg backend)"/>
    <param name="device" type="str" value="$(arg device)"/>
    <param name="depth_mode" type="str" value="$(arg depth_mode)"/>
    <param name="color_mode" type="str" value="$(arg color_mode)"/>
    <param name="depth_registration" type="bool" value="$(arg depth_registration)"/>
    <param name="skip_frames" type="int" value="$(arg skip_frames)"/>
    <param name="loop" type="bool" value="$(arg loop)"/>
    <param name="playback_speed" type="double" value="$(arg playback_speed)"/>
    <param name="depth_camera_info_url" type="str" value="$(arg depth_camera_info_url)"/>
    <param name="rgb_camera_info_url" type="str" value="$(arg rgb_camera_info_url)"/>
    <param name="depth_frame_id" type="str" value="$(arg depth_frame_id)"/>
    <param name="rgb_frame_id" type="str" value="$(arg rgb_frame_id)"/>
    <remap from="depth" to="$(arg depth_namespace)"/>
  </node>
</launch>
