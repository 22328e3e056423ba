<!-- rviz with the mapping view: map, current frame, path and tf. -->
<launch>
  <arg name="config" default="$(find kinect_mapping)/rviz/mapping.rviz" doc="rviz configuration file"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config)"/>
</launch>
