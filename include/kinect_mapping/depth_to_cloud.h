#pragma once
/// Back-projection of a depth image into an organized cloud.
#include <cstdint>
#include <memory>
#include <string>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct DepthCorrectionTable;

struct DepthToCloudSettings
{
  /// Readings whose depth (z along the optical axis, m) is outside [min_depth, max_depth] become
  /// NaN points.
  double min_depth = 0.3;
  double max_depth = 8.0;
  /// File of the camera's depth correction (calibrate_depth writes it; depth_correction.h);
  /// empty: the depth is used as it is read.
  std::string depth_correction;
  /// That file's correction, read by readDepthToCloudSettings; null: none.
  std::shared_ptr<const DepthCorrectionTable> depth_correction_table;
  /// The image's rows are split into this many contiguous parts, converted in parallel. The
  /// downsampling splits them alike, so that each thread reads the points it wrote itself.
  int num_threads = 2;
};

/// How the depth values are stored.
enum class DepthEncoding
{
  Millimetres16,  ///< 16UC1, 0 = no reading
  Metres32        ///< 32FC1, NaN or 0 = no reading
};

/// One depth image as it arrives from a camera; `data` points at `height` rows of `step` bytes.
struct DepthImageView
{
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int step = 0;
  DepthEncoding encoding = DepthEncoding::Millimetres16;
};

/// An optional color image registered to the depth image (same size), 3 bytes per pixel.
struct ColorImageView
{
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int step = 0;
  bool bgr = false;
};

/// Organized width x height cloud in the camera's optical frame, NaN where there is no valid depth.
/// Returns nullptr and sets `error` when the image and intrinsics disagree or are invalid.
Cloud::Ptr depthToCloud(const DepthImageView& depth, const CameraIntrinsics& intrinsics,
                        const DepthToCloudSettings& settings, const ColorImageView* color,
                        std::string* error);

/// The same into `cloud`, whose points are kept when it already holds width x height of them: a
/// caller that converts frame after frame into one cloud saves constructing 300k points each
/// time. False and `error` where the other returns nullptr; the header is left as it is.
bool depthToCloud(const DepthImageView& depth, const CameraIntrinsics& intrinsics, const DepthToCloudSettings& settings,
                  const ColorImageView* color, Cloud* cloud, std::string* error);
}  // namespace kinect_mapping
