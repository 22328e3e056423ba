#include <kinect_mapping/loop_closure.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace kinect_mapping
{
namespace
{
constexpr double kDegToRad = M_PI / 180.0;

double degrees(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() / kDegToRad; }

double milliseconds(std::chrono::steady_clock::time_point since)
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

std::string number(double value)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", value);
  return text;
}
}  // namespace

struct LoopClosure::Keyframe
{
  CloudNormal::ConstPtr cloud;
  std::shared_ptr<const FeatureSet> features;
  Isometry T_odom_camera = Isometry::Identity();
  double stamp = 0.0;
};

LoopClosure::LoopClosure(const LoopClosureSettings& settings) : settings_(settings) {}

LoopClosure::~LoopClosure() = default;

size_t LoopClosure::size() const { return keyframes_.size(); }

const Isometry& LoopClosure::T_odom_camera(size_t i) const { return keyframes_[i].T_odom_camera; }

double LoopClosure::stamp(size_t i) const { return keyframes_[i].stamp; }

Isometry LoopClosure::T_map_odom() const
{
  if (keyframes_.empty()) return Isometry::Identity();
  return orthonormalized(graph_.poses().back() * keyframes_.back().T_odom_camera.inverse());
}

void LoopClosure::clear()
{
  keyframes_.clear();
  graph_.clear();
  loops_.clear();
  query_target_.reset();
}

const FeatureSet& LoopClosure::features(size_t i)
{
  Keyframe& keyframe = keyframes_[i];
  if (!keyframe.features)
    keyframe.features = std::make_shared<FeatureSet>(computeFeatures(*keyframe.cloud, settings_.features));
  return *keyframe.features;
}

LoopClosureUpdate LoopClosure::addKeyframe(CloudNormal::ConstPtr cloud, const Isometry& T_odom_camera, double stamp,
                                           std::shared_ptr<const FeatureSet> features)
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
    const Matrix6d information = informationFromSigmas(settings_.odometry_translation_sigma,
                                                       settings_.odometry_rotation_sigma_deg * kDegToRad);
    graph_.addEdge(query - 1, query, T_previous_query, information);
  }
  update.added = true;
  if (!settings_.enabled)
  {
    // The graph is still kept, so that poses and corrections read the same either way; the clouds
    // are not needed.
    keyframes_.push_back({nullptr, nullptr, orthonormalized(T_odom_camera), stamp});
    return update;
  }
  keyframes_.push_back({std::move(cloud), std::move(features), orthonormalized(T_odom_camera), stamp});

  const auto start = std::chrono::steady_clock::now();
  const Matrix6d loop_information =
      informationFromSigmas(settings_.loop_translation_sigma, settings_.loop_rotation_sigma_deg * kDegToRad);
  for (size_t candidate : candidates(query))
  {
    update.checks.push_back(verify(query, candidate));
    const LoopCheck& check = update.checks.back();
    if (!check.accepted) continue;
    if (!graph_.addEdge(candidate, query, check.T_candidate_query, loop_information, &update.checks.back().reason))
    {
      update.checks.back().accepted = false;
      continue;
    }
    loops_.emplace_back(candidate, query);
    ++update.loops_closed;
  }
  update.check_ms = milliseconds(start);
  if (update.loops_closed == 0) return update;

  PoseGraphSettings optimizer;
  optimizer.max_iterations = settings_.max_iterations;
  update.optimization = graph_.optimize(optimizer);
  update.optimize_ms = update.optimization.time_ms;
  return update;
}

std::vector<size_t> LoopClosure::candidates(size_t query) const
{
  std::vector<std::pair<double, size_t>> near;
  if (query >= keyframes_.size() || settings_.max_candidates <= 0) return {};
  const Isometry& T_map_query = graph_.pose(query);
  const double min_cos = std::cos(settings_.candidate_max_angle_deg * kDegToRad);
  const size_t separation = static_cast<size_t>(std::max(settings_.min_keyframe_separation, 1));
  for (size_t i = 0; i + separation <= query; ++i)
  {
    const Isometry& T_map_i = graph_.pose(i);
    const double distance = (T_map_i.translation() - T_map_query.translation()).norm();
    if (distance > settings_.candidate_radius) continue;
    if (T_map_i.linear().col(2).dot(T_map_query.linear().col(2)) < min_cos) continue;
    near.emplace_back(distance, i);
  }
  std::sort(near.begin(), near.end());
  std::vector<size_t> result;
  for (size_t k = 0; k < near.size() && k < static_cast<size_t>(settings_.max_candidates); ++k)
    result.push_back(near[k].second);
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
    check.time_ms = milliseconds(start);
    return check;
  };
  if (query >= keyframes_.size() || candidate >= keyframes_.size())
    return reject("keyframe " + std::to_string(std::max(query, candidate)) + " does not exist (" +
                  std::to_string(keyframes_.size()) + " keyframes)");
  if (query == candidate) return reject("a keyframe is no loop of itself");
  if (!keyframes_[query].cloud || !keyframes_[candidate].cloud)
    return reject("loop closure is disabled: the keyframes' clouds are not kept");

  const FeatureSet& query_features = features(query);
  const FeatureSet& candidate_features = features(candidate);
  if (query_features.empty() || candidate_features.empty()) return reject("no features to match");
  check.fbr = alignFeatures(query_features, candidate_features, settings_.fbr);
  if (!check.fbr.converged) return reject("FBR: " + check.fbr.reason);
  if (check.fbr.inliers < settings_.min_fbr_inliers)
    return reject("FBR: " + std::to_string(check.fbr.inliers) + " inliers < " +
                  std::to_string(settings_.min_fbr_inliers));

  if (!query_target_ || query_target_index_ != query)
  {
    query_target_ = std::make_unique<IcpTarget>(keyframes_[query].cloud, settings_.icp);
    query_target_index_ = query;
  }
  check.icp = alignIcp(*query_target_, *keyframes_[candidate].cloud, check.fbr.T_target_source, settings_.icp);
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
  if (check.correction > settings_.max_correction || check.correction_deg > settings_.max_correction_deg)
    return reject("correction of " + number(check.correction) + " m, " + number(check.correction_deg) +
                  " deg exceeds " + number(settings_.max_correction) + " m, " +
                  number(settings_.max_correction_deg) + " deg");
  check.T_candidate_query = orthonormalized(icp.T_target_source.inverse());
  check.accepted = true;
  check.time_ms = milliseconds(start);
  return check;
}
}  // namespace kinect_mapping
