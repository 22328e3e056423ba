<!-- rviz with the mapping view (rviz/mapping.rviz): the map, the current registered frame, the
     keyframe path, the tf axes, and the ground truth (camera_groundtruth) when the data has one. -->
<launch>
  <arg name="config" default="$(find kinect_mapping)/rviz/mapping.rviz" doc="rviz configuration file"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config)"/>
</launch>
