<!-- Mapping with no camera attached: the simulated Kinect, in the same manager as the chain (or
     with camera_manager:=NAME in /camera/NAME, a manager of its own), on the topics of
     openni2_launch, with its ground-truth pose as tf beside the estimate (rviz:=true shows both). -->
<launch>
  <arg name="method" default="icp" doc="Registration method: icp | fbr | fbr_icp"/>
  <arg name="rate" default="30" doc="Frames per second of the simulated camera"/>
  <arg name="seed" default="1" doc="Seed of the room and of the sensor noise"/>
  <arg name="noise_model" default="kinect" doc="Sensor model of the simulated camera: kinect (a real Kinect v1's errors, rolling shutter and unsynchronised color) | basic (depth noise and dropouts only) | ideal (exact images)"/>
  <arg name="noise" default="true" doc="Deprecated: false is noise_model:=ideal"/>
  <arg name="path" default="loop" doc="Scripted camera path: loop | desk_sweep | fast_rotation"/>
  <arg name="loop" default="true" doc="Go round the scripted path again and again"/>
  <arg name="use_color" default="true" doc="Color the map"/>
  <arg name="rviz" default="false" doc="Open rviz with the mapping view"/>
  <arg name="voxel_size" default="config" doc="Voxel size (m) of downsampling, features, registration, loop closure and the map; config = the config file's"/>
  <arg name="leaf_size" default="$(arg voxel_size)" doc="Former name of voxel_size, still read"/>
  <arg name="config" default="$(find kinect_mapping)/config/mapping.yaml" doc="Parameter file, one section per nodelet"/>
  <arg name="camera_manager" default="none" doc="Run the simulated camera in a nodelet manager of this name of its own (/camera/NAME): its images reach the chain serialized; none = in the chain's manager"/>

  <arg name="load_map" default="none" doc="Map file (.pcd / .ply) to continue mapping on; none = an empty map"/>
  <arg name="autosave_period" default="0" doc="Seconds between atomic saves of the map to autosave_path; 0 = off"/>
  <arg name="autosave_path" default="none" doc="Map file (.pcd / .ply) the autosave writes; none = no autosave"/>
  <include file="$(find kinect_mapping)/launch/mapping.launch">
    <arg name="namespace" value="mapping"/>
    <arg name="manager" value="mapping_manager"/>
    <arg name="method" value="$(arg method)"/>
    <arg name="voxel_size" value="$(arg leaf_size)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="use_color" value="$(arg use_color)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="capture" value="false"/>
    <arg name="load_map" value="$(arg load_map)"/>
    <arg name="autosave_period" value="$(arg autosave_period)"/>
    <arg name="autosave_path" value="$(arg autosave_path)"/>
    <arg name="camera_manager" value="$(arg camera_manager)"/>
  </include>
  <!-- $(eval) must be a whole attribute, so the manager's path is an arg of its own. -->
  <arg name="camera_manager_path" value="$(eval '/camera/' + camera_manager if camera_manager not in ('', 'none') else '/mapping/mapping_manager')"/>
  <node pkg="nodelet" type="nodelet" name="simulated_camera" ns="camera"
        args="load kinect_mapping/SimulatedCamera $(arg camera_manager_path)">
    <param name="rate" value="$(arg rate)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="noise_model" value="$(arg noise_model)" if="$(arg noise)"/>
    <param name="noise_model" value="ideal" unless="$(arg noise)"/>
    <param name="path" value="$(arg path)"/>
    <param name="loop" value="$(arg loop)"/>
  </node>
</launch>
