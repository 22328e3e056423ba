#pragma once
/// The global map: a voxel hash whose cells keep a running mean of position and color and count
/// the keyframes that saw them, plus every inserted keyframe's points and pose, so that the map
/// can be rebuilt when the poses change (loop closure).
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct VoxelMapSettings
{
  /// Edge of a map voxel (m).
  double leaf_size = 0.01;
  /// Keyframes that must see a voxel before the map shows it; a voxel seen by fewer is shown only
  /// while the newest keyframe sees it (it cannot have been confirmed yet). 1 shows every voxel.
  int min_hits = 2;
  /// A voxel seen by fewer than min_hits keyframes is removed once this many newer keyframes
  /// have been inserted without seeing it again, so that sensor noise does not pile up. 0 = never.
  int prune_after_keyframes = 5;
};

/// One inserted keyframe as the map keeps it for rebuild(): its valid points, 16 bytes each.
struct MapKeyframe
{
  struct Point
  {
    Eigen::Vector3f position;  ///< camera frame (m)
    uint8_t r, g, b, a;
  };
  double stamp = 0.0;
  Isometry T_map_camera = Isometry::Identity();
  std::vector<Point> points;
};

class VoxelMap
{
public:
  explicit VoxelMap(const VoxelMapSettings& settings);

  /// Adds a keyframe's cloud (in the camera frame) seen from `T_map_camera` and keeps a copy of
  /// its points for rebuild(); NaN points are skipped. A non-finite pose inserts nothing and
  /// returns false.
  bool insertKeyframe(const CloudNormal& cloud, const Isometry& T_map_camera, double stamp = 0.0);

  /// Inserts every kept keyframe again, into an empty voxel table, at `T_map_camera` (one pose per
  /// keyframe, in insertion order), as if they had been inserted there. A wrong count or a
  /// non-finite pose returns false with the reason in `error` and leaves the map as it was.
  bool rebuild(const std::vector<Isometry>& T_map_camera, std::string* error = nullptr);

  /// Adds a map saved before (in the map frame: a ~save_map file read back) as confirmed voxels,
  /// one per voxel its points fall into, that keyframes then refine; the prior is kept through
  /// rebuild() (it does not move) and forgotten by clear(). Non-finite points are skipped; returns
  /// the number of voxels it added or confirmed.
  size_t insertPrior(const Cloud& cloud);
  /// Points of the prior kept for rebuild().
  size_t priorSize() const { return prior_.size(); }

  /// One point per shown voxel, at the mean of the points that fell into it. A `voxel_size`
  /// larger than the leaf size merges the voxels into cubes of that edge (weighted by points).
  Cloud::Ptr toCloud(double voxel_size = 0.0) const;
  /// Voxels toCloud() returns (see min_hits).
  size_t size() const { return confirmed_ + unconfirmed_in_newest_; }
  /// Voxels stored, including the ones not confirmed yet.
  size_t voxelCount() const { return voxels_.size(); }
  /// Memory held by the voxels (an estimate of the hash table's footprint) and the kept keyframes.
  size_t bytes() const;
  const std::vector<MapKeyframe>& keyframes() const { return keyframes_; }
  /// Forgets the voxels and the keyframes, and releases their memory.
  void clear();
  const VoxelMapSettings& settings() const { return settings_; }

private:
  struct Voxel
  {
    Eigen::Vector3f position = Eigen::Vector3f::Zero();  // running means
    Eigen::Vector3f color = Eigen::Vector3f::Zero();
    uint32_t points = 0;
    uint32_t hits = 0;           // keyframes that saw the voxel
    uint32_t last_keyframe = 0;  // sequence number of the newest of them
  };
  void insertPoints(const MapKeyframe& keyframe);
  size_t insertPriorPoints(size_t first);
  void clearVoxels();

  VoxelMapSettings settings_;
  float inv_leaf_;
  std::unordered_map<uint64_t, Voxel> voxels_;
  std::vector<MapKeyframe> keyframes_;
  std::vector<MapKeyframe::Point> prior_;  // map frame
  uint32_t sequence_ = 0;  // number of the newest keyframe in the voxel table (1 = the first)
  size_t confirmed_ = 0;   // voxels with hits >= min_hits
  size_t unconfirmed_in_newest_ = 0;
  // Per keyframe (a ring over the last prune_after_keyframes + 1), the voxels it left unconfirmed:
  // the only candidates for pruning, so that pruning never scans the whole table.
  std::vector<std::vector<uint64_t>> unconfirmed_;
};
}  // namespace kinect_mapping
