#pragma once
/// Feature-based registration: descriptor correspondences, RANSAC, then a least-squares fit on the inliers.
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
  /// Fewer RANSAC inliers than this is a failure.
  int min_inliers = 10;
  int num_threads = 2;
  unsigned seed = 42;
};

/// The inlier distance actually used for `settings`.
double inlierDistance(const FbrSettings& settings);

/// Registers source features onto target features: RANSAC over descriptor correspondences, then SVD
/// (Umeyama) on the inliers. Deterministic for a given seed, whatever the number of threads. When not
/// converged, T_target_source is the identity and `reason` says why.
RegistrationResult alignFeatures(const FeatureSet& target, const FeatureSet& source, const FbrSettings& settings);
}  // namespace kinect_mapping
