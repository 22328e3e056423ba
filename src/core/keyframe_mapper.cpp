#include <kinect_mapping/keyframe_mapper.h>

#include <chrono>

namespace kinect_mapping
{
KeyframeMapper::KeyframeMapper(const LoopClosureSettings& settings) : loop_closure_(settings) {}

LoopClosureUpdate KeyframeMapper::addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera,
                                              double stamp, std::shared_ptr<const FeatureSet> features)
{
  return loop_closure_.addKeyframe(std::move(cloud), T_odom_camera, stamp, std::move(features));
}

bool KeyframeMapper::rebuildNeeded(const VoxelMap& map) const
{
  const std::vector<MapKeyframe>& kept = map.keyframes();
  const std::vector<Isometry>& corrected = poses();
  if (kept.size() != corrected.size()) return false;
  // Half a map voxel at the keyframe's position or, through its rotation, 3 m in front of it.
  const double bound = 0.5 * map.settings().leaf_size;
  for (size_t i = 0; i < kept.size(); ++i)
  {
    const Isometry change = kept[i].T_map_camera.inverse() * corrected[i];
    if (change.translation().norm() > bound || Eigen::AngleAxisd(change.linear()).angle() * 3.0 > bound) return true;
  }
  return false;
}

KeyframeInsertion KeyframeMapper::insertKeyframe(VoxelMap* map, CloudNormal::ConstPtr cloud,
                                                 const Isometry& T_odom_camera, double stamp,
                                                 std::shared_ptr<const FeatureSet> features)
{
  KeyframeInsertion result;
  if (!cloud || cloud->empty())
  {
    result.reason = "the keyframe's cloud is empty";
    return result;
  }
  // The map and the graph hold the same keyframes in the same order: rebuild() takes one pose each.
  if (map->keyframes().size() != size())
  {
    result.reason = "the map holds " + std::to_string(map->keyframes().size()) + " keyframes, loop closure " +
                    std::to_string(size());
    return result;
  }
  if (!map->insertKeyframe(*cloud, T_map_camera(T_odom_camera), stamp))
  {
    result.reason = "the keyframe's pose is not finite";
    return result;
  }
  result.loop_closure = addKeyframe(std::move(cloud), T_odom_camera, stamp, std::move(features));
  result.inserted = true;
  if (result.loop_closure.loops_closed == 0 || !rebuildNeeded(*map)) return result;

  const auto start = std::chrono::steady_clock::now();
  result.rebuilt = map->rebuild(poses(), &result.reason);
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
}  // namespace kinect_mapping
