#pragma once
// What computeFeatures (descriptors.cpp) takes from the keypoint detectors (keypoints.cpp).
#include <vector>

#include <kinect_mapping/features.h>

#include "neighbour_grid.h"

namespace pcl
{
class RangeImagePlanar;
}

namespace kinect_mapping
{
namespace feature_stages
{
/// Fewer neighbours than this within the descriptor radius describe noise rather than a surface
/// (the same bound as ISS's minimum neighbour count).
constexpr int kMinNeighbours = 5;

int threadCount(const FeatureSettings& settings);

/// A range image of the cloud through a pinhole camera at the origin, rescaled so one pixel spans
/// about one voxel at the near end (10th percentile) of the cloud's depths: finer pixels would leave
/// holes between downsampled points, and NARF reads every hole as a border. False when the cloud
/// has no point in front of the camera or the intrinsics are unusable.
bool makeRangeImage(const CloudNormal& cloud, const FeatureSettings& settings, pcl::RangeImagePlanar* image);

/// Indices into `points` of the keypoints of settings.keypoint_type; `image` (from makeRangeImage)
/// is read only by NARF.
std::vector<int> detectKeypoints(const grid::Vectors& points, const pcl::RangeImagePlanar& image,
                                 const FeatureSettings& settings);
}  // namespace feature_stages
}  // namespace kinect_mapping
