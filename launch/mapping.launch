<!-- Live mapping from an RGB-D camera. Until kinect_mapping's own capture nodelet exists, start
     the camera with openni2_launch (or any driver publishing the same topics) first. -->
<launch>
  <arg name="namespace" default="mapping" doc="Namespace of the mapping chain's topics"/>
  <arg name="manager" default="mapping_manager" doc="Name of the nodelet manager"/>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="leaf_size" default="" doc="Voxel size (m) for downsampling, features and registration; empty = config's"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet"/>
  <arg name="depth_image" default="/camera/depth/image_raw" doc="Depth image topic (16UC1 mm or 32FC1 m)"/>
  <arg name="depth_camera_info" default="/camera/depth/camera_info" doc="camera_info of the depth image"/>
  <arg name="rgb_image" default="/camera/rgb/image_rect_color" doc="Color image registered to the depth image"/>
  <arg name="use_color" default="false" doc="Color the map (needs depth registered to color)"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view"/>

  <group ns="$(arg namespace)">
    <include file="$(find kinect_mapping)/launch/includes/manager.launch.xml">
      <arg name="name" value="$(arg manager)"/>
    </include>
    <include file="$(find kinect_mapping)/launch/includes/pipeline.launch.xml">
      <arg name="manager" value="$(arg manager)"/>
      <arg name="method" value="$(arg method)"/>
      <arg name="leaf_size" value="$(arg leaf_size)"/>
      <arg name="config" value="$(arg config)"/>
      <arg name="depth_image" value="$(arg depth_image)"/>
      <arg name="depth_camera_info" value="$(arg depth_camera_info)"/>
      <arg name="rgb_image" value="$(arg rgb_image)"/>
      <arg name="use_color" value="$(arg use_color)"/>
    </include>
  </group>
  <include if="$(arg rviz)" file="$(find kinect_mapping)/launch/includes/rviz.launch.xml"/>
</launch>
