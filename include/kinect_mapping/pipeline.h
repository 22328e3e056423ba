#pragma once
/// The whole mapping chain in one object, for offline tools: the same core calls, in the same
/// order and with the same settings, as the nodelets make.
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/parameters.h>
#include <kinect_mapping/voxel_map.h>

namespace kinect_mapping
{
/// The settings of every stage; the sections of config/mapping.yaml.
struct PipelineSettings
{
  DepthToCloudSettings depth_to_cloud;
  DownsampleSettings downsample;
  OrganizedNormalSettings normals;
  FeatureSettings features;
  OdometrySettings odometry;
  VoxelMapSettings map;
};

/// Reads each stage from its section ("downsample/leaf_size", ...), named after the nodelets.
std::vector<std::string> readPipelineSettings(const ParameterSource& source, PipelineSettings* settings);

/// Milliseconds spent in each stage of one frame.
struct StageTimes
{
  double depth_to_cloud = 0.0;
  /// Image-grid normals and the voxel grid, one pass.
  double downsample = 0.0;
  double features = 0.0;
  double registration = 0.0;
  double map = 0.0;
  double total = 0.0;
};

struct PipelineFrameResult
{
  /// The frame never reached registration (bad image, no valid point); `reason` says why.
  bool skipped = false;
  std::string reason;
  OdometryUpdate odometry;
  StageTimes times;
};

class MappingPipeline
{
public:
  explicit MappingPipeline(const PipelineSettings& settings);

  /// Runs one depth image (and optional registered color) through the chain.
  PipelineFrameResult process(const DepthImageView& depth, const CameraIntrinsics& intrinsics,
                              const ColorImageView* color, double stamp);

  const VoxelMap& map() const { return map_; }
  const Odometry& odometry() const { return odometry_; }
  const PipelineSettings& settings() const { return settings_; }

private:
  PipelineSettings settings_;
  Odometry odometry_;
  VoxelMap map_;
};
}  // namespace kinect_mapping
