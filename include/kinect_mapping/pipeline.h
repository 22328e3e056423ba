#pragma once
/// The whole mapping chain in one object, for offline tools: the same core calls, in the same
/// order and with the same settings, as the nodelets make.
#include <map>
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
  /// The final map: rebuilds it if the corrected poses have moved a keyframe by more than half a
  /// map voxel since it was last built (while mapping, a rebuild waits for the larger
  /// map_accumulator/rebuild_tolerance). Returns whether it rebuilt.
  bool settleMap();
  const KeyframeMapper& mapper() const { return mapper_; }
  const Odometry& odometry() const { return odometry_; }
  const PipelineSettings& settings() const { return settings_; }
  /// The camera pose of every tracked frame of the main trajectory segment in the map frame,
  /// loop-closure corrected: a frame moves with the correction of the keyframe it was tracked
  /// against. The main segment is the first keyframe's and every segment a loop joined to it
  /// (KeyframeMapper::segment); frames after a loss of tracking that no loop placed, and after
  /// time went back (a new pass), are in other segments.
  Trajectory trajectory() const;
  /// The same frames at their odometry poses, as without loop closure.
  Trajectory odometryTrajectory() const;
  /// The other segments' poses, by segment number (increasing from 1), each in the frame that
  /// its odometry guessed: they cannot be compared with the main segment's.
  std::map<int, Trajectory> otherSegments() const;
  /// Segments with at least one tracked frame, the main one included.
  size_t segmentCount() const;
  /// Loops closed over the whole run, restarts included.
  size_t loopsClosed() const { return loops_before_restart_ + mapper_.loopsClosed(); }

private:
  struct TrackedFrame
  {
    double stamp;
    Isometry T_odom_camera;
    bool after_loss;  // tracked after a loss of tracking, before the next keyframe was inserted
  };
  struct SegmentPose
  {
    int segment;
    StampedPose corrected, odometry;
  };
  /// The frames since the last restart with their segments and poses.
  std::vector<SegmentPose> segmented() const;

  PipelineSettings settings_;
  // Each frame's organized cloud, only used within process(): its points are reused.
  Cloud organized_;
  Odometry odometry_;
  VoxelMap map_;
  KeyframeMapper mapper_;
  std::vector<TrackedFrame> frames_;  // since the last restart
  std::vector<SegmentPose> before_restart_;
  // Added to the mapper's segment numbers: those of the passes before the last restart come first.
  int segment_offset_ = 0;
  size_t loops_before_restart_ = 0;
  // The odometry restarted after losing track since the last keyframe inserted.
  bool lost_since_keyframe_ = false;
};
}  // namespace kinect_mapping
