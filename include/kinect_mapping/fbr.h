#pragma once
/// Feature-based registration: descriptor correspondences, RANSAC, then a least-squares fit on the inliers.
#include <vector>

#include <kinect_mapping/features.h>
#include <kinect_mapping/registration_result.h>

namespace kinect_mapping
{
struct FbrSettings
{
  /// Keep a correspondence only if each descriptor is the other's nearest neighbour.
  bool mutual_check = true;
  /// Keep a correspondence only if nearest / second-nearest descriptor distance < ratio_test; 1 = off.
  double ratio_test = 0.9;
  /// Upper bound; RANSAC stops earlier once `confidence` is reached for the best inlier ratio so far.
  int ransac_iterations = 10000;
  double confidence = 0.999;
  /// Resolution of the clouds the features came from (m); inlier_distance derives from it.
  double voxel_size = 0.01;
  /// A correspondence is an inlier when the transformed source keypoint is this close to its target (m);
  /// 0 = 2.5 * voxel_size.
  double inlier_distance = 0.0;
  /// A sample is tried only if each of its three source edges and the matching target edge agree in
  /// length to this ratio: a rigid motion preserves lengths, so most wrong samples end here.
  double edge_length_similarity = 0.9;
  /// After RANSAC, rounds of point-to-point ICP on the keypoints themselves (each source keypoint with
  /// the nearest target keypoint within the inlier distance), kept if it keeps 95 % of the descriptor
  /// inliers. Descriptor matches lean towards neighbouring keypoints; the nearest keypoint does not:
  /// on the milk carton with dense keypoints this cut the rotation error from 2.3 to 0.6 degrees, and
  /// it registered 6 of 6 consecutive room pairs instead of 5. 0 = off.
  int refine_iterations = 10;
  /// Distinct RANSAC answers (more than kDistinctRotationDeg / kDistinctTranslation apart) kept by
  /// alignFeatureHypotheses: the second best tells a repeated or symmetric scene from a unique fit.
  int hypotheses = 4;
  /// Fewer RANSAC inliers than this is a failure.
  int min_inliers = 10;
  int num_threads = 2;
  unsigned seed = 42;
};

/// Two poses closer than this are one answer, not two hypotheses.
constexpr double kDistinctRotationDeg = 5.0;
constexpr double kDistinctTranslation = 0.10;

/// Whether `a` and `b` differ by less than `max_deg` and `max_m`.
bool posesWithin(const Isometry& a, const Isometry& b, double max_deg, double max_m);

/// Whether `a` and `b` differ by less than kDistinctRotationDeg and kDistinctTranslation.
bool samePose(const Isometry& a, const Isometry& b);

/// The inlier distance actually used for `settings`.
double inlierDistance(const FbrSettings& settings);

/// Registers source features onto target features: RANSAC over descriptor correspondences, then SVD
/// (Umeyama) on the inliers. Deterministic for a given seed, whatever the number of threads. When not
/// converged, T_target_source is the identity and `reason` says why.
RegistrationResult alignFeatures(const FeatureSet& target, const FeatureSet& source, const FbrSettings& settings);

/// The same, keeping up to `settings.hypotheses` distinct answers, most inliers first: every one
/// converged, or a single failure when none is. alignFeatures returns the first.
std::vector<RegistrationResult> alignFeatureHypotheses(const FeatureSet& target, const FeatureSet& source,
                                                       const FbrSettings& settings);
}  // namespace kinect_mapping
