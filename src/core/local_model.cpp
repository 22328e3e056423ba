#include <kinect_mapping/local_model.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "depth_noise.h"
#include "radix_sort.h"
#include "voxel_key.h"

namespace kinect_mapping
{
namespace
{
// Points nearer the camera plane than this (m) cannot be a depth camera's: left out of cloudIn().
constexpr float kMinDepth = 0.05f;

bool valid(const PointNormal& p) { return p.getVector3fMap().allFinite() && p.getNormalVector3fMap().allFinite(); }

// The tangent of a half field of view widened by `margin_deg`; infinite once that reaches 90 deg.
float widened(float tan_half_angle, double margin_deg)
{
  const double angle = std::atan(tan_half_angle) + margin_deg * M_PI / 180.0;
  return angle >= M_PI / 2 ? std::numeric_limits<float>::infinity() : static_cast<float>(std::tan(angle));
}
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

void LocalModel::clear()
{
  keyframes_.clear();
  view_tan_x_ = view_tan_y_ = 0.f;
}

void LocalModel::add(const CloudNormal& cloud, const Isometry& T_odom_camera)
{
  const size_t capacity = static_cast<size_t>(
      settings_.type == LocalModelType::Keyframe ? 1 : std::max({settings_.keyframes, settings_.kept_keyframes, 1}));
  Keyframe keyframe;
  keyframe.T_odom_camera = T_odom_camera;
  keyframe.points.reserve(cloud.size());
  keyframe.weights.reserve(cloud.size());
  const Eigen::Affine3f T = T_odom_camera.cast<float>();
  view_tan_x_ = view_tan_y_ = 0.f;
  for (const PointNormal& p : cloud.points)
  {
    if (!valid(p)) continue;
    if (p.z >= kMinDepth)
    {
      view_tan_x_ = std::max(view_tan_x_, std::fabs(p.x) / p.z);
      view_tan_y_ = std::max(view_tan_y_, std::fabs(p.y) / p.z);
    }
    PointNormal q = p;
    q.getVector3fMap() = T * p.getVector3fMap();
    q.getNormalVector3fMap() = T.linear() * p.getNormalVector3fMap();
    keyframe.points.push_back(q);
    keyframe.bounds.extend(q.getVector3fMap());
    keyframe.weights.push_back(settings_.depth_noise_weighting ? static_cast<float>(depth_noise::weight(p.z)) : 1.f);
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
  // Less of the model is in view than out of it (a third to a half on the simulated loop), and
  // every point in it costs its plane fit and its place in the kd-tree at each keyframe.
  const float tan_x = widened(view_tan_x_, settings_.view_margin_deg);
  const float tan_y = widened(view_tan_y_, settings_.view_margin_deg);
  const auto inView = [&](const Eigen::Vector3f& p) {
    return p.z() >= kMinDepth && std::fabs(p.x()) <= tan_x * p.z() && std::fabs(p.y()) <= tan_y * p.z();
  };
  const auto emit = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& normal, const PointNormal& look) {
    PointNormal q = look;
    q.getVector3fMap() = p;
    q.getNormalVector3fMap() = T_camera_odom.linear() * normal;
    result->push_back(q);
  };
  // The keyframes with points in view, newest first: a keyframe whose points' box lies wholly
  // outside one side of the view (all eight corners) has none.
  const auto outOfView = [&](const Keyframe& k) {
    if (k.bounds.isEmpty()) return true;
    int behind = 0, right = 0, left = 0, below = 0, above = 0;
    for (int c = 0; c < 8; ++c)
    {
      const Eigen::Vector3f p = T_camera_odom * k.bounds.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c));
      behind += p.z() < kMinDepth;
      right += p.x() > tan_x * p.z();
      left += -p.x() > tan_x * p.z();
      below += p.y() > tan_y * p.z();
      above += -p.y() > tan_y * p.z();
    }
    return behind == 8 || right == 8 || left == 8 || below == 8 || above == 8;
  };
  std::vector<size_t> chosen;
  for (size_t i = keyframes_.size(); i-- > 0;)
    if (i + 1 == keyframes_.size() || !outOfView(keyframes_[i])) chosen.push_back(i);
  // Beyond `keyframes`, the newest and those facing most nearly its way: on a camera turning back
  // and forth, the views of the same wall from the swing before, whose drift is bounded, rather
  // than the recent ones at the edge of the view (measured in docs/accuracy.md).
  const size_t most = static_cast<size_t>(std::max(settings_.keyframes, 1));
  if (chosen.size() > most)
  {
    const Eigen::Vector3d axis = keyframes_.back().T_odom_camera.linear().col(2);
    const auto facing = [&](size_t i) { return keyframes_[i].T_odom_camera.linear().col(2).dot(axis); };
    std::stable_sort(chosen.begin() + 1, chosen.end(), [&](size_t a, size_t b) { return facing(a) > facing(b); });
    chosen.resize(most);
    std::sort(chosen.begin(), chosen.end(), std::greater<size_t>());
  }
  size_t total = 0;
  for (const size_t i : chosen) total += keyframes_[i].points.size();
  if (settings_.type != LocalModelType::Fused)
  {
    result->reserve(total);
    for (auto i = chosen.rbegin(); i != chosen.rend(); ++i)
      for (const PointNormal& p : keyframes_[*i].points)
      {
        const Eigen::Vector3f seen = T_camera_odom * p.getVector3fMap();
        if (inView(seen)) emit(seen, p.getNormalVector3fMap(), p);
      }
  }
  else
  {
    // One point per voxel: the mean position and mean normal (its sign set by the newest
    // observation) of the keyframes' points in it, weighted by depth_noise_weighting. Measured on
    // the simulated loop, this beat both the window and a fusion along each point's normal (which
    // rounds the edges ICP holds on to): the target's own plane fit (icp/target_plane_radius) does
    // the averaging across views.
    // The color is the mean of the points that have one (all channels zero is none), as the
    // downsampling's is: the color of the mean position, which the photometric term of ICP
    // compares, where the newest point's would be of a point up to a voxel away.
    // The points in view are sorted by voxel, newest keyframe first within one (a stable sort),
    // and each voxel is one run of the array: no allocation per voxel, as a hash map's nodes are.
    struct Entry
    {
      uint64_t key;
      const PointNormal* point;
      float weight;
    };
    std::vector<Entry> entries;
    entries.reserve(total);
    const float inv_leaf = static_cast<float>(1.0 / std::max(settings_.voxel_size, 1e-4));
    for (const size_t index : chosen)
    {
      const Keyframe& k = keyframes_[index];
      for (size_t i = 0; i < k.points.size(); ++i)
      {
        const PointNormal& p = k.points[i];
        if (inView(T_camera_odom * p.getVector3fMap()))
          entries.push_back({voxelKey(p.getVector3fMap(), inv_leaf), &p, k.weights[i]});
      }
    }
    stableSortByKey(&entries, [](const Entry& e) { return e.key; });
    result->reserve(entries.size() / 2);
    for (size_t begin = 0; begin < entries.size();)
    {
      const PointNormal& newest = *entries[begin].point;
      Eigen::Vector3f position_sum = Eigen::Vector3f::Zero(), normal_sum = Eigen::Vector3f::Zero();
      Eigen::Vector3f color_sum = Eigen::Vector3f::Zero();
      int colored = 0;
      float weight_sum = 0.f;
      size_t end = begin;
      for (; end < entries.size() && entries[end].key == entries[begin].key; ++end)
      {
        const PointNormal& p = *entries[end].point;
        const float w = entries[end].weight;
        const Eigen::Vector3f n = p.getNormalVector3fMap();
        normal_sum += w * (newest.getNormalVector3fMap().dot(n) < 0.f ? -n : n);
        position_sum += w * p.getVector3fMap();
        weight_sum += w;
        if (p.r != 0 || p.g != 0 || p.b != 0)
        {
          color_sum += Eigen::Vector3f(p.r, p.g, p.b);
          ++colored;
        }
      }
      begin = end;
      const Eigen::Vector3f seen = T_camera_odom * Eigen::Vector3f(position_sum / weight_sum);
      // A voxel on the margin's edge or at the near limit may have its mean just outside.
      if (!(seen.z() >= kMinDepth)) continue;
      PointNormal look = newest;
      if (colored > 0)
      {
        // Means of channels in [0, 255]: adding 0.5 and truncating rounds to nearest.
        const Eigen::Vector3f color = color_sum / static_cast<float>(colored);
        look.r = static_cast<uint8_t>(color.x() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
        look.g = static_cast<uint8_t>(color.y() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
        look.b = static_cast<uint8_t>(color.z() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
      }
      const float length = normal_sum.norm();
      emit(seen, length > 1e-6f ? Eigen::Vector3f(normal_sum / length) : newest.getNormalVector3fMap(), look);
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
