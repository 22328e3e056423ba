#pragma once
/// The whole mapping chain in one object, for offline tools: the same core calls, in the same
/// order and with the same settings, as the nodelets make.
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/keyframe_mapper.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/parameters.h>
#include <kinect_mapping/trajectory.h>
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
  LoopClosureSettings loop_closure;
};

/// Reads each stage from its section ("downsample/voxel_size", ...), named after the nodelets; loop
/// closure verifies with the registration's ICP, FBR and features settings.
std::vector<std::string> readPipelineSettings(const ParameterSource& source, PipelineSettings* settings);

/// Milliseconds spent in each stage of one frame.
struct StageTimes
{
  double depth_to_cloud = 0.0;
  /// Image-grid normals and the voxel grid, one pass.
  double downsample = 0.0;
  double features = 0.0;
  double registration = 0.0;
  /// Inserting a keyframe, with its loop closure and, after a closure, the map's rebuild.
  double map = 0.0;
  double total = 0.0;
};

struct PipelineFrameResult
{
  /// The frame never reached registration (bad image, no valid point, or dropped for its stamp:
  /// odometry.dropped); `reason` says why.
  bool skipped = false;
  std::string reason;
  OdometryUpdate odometry;
  /// The keyframe's insertion and loop closure (inserted is false on other frames).
  KeyframeInsertion keyframe;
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
  const KeyframeMapper& mapper() const { return mapper_; }
  const Odometry& odometry() const { return odometry_; }
  const PipelineSettings& settings() const { return settings_; }
  /// Every tracked frame's camera pose in the map frame, loop-closure corrected: a frame moves with
  /// the correction of the keyframe it was tracked against. Frames before an odometry restart keep
  /// the corrections they had then.
  Trajectory trajectory() const;
  /// The same frames at their odometry poses, as without loop closure.
  Trajectory odometryTrajectory() const;
  /// Loops closed over the whole run, restarts included.
  size_t loopsClosed() const { return loops_before_restart_ + mapper_.loopsClosed(); }

private:
  struct TrackedFrame
  {
    double stamp;
    Isometry T_odom_camera;
    long keyframe;  // index in mapper_ of the newest keyframe at the frame, -1 before the first
  };
  Trajectory corrected(const std::vector<TrackedFrame>& frames) const;

  PipelineSettings settings_;
  Odometry odometry_;
  VoxelMap map_;
  KeyframeMapper mapper_;
  std::vector<TrackedFrame> frames_;  // since the last restart
  Trajectory trajectory_before_restart_, odometry_before_restart_;
  size_t loops_before_restart_ = 0;
  // The odometry restarted after losing track since the last keyframe inserted.
  bool lost_since_keyframe_ = false;
};
}  // namespace kinect_mapping
