#include <kinect_mapping/keyframe_mapper.h>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace kinect_mapping
{
KeyframeMapper::KeyframeMapper(const LoopClosureSettings& settings) : loop_closure_(settings) {}

void KeyframeMapper::clear()
{
  loop_closure_.clear();
  std::vector<size_t>().swap(map_nodes_);
  relocalizing_keyframes_ = 0;
}

RevisitCheck KeyframeMapper::revisit(const VoxelMap& map, const CloudNormal& cloud,
                                     const Isometry& T_odom_camera) const
{
  RevisitCheck check;
  const VoxelMapSettings& settings = map.settings();
  if (!(settings.revisit_min_overlap <= 1.0) || map.keyframes().size() != map_nodes_.size()) return check;
  const Isometry T_map_query = T_map_camera(T_odom_camera);
  if (!T_map_query.matrix().allFinite()) return check;
  const double min_cos = std::cos(settings.revisit_max_angle_deg * M_PI / 180.0);
  const size_t separation =
      static_cast<size_t>(std::max(loop_closure_.settings().min_keyframe_separation, 1));
  const size_t query = size();
  for (size_t i = 0; i < map_nodes_.size() && map_nodes_[i] + separation <= query; ++i)
  {
    const Isometry& T_map_i = map.keyframes()[i].T_map_camera;
    const double distance = (T_map_i.translation() - T_map_query.translation()).norm();
    if (distance > settings.revisit_radius) continue;
    if (T_map_i.linear().col(2).dot(T_map_query.linear().col(2)) < min_cos) continue;
    if (check.nearest < 0 || distance < check.distance)
    {
      check.nearest = static_cast<long>(i);
      check.distance = distance;
    }
  }
  if (check.nearest < 0) return check;
  check.overlap = map.overlap(cloud, T_map_query);
  check.revisit = check.overlap >= settings.revisit_min_overlap;
  return check;
}

LoopClosureUpdate KeyframeMapper::addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera,
                                              double stamp, std::shared_ptr<const FeatureSet> features, bool in_map,
                                              bool after_tracking_loss)
{
  const size_t node = size();
  const bool after_loss = after_tracking_loss && node > 0;
  loop_closure_.setRelocalizing((after_loss && relocalizes()) || relocalizing_keyframes_ > 0);
  LoopClosureUpdate update = loop_closure_.addKeyframe(std::move(cloud), T_odom_camera, stamp, std::move(features),
                                                       in_map, after_loss);
  if (!update.added) return update;
  if (in_map) map_nodes_.push_back(node);
  if (after_loss && relocalizes())
    relocalizing_keyframes_ = 1;
  else if (relocalizing_keyframes_ > 0)
    ++relocalizing_keyframes_;
  if (relocalizing_keyframes_ > 0 && (update.loops_closed > 0 || relocalizing_keyframes_ >=
                                                                    loop_closure_.settings().max_relocalization_keyframes))
    relocalizing_keyframes_ = 0;
  return update;
}

bool KeyframeMapper::relocalizes() const
{
  const LoopClosureSettings& settings = loop_closure_.settings();
  return settings.enabled && settings.max_relocalization_keyframes > 0;
}

bool KeyframeMapper::maps(bool after_tracking_loss) const
{
  if (relocalizing_keyframes_ > 0) return false;
  return !(after_tracking_loss && size() > 0 && relocalizes());
}

std::vector<Isometry> KeyframeMapper::mapPoses() const
{
  std::vector<Isometry> result;
  result.reserve(map_nodes_.size());
  for (const size_t node : map_nodes_) result.push_back(loop_closure_.T_map_camera(node));
  return result;
}

bool KeyframeMapper::rebuildNeeded(const VoxelMap& map, double tolerance) const
{
  const std::vector<MapKeyframe>& kept = map.keyframes();
  if (kept.size() != map_nodes_.size()) return false;
  // Each rebuild inserts every keyframe again (a third of a second for 26 keyframes), and a camera
  // that keeps revisiting closes a loop at most keyframes, each moving the map by millimetres.
  for (size_t i = 0; i < kept.size(); ++i)
  {
    const Isometry change = kept[i].T_map_camera.inverse() * loop_closure_.T_map_camera(map_nodes_[i]);
    if (change.translation().norm() > tolerance || Eigen::AngleAxisd(change.linear()).angle() * 3.0 > tolerance)
      return true;
  }
  return false;
}

KeyframeInsertion KeyframeMapper::insertKeyframe(VoxelMap* map, CloudNormal::ConstPtr cloud,
                                                 const Isometry& T_odom_camera, double stamp,
                                                 std::shared_ptr<const FeatureSet> features, bool after_tracking_loss)
{
  KeyframeInsertion result;
  if (!cloud || cloud->empty())
  {
    result.reason = "the keyframe's cloud is empty";
    return result;
  }
  // The map holds the map keyframes in the graph's order: rebuild() takes one pose each.
  if (map->keyframes().size() != mapKeyframes())
  {
    result.reason = "the map holds " + std::to_string(map->keyframes().size()) + " keyframes, the mapper " +
                    std::to_string(mapKeyframes());
    return result;
  }
  if (!T_map_camera(T_odom_camera).matrix().allFinite())
  {
    result.reason = "the keyframe's pose is not finite";
    return result;
  }
  const bool maps_keyframe = maps(after_tracking_loss);
  if (maps_keyframe) result.revisit = revisit(*map, *cloud, T_odom_camera);
  if (maps_keyframe && !result.revisit.revisit)
  {
    if (!map->insertKeyframe(*cloud, T_map_camera(T_odom_camera), stamp))
    {
      result.reason = "the keyframe's pose is not finite";
      return result;
    }
    result.in_map = true;
  }
  result.loop_closure =
      addKeyframe(std::move(cloud), T_odom_camera, stamp, std::move(features), result.in_map, after_tracking_loss);
  result.inserted = result.loop_closure.added;
  if (!result.inserted) result.reason = result.loop_closure.reason;
  if (result.loop_closure.loops_closed == 0 || !rebuildNeeded(*map)) return result;

  const auto start = std::chrono::steady_clock::now();
  result.rebuilt = map->rebuild(mapPoses(), &result.reason);
  result.rebuild_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return result;
}

Isometry KeyframeMapper::correction(size_t i) const
{
  return orthonormalized(loop_closure_.T_map_camera(i) * loop_closure_.T_odom_camera(i).inverse());
}

Trajectory KeyframeMapper::keyframePoses(const Isometry& T_camera_frame) const
{
  Trajectory poses;
  poses.reserve(loop_closure_.size());
  for (size_t i = 0; i < loop_closure_.size(); ++i)
    poses.push_back({loop_closure_.stamp(i), orthonormalized(loop_closure_.T_map_camera(i) * T_camera_frame)});
  return poses;
}

std::vector<KeyframeMapper::PlacedPose> KeyframeMapper::placePoses(const Trajectory& odometry,
                                                                   const std::vector<bool>& after_loss) const
{
  std::vector<PlacedPose> placed;
  placed.reserve(odometry.size());
  size_t next = 0;  // the first keyframe after the pose
  for (size_t k = 0; k < odometry.size(); ++k)
  {
    const StampedPose& pose = odometry[k];
    while (next < size() && loop_closure_.stamp(next) <= pose.timestamp) ++next;
    const bool lost = k < after_loss.size() && after_loss[k];
    // The keyframe that places the pose: the newest at or before it, or after a loss the one that
    // followed the loss (at the pose's own stamp when the pose is that keyframe's).
    long owner = static_cast<long>(next) - 1;
    if (lost)
      owner = owner >= 0 && loop_closure_.stamp(static_cast<size_t>(owner)) == pose.timestamp
                  ? owner
                  : (next < size() ? static_cast<long>(next) : -2);
    const int segment = owner >= 0 ? this->segment(static_cast<size_t>(owner)) : owner == -2 ? nextSegment() : 0;
    const Isometry correction = owner >= 0 ? this->correction(static_cast<size_t>(owner))
                                : owner == -2 ? T_map_odom() : Isometry::Identity();
    placed.push_back({segment, {pose.timestamp, orthonormalized(correction * pose.pose)}});
  }
  return placed;
}

std::map<int, Trajectory> KeyframeMapper::correctedSegments(const Trajectory& odometry,
                                                            const std::vector<bool>& after_loss) const
{
  std::map<int, Trajectory> segments;
  for (PlacedPose& pose : placePoses(odometry, after_loss)) segments[pose.segment].push_back(pose.corrected);
  return segments;
}

Trajectory KeyframeMapper::corrected(const Trajectory& odometry) const
{
  Trajectory trajectory;
  trajectory.reserve(odometry.size());
  size_t next = 0;  // the first keyframe after the pose
  Isometry correction = Isometry::Identity();
  for (const StampedPose& pose : odometry)
  {
    for (; next < loop_closure_.size() && loop_closure_.stamp(next) <= pose.timestamp; ++next)
      correction = this->correction(next);
    trajectory.push_back({pose.timestamp, orthonormalized(correction * pose.pose)});
  }
  return trajectory;
}
}  // namespace kinect_mapping
