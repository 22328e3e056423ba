#pragma once
// One reading of a DepthImageView, in metres (NaN where there is none), for the core's readers of
// depth images.
#include <cstdint>
#include <cstring>
#include <limits>

#include <kinect_mapping/depth_to_cloud.h>

namespace kinect_mapping
{
inline float depthAt(const DepthImageView& depth, int u, int v)
{
  const uint8_t* row = depth.data + static_cast<size_t>(v) * depth.step;
  if (depth.encoding == DepthEncoding::Millimetres16)
  {
    uint16_t mm;
    std::memcpy(&mm, row + 2 * u, sizeof(mm));
    return mm == 0 ? std::numeric_limits<float>::quiet_NaN() : mm * 0.001f;
  }
  float m;
  std::memcpy(&m, row + 4 * u, sizeof(m));
  return m;
}
}  // namespace kinect_mapping
