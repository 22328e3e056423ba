#include <kinect_mapping/loop_closure.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "report_text.h"

namespace kinect_mapping
{
namespace
{
constexpr double kDegToRad = M_PI / 180.0;

double degrees(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() / kDegToRad; }

using report_text::number;
using report_text::millisecondsSince;

// The points ICP would use of `cloud` as its source: at most `max_points` of the ones with a finite
// position and normal, the k-th being the floor(k * count / kept)-th (as alignIcp subsamples), so
// that a candidate registers as it would from its whole cloud. 0 keeps every valid point.
CloudNormal::ConstPtr icpSubsample(const CloudNormal& cloud, int max_points)
{
  const auto valid = [](const PointNormal& p) {
    return p.getVector3fMap().allFinite() && p.getNormalVector3fMap().allFinite();
  };
  const size_t count = static_cast<size_t>(std::count_if(cloud.points.begin(), cloud.points.end(), valid));
  const size_t kept = max_points > 0 ? std::min(count, static_cast<size_t>(max_points)) : count;
  auto result = std::make_shared<CloudNormal>();
  result->header = cloud.header;
  result->reserve(kept);
  const double stride = kept > 0 ? static_cast<double>(count) / static_cast<double>(kept) : 1.0;
  size_t valid_index = 0;
  for (const PointNormal& p : cloud.points)
  {
    if (result->size() == kept) break;
    if (!valid(p)) continue;
    if (valid_index++ != static_cast<size_t>(static_cast<double>(result->size()) * stride)) continue;
    result->push_back(p);
  }
  result->is_dense = true;
  return result;
}

size_t featureBytes(const FeatureSet& features)
{
  return features.keypoints.capacity() * sizeof(Eigen::Vector3f) +
         static_cast<size_t>(features.descriptors.size()) * sizeof(float);
}
}  // namespace

struct LoopClosure::Keyframe
{
  // Both null for a keyframe not kept (or with loop closure disabled).
  CloudNormal::ConstPtr icp_cloud;
  std::shared_ptr<const FeatureSet> features;
  Isometry T_odom_camera = Isometry::Identity();
  double stamp = 0.0;
  int segment = 0;
};

LoopClosure::LoopClosure(const LoopClosureSettings& settings) : settings_(settings) {}

LoopClosure::~LoopClosure() = default;

size_t LoopClosure::size() const { return keyframes_.size(); }

size_t LoopClosure::keptSize() const
{
  return static_cast<size_t>(
      std::count_if(keyframes_.begin(), keyframes_.end(), [](const Keyframe& k) { return k.icp_cloud != nullptr; }));
}

size_t LoopClosure::bytes() const
{
  size_t total = keyframes_.capacity() * sizeof(Keyframe) + loops_.capacity() * sizeof(loops_.front());
  for (const Keyframe& keyframe : keyframes_)
  {
    if (keyframe.icp_cloud) total += keyframe.icp_cloud->points.capacity() * sizeof(PointNormal);
    if (keyframe.features) total += featureBytes(*keyframe.features);
  }
  if (newest_cloud_) total += newest_cloud_->points.capacity() * sizeof(PointNormal);
  // Every keyframe's pose and anchor (culled ones too), and the edges left between active nodes.
  total += graph_.size() * (2 * sizeof(Isometry) + sizeof(long) + 1) + graph_.edges().capacity() * sizeof(PoseGraphEdge);
  return total;
}

const CloudNormal::ConstPtr& LoopClosure::icpCloud(size_t i) const
{
  return i + 1 == keyframes_.size() && newest_cloud_ ? newest_cloud_ : keyframes_[i].icp_cloud;
}

const Isometry& LoopClosure::T_odom_camera(size_t i) const { return keyframes_[i].T_odom_camera; }

double LoopClosure::stamp(size_t i) const { return keyframes_[i].stamp; }

int LoopClosure::segment(size_t i) const { return i < keyframes_.size() ? keyframes_[i].segment : 0; }

bool LoopClosure::placedTogether(size_t a, size_t b) const { return segment(a) == segment(b); }

void LoopClosure::joinSegments(size_t a, size_t b)
{
  const int kept = std::min(segment(a), segment(b)), joined = std::max(segment(a), segment(b));
  for (Keyframe& keyframe : keyframes_)
    if (keyframe.segment == joined) keyframe.segment = kept;
}

Isometry LoopClosure::T_map_odom() const
{
  if (keyframes_.empty()) return Isometry::Identity();
  return orthonormalized(graph_.poses().back() * keyframes_.back().T_odom_camera.inverse());
}

void LoopClosure::clear()
{
  keyframes_.clear();
  relocalizing_ = false;
  last_loop_query_ = -1;
  next_segment_ = 1;
  newest_cloud_.reset();
  graph_.clear();
  loops_.clear();
  query_target_.reset();
}

const FeatureSet& LoopClosure::features(size_t i)
{
  Keyframe& keyframe = keyframes_[i];
  if (!keyframe.features)
    keyframe.features = std::make_shared<FeatureSet>(computeFeatures(*icpCloud(i), settings_.features));
  return *keyframe.features;
}

LoopClosureUpdate LoopClosure::addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera, double stamp,
                                           std::shared_ptr<const FeatureSet> features, bool keep,
                                           bool after_tracking_loss)
{
  LoopClosureUpdate update;
  if (!cloud || cloud->empty())
  {
    update.reason = "the keyframe's cloud is empty";
    return update;
  }
  // Before any closure the map frame is the odometry's; afterwards a new keyframe is placed by the
  // newest correction, which the odometry edge then ties it to.
  const Isometry T_map_camera = T_map_odom() * T_odom_camera;
  if (graph_.addNode(T_map_camera, &update.reason) < 0) return update;
  const size_t query = keyframes_.size();
  if (query > 0)
  {
    const Isometry T_previous_query = keyframes_.back().T_odom_camera.inverse() * T_odom_camera;
    const Matrix6d information =
        after_tracking_loss
            ? informationFromSigmas(settings_.lost_translation_sigma, settings_.lost_rotation_sigma_deg * kDegToRad)
            : informationFromSigmas(settings_.odometry_translation_sigma,
                                    settings_.odometry_rotation_sigma_deg * kDegToRad);
    graph_.addEdge(query - 1, query, T_previous_query, information);
    // A keyframe not kept (a revisit, or one while relocalizing) adds no place: its loops and
    // odometry now go through its neighbours, and it follows them.
    if (settings_.enabled && !keyframes_.back().icp_cloud) graph_.cull(query - 1);
  }
  update.added = true;
  const int segment = query == 0 ? 0 : after_tracking_loss ? next_segment_++ : keyframes_.back().segment;
  // The previous newest keyframe's whole cloud is no longer any check's target.
  newest_cloud_.reset();
  query_target_.reset();
  if (!settings_.enabled)
  {
    // The graph is still kept, so that poses and corrections read the same either way; the clouds
    // are not needed.
    keyframes_.push_back({nullptr, nullptr, orthonormalized(T_odom_camera), stamp, segment});
    return update;
  }
  const auto start = std::chrono::steady_clock::now();
  // The features now, from the whole cloud, which is not kept: a later check may need them.
  if (!features && keep) features = std::make_shared<FeatureSet>(computeFeatures(*cloud, settings_.features));
  keyframes_.push_back({icpSubsample(*cloud, settings_.icp.max_source_points), std::move(features),
                        orthonormalized(T_odom_camera), stamp, segment});
  newest_cloud_ = std::move(cloud);

  const Matrix6d loop_information =
      informationFromSigmas(settings_.loop_translation_sigma, settings_.loop_rotation_sigma_deg * kDegToRad);
  const bool checked = keep || relocalizing_ || last_loop_query_ < 0 ||
                       query >= static_cast<size_t>(last_loop_query_) +
                                    static_cast<size_t>(std::max(settings_.revisit_loop_interval, 1));
  for (size_t candidate : checked ? candidates(query) : std::vector<size_t>())
  {
    update.checks.push_back(verify(query, candidate));
    const LoopCheck& check = update.checks.back();
    if (!check.accepted) continue;
    if (!graph_.addEdge(candidate, query, check.T_candidate_query, loop_information, EdgeKind::Loop,
                        &update.checks.back().reason))
    {
      update.checks.back().accepted = false;
      continue;
    }
    loops_.emplace_back(candidate, query);
    joinSegments(candidate, query);
    ++update.loops_closed;
    last_loop_query_ = static_cast<long>(query);
  }
  update.check_ms = millisecondsSince(start);
  if (!keep)
  {
    // A revisit: its pose stays in the graph, its features and points go (the whole cloud stays
    // until the next keyframe, as it would for any newest keyframe).
    keyframes_.back().icp_cloud.reset();
    keyframes_.back().features.reset();
  }
  if (update.loops_closed == 0) return update;

  PoseGraphSettings optimizer;
  optimizer.max_iterations = settings_.max_iterations;
  update.optimization = graph_.optimize(optimizer);
  update.optimize_ms = update.optimization.time_ms;
  return update;
}

double LoopClosure::candidateRadius(bool placed_together) const
{
  return relocalizing_ || !placed_together ? std::max(settings_.relocalization_radius, settings_.candidate_radius)
                       : settings_.candidate_radius;
}

double LoopClosure::maxAngleDeg(bool placed_together) const
{
  return relocalizing_ || !placed_together ? std::max(settings_.relocalization_max_angle_deg, settings_.candidate_max_angle_deg)
                       : settings_.candidate_max_angle_deg;
}

std::vector<size_t> LoopClosure::candidates(size_t query) const
{
  if (query >= keyframes_.size()) return {};
  // Keyframes placed with the query: older than the odometry's own reach, within the drift.
  // Keyframes of another segment: the odometry ties none of them to the query and its estimate is
  // off by the motion missed while lost, so they are looked for within the relocalization bounds,
  // the newest ones included (re-acquisition just after a loss matches what was seen just before).
  const int max_candidates = relocalizing_ ? std::max(settings_.relocalization_max_candidates, settings_.max_candidates)
                                           : settings_.max_candidates;
  const int max_other_segments = std::max(settings_.relocalization_max_candidates, max_candidates);
  const Isometry& T_map_query = graph_.pose(query);
  const size_t separation = static_cast<size_t>(std::max(settings_.min_keyframe_separation, 1));
  std::vector<std::pair<double, size_t>> near, other_segments;
  for (size_t i = 0; i < query; ++i)
  {
    if (!keyframes_[i].icp_cloud) continue;  // not kept: nothing to register with
    const bool together = placedTogether(i, query);
    if (together && i + separation > query) continue;
    const Isometry& T_map_i = graph_.pose(i);
    const double distance = (T_map_i.translation() - T_map_query.translation()).norm();
    if (distance > candidateRadius(together)) continue;
    if (T_map_i.linear().col(2).dot(T_map_query.linear().col(2)) < std::cos(maxAngleDeg(together) * kDegToRad))
      continue;
    (together ? near : other_segments).emplace_back(distance, i);
  }
  std::vector<size_t> result;
  const auto take = [&](std::vector<std::pair<double, size_t>>& list, int count) {
    std::sort(list.begin(), list.end());
    for (size_t k = 0; k < list.size() && k < static_cast<size_t>(std::max(count, 0)); ++k)
      result.push_back(list[k].second);
  };
  take(near, max_candidates);
  take(other_segments, max_other_segments);
  return result;
}

LoopCheck LoopClosure::verify(size_t query, size_t candidate)
{
  const auto start = std::chrono::steady_clock::now();
  LoopCheck check;
  check.query = query;
  check.candidate = candidate;
  const auto reject = [&](const std::string& reason) {
    check.reason = reason;
    check.time_ms = millisecondsSince(start);
    return check;
  };
  if (query >= keyframes_.size() || candidate >= keyframes_.size())
    return reject("keyframe " + std::to_string(std::max(query, candidate)) + " does not exist (" +
                  std::to_string(keyframes_.size()) + " keyframes)");
  if (query == candidate) return reject("a keyframe is no loop of itself");
  if (!settings_.enabled) return reject("loop closure is disabled: the keyframes' clouds are not kept");
  if (!icpCloud(query) || !icpCloud(candidate))
    return reject("keyframe " + std::to_string(icpCloud(query) ? candidate : query) +
                  " is a revisit: its points are not kept");

  const FeatureSet& query_features = features(query);
  const FeatureSet& candidate_features = features(candidate);
  if (query_features.empty() || candidate_features.empty()) return reject("no features to match");
  if (!query_target_ || query_target_index_ != query)
  {
    query_target_ = std::make_unique<RegistrationTarget>(icpCloud(query), keyframes_[query].features, settings_.icp,
                                                         settings_.verification);
    query_target_index_ = query;
  }
  // No guess: a loop comes from the features or not at all.
  check.icp = registerVerified(*query_target_, *icpCloud(candidate), &candidate_features, nullptr,
                               RegistrationMethod::FbrIcp, settings_.icp, settings_.fbr, settings_.verification,
                               &check.fbr);
  if (!check.fbr.converged) return reject("FBR: " + check.fbr.reason);
  if (check.fbr.inliers < settings_.min_fbr_inliers)
    return reject("FBR: " + std::to_string(check.fbr.inliers) + " inliers < " +
                  std::to_string(settings_.min_fbr_inliers));
  const RegistrationResult& icp = check.icp;
  if (!icp.converged) return reject("ICP: " + icp.reason);
  if (icp.degenerate) return reject("ICP: degenerate");
  if (icp.fitness < settings_.min_fitness)
    return reject("ICP: fitness " + number(icp.fitness) + " < " + number(settings_.min_fitness));
  if (icp.inliers < settings_.min_inliers)
    return reject("ICP: " + std::to_string(icp.inliers) + " inliers < " + std::to_string(settings_.min_inliers));
  if (icp.rms > settings_.max_rms)
    return reject("ICP: rms " + number(icp.rms) + " m > " + number(settings_.max_rms) + " m");

  const Isometry estimate_T_query_candidate = graph_.pose(query).inverse() * graph_.pose(candidate);
  const Isometry difference = estimate_T_query_candidate.inverse() * icp.T_target_source;
  check.correction = difference.translation().norm();
  check.correction_deg = degrees(difference);
  // Across a loss the estimate is off by the unknown motion while lost, not by drift alone.
  const bool drift_only = !relocalizing_ && placedTogether(query, candidate);
  const double max_correction = drift_only ? settings_.max_correction : candidateRadius(false);
  const double max_correction_deg = drift_only ? settings_.max_correction_deg : maxAngleDeg(false);
  if (check.correction > max_correction || check.correction_deg > max_correction_deg)
    return reject("correction of " + number(check.correction) + " m, " + number(check.correction_deg) +
                  " deg exceeds " + number(max_correction) + " m, " + number(max_correction_deg) + " deg");
  check.T_candidate_query = orthonormalized(icp.T_target_source.inverse());
  check.accepted = true;
  check.time_ms = millisecondsSince(start);
  return check;
}
}  // namespace kinect_mapping
