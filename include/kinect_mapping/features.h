#pragma once
/// Keypoints and local shape descriptors of a cloud, the input of feature-based registration.
#include <string>
#include <vector>

#include <Eigen/Core>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
enum class KeypointType
{
  Narf,     ///< Borders and corners of a range image rendered from the cloud.
  Iss,      ///< Intrinsic shape signatures: points whose neighbourhood is distinct along all three axes.
  Uniform,  ///< One point per cell of a grid: dense, so RANSAC has many correspondences to choose from.
};

enum class DescriptorType
{
  Fpfh,  ///< 33 floats.
  Pfh,   ///< 125 floats; O(k^2) per keypoint, several times slower than FPFH.
  Narf,  ///< 36 floats from the range image, rotation invariant about the normal.
};

/// Parses "narf" | "iss" | "uniform"; returns false and leaves `type` untouched otherwise.
bool parseKeypointType(const std::string& name, KeypointType* type);
/// Parses "fpfh" | "pfh" | "narf"; returns false and leaves `type` untouched otherwise.
bool parseDescriptorType(const std::string& name, DescriptorType* type);
std::string toString(KeypointType type);
std::string toString(DescriptorType type);
/// Floats per descriptor of `type`.
int descriptorSize(DescriptorType type);

struct FeatureSettings
{
  KeypointType keypoint_type = KeypointType::Uniform;
  DescriptorType descriptor_type = DescriptorType::Fpfh;
  /// Resolution of the input cloud (m): every radius below derives from it when left at 0.
  double voxel_size = 0.01;
  /// Uniform: grid cell; ISS: non-maximum suppression radius; NARF: support size (m). 0 = derived.
  double keypoint_radius = 0.0;
  /// Neighbourhood a descriptor summarises (m); 0 = derived. Too small a radius describes noise and
  /// every keypoint looks alike, the usual reason for few correspondences.
  double descriptor_radius = 0.0;
  /// FPFH / PFH: spacing of the points the histograms are built from (m); 0 = voxel_size (all points).
  /// Their cost grows with the neighbours per radius: 2 * voxel_size is about 3x faster, but on the milk
  /// test it cost two thirds of the inliers.
  double descriptor_spacing = 0.0;
  /// Camera model of the NARF range image; it is rescaled so one pixel spans about one voxel.
  CameraIntrinsics intrinsics;
  int num_threads = 2;
};

/// The radii actually used for `settings` (the derived ones filled in).
double keypointRadius(const FeatureSettings& settings);
double descriptorRadius(const FeatureSettings& settings);
double descriptorSpacing(const FeatureSettings& settings);

struct FeatureSet
{
  using Descriptors = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  KeypointType keypoint_type = KeypointType::Uniform;
  DescriptorType descriptor_type = DescriptorType::Fpfh;
  /// In the cloud's frame. NARF descriptors repeat a keypoint once per dominant orientation of its patch.
  std::vector<Eigen::Vector3f> keypoints;
  /// One row per keypoint; keypoints whose descriptor could not be computed are dropped.
  Descriptors descriptors;

  bool empty() const { return keypoints.empty() || descriptors.rows() == 0 || descriptors.cols() == 0; }
};

/// Keypoints and descriptors of a cloud with normals (the output of computeNormals); the cloud is
/// expected to be downsampled to about settings.voxel_size. Empty when the cloud is.
FeatureSet computeFeatures(const CloudNormal& cloud, const FeatureSettings& settings);
}  // namespace kinect_mapping
