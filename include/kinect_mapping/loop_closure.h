#pragma once
/// Loop closure over keyframes: candidates close in space and far apart in the sequence, verified
/// by FBR then ICP, added to a pose graph of the odometry, which is optimized on every closure.
/// A keyframe is kept as its features and a subsample of its points for ICP (max_source_points of
/// the ICP settings), not as its cloud: only the newest keyframe's whole cloud is held, as the ICP
/// target of its own checks.
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/pose_graph.h>
#include <kinect_mapping/types.h>
#include <kinect_mapping/verified_registration.h>

namespace kinect_mapping
{
struct LoopClosureSettings
{
  bool enabled = true;
  /// A keyframe is a candidate when its camera is at most this far from the new one's (m, in the
  /// corrected map frame): it must cover the drift accumulated around the loop.
  double candidate_radius = 1.0;
  /// ... and their optical axes differ by at most this (deg): cameras facing apart see different things.
  double candidate_max_angle_deg = 45.0;
  /// ... and at least this many keyframes lie between them: neighbours in the sequence are the
  /// odometry's business, and their match says nothing about the drift.
  int min_keyframe_separation = 10;
  /// The nearest this many candidates of each new keyframe are verified (each costs FBR + ICP).
  int max_candidates = 2;
  /// A keyframe not kept (a revisit of the map) is verified only when this many keyframes have
  /// come since the last one that closed a loop. 1 verifies every revisit (the most accurate: on
  /// four simulated loops ATE 3.3 mm, against 5.2 mm at 2 and 5.9 mm at 5); more saves FBR + ICP
  /// per revisit where the CPU is short.
  int revisit_loop_interval = 1;
  /// Verification. FBR must keep at least this many RANSAC inliers (a loop's views overlap less
  /// than consecutive frames, and a wrong match of a repeated structure keeps few).
  int min_fbr_inliers = 20;
  /// ICP from the FBR result: at least this fitness (fraction of the candidate's points with a
  /// correspondence), this many inliers, at most this RMS (m), and not degenerate.
  double min_fitness = 0.4;
  int min_inliers = 1000;
  double max_rms = 0.015;
  /// The loop's relative pose may differ from the current estimate by at most this (m, deg): the
  /// drift a loop can plausibly correct; more means a match of the wrong place.
  double max_correction = 0.5;
  double max_correction_deg = 20.0;
  /// Standard deviations of a keyframe-to-keyframe odometry edge and of a loop edge (m, deg):
  /// their ratio decides how the loop's error is spread along the chain.
  double odometry_translation_sigma = 0.01;
  double odometry_rotation_sigma_deg = 0.5;
  double loop_translation_sigma = 0.01;
  double loop_rotation_sigma_deg = 0.5;
  /// The odometry edge into the first keyframe after the odometry lost track (m, deg): the motion
  /// while lost is unknown, so the edge barely holds and a loop closure places the keyframes after
  /// the loss instead.
  double lost_translation_sigma = 1.0;
  double lost_rotation_sigma_deg = 45.0;
  /// After a loss the keyframes join only the pose graph, not the map, until one of them closes a
  /// loop (relocalization); after this many without one, mapping resumes from the odometry as it is.
  int max_relocalization_keyframes = 15;
  /// While relocalizing the pose estimate is off by the motion missed while lost: candidates are
  /// looked for this far (m) and this far turned (deg), these many of them, and a correction up to
  /// the same bounds is accepted (FBR needs no initial guess; the ICP bounds still verify).
  double relocalization_radius = 3.0;
  double relocalization_max_angle_deg = 90.0;
  int relocalization_max_candidates = 4;
  /// Levenberg-Marquardt iterations per optimization.
  int max_iterations = 30;

  /// Registration used for verification (by default the odometry's, see readPipelineSettings).
  FeatureSettings features;
  FbrSettings fbr;
  IcpSettings icp;
  /// Every loop passes this check against both keyframes' clouds, ambiguity included.
  VerificationSettings verification;
};

/// The verification of one candidate.
struct LoopCheck
{
  size_t query = 0;      ///< the new keyframe
  size_t candidate = 0;  ///< the older keyframe
  bool accepted = false;
  /// Why it was rejected (empty when accepted).
  std::string reason;
  RegistrationResult fbr;  ///< T_target_source = T_query_candidate
  RegistrationResult icp;
  /// The verified relative pose, valid when accepted.
  Isometry T_candidate_query = Isometry::Identity();
  /// How far the verified pose is from the current estimate (m, deg).
  double correction = 0.0;
  double correction_deg = 0.0;
  double time_ms = 0.0;
};

/// What adding one keyframe did.
struct LoopClosureUpdate
{
  /// The keyframe was added (a non-finite pose or an empty cloud is not).
  bool added = false;
  std::string reason;
  std::vector<LoopCheck> checks;
  /// Loop edges added by this keyframe; when > 0 the graph was optimized.
  size_t loops_closed = 0;
  PoseGraphResult optimization;
  /// Features, FBR and ICP of all candidates; and the optimization (ms).
  double check_ms = 0.0;
  double optimize_ms = 0.0;
};

class LoopClosure
{
public:
  explicit LoopClosure(const LoopClosureSettings& settings);
  ~LoopClosure();
  LoopClosure(const LoopClosure&) = delete;
  LoopClosure& operator=(const LoopClosure&) = delete;

  /// Adds a keyframe (its cloud in the camera frame and its odometry pose), linked to the previous
  /// one by the odometry; verifies its candidates and optimizes when a loop is closed. `features`
  /// may be passed when already computed; otherwise they are computed here. A keyframe added with
  /// `keep` false (a revisit, see KeyframeMapper) closes loops too (every revisit_loop_interval
  /// keyframes, always while relocalizing) but keeps only its pose afterwards, and is never a
  /// candidate. `after_tracking_loss`: the odometry lost track since the previous keyframe, whose
  /// edge to this one is then the weak lost_* one.
  LoopClosureUpdate addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera, double stamp = 0.0,
                                std::shared_ptr<const FeatureSet> features = nullptr, bool keep = true,
                                bool after_tracking_loss = false);

  /// While set, candidates and corrections are bounded by the relocalization_* settings.
  void setRelocalizing(bool relocalizing) { relocalizing_ = relocalizing; }

  /// Keyframes that qualify as loop candidates of keyframe `query`: of its own segment, at least
  /// min_keyframe_separation back, nearest first, at most max_candidates; then of other segments
  /// (see segment()), within the relocalization bounds, at most relocalization_max_candidates.
  std::vector<size_t> candidates(size_t query) const;
  /// Registers keyframe `candidate` to keyframe `query` and applies the verification bounds;
  /// adds nothing to the graph. The query's ICP target is its whole cloud when it is the newest
  /// keyframe, its subsample otherwise (fewer correspondences: lower fitness).
  LoopCheck verify(size_t query, size_t candidate);

  size_t size() const;
  /// Keyframes whose features and points are kept (the possible candidates).
  size_t keptSize() const;
  /// The pose graph, in which a keyframe not kept is culled once the next one is added (see
  /// PoseGraph::cull): its nodes and edges grow with the map keyframes, not with the time spent
  /// revisiting them.
  const PoseGraph& graph() const { return graph_; }
  /// Memory held by the kept features and points, the newest cloud and the graph (an estimate).
  size_t bytes() const;
  /// Corrected camera pose of keyframe `i` in the map frame.
  const Isometry& T_map_camera(size_t i) const { return graph_.pose(i); }
  const std::vector<Isometry>& poses() const { return graph_.poses(); }
  const Isometry& T_odom_camera(size_t i) const;
  double stamp(size_t i) const;
  /// The correction of the newest keyframe: map -> odom; the identity before any closure.
  Isometry T_map_odom() const;
  /// The trajectory segment of keyframe `i`: 0 for the first keyframe and every keyframe placed
  /// with it; a keyframe after a loss of tracking starts a new one, which a loop from any of its
  /// keyframes to another segment joins to that one (the smaller number stays).
  int segment(size_t i) const;
  /// The segment the next keyframe after a loss of tracking will start.
  int nextSegment() const { return next_segment_; }
  /// The accepted loops, (candidate, query) pairs.
  const std::vector<std::pair<size_t, size_t>>& loops() const { return loops_; }
  const LoopClosureSettings& settings() const { return settings_; }
  /// Forgets every keyframe and loop.
  void clear();

private:
  struct Keyframe;
  const FeatureSet& features(size_t i);
  // The cloud ICP registers keyframe `i` with: the newest's whole cloud, or the kept subsample.
  const CloudNormal::ConstPtr& icpCloud(size_t i) const;

  LoopClosureSettings settings_;
  std::vector<Keyframe> keyframes_;
  CloudNormal::ConstPtr newest_cloud_;
  PoseGraph graph_;
  std::vector<std::pair<size_t, size_t>> loops_;
  // The newest query's ICP target, built once for all its candidates.
  std::unique_ptr<RegistrationTarget> query_target_;
  size_t query_target_index_ = 0;
  bool relocalizing_ = false;
  // The newest keyframe that closed a loop, -1 before any.
  long last_loop_query_ = -1;
  int next_segment_ = 1;
  bool placedTogether(size_t a, size_t b) const;
  void joinSegments(size_t a, size_t b);
  // The candidate bounds (m, deg) for keyframes of the query's own segment or of another one.
  double candidateRadius(bool placed_together) const;
  double maxAngleDeg(bool placed_together) const;
};
}  // namespace kinect_mapping
