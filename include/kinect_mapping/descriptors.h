#pragma once
/// The local shape descriptors computeFeatures offers (features.h), by name and size.
#include <string>

namespace kinect_mapping
{
enum class DescriptorType
{
  Fpfh,  ///< 33 floats.
  Pfh,   ///< 125 floats; O(k^2) per keypoint, several times slower than FPFH.
  Narf,  ///< 36 floats from the range image, rotation invariant about the normal.
};

/// Parses "fpfh" | "pfh" | "narf"; returns false and leaves `type` untouched otherwise.
bool parseDescriptorType(const std::string& name, DescriptorType* type);
std::string toString(DescriptorType type);
/// Floats per descriptor of `type`.
int descriptorSize(DescriptorType type);
}  // namespace kinect_mapping
