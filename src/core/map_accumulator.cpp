#include <kinect_mapping/map_accumulator.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include <kinect_mapping/keyframe_mapper.h>
#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/thread_priority.h>

namespace kinect_mapping
{
namespace
{
double secondsSince(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

class MapAccumulator::Impl
{
public:
  Impl(const MapAccumulatorSettings& settings, MapAccumulatorCallbacks callbacks)
    : settings_(settings), callbacks_(std::move(callbacks)), map_(settings.map), mapper_(settings.loop_closure)
  {
    worker_ = std::thread(&Impl::work, this);
  }

  ~Impl()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    work_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

  AccumulatorAdmission add(AccumulatorKeyframe keyframe)
  {
    AccumulatorAdmission admission;
    if (paused_) return admission;
    admission.queued = true;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_.push_back(std::move(keyframe));
      while (pending_.size() > settings_.max_pending_keyframes)
      {
        admission.dropped = true;
        admission.dropped_stamp = pending_.front().stamp;
        // The loss is the next keyframe's too: the odometry between them is as unknown.
        const bool after_tracking_loss = pending_.front().after_tracking_loss;
        pending_.pop_front();
        pending_.front().after_tracking_loss |= after_tracking_loss;
        admission.dropped_total = ++keyframes_dropped_;
      }
    }
    work_.notify_all();
    return admission;
  }

  void recordPose(double stamp, const Isometry& T_odom_camera, bool after_tracking_loss)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // After a loss the pose is in another odometry frame: no step from the one before.
    if (!odometry_trajectory_.empty() && after_tracking_loss == odometry_after_loss_.back())
    {
      const Isometry step = odometry_trajectory_.back().pose.inverse() * T_odom_camera;
      if (step.translation().norm() < settings_.trajectory_min_translation &&
          Eigen::AngleAxisd(step.linear()).angle() < settings_.trajectory_min_rotation)
        return;
    }
    odometry_trajectory_.push_back({stamp, T_odom_camera});
    odometry_after_loss_.push_back(after_tracking_loss);
  }

  void clear()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++generation_;
    pending_.clear();
    map_.clear();
    odometry_trajectory_.clear();
    odometry_after_loss_.clear();
    if (callbacks_.cleared) callbacks_.cleared();
    changed_ = true;
    updateStats();
    loops_ = 0;
    revisits_ = 0;
    relocalizing_ = false;
    std::lock_guard<std::mutex> correction_lock(correction_mutex_);
    T_map_odom_ = Isometry::Identity();
  }

  bool setPaused(bool paused) { return paused_.exchange(paused); }
  bool paused() const { return paused_; }

  void requestPublish()
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      publish_requested_ = true;
    }
    work_.notify_all();
  }

  Cloud::Ptr toCloud(double voxel_size) const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return map_.toCloud(voxel_size);
  }

  SaveResult saveMap(const std::string& path, const std::string& format_name, double voxel_size, bool* refused) const
  {
    SaveResult result;
    MapFileFormat format;
    if (format_name.empty() ? !mapFileFormatFromPath(path, &format) : !parseMapFileFormat(format_name, &format))
      result.message = format_name.empty()
                           ? "cannot tell the format of '" + path + "': name it .pcd or .ply, or give format"
                           : "format must be pcd or ply, got '" + format_name + "'";
    else if (!(voxel_size >= 0.0) || !std::isfinite(voxel_size))
      result.message = "voxel_size must be 0 (the map's) or positive, got " + std::to_string(voxel_size);
    if (refused) *refused = !result.message.empty();
    if (!result.message.empty()) return result;
    return saveCloudAtomically(*toCloud(voxel_size), path, format);
  }

  bool autosave(const std::string& path, MapFileFormat format, SaveResult* result)
  {
    Cloud::Ptr cloud;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::array<size_t, 3> state = {static_cast<size_t>(generation_), map_.keyframes().size(), map_.size()};
      if (state == autosaved_state_) return false;
      autosaved_state_ = state;
      cloud = map_.toCloud();
    }
    *result = saveCloudAtomically(*cloud, path, format);
    return true;
  }

  AccumulatorPrior loadPrior(const std::string& path)
  {
    AccumulatorPrior prior;
    Cloud cloud;
    const auto start = std::chrono::steady_clock::now();
    if (!loadCloud(path, &cloud, &prior.error)) return prior;
    std::lock_guard<std::mutex> lock(mutex_);
    prior.voxels = map_.insertPrior(cloud);
    changed_ = true;
    updateStats();
    prior.success = true;
    prior.points = cloud.size();
    prior.seconds = secondsSince(start);
    return prior;
  }

  Isometry mapToOdom() const
  {
    std::lock_guard<std::mutex> lock(correction_mutex_);
    return T_map_odom_;
  }

  Trajectory odometryTrajectory() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return odometry_trajectory_;
  }

  std::map<int, Trajectory> correctedSegments() const
  {
    Trajectory odometry;
    std::vector<bool> after_loss;
    uint64_t generation = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      odometry = odometry_trajectory_;
      after_loss = odometry_after_loss_;
      generation = generation_;
    }
    // A mapper of the map before a clear that no keyframe has cleared yet corrects nothing.
    std::lock_guard<std::mutex> lock(mapper_mutex_);
    if (mapper_generation_ != generation) return {{0, odometry}};
    return mapper_.correctedSegments(odometry, after_loss);
  }

  Trajectory correctedTrajectory() const
  {
    std::map<int, Trajectory> segments = correctedSegments();
    return segments.count(0) ? std::move(segments[0]) : Trajectory();
  }

  std::vector<Trajectory> otherSegments() const
  {
    std::vector<Trajectory> others;
    for (auto& segment : correctedSegments())
      if (segment.first != 0) others.push_back(std::move(segment.second));
    return others;
  }

  MapAccumulatorStats stats() const
  {
    MapAccumulatorStats stats;
    stats.points = points_;
    stats.bytes = bytes_;
    stats.voxels = voxels_;
    stats.keyframes = keyframes_;
    stats.loops_closed = loops_;
    stats.revisits = revisits_;
    stats.graph_keyframes = graph_keyframes_;
    stats.graph_nodes = graph_nodes_;
    stats.graph_edges = graph_edges_;
    stats.keyframes_dropped = keyframes_dropped_;
    stats.loop_closure_bytes = mapper_bytes_;
    stats.relocalizing = relocalizing_;
    return stats;
  }

  const MapAccumulatorSettings& settings() const { return settings_; }

private:
  // Inserts keyframes and converts the map for publishing, off the caller's threads.
  void work()
  {
    std::string error;
    if (settings_.worker_nice_increment != 0 && !lowerThreadPriority(settings_.worker_nice_increment, &error) &&
        callbacks_.warning)
      callbacks_.warning("the map worker keeps its priority: " + error);
    std::unique_lock<std::mutex> lock(mutex_);
    while (true)
    {
      work_.wait(lock, [this] { return stopping_ || !pending_.empty() || publish_requested_; });
      if (stopping_) return;
      if (!pending_.empty())
      {
        const AccumulatorKeyframe keyframe = std::move(pending_.front());
        pending_.pop_front();
        const uint64_t generation = generation_;
        lock.unlock();
        insert(keyframe, generation);
        releaseFreeMemory();
        lock.lock();
        continue;
      }
      publish_requested_ = false;
      if (!changed_ || (callbacks_.map_wanted && !callbacks_.map_wanted())) continue;
      changed_ = false;
      const Cloud::Ptr cloud = map_.toCloud();
      lock.unlock();
      if (callbacks_.publish_map) callbacks_.publish_map(cloud);
      lock.lock();
    }
  }

  void insert(const AccumulatorKeyframe& keyframe, uint64_t generation)
  {
    Isometry T_odom_camera, T_camera_path;
    if (!keyframe.locate || !keyframe.locate(&T_odom_camera, &T_camera_path)) return;
    // A clear (generation_) clears the mapper here, before the first keyframe of the new map.
    if (generation != mapper_generation_)
    {
      std::lock_guard<std::mutex> lock(mapper_mutex_);
      mapper_.clear();
      mapper_generation_ = generation;
    }
    bool in_map = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // A clear while this keyframe was located: it belongs to the map before.
      if (generation != generation_) return;
      // A revisit of a place the map covers joins only the pose graph: memory grows with the
      // explored volume, not with the time spent in it. So does a keyframe while relocalizing
      // after a loss of tracking: its pose is off by the motion the odometry missed.
      const bool maps_keyframe = mapper_.maps(keyframe.after_tracking_loss);
      const RevisitCheck revisit =
          maps_keyframe ? mapper_.revisit(map_, *keyframe.cloud, T_odom_camera) : RevisitCheck();
      if (maps_keyframe && !revisit.revisit)
      {
        if (!map_.insertKeyframe(*keyframe.cloud, mapper_.T_map_camera(T_odom_camera), keyframe.stamp)) return;
        in_map = true;
        changed_ = true;
      }
      else if (revisit.revisit)
        ++revisits_;
      updateStats();
    }
    // Off the map's lock: verifying a loop (FBR and ICP) takes a fraction of a second.
    const bool was_relocalizing = mapper_.relocalizing();
    std::unique_lock<std::mutex> mapper_lock(mapper_mutex_);
    const LoopClosureUpdate update = mapper_.addKeyframe(keyframe.cloud, T_odom_camera, keyframe.stamp, nullptr,
                                                         in_map, keyframe.after_tracking_loss);
    mapper_lock.unlock();
    relocalizing_ = mapper_.relocalizing();
    if (was_relocalizing != relocalizing_ && callbacks_.relocalization)
      callbacks_.relocalization({relocalizing_, !relocalizing_ && update.loops_closed > 0, keyframe.stamp});
    mapper_bytes_ = mapper_.bytes();
    graph_keyframes_ = mapper_.size();
    graph_nodes_ = mapper_.loopClosure().graph().activeSize();
    graph_edges_ = mapper_.loopClosure().graph().edges().size();
    if (update.loops_closed > 0)
    {
      const Isometry correction = mapper_.T_map_odom();
      {
        std::lock_guard<std::mutex> lock(correction_mutex_);
        T_map_odom_ = correction;
      }
      loops_ = mapper_.loopsClosed();
      if (callbacks_.loop_closed)
        callbacks_.loop_closed(
            {mapper_.size() - 1, mapper_.loopsClosed(), correction, update.check_ms, update.optimize_ms});
      rebuild(generation);
    }
    const Trajectory path = mapper_.keyframePoses(T_camera_path);
    std::lock_guard<std::mutex> lock(mutex_);
    if (generation != generation_) return;
    if (keyframe.inserted) keyframe.inserted(path);
  }

  // Rebuilds a copy of the map at the corrected poses without holding the map's lock (saving,
  // publishing and the callers carry on meanwhile), then swaps it in.
  void rebuild(uint64_t generation)
  {
    VoxelMap copy(map_.settings());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (generation != generation_ || !mapper_.rebuildNeeded(map_)) return;
      // The keyframes' points are shared, not copied; the voxels are made anew.
      copy = map_.withoutVoxels();
    }
    const auto start = std::chrono::steady_clock::now();
    AccumulatorRebuild report;
    if (!copy.rebuild(mapper_.mapPoses(), &report.error))
    {
      if (callbacks_.rebuilt) callbacks_.rebuilt(report);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // Cleared or given a prior meanwhile: the copy is of a map that is gone.
      if (generation != generation_ || copy.keyframes().size() != map_.keyframes().size() ||
          copy.priorSize() != map_.priorSize())
        return;
      map_ = std::move(copy);
      changed_ = true;
      updateStats();
      report.success = true;
      report.keyframes = map_.keyframes().size();
      report.seconds = secondsSince(start);
    }
    if (callbacks_.rebuilt) callbacks_.rebuilt(report);
  }

  // Under mutex_.
  void updateStats()
  {
    points_ = map_.size();
    bytes_ = map_.bytes();
    voxels_ = map_.voxelCount();
    keyframes_ = map_.keyframes().size();
  }

  const MapAccumulatorSettings settings_;
  const MapAccumulatorCallbacks callbacks_;

  // Under mutex_.
  mutable std::mutex mutex_;
  std::condition_variable work_;
  VoxelMap map_;
  std::deque<AccumulatorKeyframe> pending_;
  uint64_t generation_ = 0;  // counts clears: a keyframe queued before one is dropped
  bool publish_requested_ = false, changed_ = false, stopping_ = false;
  // The camera's odometry poses (T_odom_camera): correctedTrajectory() corrects them by the keyframes.
  Trajectory odometry_trajectory_;
  std::vector<bool> odometry_after_loss_;  // per pose of odometry_trajectory_
  std::array<size_t, 3> autosaved_state_{};  // generation, keyframes, points of the last autosave

  // Keyframes and loop closure: changed only by the worker (cleared by it after a clear, see
  // insert()), which reads it without a lock; the others read it under mapper_mutex_.
  mutable std::mutex mapper_mutex_;
  KeyframeMapper mapper_;
  uint64_t mapper_generation_ = 0;

  // The loop-closure correction: set by the worker, read by mapToOdom().
  mutable std::mutex correction_mutex_;
  Isometry T_map_odom_ = Isometry::Identity();

  std::atomic<bool> paused_{false}, relocalizing_{false};
  std::atomic<size_t> points_{0}, bytes_{0}, voxels_{0}, keyframes_{0}, loops_{0};
  std::atomic<size_t> revisits_{0}, graph_keyframes_{0}, graph_nodes_{0}, graph_edges_{0}, keyframes_dropped_{0};
  std::atomic<size_t> mapper_bytes_{0};

  // Last: started once everything above is in place, joined before any of it goes.
  std::thread worker_;
};

MapAccumulator::MapAccumulator(const MapAccumulatorSettings& settings, MapAccumulatorCallbacks callbacks)
  : impl_(std::make_unique<Impl>(settings, std::move(callbacks)))
{
}

MapAccumulator::~MapAccumulator() = default;

AccumulatorAdmission MapAccumulator::add(AccumulatorKeyframe keyframe) { return impl_->add(std::move(keyframe)); }
void MapAccumulator::recordPose(double stamp, const Isometry& T_odom_camera, bool after_tracking_loss)
{
  impl_->recordPose(stamp, T_odom_camera, after_tracking_loss);
}
void MapAccumulator::clear() { impl_->clear(); }
bool MapAccumulator::pause() { return impl_->setPaused(true); }
bool MapAccumulator::resume() { return impl_->setPaused(false); }
bool MapAccumulator::paused() const { return impl_->paused(); }
void MapAccumulator::requestPublish() { impl_->requestPublish(); }
Cloud::Ptr MapAccumulator::toCloud(double voxel_size) const { return impl_->toCloud(voxel_size); }
SaveResult MapAccumulator::saveMap(const std::string& path, const std::string& format, double voxel_size,
                                   bool* refused) const
{
  return impl_->saveMap(path, format, voxel_size, refused);
}
SaveResult MapAccumulator::saveTrajectory(const std::string& path) const
{
  const std::map<int, Trajectory> segments = impl_->correctedSegments();
  std::vector<Trajectory> others;
  for (const auto& segment : segments)
    if (segment.first != 0) others.push_back(segment.second);
  SaveResult result = saveTrajectoryAtomically(segments.count(0) ? segments.at(0) : Trajectory(), path);
  if (!result.success) return result;
  const std::string parent = std::filesystem::path(path).parent_path().string();
  SaveResult rest = saveTrajectorySegments(others, (parent.empty() ? std::string(".") : parent) + "/trajectory_segments");
  if (!rest.success) return rest;
  if (!others.empty()) result.message += "; " + rest.message + " (not placed by a loop)";
  return result;
}
bool MapAccumulator::autosave(const std::string& path, MapFileFormat format, SaveResult* result)
{
  return impl_->autosave(path, format, result);
}
AccumulatorPrior MapAccumulator::loadPrior(const std::string& path) { return impl_->loadPrior(path); }
Isometry MapAccumulator::mapToOdom() const { return impl_->mapToOdom(); }
Trajectory MapAccumulator::odometryTrajectory() const { return impl_->odometryTrajectory(); }
Trajectory MapAccumulator::correctedTrajectory() const { return impl_->correctedTrajectory(); }
std::vector<Trajectory> MapAccumulator::otherSegments() const { return impl_->otherSegments(); }
MapAccumulatorStats MapAccumulator::stats() const { return impl_->stats(); }
const MapAccumulatorSettings& MapAccumulator::settings() const { return impl_->settings(); }
}  // namespace kinect_mapping
