#include <kinect_mapping/voxel_map.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "voxel_key.h"

namespace kinect_mapping
{
namespace
{
bool finite(const Isometry& T) { return T.matrix().allFinite(); }

// Beyond this (m) from the origin a point is dropped before its voxel key: the float-to-integer
// conversion of a huge coordinate is undefined, and 21 bits per axis hold +-10 km at 1 cm anyway.
constexpr float kMaxCoordinate = 1e4f;
// Also false for NaN.
bool inRange(const Eigen::Vector3f& p) { return (p.array().abs() <= kMaxCoordinate).all(); }

uint8_t channel(float value) { return static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L)); }
}  // namespace

VoxelMap::VoxelMap(const VoxelMapSettings& settings)
  : settings_(settings),
    inv_leaf_(1.0f / static_cast<float>(settings.voxel_size)),
    inv_cell_(1.0f / static_cast<float>(std::max(settings.revisit_cell, settings.voxel_size)))
{
  if (settings_.prune_after_keyframes > 0 && settings_.min_hits > 1)
    unconfirmed_.resize(static_cast<size_t>(settings_.prune_after_keyframes) + 1);
}

bool VoxelMap::insertKeyframe(const CloudNormal& cloud, const Isometry& T_map_camera, double stamp)
{
  if (!finite(T_map_camera)) return false;
  MapKeyframe keyframe;
  keyframe.stamp = stamp;
  keyframe.T_map_camera = T_map_camera;
  size_t valid = 0;
  for (const auto& point : cloud.points) valid += point.getVector3fMap().allFinite();
  auto points = std::make_shared<std::vector<MapKeyframe::Point>>();
  points->reserve(valid);
  for (const auto& point : cloud.points)
  {
    const Eigen::Vector3f p = point.getVector3fMap();
    if (p.allFinite()) points->push_back({p, point.r, point.g, point.b, 255});
  }
  keyframe.points = std::move(points);
  keyframes_.push_back(std::move(keyframe));
  insertPoints(keyframes_.back());
  return true;
}

void VoxelMap::insertPoints(const MapKeyframe& keyframe)
{
  ++sequence_;
  unconfirmed_in_newest_ = 0;
  const uint32_t min_hits = static_cast<uint32_t>(settings_.min_hits);
  const uint32_t period = static_cast<uint32_t>(unconfirmed_.size());  // prune_after_keyframes + 1, or 0
  std::vector<uint64_t>* candidates = period > 0 ? &unconfirmed_[sequence_ % period] : nullptr;

  const Eigen::Matrix3f R = keyframe.T_map_camera.linear().cast<float>();
  const Eigen::Vector3f t = keyframe.T_map_camera.translation().cast<float>();
  for (const MapKeyframe::Point& point : *keyframe.points)
  {
    const Eigen::Vector3f p = R * point.position + t;
    if (!inRange(p))
    {
      ++out_of_range_;
      continue;
    }
    const uint64_t key = voxelKey(p, inv_leaf_);
    Voxel& voxel = voxels_[key];
    // Hits count keyframes, not points: a noisy keyframe can put several points into one voxel.
    if (voxel.last_keyframe != sequence_)
    {
      voxel.last_keyframe = sequence_;
      ++voxel.hits;
      if (voxel.hits == min_hits)
      {
        ++confirmed_;
        confirm(p);
      }
      else if (voxel.hits < min_hits)
      {
        ++unconfirmed_in_newest_;
        if (candidates) candidates->push_back(key);
      }
    }
    // Running means rather than sums: a float sum of many hits far from the origin loses the
    // centimetres the voxel is about.
    ++voxel.points;
    const float weight = 1.0f / static_cast<float>(voxel.points);
    voxel.position += (p - voxel.position) * weight;
    voxel.color += (Eigen::Vector3f(point.r, point.g, point.b) - voxel.color) * weight;
  }

  if (!candidates || sequence_ < period) return;
  // The keyframe prune_after_keyframes before this one: its voxels that no keyframe since has
  // seen, and that are still unconfirmed, go.
  const uint32_t stale = sequence_ + 1 - period;
  std::vector<uint64_t>& list = unconfirmed_[stale % period];
  for (const uint64_t key : list)
  {
    const auto it = voxels_.find(key);
    if (it != voxels_.end() && it->second.last_keyframe == stale && it->second.hits < min_hits) voxels_.erase(it);
  }
  list.clear();
}

bool VoxelMap::rebuild(const std::vector<Isometry>& T_map_camera, std::string* error)
{
  const auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (T_map_camera.size() != keyframes_.size())
    return fail(std::to_string(T_map_camera.size()) + " poses for " + std::to_string(keyframes_.size()) +
                " keyframes");
  for (size_t i = 0; i < T_map_camera.size(); ++i)
    if (!finite(T_map_camera[i])) return fail("the pose of keyframe " + std::to_string(i) + " is not finite");
  clearVoxels();
  insertPriorPoints(0);
  for (size_t i = 0; i < keyframes_.size(); ++i)
  {
    keyframes_[i].T_map_camera = T_map_camera[i];
    insertPoints(keyframes_[i]);
  }
  return true;
}

size_t VoxelMap::insertPrior(const Cloud& cloud)
{
  // A new vector rather than appending: copies of this map share the old one.
  auto prior = prior_ ? std::make_shared<std::vector<MapKeyframe::Point>>(*prior_)
                      : std::make_shared<std::vector<MapKeyframe::Point>>();
  const size_t first = prior->size();
  for (const Point& point : cloud.points)
  {
    if (!point.getVector3fMap().allFinite()) continue;
    if (!inRange(point.getVector3fMap()))
    {
      ++out_of_range_;
      continue;
    }
    prior->push_back({point.getVector3fMap(), point.r, point.g, point.b, 255});
  }
  prior_ = std::move(prior);
  return insertPriorPoints(first);
}

size_t VoxelMap::insertPriorPoints(size_t first)
{
  // A saved map holds only what was shown: voxels confirmed then, or seen by the newest keyframe
  // of the time. Both count as confirmed now, or a restart would prune the map it continues.
  const uint32_t min_hits = static_cast<uint32_t>(std::max(settings_.min_hits, 1));
  size_t confirmed = 0;
  const size_t count = priorSize();
  for (size_t i = first; i < count; ++i)
  {
    const MapKeyframe::Point& point = (*prior_)[i];
    Voxel& voxel = voxels_[voxelKey(point.position, inv_leaf_)];
    if (voxel.hits < min_hits)
    {
      // Shown already as seen by the newest keyframe: counted in unconfirmed_in_newest_.
      if (voxel.hits > 0 && voxel.last_keyframe == sequence_) --unconfirmed_in_newest_;
      voxel.hits = min_hits;
      ++confirmed_;
      ++confirmed;
      confirm(point.position);
    }
    ++voxel.points;
    const float weight = 1.0f / static_cast<float>(voxel.points);
    voxel.position += (point.position - voxel.position) * weight;
    voxel.color += (Eigen::Vector3f(point.r, point.g, point.b) - voxel.color) * weight;
  }
  return confirmed;
}

void VoxelMap::confirm(const Eigen::Vector3f& position) { ++cells_[voxelKey(position, inv_cell_)]; }

double VoxelMap::overlap(const CloudNormal& cloud, const Isometry& T_map_camera) const
{
  if (!finite(T_map_camera) || cells_.empty()) return 0.0;
  constexpr size_t kMaxTested = 2000;
  size_t valid = 0;
  for (const auto& point : cloud.points) valid += point.getVector3fMap().allFinite();
  if (valid == 0) return 0.0;
  const size_t stride = (valid + kMaxTested - 1) / kMaxTested;
  const Eigen::Matrix3f R = T_map_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_map_camera.translation().cast<float>();
  const float cell = 1.0f / inv_cell_;
  size_t tested = 0, near = 0, index = 0;
  for (const auto& point : cloud.points)
  {
    if (!point.getVector3fMap().allFinite() || index++ % stride != 0) continue;
    const Eigen::Vector3f p = R * point.getVector3fMap() + t;
    ++tested;
    if (!inRange(p)) continue;
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz)
          found = cells_.count(voxelKey(p + cell * Eigen::Vector3f(dx, dy, dz), inv_cell_)) > 0;
    near += found;
  }
  return tested > 0 ? static_cast<double>(near) / static_cast<double>(tested) : 0.0;
}

VoxelMap VoxelMap::withoutVoxels() const
{
  VoxelMap copy(settings_);
  copy.keyframes_ = keyframes_;
  copy.prior_ = prior_;
  return copy;
}

void VoxelMap::clearVoxels()
{
  // Assigning an empty table releases the buckets too (clear() keeps them).
  voxels_ = {};
  cells_ = {};
  for (std::vector<uint64_t>& list : unconfirmed_) std::vector<uint64_t>().swap(list);
  sequence_ = 0;
  confirmed_ = 0;
  unconfirmed_in_newest_ = 0;
}

void VoxelMap::clear()
{
  clearVoxels();
  std::vector<MapKeyframe>().swap(keyframes_);
  prior_.reset();
  out_of_range_ = 0;
}

Cloud::Ptr VoxelMap::toCloud(double voxel_size) const
{
  const uint32_t min_hits = static_cast<uint32_t>(settings_.min_hits);
  const auto shown = [&](const Voxel& voxel) { return voxel.hits >= min_hits || voxel.last_keyframe == sequence_; };
  const auto makePoint = [](const Eigen::Vector3f& position, const Eigen::Vector3f& color) {
    Point p;
    p.getVector3fMap() = position;
    p.r = channel(color.x());
    p.g = channel(color.y());
    p.b = channel(color.z());
    p.a = 255;
    return p;
  };

  auto cloud = std::make_shared<Cloud>();
  if (!(voxel_size > settings_.voxel_size))
  {
    cloud->reserve(size());
    for (const auto& entry : voxels_)
      if (shown(entry.second)) cloud->push_back(makePoint(entry.second.position, entry.second.color));
  }
  else
  {
    struct Cell
    {
      Eigen::Vector3d position = Eigen::Vector3d::Zero();
      Eigen::Vector3d color = Eigen::Vector3d::Zero();
      double weight = 0.0;
    };
    std::unordered_map<uint64_t, Cell> cells;
    const float inv = static_cast<float>(1.0 / voxel_size);
    for (const auto& entry : voxels_)
    {
      const Voxel& voxel = entry.second;
      if (!shown(voxel)) continue;
      Cell& cell = cells[voxelKey(voxel.position, inv)];
      cell.position += voxel.position.cast<double>() * voxel.points;
      cell.color += voxel.color.cast<double>() * voxel.points;
      cell.weight += voxel.points;
    }
    cloud->reserve(cells.size());
    for (const auto& entry : cells)
    {
      const Cell& cell = entry.second;
      cloud->push_back(makePoint((cell.position / cell.weight).cast<float>(), (cell.color / cell.weight).cast<float>()));
    }
  }
  cloud->is_dense = true;
  return cloud;
}

size_t VoxelMap::bytes() const
{
  // Each node holds the key, the voxel and a next pointer; the table adds one bucket pointer.
  const size_t node = sizeof(uint64_t) + sizeof(Voxel) + sizeof(void*);
  size_t total = voxels_.size() * node + voxels_.bucket_count() * sizeof(void*);
  const size_t cell_node = sizeof(uint64_t) + sizeof(uint32_t) + sizeof(void*) + 4;  // padded
  total += cells_.size() * cell_node + cells_.bucket_count() * sizeof(void*);
  total += keyframes_.capacity() * sizeof(MapKeyframe);
  for (const MapKeyframe& keyframe : keyframes_)
    if (keyframe.points) total += keyframe.points->capacity() * sizeof(MapKeyframe::Point);
  for (const std::vector<uint64_t>& list : unconfirmed_) total += list.capacity() * sizeof(uint64_t);
  if (prior_) total += prior_->capacity() * sizeof(MapKeyframe::Point);
  return total;
}
}  // namespace kinect_mapping
