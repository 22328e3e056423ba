#pragma once
/// Keypoints and local shape descriptors of a cloud, the input of feature-based registration.
#include <string>
#include <vector>

#include <Eigen/Core>

#include <kinect_mapping/descriptors.h>
#include <kinect_mapping/keypoints.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct FeatureSettings
{
  KeypointType keypoint_type = KeypointType::Uniform;
  DescriptorType descriptor_type = DescriptorType::Fpfh;
  /// Resolution of the input cloud (m): every radius below derives from it when left at 0. The derived
  /// values suit Kinect frames of a room; an object a few centimetres across needs radii of its size.
  double voxel_size = 0.01;
  /// Uniform: grid cell, 0 = 5 voxels; ISS: non-maximum suppression radius, 0 = 3 voxels; NARF: support
  /// size, 0 = 10 voxels (m).
  double keypoint_radius = 0.0;
  /// Neighbourhood a descriptor summarises (m); 0 = 15 voxels (NARF: 20). Too small a radius describes
  /// noise and every keypoint looks alike, the usual reason for few correspondences: on Kinect frames
  /// of a room, 5 voxels kept about half the inliers of 15 and registered 2 of 6 consecutive pairs
  /// instead of 5.
  double descriptor_radius = 0.0;
  /// FPFH / PFH: the histograms are built from the cloud averaged over cubes of this edge (m); 0 = a
  /// fifth of the descriptor radius (3 voxels by default); at most 1.2 voxels uses the cloud as it is.
  /// Their cost grows with the points per radius.
  double descriptor_spacing = 0.0;
  /// FPFH / PFH: the normals of those points are refitted over this radius (m); 0 = half the descriptor
  /// radius; below the spacing the input's normals are kept. A Kinect frame's per-pixel normals are too
  /// noisy for histograms of angles: refitting them roughly doubled the inliers.
  double normal_radius = 0.0;
  /// Uniform keypoints: the grid is coarsened until there are at most this many (matching costs the
  /// product of the two frames' counts); 0 = derived, FPFH 4000, PFH 2000, NARF 1500 (their
  /// descriptors cost more per keypoint).
  int max_keypoints = 0;
  /// Camera model of the NARF range image; it is rescaled so one pixel spans about one voxel.
  CameraIntrinsics intrinsics;
  int num_threads = 2;
};

/// The radii actually used for `settings` (the derived ones filled in).
double keypointRadius(const FeatureSettings& settings);
double descriptorRadius(const FeatureSettings& settings);
double normalRadius(const FeatureSettings& settings);
double descriptorSpacing(const FeatureSettings& settings);
int maxKeypoints(const FeatureSettings& settings);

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

/// Keypoints and descriptors of a cloud with normals (the chain's downsampled frame, or the output of
/// computeNormals); the cloud is expected to be downsampled to about settings.voxel_size. Points or
/// normals that are not finite are ignored. Empty when no keypoint gets a descriptor.
FeatureSet computeFeatures(const CloudNormal& input, const FeatureSettings& settings);
}  // namespace kinect_mapping
