<library path="lib/libkinect_mapping_nodelets">
  <class name="kinect_mapping/DepthToCloud" type="kinect_mapping::DepthToCloudNodelet" base_class_type="nodelet::Nodelet">
    <description>Depth image (16UC1 mm or 32FC1 m) and camera_info, with an optional registered color image, to an organized cloud. Subscribes only while its output has subscribers.</description>
  </class>
  <class name="kinect_mapping/Downsample" type="kinect_mapping::DownsampleNodelet" base_class_type="nodelet::Nodelet">
    <description>Range and NaN filtering followed by a voxel grid.</description>
  </class>
  <class name="kinect_mapping/Features" type="kinect_mapping::FeaturesNodelet" base_class_type="nodelet::Nodelet">
    <description>Normals for every point, and keypoints with descriptors while someone subscribes to them.</description>
  </class>
  <class name="kinect_mapping/Odometry" type="kinect_mapping::OdometryNodelet" base_class_type="nodelet::Nodelet">
    <description>Camera odometry against the last keyframe with ICP, feature-based registration or both; publishes odometry, the registration's status and tf.</description>
  </class>
  <class name="kinect_mapping/Registration" type="kinect_mapping::RegistrationNodelet" base_class_type="nodelet::Nodelet">
    <description>The former name of kinect_mapping/Odometry, kept for existing launch files.</description>
  </class>
  <class name="kinect_mapping/MapAccumulator" type="kinect_mapping::MapAccumulatorNodelet" base_class_type="nodelet::Nodelet">
    <description>Inserts registered keyframes into a voxel map; publishes the merged cloud and the path.</description>
  </class>
  <class name="kinect_mapping/SimulatedCamera" type="kinect_mapping::SimulatedCameraNodelet" base_class_type="nodelet::Nodelet">
    <description>A simulated Kinect v1 in a procedurally built room, on the topics of openni2_launch, with the ground-truth pose as tf.</description>
  </class>
  <class name="kinect_mapping/Capture" type="kinect_mapping::CaptureNodelet" base_class_type="nodelet::Nodelet">
    <description>An RGB-D camera through OpenNI2 (Xtion / PrimeSense, .oni recordings) or libfreenect (Kinect v1), on the topics of openni2_launch; streams only while subscribed, reopens a device that was unplugged.</description>
  </class>
  <class name="kinect_mapping/DecompressImages" type="kinect_mapping::DecompressImagesNodelet" base_class_type="nodelet::Nodelet">
    <description>Decodes image_transport's compressed color (JPEG / PNG) and compressedDepth images onto the raw topics the chain subscribes to, while those have subscribers.</description>
  </class>
  <class name="kinect_mapping/CompressImages" type="kinect_mapping::CompressImagesNodelet" base_class_type="nodelet::Nodelet">
    <description>Encodes the camera's raw depth (compressedDepth PNG) and color (JPEG) images as image_transport's compressed topics, while those have subscribers.</description>
  </class>
</library>
