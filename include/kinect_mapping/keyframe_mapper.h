#pragma once
/// The keyframes' side of mapping, shared by the map accumulator nodelet and the offline pipeline:
/// where a keyframe goes into the voxel map, loop closure over the keyframes, when the map must be
/// rebuilt, and the corrected keyframe poses (the path).
///
/// The voxel map is the caller's: the nodelet guards it with its own lock and rebuilds a copy
/// off that lock, the pipeline calls insertKeyframe() with everything in one go.
#include <cstddef>
#include <memory>
#include <string>

#include <kinect_mapping/loop_closure.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/voxel_map.h>

namespace kinect_mapping
{
/// What inserting one keyframe did.
struct KeyframeInsertion
{
  bool inserted = false;
  /// Why the keyframe was not inserted, or why the map could not be rebuilt.
  std::string reason;
  LoopClosureUpdate loop_closure;
  /// The map was rebuilt from the corrected poses (a closure moved some keyframe noticeably).
  bool rebuilt = false;
  double rebuild_ms = 0.0;
};

class KeyframeMapper
{
public:
  explicit KeyframeMapper(const LoopClosureSettings& settings);

  /// Where a keyframe at `T_odom_camera` goes into the map now: moved by the current correction.
  Isometry T_map_camera(const Isometry& T_odom_camera) const { return orthonormalized(T_map_odom() * T_odom_camera); }
  /// Adds a keyframe to loop closure, after it was inserted into the map at T_map_camera().
  LoopClosureUpdate addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera, double stamp = 0.0,
                                std::shared_ptr<const FeatureSet> features = nullptr);
  /// Whether `map` (holding the same keyframes, in the same order) has a keyframe that the
  /// corrected poses moved by half a map voxel: only then is a rebuild worth its cost.
  bool rebuildNeeded(const VoxelMap& map) const;
  /// The corrected pose of every keyframe, for VoxelMap::rebuild().
  const std::vector<Isometry>& poses() const { return loop_closure_.poses(); }

  /// All of it in one call: inserts into `map`, adds to loop closure and, after a closure, rebuilds
  /// `map` in place. An empty cloud or a non-finite pose inserts nothing.
  KeyframeInsertion insertKeyframe(VoxelMap* map, CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera,
                                   double stamp = 0.0, std::shared_ptr<const FeatureSet> features = nullptr);

  const LoopClosure& loopClosure() const { return loop_closure_; }
  /// Keyframes added since the last clear().
  size_t size() const { return loop_closure_.size(); }
  size_t loopsClosed() const { return loop_closure_.loops().size(); }
  /// The loop-closure correction: map -> odom, the identity until a loop is closed.
  Isometry T_map_odom() const { return loop_closure_.T_map_odom(); }
  /// map -> odom as keyframe `i` is corrected: T_map_camera(i) * T_odom_camera(i)^-1. Frames
  /// tracked against that keyframe are corrected by it.
  Isometry correction(size_t i) const;
  /// The keyframes' corrected poses in the map frame, of the camera moved by `T_camera_frame`
  /// (the identity: the camera itself; the inverse of a base -> camera mount: the base).
  Trajectory keyframePoses(const Isometry& T_camera_frame = Isometry::Identity()) const;
  /// Forgets the keyframes and the loops.
  void clear() { loop_closure_.clear(); }

private:
  LoopClosure loop_closure_;
};
}  // namespace kinect_mapping
