<!-- The static part of the REP-105 tree: base_frame -> camera_frame -> the depth and color optical
     frames (z forward, x right, y down, rotated as openni2_launch rotates them), one latched
     /tf_static message from its own process. Leave it out when a robot's description (e.g.
     robot_state_publisher) already places the camera. -->
<launch>
  <arg name="base_frame" default="base_link" doc="The robot's base frame, the child of odom"/>
  <arg name="camera_frame" default="camera_link" doc="The camera's body frame (x forward, y left, z up)"/>
  <arg name="depth_optical_frame" default="camera_depth_optical_frame" doc="frame_id of the depth images"/>
  <arg name="rgb_optical_frame" default="camera_rgb_optical_frame" doc="frame_id of the color images (and of registered depth)"/>
  <arg name="base_to_camera" default="0 0 0 0 0 0" doc="'x y z yaw pitch roll' (m, rad) of camera_frame in base_frame; the default makes the camera the base (no robot)"/>
  <arg name="camera_to_depth" default="0 -0.02 0" doc="'x y z' (m) of the depth optical frame in camera_frame (Kinect v1: 0 -0.02 0)"/>
  <arg name="camera_to_rgb" default="0 -0.045 0" doc="'x y z' (m) of the color optical frame in camera_frame (Kinect v1: 0 -0.045 0)"/>
  <arg name="name" default="camera_frames" doc="Name of the publishing node"/>

  <node pkg="kinect_mapping" type="camera_frames" name="$(arg name)">
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="camera_frame" value="$(arg camera_frame)"/>
    <param name="depth_optical_frame" value="$(arg depth_optical_frame)"/>
    <param name="rgb_optical_frame" value="$(arg rgb_optical_frame)"/>
    <param name="base_to_camera" type="str" value="$(arg base_to_camera)"/>
    <param name="camera_to_depth" type="str" value="$(arg camera_to_depth)"/>
    <param name="camera_to_rgb" type="str" value="$(arg camera_to_rgb)"/>
  </node>
</launch>
