#include <kinect_mapping/depth_to_cloud.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <kinect_mapping/depth_correction.h>

#include "depth_image_access.h"

namespace kinect_mapping
{
Cloud::Ptr depthToCloud(const DepthImageView& depth, const CameraIntrinsics& intrinsics,
                        const DepthToCloudSettings& settings, const ColorImageView* color,
                        std::string* error)
{
  auto cloud = std::make_shared<Cloud>();
  return depthToCloud(depth, intrinsics, settings, color, cloud.get(), error) ? cloud : nullptr;
}

bool depthToCloud(const DepthImageView& depth, const CameraIntrinsics& intrinsics, const DepthToCloudSettings& settings,
                  const ColorImageView* color, Cloud* cloud, std::string* error)
{
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!intrinsics.valid() || !std::isfinite(intrinsics.fx) || !std::isfinite(intrinsics.fy) ||
      !std::isfinite(intrinsics.cx) || !std::isfinite(intrinsics.cy))
    return fail("invalid intrinsics fx " + std::to_string(intrinsics.fx) + ", fy " + std::to_string(intrinsics.fy) +
                ", cx " + std::to_string(intrinsics.cx) + ", cy " + std::to_string(intrinsics.cy) +
                " (focal lengths must be positive, all finite)");
  if (!depth.data || depth.width <= 0 || depth.height <= 0)
    return fail("empty depth image");
  if (depth.width != intrinsics.width || depth.height != intrinsics.height)
    return fail("depth image is " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                " but camera_info says " + std::to_string(intrinsics.width) + "x" +
                std::to_string(intrinsics.height));
  const int bytes_per_pixel = depth.encoding == DepthEncoding::Millimetres16 ? 2 : 4;
  if (depth.step < depth.width * bytes_per_pixel)
    return fail("depth image row step is smaller than its width");
  if (color && (color->width != depth.width || color->height != depth.height || !color->data ||
                color->step < 3 * color->width))
    return fail("color image size differs from the depth image");

  cloud->width = depth.width;
  cloud->height = depth.height;
  cloud->is_dense = false;
  // Every field the loop does not write (the padding) is the same in a kept point as in a new one.
  cloud->points.resize(static_cast<size_t>(depth.width) * depth.height);

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inv_fx = 1.0f / intrinsics.fx, inv_fy = 1.0f / intrinsics.fy;
  const float cx = intrinsics.cx, cy = intrinsics.cy;
  const float min_depth = settings.min_depth, max_depth = settings.max_depth;
  // At another size than the calibrated one, the correction at the same relative positions.
  const DepthCorrectionTable* table = settings.depth_correction_table.get();
  const float* offsets = table ? table->offsetsFor(depth.width, depth.height) : nullptr;
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(static)
  for (int v = 0; v < depth.height; ++v)
  {
    const uint8_t* color_row = color ? color->data + static_cast<size_t>(v) * color->step : nullptr;
    for (int u = 0; u < depth.width; ++u)
    {
      Point& p = cloud->points[static_cast<size_t>(v) * depth.width + u];
      float z = depthAt(depth, u, v);
      if (offsets && z > 0.0f) z = 1.0f / (1.0f / z + offsets[static_cast<size_t>(v) * depth.width + u]);
      // The negated comparison also rejects NaN readings.
      if (!(z >= min_depth && z <= max_depth))
      {
        p.x = p.y = p.z = nan;
      }
      else
      {
        p.x = (u - cx) * z * inv_fx;
        p.y = (v - cy) * z * inv_fy;
        p.z = z;
      }
      if (color_row)
      {
        const uint8_t* c = color_row + 3 * u;
        p.r = color->bgr ? c[2] : c[0];
        p.g = c[1];
        p.b = color->bgr ? c[0] : c[2];
      }
      else
      {
        p.r = p.g = p.b = 255;
      }
      p.a = 255;
    }
  }
  return true;
}
}  // namespace kinect_mapping
