#include <kinect_mapping/fbr.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <omp.h>

#include "descriptor_matching.h"
#include "neighbour_grid.h"

namespace kinect_mapping
{
namespace
{
using Clock = std::chrono::steady_clock;
using descriptor_matching::bruteForceNearest;
using descriptor_matching::NearestNeighbours;
using descriptor_matching::RowMatrix;

struct Correspondence
{
  Eigen::Vector3f source;
  Eigen::Vector3f target;
};

/// Rows of `descriptors` and their keypoints, keeping only finite ones.
struct ValidFeatures
{
  RowMatrix descriptors;
  std::vector<Eigen::Vector3f> keypoints;
};

ValidFeatures validFeatures(const FeatureSet& features)
{
  std::vector<Eigen::Index> keep;
  keep.reserve(features.keypoints.size());
  for (Eigen::Index i = 0; i < features.descriptors.rows(); ++i)
    if (features.descriptors.row(i).allFinite() && features.keypoints[i].allFinite()) keep.push_back(i);
  ValidFeatures valid;
  valid.descriptors.resize(static_cast<Eigen::Index>(keep.size()), features.descriptors.cols());
  valid.keypoints.reserve(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k)
  {
    valid.descriptors.row(static_cast<Eigen::Index>(k)) = features.descriptors.row(keep[k]);
    valid.keypoints.push_back(features.keypoints[keep[k]]);
  }
  return valid;
}
}  // namespace

namespace
{
std::uint64_t splitmix64(std::uint64_t* state)
{
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// The three correspondences of RANSAC iteration `iteration`, distinct; seeding per iteration keeps
/// the samples independent of how iterations are spread over threads.
void drawSample(unsigned seed, std::uint64_t iteration, int n, int* sample)
{
  std::uint64_t state = (static_cast<std::uint64_t>(seed) << 32) ^ (iteration * 0xD1B54A32D192ED03ull);
  for (int k = 0; k < 3;)
  {
    const int candidate = static_cast<int>(splitmix64(&state) % static_cast<std::uint64_t>(n));
    bool repeated = false;
    for (int j = 0; j < k; ++j) repeated = repeated || sample[j] == candidate;
    if (!repeated) sample[k++] = candidate;
  }
}

bool edgesAgree(const std::vector<Correspondence>& c, const int* s, double similarity, double min_edge)
{
  static constexpr int kEdges[3][2] = {{0, 1}, {1, 2}, {0, 2}};
  for (const auto& e : kEdges)
  {
    const float ds = (c[s[e[0]]].source - c[s[e[1]]].source).norm();
    const float dt = (c[s[e[0]]].target - c[s[e[1]]].target).norm();
    // Short edges make the rotation of the sample ill-conditioned.
    if (ds < min_edge || dt < min_edge) return false;
    if (std::min(ds, dt) < similarity * std::max(ds, dt)) return false;
  }
  return true;
}

int countInliers(const std::vector<Correspondence>& c, const Eigen::Matrix4f& T, float threshold_sq)
{
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>();
  int inliers = 0;
  for (const auto& x : c) inliers += (R * x.source + t - x.target).squaredNorm() < threshold_sq;
  return inliers;
}

std::vector<int> inliersOf(const std::vector<Correspondence>& c, const Eigen::Matrix4d& T, double threshold)
{
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  std::vector<int> inliers;
  for (int i = 0; i < static_cast<int>(c.size()); ++i)
    if ((R * c[i].source.cast<double>() + t - c[i].target.cast<double>()).norm() < threshold) inliers.push_back(i);
  return inliers;
}

/// Least-squares rigid fit on the given correspondences, in double precision: the sums over a full
/// frame's inliers lose digits in float.
Eigen::Matrix4d fit(const std::vector<Correspondence>& c, const std::vector<int>& subset)
{
  Eigen::Matrix3Xd src(3, subset.size()), dst(3, subset.size());
  for (std::size_t k = 0; k < subset.size(); ++k)
  {
    src.col(static_cast<Eigen::Index>(k)) = c[subset[k]].source.cast<double>();
    dst.col(static_cast<Eigen::Index>(k)) = c[subset[k]].target.cast<double>();
  }
  return Eigen::umeyama(src, dst, false);
}

/// Point-to-point ICP on the keypoints themselves from `T`: each source keypoint paired with the
/// nearest target keypoint within `distance`. A descriptor match often picks a keypoint next to the
/// right one (their histograms differ little), and over a face or an edge those errors lean the same
/// way; the nearest keypoint in space is off only by the sampling.
Eigen::Matrix4d refineOnKeypoints(const std::vector<Eigen::Vector3f>& source,
                                  const std::vector<Eigen::Vector3f>& target, const grid::NeighbourGrid& target_grid,
                                  Eigen::Matrix4d T, double distance, const FbrSettings& settings)
{
  const float distance_sq = static_cast<float>(distance * distance);
  std::vector<Correspondence> pairs(source.size());
  std::vector<char> paired(source.size());
  for (int round = 0; round < settings.refine_iterations; ++round)
  {
    const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(static)
    for (int i = 0; i < static_cast<int>(source.size()); ++i)
    {
      const Eigen::Vector3f moved = R * source[i] + t;
      const int j = target_grid.nearest(moved, distance_sq);
      paired[i] = j >= 0;
      if (j >= 0) pairs[i] = {source[i], target[j]};
    }
    std::vector<int> subset;
    for (int i = 0; i < static_cast<int>(source.size()); ++i)
      if (paired[i]) subset.push_back(i);
    if (subset.size() < 3) break;
    const Eigen::Matrix4d fitted = fit(pairs, subset);
    if (!fitted.allFinite()) break;
    const Eigen::Matrix4d step = fitted * T.inverse();
    T = fitted;
    if (step.topRightCorner<3, 1>().norm() < 1e-4 &&
        Eigen::AngleAxisd(Eigen::Matrix3d(step.topLeftCorner<3, 3>())).angle() < 1e-4)
      break;
  }
  return T;
}

RegistrationResult failure(RegistrationResult result, const std::string& reason, Clock::time_point start)
{
  result.converged = false;
  result.T_target_source = Isometry::Identity();
  result.reason = reason;
  result.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}

double angleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI; }

struct Candidate
{
  int inliers = 0;
  Eigen::Matrix4f T;
};

/// Keeps `candidate` in `list` (most inliers first, at most `capacity`) unless a better sample of
/// nearly the same pose is there already; a worse one of that pose gives way to it.
void keepCandidate(const Candidate& candidate, size_t capacity, std::vector<Candidate>* list)
{
  const auto near = [&](const Candidate& c) {
    return posesWithin(Isometry(c.T.cast<double>()), Isometry(candidate.T.cast<double>()),
                       2.0 * kDistinctRotationDeg, 2.0 * kDistinctTranslation);
  };
  const auto same = std::find_if(list->begin(), list->end(), near);
  if (same != list->end())
  {
    if (same->inliers >= candidate.inliers) return;
    list->erase(same);
  }
  else if (list->size() >= capacity && list->back().inliers >= candidate.inliers)
    return;
  const auto at = std::find_if(list->begin(), list->end(), [&](const Candidate& c) { return c.inliers < candidate.inliers; });
  list->insert(at, candidate);
  if (list->size() > capacity) list->pop_back();
}

/// One RANSAC answer refitted and checked: the least-squares fits on its inliers, the keypoint
/// ICP, then the inlier count and spread.
/// The least-squares fits on a sample's inliers: until the inlier set settles, then again within a
/// tighter distance (a wide RANSAC threshold admits correspondences that are off by most of it, and
/// on a small object those tilt the fit by degrees). A refit that loses inliers is discarded.
Eigen::Matrix4d refit(const std::vector<Correspondence>& correspondences, Eigen::Matrix4d T, double threshold)
{
  for (const double distance : {threshold, 0.6 * threshold})
  {
    std::vector<int> inliers = inliersOf(correspondences, T, distance);
    for (int round = 0; round < 10 && inliers.size() >= 3; ++round)
    {
      const Eigen::Matrix4d fitted = fit(correspondences, inliers);
      if (!fitted.allFinite()) break;
      std::vector<int> refitted = inliersOf(correspondences, fitted, distance);
      if (refitted.size() < inliers.size()) break;
      T = fitted;
      const bool settled = refitted == inliers;
      inliers = std::move(refitted);
      if (settled) break;
    }
  }
  return T;
}

/// A refitted RANSAC answer refined on the keypoints and checked: the inlier count and spread.
RegistrationResult refineHypothesis(const std::vector<Correspondence>& correspondences, Eigen::Matrix4d T,
                                    const std::vector<Eigen::Vector3f>& source_keypoints,
                                    const std::vector<Eigen::Vector3f>& target_keypoints,
                                    const grid::NeighbourGrid& target_grid, double threshold,
                                    const FbrSettings& settings, RegistrationResult result, Clock::time_point start)
{
  const int n = static_cast<int>(correspondences.size());
  std::vector<int> inliers;
  if (settings.refine_iterations > 0)
  {
    const Eigen::Matrix4d refined =
        refineOnKeypoints(source_keypoints, target_keypoints, target_grid, T, threshold, settings);
    // Sliding along a wall would keep the keypoints paired but lose descriptor matches; a better fit
    // may trade a few at the edge of the distance.
    const std::size_t before = inliersOf(correspondences, T, threshold).size();
    if (inliersOf(correspondences, refined, threshold).size() >= 0.95 * before) T = refined;
  }
  // Inliers, fitness and rms are reported at the RANSAC threshold, comparable across settings.
  inliers = inliersOf(correspondences, T, threshold);

  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  double sum_sq = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : inliers)
  {
    sum_sq += (R * correspondences[i].source.cast<double>() + t - correspondences[i].target.cast<double>()).squaredNorm();
    mean += correspondences[i].source.cast<double>();
  }
  const int m = static_cast<int>(inliers.size());
  result.inliers = m;
  result.fitness = static_cast<double>(m) / n;
  result.rms = m > 0 ? std::sqrt(sum_sq / m) : 0.0;
  if (m < std::max(3, settings.min_inliers))
    return failure(result, "too few inliers (" + std::to_string(m) + " of " + std::to_string(n) + " correspondences)",
                   start);

  // Inliers along a line leave the rotation about that line free.
  mean /= m;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int i : inliers)
  {
    const Eigen::Vector3d d = correspondences[i].source.cast<double>() - mean;
    covariance += d * d.transpose();
  }
  covariance /= m;
  const Eigen::Vector3d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  if (!(spread[1] > threshold * threshold))
  {
    result.degenerate = true;
    return failure(result, "inliers nearly collinear", start);
  }
  if (!T.allFinite()) return failure(result, "non-finite transform", start);
  result.T_target_source.matrix() = T;
  result.converged = true;
  result.reason.clear();
  return result;
}
}  // namespace

bool posesWithin(const Isometry& a, const Isometry& b, double max_deg, double max_m)
{
  const Isometry d = a.inverse() * b;
  return d.translation().norm() < max_m && angleDeg(d.linear()) < max_deg;
}

bool samePose(const Isometry& a, const Isometry& b)
{
  return posesWithin(a, b, kDistinctRotationDeg, kDistinctTranslation);
}

double inlierDistance(const FbrSettings& settings)
{
  return settings.inlier_distance > 0.0 ? settings.inlier_distance : 2.5 * settings.voxel_size;
}

std::vector<RegistrationResult> alignFeatureHypotheses(const FeatureSet& target, const FeatureSet& source,
                                                       const FbrSettings& settings)
{
  const auto start = Clock::now();
  RegistrationResult result;
  const auto fail = [&start](RegistrationResult r, const std::string& reason) {
    return std::vector<RegistrationResult>{failure(std::move(r), reason, start)};
  };

  const double threshold = inlierDistance(settings);
  if (!(threshold > 0.0) || settings.ransac_iterations < 1 || !(settings.ratio_test > 0.0) ||
      !(settings.edge_length_similarity >= 0.0 && settings.edge_length_similarity < 1.0) ||
      !(settings.confidence > 0.0 && settings.confidence < 1.0))
    return fail(result, "invalid settings");

  const std::size_t min_keypoints = static_cast<std::size_t>(std::max(3, settings.min_inliers));
  if (target.keypoints.size() < min_keypoints || source.keypoints.size() < min_keypoints)
    return fail(result,
                "too few keypoints (target " + std::to_string(target.keypoints.size()) + ", source " +
                    std::to_string(source.keypoints.size()) + ", need " + std::to_string(min_keypoints) + ")");
  if (target.descriptors.size() == 0 || source.descriptors.size() == 0) return fail(result, "no descriptors");
  if (target.descriptor_type != source.descriptor_type)
    return fail(result,
                "descriptor types differ (target " + toString(target.descriptor_type) + ", source " +
                    toString(source.descriptor_type) + ")");
  if (target.descriptors.cols() != source.descriptors.cols())
    return fail(result, "descriptor sizes differ");
  if (target.descriptors.rows() != static_cast<Eigen::Index>(target.keypoints.size()) ||
      source.descriptors.rows() != static_cast<Eigen::Index>(source.keypoints.size()))
    return fail(result, "descriptor count does not match keypoint count");

  const ValidFeatures tgt = validFeatures(target);
  const ValidFeatures src = validFeatures(source);
  if (tgt.keypoints.size() < min_keypoints || src.keypoints.size() < min_keypoints)
    return fail(result, "too few keypoints with finite descriptors");

  NearestNeighbours src_nn;
  std::vector<int> tgt_best;
  bruteForceNearest(src.descriptors, tgt.descriptors, settings.num_threads, &src_nn, &tgt_best);

  const bool ratio_on = settings.ratio_test < 1.0;
  const float ratio_sq = static_cast<float>(settings.ratio_test * settings.ratio_test);
  std::vector<Correspondence> correspondences;
  correspondences.reserve(src.keypoints.size());
  for (std::size_t i = 0; i < src.keypoints.size(); ++i)
  {
    const int j = src_nn.best[i];
    if (j < 0) continue;
    if (settings.mutual_check && tgt_best[j] != static_cast<int>(i)) continue;
    // Strict, so identical descriptors (a flat wall, a constant histogram) never pass.
    if (ratio_on && !(src_nn.best_sq[i] < ratio_sq * src_nn.second_sq[i])) continue;
    correspondences.push_back({src.keypoints[i], tgt.keypoints[j]});
  }
  const int n = static_cast<int>(correspondences.size());
  if (n == 0) return fail(result, "all correspondences rejected by the mutual check / ratio test");
  if (n < std::max(3, settings.min_inliers))
    return fail(result, "too few correspondences (" + std::to_string(n) + ")");

  const float threshold_sq = static_cast<float>(threshold * threshold);
  const double log_miss = std::log(1.0 - settings.confidence);
  constexpr int kBatch = 1024;
  std::vector<int> batch_inliers(kBatch);
  std::vector<Eigen::Matrix4f> batch_T(kBatch);
  // The best samples of distinct poses; a sample's pose is rough, so "distinct" is twice as loose
  // here as between the refitted answers.
  const size_t kept_samples = static_cast<size_t>(4 * std::max(1, settings.hypotheses));
  std::vector<Candidate> candidates;
  int best_inliers = 0;
  long needed = settings.ransac_iterations;
  long drawn = 0;
  while (drawn < needed)
  {
    const int count = static_cast<int>(std::min<long>(kBatch, needed - drawn));
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(static)
    for (int k = 0; k < count; ++k)
    {
      batch_inliers[k] = 0;
      int s[3];
      drawSample(settings.seed, static_cast<std::uint64_t>(drawn + k), n, s);
      if (!edgesAgree(correspondences, s, settings.edge_length_similarity, threshold)) continue;
      // In double, which costs nothing for three points.
      Eigen::Matrix3d a, b;
      for (int m = 0; m < 3; ++m)
      {
        a.col(m) = correspondences[s[m]].source.cast<double>();
        b.col(m) = correspondences[s[m]].target.cast<double>();
      }
      const Eigen::Matrix4f T = Eigen::umeyama(a, b, false).cast<float>();
      if (!T.allFinite()) continue;
      batch_T[k] = T;
      batch_inliers[k] = countInliers(correspondences, T, threshold_sq);
    }
    for (int k = 0; k < count; ++k)
      if (batch_inliers[k] >= 3) keepCandidate({batch_inliers[k], batch_T[k]}, kept_samples, &candidates);
    best_inliers = candidates.empty() ? 0 : candidates.front().inliers;
    drawn += count;
    // The classic bound on the samples needed to draw one all-inlier triple with the given confidence.
    const double w = static_cast<double>(best_inliers) / n;
    const double p_good = w * w * w;
    if (p_good >= 1.0)
      needed = std::min<long>(needed, drawn);
    else if (p_good > 0.0)
      needed = std::min<long>(needed, static_cast<long>(std::ceil(log_miss / std::log1p(-p_good))));
  }
  result.iterations = static_cast<int>(drawn);
  if (best_inliers < 3) return fail(result, "no consistent sample among " + std::to_string(n) + " correspondences");

  const grid::NeighbourGrid target_keypoints(tgt.keypoints, threshold);
  std::vector<RegistrationResult> answers;
  RegistrationResult first_failure;
  // Samples of one pose that RANSAC kept apart meet after the refit: those are skipped before the
  // costlier keypoint refinement.
  std::vector<Isometry> refitted;
  for (const Candidate& candidate : candidates)
  {
    if (static_cast<int>(answers.size()) >= std::max(1, settings.hypotheses)) break;
    Isometry start_T;
    start_T.matrix() = refit(correspondences, candidate.T.cast<double>(), threshold);
    if (std::any_of(refitted.begin(), refitted.end(), [&](const Isometry& r) { return samePose(r, start_T); }))
      continue;
    refitted.push_back(start_T);
    // Most samples of a wrong pose gather only a few inliers: not worth refining on the keypoints.
    const int refit_inliers = static_cast<int>(inliersOf(correspondences, start_T.matrix(), threshold).size());
    if (refit_inliers < std::max(3, settings.min_inliers))
    {
      if (answers.empty() && first_failure.reason.empty())
        first_failure = failure(result,
                                "too few inliers (" + std::to_string(refit_inliers) + " of " + std::to_string(n) +
                                    " correspondences)",
                                start);
      continue;
    }
    // The keypoint ICP sharpens the answer FBR trusts most; the others are there to be compared.
    FbrSettings hypothesis_settings = settings;
    if (!answers.empty()) hypothesis_settings.refine_iterations = 0;
    RegistrationResult answer = refineHypothesis(correspondences, start_T.matrix(), src.keypoints, tgt.keypoints,
                                                 target_keypoints, threshold, hypothesis_settings, result, start);
    if (!answer.converged)
    {
      if (answers.empty() && first_failure.reason.empty()) first_failure = answer;
      continue;
    }
    const bool repeated = std::any_of(answers.begin(), answers.end(), [&](const RegistrationResult& a) {
      return samePose(a.T_target_source, answer.T_target_source);
    });
    if (!repeated) answers.push_back(std::move(answer));
  }
  if (answers.empty()) return {first_failure};
  std::stable_sort(answers.begin(), answers.end(),
                   [](const RegistrationResult& a, const RegistrationResult& b) { return a.inliers > b.inliers; });
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  for (RegistrationResult& answer : answers) answer.time_ms = ms;
  return answers;
}

RegistrationResult alignFeatures(const FeatureSet& target, const FeatureSet& source, const FbrSettings& settings)
{
  return alignFeatureHypotheses(target, source, settings).front();
}
}  // namespace kinect_mapping
