#pragma once
/// The keyframes' side of mapping, shared by the map accumulator nodelet and the offline pipeline:
/// whether a keyframe goes into the voxel map (not when it revisits a place the map covers), where
/// it goes, loop closure over the keyframes, when the map must be rebuilt, and the corrected
/// keyframe poses (the path).
///
/// The voxel map is the caller's: the nodelet guards it with its own lock and rebuilds a copy
/// off that lock, the pipeline calls insertKeyframe() with everything in one go.
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <kinect_mapping/loop_closure.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/voxel_map.h>

namespace kinect_mapping
{
/// Whether a new keyframe revisits a place the map covers (see VoxelMapSettings::revisit_*).
struct RevisitCheck
{
  /// Covered: the keyframe joins the pose graph (and closes loops) but not the map.
  bool revisit = false;
  /// The nearest older map keyframe within the radius and angle (its index in the map), -1 if none.
  long nearest = -1;
  double distance = 0.0;  ///< m, to that keyframe's camera
  /// Fraction of the keyframe's points near confirmed voxels (computed only when `nearest` >= 0).
  double overlap = 0.0;
};

/// What inserting one keyframe did.
struct KeyframeInsertion
{
  /// The keyframe was taken: it is in the pose graph (and in the map unless it is a revisit or
  /// came while relocalizing).
  bool inserted = false;
  /// It went into the voxel map too (false for a revisit and while relocalizing).
  bool in_map = false;
  RevisitCheck revisit;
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
  /// Whether a keyframe at `T_odom_camera` revisits what `map` (holding this mapper's map
  /// keyframes) covers: an older map keyframe, at least the loop closure's min_keyframe_separation
  /// keyframes back (the newest ones see what it sees anyway, on a first pass too), is near
  /// enough, and enough of `cloud` lies near confirmed voxels.
  RevisitCheck revisit(const VoxelMap& map, const CloudNormal& cloud, const Isometry& T_odom_camera) const;
  /// Adds a keyframe to loop closure, after it was inserted into the map at T_map_camera()
  /// (`in_map`) or found a revisit or kept out while relocalizing (not `in_map`: its features and
  /// points are not kept). `after_tracking_loss` (the odometry lost track since the previous
  /// keyframe) starts relocalizing.
  LoopClosureUpdate addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera, double stamp = 0.0,
                                std::shared_ptr<const FeatureSet> features = nullptr, bool in_map = true,
                                bool after_tracking_loss = false);
  /// Whether a keyframe that comes now may go into the map (if it is no revisit). Not from a
  /// keyframe after a loss of tracking (its pose is off by the unknown motion while lost) until a
  /// keyframe closes a loop, which places them, or max_relocalization_keyframes have come; always
  /// without loop closure, which could not place them.
  bool maps(bool after_tracking_loss) const;
  /// Relocalizing: keyframes since a loss of tracking join only the pose graph.
  bool relocalizing() const { return relocalizing_keyframes_ > 0; }
  /// The trajectory segment of keyframe `i`: 0 for the first keyframe and every keyframe placed
  /// with it; a keyframe after a loss of tracking starts a new segment, which a loop closed from
  /// it to a keyframe of another segment joins to that one (its keyframes placed by the loop).
  int segment(size_t i) const { return loop_closure_.segment(i); }
  /// The segment the newest keyframe belongs to (0 before the first).
  int currentSegment() const { return size() == 0 ? 0 : segment(size() - 1); }
  /// The segment the next keyframe after a loss of tracking will start.
  int nextSegment() const { return loop_closure_.nextSegment(); }
  /// Whether `map` (holding this mapper's map keyframes, in the same order) has a keyframe that
  /// the corrected poses moved by more than its settings' rebuild_tolerance, or than `tolerance`.
  bool rebuildNeeded(const VoxelMap& map) const { return rebuildNeeded(map, map.settings().rebuild_tolerance); }
  bool rebuildNeeded(const VoxelMap& map, double tolerance) const;
  /// The corrected pose of every map keyframe, for VoxelMap::rebuild().
  std::vector<Isometry> mapPoses() const;
  /// Keyframes in the map (the others were revisits).
  size_t mapKeyframes() const { return map_nodes_.size(); }

  /// All of it in one call: decides whether the keyframe is a revisit, inserts it into `map` if it
  /// is not, adds it to loop closure and, after a closure, rebuilds `map` in place. An empty cloud
  /// or a non-finite pose inserts nothing.
  KeyframeInsertion insertKeyframe(VoxelMap* map, CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera,
                                   double stamp = 0.0, std::shared_ptr<const FeatureSet> features = nullptr,
                                   bool after_tracking_loss = false);

  const LoopClosure& loopClosure() const { return loop_closure_; }
  /// Keyframes added since the last clear(), revisits included (the pose graph's nodes).
  size_t size() const { return loop_closure_.size(); }
  size_t loopsClosed() const { return loop_closure_.loops().size(); }
  /// Corrected pose of every keyframe, revisits included.
  const std::vector<Isometry>& poses() const { return loop_closure_.poses(); }
  /// The loop-closure correction: map -> odom, the identity until a loop is closed.
  Isometry T_map_odom() const { return loop_closure_.T_map_odom(); }
  /// map -> odom as keyframe `i` is corrected: T_map_camera(i) * T_odom_camera(i)^-1. Frames
  /// tracked against that keyframe are corrected by it.
  Isometry correction(size_t i) const;
  /// The keyframes' corrected poses in the map frame, of the camera moved by `T_camera_frame`
  /// (the identity: the camera itself; the inverse of a base -> camera mount: the base).
  Trajectory keyframePoses(const Isometry& T_camera_frame = Isometry::Identity()) const;
  /// Odometry poses (T_odom_camera, stamps increasing) in the map frame: each moved by the
  /// correction of the newest keyframe at or before its stamp, the one it was tracked against;
  /// poses before the first keyframe are left as they are.
  Trajectory corrected(const Trajectory& odometry) const;
  /// The same, split by trajectory segment (segment(); 0 is the main one). A pose flagged in
  /// `after_loss` was tracked after a loss of tracking, before the keyframe that followed it: it is
  /// in that keyframe's odometry frame, so it goes with, and is corrected by, the first keyframe at
  /// or after its stamp; until that one comes, with nextSegment() and the newest correction.
  /// `after_loss` is empty or as long as `odometry`.
  std::map<int, Trajectory> correctedSegments(const Trajectory& odometry, const std::vector<bool>& after_loss) const;
  /// A pose as correctedSegments() places it: its segment and its pose in the map frame.
  struct PlacedPose
  {
    int segment;
    StampedPose corrected;
  };
  /// Every pose of `odometry` placed, in order (the arguments as for correctedSegments()).
  std::vector<PlacedPose> placePoses(const Trajectory& odometry, const std::vector<bool>& after_loss) const;
  /// Memory held by loop closure and this mapper (the map's is VoxelMap::bytes()).
  size_t bytes() const { return loop_closure_.bytes() + map_nodes_.capacity() * sizeof(size_t); }
  /// Forgets the keyframes and the loops.
  void clear();

private:
  LoopClosure loop_closure_;
  bool relocalizes() const;

  std::vector<size_t> map_nodes_;  // the keyframe (graph node) of each map keyframe
  // Keyframes since a loss of tracking without a loop closed (counting the one after the loss);
  // 0: mapping.
  int relocalizing_keyframes_ = 0;
};
}  // namespace kinect_mapping
