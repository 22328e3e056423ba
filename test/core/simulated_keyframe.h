#pragma once
// A keyframe cloud of the simulated room, as the chain makes it from a rendered depth image.
#include <string>

#include <gtest/gtest.h>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/sim/simulated_scene.h>

namespace kinect_mapping
{
namespace test
{
/// The downsampled cloud with normals the chain makes of a rendered frame.
inline CloudNormal::Ptr keyframeCloudOf(const RenderedFrame& frame, const CameraIntrinsics& intrinsics)
{
  const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                             2 * frame.width};
  std::string error;
  const Cloud::Ptr organized = depthToCloud(depth, intrinsics, DepthToCloudSettings(), nullptr, &error);
  EXPECT_TRUE(organized) << error;
  if (!organized) return CloudNormal::Ptr(new CloudNormal);
  return downsampleWithNormals(*organized, OrganizedNormalSettings(), DownsampleSettings());
}

/// The downsampled cloud with normals of the camera at `T_world_camera`, rendered with noise `seed`
/// of the basic model (or none): the keyframe tests measure mapping, not the sensor.
inline CloudNormal::Ptr simulatedKeyframeCloud(const SimulatedScene& scene, const Isometry& T_world_camera,
                                               unsigned seed, bool noise = true)
{
  SimulatedCameraSettings camera;
  camera.noise_model = noise ? NoiseModel::basic : NoiseModel::ideal;
  return keyframeCloudOf(renderFrame(scene, T_world_camera, camera, seed), camera.intrinsics);
}
}  // namespace test
}  // namespace kinect_mapping
