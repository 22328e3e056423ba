#pragma once
// What a run over a bag gives: per-frame statistics, the trajectories, loop closure and memory.
#include <cstddef>
#include <string>
#include <vector>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/trajectory.h>

namespace kinect_mapping
{
namespace map_bag
{
struct FrameStats
{
  double stamp = 0.0;
  bool skipped = false;
  bool tracked = false;
  int inliers = 0;
  double fitness = 0.0;
  bool converged = false;
  size_t map_points = 0;
  StageTimes times;
};

// What loop closure did over the run.
struct LoopStats
{
  size_t loops_closed = 0;
  std::vector<double> check_ms;     // per verified candidate: features (first use), FBR, ICP
  std::vector<double> keyframe_ms;  // per keyframe with candidates: all its checks
  std::vector<double> optimize_ms;  // per optimization
  std::vector<double> rebuild_ms;   // per rebuild of the map
};

// The memory the map and loop closure hold at one moment of the run (the progress's memory lines).
struct MemorySample
{
  double seconds = 0.0;  // bag time since the first frame
  size_t frames = 0;
  size_t map_points = 0, map_bytes = 0, map_keyframes = 0;
  size_t graph_keyframes = 0, kept_keyframes = 0, loop_closure_bytes = 0;
  size_t graph_nodes = 0, graph_edges = 0;  // what an optimization works on (revisits are culled)
  size_t resident_bytes = 0;
};

struct RunResult
{
  std::string depth_topic;
  std::string camera_frame;  // the depth images' frame_id
  // The map frame's pose of the first camera frame, in which the pipeline maps: the mount.
  Isometry T_map_first_camera = Isometry::Identity();
  std::string mount_source;
  // Every 15 s of bag time and at the end.
  std::vector<MemorySample> memory;
  size_t total = 0;  // depth images in the selected time range
  std::vector<FrameStats> frames;
  Trajectory trajectory;           // loop-closure corrected, the main segment
  Trajectory odometry_trajectory;  // the odometry's poses of the same frames
  // The other segments (MappingPipeline::otherSegments), in order: not placed with the main one.
  std::vector<Trajectory> other_segments;
  Trajectory groundtruth;
  std::string groundtruth_source;
  LoopStats loops;
  double wall_seconds = 0.0;
  bool interrupted = false;
};
}  // namespace map_bag
}  // namespace kinect_mapping
