#include <kinect_mapping/local_model.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "voxel_key.h"

namespace kinect_mapping
{
namespace
{
// Points nearer the camera plane than this (m) cannot be a depth camera's: left out of cloudIn().
constexpr float kMinDepth = 0.05f;

bool valid(const PointNormal& p) { return p.getVector3fMap().allFinite() && p.getNormalVector3fMap().allFinite(); }
}  // namespace

bool parseLocalModelType(const std::string& name, LocalModelType* type)
{
  if (name == "keyframe") *type = LocalModelType::Keyframe;
  else if (name == "window") *type = LocalModelType::Window;
  else if (name == "fused") *type = LocalModelType::Fused;
  else return false;
  return true;
}

std::string toString(LocalModelType type)
{
  switch (type)
  {
    case LocalModelType::Keyframe: return "keyframe";
    case LocalModelType::Window: return "window";
    case LocalModelType::Fused: return "fused";
  }
  return "unknown";
}

LocalModel::LocalModel(const LocalModelSettings& settings) : settings_(settings) {}

void LocalModel::clear() { keyframes_.clear(); }

void LocalModel::add(const CloudNormal& cloud, const Isometry& T_odom_camera)
{
  const size_t capacity = static_cast<size_t>(
      settings_.type == LocalModelType::Keyframe ? 1 : std::max(settings_.keyframes, 1));
  Keyframe keyframe;
  keyframe.T_odom_camera = T_odom_camera;
  keyframe.points.reserve(cloud.size());
  const Eigen::Affine3f T = T_odom_camera.cast<float>();
  for (const PointNormal& p : cloud.points)
  {
    if (!valid(p)) continue;
    PointNormal q = p;
    q.getVector3fMap() = T * p.getVector3fMap();
    q.getNormalVector3fMap() = T.linear() * p.getNormalVector3fMap();
    keyframe.points.push_back(q);
  }
  keyframes_.push_back(std::move(keyframe));
  while (keyframes_.size() > capacity) keyframes_.pop_front();
  if (settings_.max_distance > 0.0)
  {
    const Eigen::Vector3d newest = T_odom_camera.translation();
    keyframes_.erase(std::remove_if(keyframes_.begin(), keyframes_.end() - 1,
                                    [&](const Keyframe& k) {
                                      return (k.T_odom_camera.translation() - newest).norm() > settings_.max_distance;
                                    }),
                     keyframes_.end() - 1);
  }
}

CloudNormal::Ptr LocalModel::cloudIn(const Isometry& T_odom_camera) const
{
  auto result = std::make_shared<CloudNormal>();
  const Eigen::Affine3f T_camera_odom = T_odom_camera.inverse().cast<float>();
  const auto emit = [&](const Eigen::Vector3f& position, const Eigen::Vector3f& normal, const PointNormal& look) {
    const Eigen::Vector3f p = T_camera_odom * position;
    if (p.z() < kMinDepth) return;
    PointNormal q = look;
    q.getVector3fMap() = p;
    q.getNormalVector3fMap() = T_camera_odom.linear() * normal;
    result->push_back(q);
  };
  if (settings_.type != LocalModelType::Fused)
  {
    size_t total = 0;
    for (const Keyframe& k : keyframes_) total += k.points.size();
    result->reserve(total);
    for (const Keyframe& k : keyframes_)
      for (const PointNormal& p : k.points) emit(p.getVector3fMap(), p.getNormalVector3fMap(), p);
  }
  else
  {
    // One point per voxel: the mean position and mean normal (its sign set by the newest
    // observation) of the keyframes' points in it. Measured on the simulated loop, this beat both
    // the window and a fusion along each point's normal (which rounds the edges ICP holds on to):
    // the target's own plane fit (icp/target_plane_radius) does the averaging across views.
    // The color is the mean of the points that have one (all channels zero is none), as the
    // downsampling's is: the color of the mean position, which the photometric term of ICP
    // compares, where the newest point's would be of a point up to a voxel away.
    struct Cell
    {
      Eigen::Vector3f position_sum = Eigen::Vector3f::Zero();
      Eigen::Vector3f normal_sum = Eigen::Vector3f::Zero();
      Eigen::Vector3f color_sum = Eigen::Vector3f::Zero();
      int count = 0;
      int colored = 0;
      const PointNormal* newest = nullptr;
    };
    std::unordered_map<uint64_t, Cell> cells;
    size_t total = 0;
    for (const Keyframe& k : keyframes_) total += k.points.size();
    cells.reserve(total);
    std::vector<uint64_t> order;  // first-seen (newest first) order: the same cloud on every run
    order.reserve(total);
    const float inv_leaf = static_cast<float>(1.0 / std::max(settings_.voxel_size, 1e-4));
    for (auto k = keyframes_.rbegin(); k != keyframes_.rend(); ++k)
      for (const PointNormal& p : k->points)
      {
        const uint64_t key = voxelKey(p.getVector3fMap(), inv_leaf);
        Cell& cell = cells[key];
        if (cell.count == 0)
        {
          order.push_back(key);
          cell.newest = &p;
        }
        const Eigen::Vector3f n = p.getNormalVector3fMap();
        cell.normal_sum += cell.newest->getNormalVector3fMap().dot(n) < 0.f ? -n : n;
        cell.position_sum += p.getVector3fMap();
        ++cell.count;
        if (p.r != 0 || p.g != 0 || p.b != 0)
        {
          cell.color_sum += Eigen::Vector3f(p.r, p.g, p.b);
          ++cell.colored;
        }
      }
    result->reserve(order.size());
    for (const uint64_t key : order)
    {
      const Cell& cell = cells[key];
      const float length = cell.normal_sum.norm();
      PointNormal look = *cell.newest;
      if (cell.colored > 0)
      {
        // Means of channels in [0, 255]: adding 0.5 and truncating rounds to nearest.
        const Eigen::Vector3f color = cell.color_sum / static_cast<float>(cell.colored);
        look.r = static_cast<uint8_t>(color.x() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
        look.g = static_cast<uint8_t>(color.y() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
        look.b = static_cast<uint8_t>(color.z() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
      }
      emit(cell.position_sum / static_cast<float>(cell.count),
           length > 1e-6f ? Eigen::Vector3f(cell.normal_sum / length) : cell.newest->getNormalVector3fMap(),
           look);
    }
  }
  result->width = static_cast<uint32_t>(result->size());
  result->height = 1;
  result->is_dense = true;
  return result;
}

size_t LocalModel::bytes() const
{
  size_t total = 0;
  for (const Keyframe& k : keyframes_) total += k.points.points.capacity() * sizeof(PointNormal);
  return total;
}
}  // namespace kinect_mapping
