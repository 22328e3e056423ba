#pragma once
/// The global map: a voxel hash whose cells keep a running mean of position and color and count
/// the keyframes that saw them, plus every inserted keyframe's points and pose, so that the map
/// can be rebuilt when the poses change (loop closure).
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct VoxelMapSettings
{
  /// Edge of a map voxel (m).
  double voxel_size = 0.01;
  /// Keyframes that must see a voxel before the map shows it; a voxel seen by fewer is shown only
  /// while the newest keyframe sees it (it cannot have been confirmed yet). 1 shows every voxel.
  int min_hits = 2;
  /// A voxel seen by fewer than min_hits keyframes is removed once this many newer keyframes
  /// have been inserted without seeing it again, so that sensor noise does not pile up. 0 = never.
  int prune_after_keyframes = 5;
  /// A revisit adds no keyframe to the map (KeyframeMapper): a new keyframe whose camera is within
  /// revisit_radius (m) and revisit_max_angle_deg of an older map keyframe's, and of whose points
  /// at least revisit_min_overlap lie near confirmed voxels (overlap()), only joins the pose graph.
  /// Otherwise every pass over a room adds its keyframes, their kept points, and the voxels that
  /// the drift between passes moves the surfaces into. revisit_min_overlap > 1 inserts every keyframe.
  double revisit_radius = 0.3;
  double revisit_max_angle_deg = 20.0;
  double revisit_min_overlap = 0.9;
  /// A point counts as near the map when a confirmed voxel lies in its cube of this edge (m) or
  /// in one of the 26 around it: the drift between two passes must not make a revisit look new.
  double revisit_cell = 0.03;
  /// A loop closure rebuilds the map once the corrected poses have moved one of its keyframes by
  /// more than this (m), at the keyframe or, through its rotation, 3 m in front of it; smaller
  /// corrections add up until they do. MappingPipeline::settleMap() rebuilds for half a voxel.
  double rebuild_tolerance = 0.01;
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
  /// Shared, never changed: a copy of the map (for a rebuild off its lock) copies no points.
  std::shared_ptr<const std::vector<Point>> points;
};

class VoxelMap
{
public:
  explicit VoxelMap(const VoxelMapSettings& settings);

  /// Adds a keyframe's cloud (in the camera frame) seen from `T_map_camera` and keeps a copy of
  /// its points for rebuild(); NaN points, and points beyond 10 km of the map's origin (their
  /// voxel index would overflow), are skipped. A non-finite pose inserts nothing and returns false.
  bool insertKeyframe(const CloudNormal& cloud, const Isometry& T_map_camera, double stamp = 0.0);

  /// Inserts every kept keyframe again, into an empty voxel table, at `T_map_camera` (one pose per
  /// keyframe, in insertion order), as if they had been inserted there. A wrong count or a
  /// non-finite pose returns false with the reason in `error` and leaves the map as it was.
  bool rebuild(const std::vector<Isometry>& T_map_camera, std::string* error = nullptr);
  /// The keyframes (sharing their points) and the prior without the voxels: what rebuild() needs,
  /// at a fraction of a full copy's memory and time.
  VoxelMap withoutVoxels() const;

  /// Adds a map saved before (in the map frame: a ~save_map file read back) as confirmed voxels,
  /// one per voxel its points fall into, that keyframes then refine; the prior is kept through
  /// rebuild() (it does not move) and forgotten by clear(). Non-finite points are skipped; returns
  /// the number of voxels it added or confirmed.
  size_t insertPrior(const Cloud& cloud);
  /// Points of the prior kept for rebuild().
  size_t priorSize() const { return prior_ ? prior_->size() : 0; }

  /// Fraction (0 to 1) of the cloud's finite points, seen from `T_map_camera`, that have a
  /// confirmed voxel near them (see revisit_cell); at most 2000 of them, evenly spread, are tested.
  /// 0 for an empty cloud or a non-finite pose.
  double overlap(const CloudNormal& cloud, const Isometry& T_map_camera) const;

  /// One point per shown voxel, at the mean of the points that fell into it. A `voxel_size`
  /// larger than the leaf size merges the voxels into cubes of that edge (weighted by points).
  Cloud::Ptr toCloud(double voxel_size = 0.0) const;
  /// Voxels toCloud() returns (see min_hits).
  size_t size() const { return confirmed_ + unconfirmed_in_newest_; }
  /// Voxels stored, including the ones not confirmed yet.
  size_t voxelCount() const { return voxels_.size(); }
  /// Memory held by the voxels (an estimate of the hash table's footprint), the coverage cells
  /// and the kept keyframes.
  size_t bytes() const;
  const std::vector<MapKeyframe>& keyframes() const { return keyframes_; }
  /// Points skipped since the last clear() for lying beyond 10 km of the origin.
  size_t pointsOutOfRange() const { return out_of_range_; }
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
  void confirm(const Eigen::Vector3f& position);
  void clearVoxels();

  VoxelMapSettings settings_;
  float inv_leaf_;
  float inv_cell_;
  std::unordered_map<uint64_t, Voxel> voxels_;
  // Confirmed voxels per revisit cell, for overlap(): confirmed voxels are never pruned, so the
  // counts only grow until a rebuild or clear() starts them again.
  std::unordered_map<uint64_t, uint32_t> cells_;
  std::vector<MapKeyframe> keyframes_;
  std::shared_ptr<const std::vector<MapKeyframe::Point>> prior_;  // map frame; shared like the keyframes'
  uint32_t sequence_ = 0;  // number of the newest keyframe in the voxel table (1 = the first)
  size_t confirmed_ = 0;   // voxels with hits >= min_hits
  size_t unconfirmed_in_newest_ = 0;
  size_t out_of_range_ = 0;
  // Per keyframe (a ring over the last prune_after_keyframes + 1), the voxels it left unconfirmed:
  // the only candidates for pruning, so that pruning never scans the whole table.
  std::vector<std::vector<uint64_t>> unconfirmed_;
};
}  // namespace kinect_mapping
