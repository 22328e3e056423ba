#pragma once
/// The keypoint detectors computeFeatures offers (features.h), by name.
#include <string>

namespace kinect_mapping
{
enum class KeypointType
{
  Narf,     ///< Borders and corners of a range image rendered from the cloud.
  Iss,      ///< Intrinsic shape signatures: points whose neighbourhood is distinct along all three axes.
  Uniform,  ///< One point per cell of a grid: dense, so RANSAC has many correspondences to choose from.
};

/// Parses "narf" | "iss" | "uniform"; returns false and leaves `type` untouched otherwise.
bool parseKeypointType(const std::string& name, KeypointType* type);
std::string toString(KeypointType type);
}  // namespace kinect_mapping
