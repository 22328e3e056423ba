#pragma once
/// The live map behind the map accumulator nodelet: registered keyframes go into the voxel map on
/// a worker thread of its own, loop closure runs over them there and the map is rebuilt from the
/// corrected poses; beside it, the odometry trajectory for ~save_trajectory, pause, reset, a prior
/// map and the figures for /diagnostics. Thread-safe: every method may be called from any thread.
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include <kinect_mapping/loop_closure.h>
#include <kinect_mapping/map_io.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>
#include <kinect_mapping/voxel_map.h>

namespace kinect_mapping
{
struct MapAccumulatorSettings
{
  VoxelMapSettings map;
  LoopClosureSettings loop_closure;
  /// Keyframes waiting for the worker at most: each holds its cloud (a few MB). When loop closure
  /// or a rebuild falls behind the keyframes, the oldest waiting one is dropped (the odometry
  /// still links the ones around it), rather than memory growing with the backlog.
  size_t max_pending_keyframes = 4;
  /// Frames in which the camera moved less add no pose to the trajectory: a camera standing still
  /// must not grow memory with time. Well below the odometry's jitter on a moving camera.
  double trajectory_min_translation = 1e-3;  ///< m
  double trajectory_min_rotation = 1e-3;     ///< rad
  /// The worker's nice value above its creator's: loop closure and rebuilds take the CPU the
  /// odometry leaves, and on a loaded machine the queue overflows rather than the odometry falling
  /// behind the camera.
  int worker_nice_increment = 10;
};

/// A registered keyframe handed to the accumulator.
struct AccumulatorKeyframe
{
  CloudNormal::ConstPtr cloud;  ///< camera frame
  double stamp = 0.0;           ///< s, as the trajectory's poses are stamped
  /// On the worker, when the keyframe's turn comes: the camera's odometry pose and the transform
  /// from the camera to the frame the path is of. May block (a mount still to arrive); false (or
  /// none given) skips the keyframe.
  std::function<bool(Isometry* T_odom_camera, Isometry* T_camera_path)> locate;
  /// On the worker once the keyframe is in (the map, or only the pose graph for a revisit), under
  /// the accumulator's lock so that no clear() comes between: every keyframe's corrected pose, of
  /// the path's frame. Must not call the accumulator.
  std::function<void(const Trajectory& path)> inserted;
  /// The odometry lost track and restarted since the keyframe before (see KeyframeMapper::maps).
  bool after_tracking_loss = false;
};

/// What add() did with a keyframe.
struct AccumulatorAdmission
{
  /// Queued; false while paused.
  bool queued = false;
  /// The queue was full: its oldest keyframe, stamped `dropped_stamp`, was dropped for this one.
  bool dropped = false;
  double dropped_stamp = 0.0;
  /// Keyframes dropped so far.
  size_t dropped_total = 0;
};

/// A loop closure, reported before the map is rebuilt for it.
struct AccumulatorLoopClosure
{
  size_t keyframe = 0;      ///< the closing keyframe's index in the pose graph
  size_t loops_closed = 0;  ///< since the last clear
  Isometry T_map_odom = Isometry::Identity();
  double check_ms = 0.0;
  double optimize_ms = 0.0;
};

/// The rebuild after a loop closure; not reported when a clear or a prior made it moot.
struct AccumulatorRebuild
{
  bool success = false;
  std::string error;
  size_t keyframes = 0;
  double seconds = 0.0;
};

/// Relocalizing (keyframes join only the pose graph after a loss of tracking) started or ended.
struct AccumulatorRelocalization
{
  bool started = false;
  /// Ended by a loop closure; otherwise max_relocalization_keyframes passed without one.
  bool by_loop_closure = false;
  double stamp = 0.0;  ///< of the keyframe at which it started or ended
};

/// Calls from the accumulator to its owner; each may be empty.
struct MapAccumulatorCallbacks
{
  /// In clear(), under the accumulator's lock: the map, the path and the trajectory are empty.
  /// Must not call the accumulator.
  std::function<void()> cleared;
  /// On the worker, under the lock, when a publish is due and the map changed: whether the cloud
  /// is wanted at all; when not, the change stays pending for the next publish. Empty: wanted.
  /// Must not call the accumulator.
  std::function<bool()> map_wanted;
  /// On the worker, off the lock: the map as it was when the publish was due.
  std::function<void(Cloud::Ptr map)> publish_map;
  std::function<void(const AccumulatorLoopClosure& closure)> loop_closed;
  std::function<void(const AccumulatorRebuild& rebuild)> rebuilt;
  std::function<void(const AccumulatorRelocalization& relocalization)> relocalization;
  /// Problems the owner should log that need nothing else of it.
  std::function<void(const std::string& message)> warning;
};

/// The figures /diagnostics reports.
struct MapAccumulatorStats
{
  size_t points = 0;  ///< shown voxels (VoxelMap::size)
  size_t bytes = 0;
  size_t voxels = 0;     ///< stored voxels, unconfirmed ones included
  size_t keyframes = 0;  ///< in the map
  size_t loops_closed = 0;
  /// Keyframes that were revisits (not in the map), in the pose graph, and dropped from the queue.
  size_t revisits = 0;
  size_t graph_keyframes = 0;
  /// The pose graph's nodes not culled (map keyframes and the newest keyframe) and its edges: what
  /// an optimization costs.
  size_t graph_nodes = 0;
  size_t graph_edges = 0;
  size_t keyframes_dropped = 0;
  size_t loop_closure_bytes = 0;
  bool relocalizing = false;
};

/// A prior map read by loadPrior().
struct AccumulatorPrior
{
  bool success = false;
  std::string error;
  size_t points = 0;
  size_t voxels = 0;
  double seconds = 0.0;  ///< reading and inserting
};

class MapAccumulator
{
public:
  /// Starts the worker.
  MapAccumulator(const MapAccumulatorSettings& settings, MapAccumulatorCallbacks callbacks);
  /// Stops the worker after the keyframe in work, if any; the waiting ones are dropped.
  ~MapAccumulator();
  MapAccumulator(const MapAccumulator&) = delete;
  MapAccumulator& operator=(const MapAccumulator&) = delete;

  /// Queues a keyframe for the worker, unless paused (see AccumulatorAdmission).
  AccumulatorAdmission add(AccumulatorKeyframe keyframe);
  /// Adds a tracked frame's camera pose to the odometry trajectory unless it moved too little
  /// since the last one (see MapAccumulatorSettings::trajectory_min_*). `after_tracking_loss`: the
  /// odometry lost track and restarted since the last keyframe was added (see
  /// KeyframeMapper::correctedSegments).
  void recordPose(double stamp, const Isometry& T_odom_camera, bool after_tracking_loss = false);
  /// Empties the map, the path, the trajectory and the queue, and forgets the loop closures: a
  /// keyframe in work belongs to the map before and is not inserted.
  void clear();

  /// Stops queueing keyframes; returns whether it was paused already.
  bool pause();
  /// Queues keyframes again; returns whether it was paused.
  bool resume();
  bool paused() const;

  /// Has the worker hand the map to publish_map if it changed since it last did.
  void requestPublish();
  /// The map as a cloud (see VoxelMap::toCloud).
  Cloud::Ptr toCloud(double voxel_size = 0.0) const;
  /// Writes toCloud(voxel_size) to `path` atomically (saveCloudAtomically), as `format` says ("pcd",
  /// "ply", or empty: the path's extension). A format it cannot tell or a negative voxel size is
  /// refused before the map is touched: `refused` tells that from a failed write.
  SaveResult saveMap(const std::string& path, const std::string& format = "", double voxel_size = 0.0,
                     bool* refused = nullptr) const;
  /// Writes correctedTrajectory() to `path` atomically (saveTrajectoryAtomically), and the
  /// otherSegments() into trajectory_segments/ beside it (saveTrajectorySegments).
  SaveResult saveTrajectory(const std::string& path) const;
  /// Writes the map to `path` atomically if it changed since the last autosave (a clear counts);
  /// false, with nothing written, when it had not.
  bool autosave(const std::string& path, MapFileFormat format, SaveResult* result);
  /// Reads a map saved before (see loadCloud) and adds it as the prior (VoxelMap::insertPrior).
  AccumulatorPrior loadPrior(const std::string& path);

  /// The loop-closure correction: map -> odom, the identity until a loop is closed.
  Isometry mapToOdom() const;
  /// The camera's odometry poses since the last clear (T_odom_camera).
  Trajectory odometryTrajectory() const;
  /// The same poses in the map frame, each corrected through the keyframe it was tracked against,
  /// of the main trajectory segment (KeyframeMapper::correctedSegments): after a loss of tracking
  /// that no loop placed, the poses are in otherSegments().
  Trajectory correctedTrajectory() const;
  /// The segments that no loop placed with the main one, in order, each in the frame its odometry
  /// guessed.
  std::vector<Trajectory> otherSegments() const;
  MapAccumulatorStats stats() const;
  const MapAccumulatorSettings& settings() const;

private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};
}  // namespace kinect_mapping
