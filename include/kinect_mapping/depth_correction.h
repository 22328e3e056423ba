#pragma once
/// A depth camera's fixed depth distortion, learned from views of a flat wall and undone in
/// depthToCloud. An uncalibrated Kinect v1 reads a flat wall as a shallow bowl: its disparity
/// error varies smoothly over the image and is constant in inverse depth (so the depth error grows
/// with z^2). The correction adds a per-pixel offset to the inverse depth, 1/z' = 1/z + offset.
/// A flat wall cannot tell an offset that is affine over the image from the wall's own distance
/// and tilt, so the learned correction has no affine part: it straightens the bowl, it does not
/// rescale depth.
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct DepthImageView;

/// Inverse-depth offsets (1/m) on a grid of cells over the image, bilinear between cell centres.
struct DepthCorrection
{
  /// The image size the correction was calibrated on; images of another size are corrected at
  /// the same relative position.
  int image_width = 0;
  int image_height = 0;
  int grid_columns = 0;
  int grid_rows = 0;
  /// grid_rows x grid_columns offsets, row-major (1/m).
  std::vector<float> inverse_depth_offset;
};

/// A correction with the offset of every pixel of the image size it was calibrated on.
struct DepthCorrectionTable
{
  DepthCorrection correction;
  /// image_height x image_width offsets, row-major (1/m).
  std::vector<float> pixel_offsets;

  /// The offsets of a width x height image, row-major: pixel_offsets at the calibrated size,
  /// else computed on the first call for that size and kept as long as the table (thread-safe).
  const float* offsetsFor(int width, int height) const;

private:
  mutable std::mutex mutex_;
  mutable std::map<std::pair<int, int>, std::vector<float>> other_sizes_;
};

/// The table of a valid `correction`.
std::shared_ptr<const DepthCorrectionTable> makeDepthCorrectionTable(const DepthCorrection& correction);

/// True when `correction` has a positive size and a grid of the size it claims, all finite.
bool isValid(const DepthCorrection& correction);

/// The offset (1/m) at pixel (u, v) of a width x height image.
double inverseDepthOffset(const DepthCorrection& correction, double u, double v, int width, int height);

/// Offsets of every pixel of a width x height image, row-major (what depthToCloud adds).
std::vector<float> pixelOffsets(const DepthCorrection& correction, int width, int height);

/// Writes `correction` as an OpenCV FileStorage file (.yaml, .yml or .json by the name).
bool writeDepthCorrection(const std::string& path, const DepthCorrection& correction, std::string* error);
/// Reads a file writeDepthCorrection wrote; false with `error` when it is missing or malformed.
bool readDepthCorrection(const std::string& path, DepthCorrection* correction, std::string* error);

/// Settings of DepthCalibration.
struct DepthCalibrationSettings
{
  int grid_columns = 32;
  int grid_rows = 24;
  /// Readings used (m of depth); the Kinect's far readings are too noisy to help.
  double min_depth = 0.5;
  double max_depth = 4.0;
  /// Every pixel_step-th pixel and row enters the plane fit and the grid.
  int pixel_step = 2;
  /// A frame whose wall plane explains less than this fraction of its readings, or whose readings
  /// cover less than this fraction of the image, is not a view of a wall and is left out.
  double min_plane_fraction = 0.8;
  /// Readings farther than this many robust standard deviations from the frame's plane are outliers,
  /// and farther than max_plane_distance (inverse depth, 1/m; a Kinect v1's noise is about 0.0017)
  /// whatever the spread: a scene of many surfaces would otherwise pass for a noisy wall.
  double outlier_sigmas = 3.0;
  double max_plane_distance = 0.006;
  /// Frames needed before result() returns a correction.
  int min_frames = 10;
};

/// What DepthCalibration::addFrame made of one frame.
struct DepthCalibrationFrame
{
  bool used = false;
  /// Why the frame was left out, when it was.
  std::string reason;
  /// Readings within the plane's band over the readings in range.
  double plane_fraction = 0.0;
  /// RMS of the plane's inverse-depth residual over its inliers (1/m).
  double rms_residual = 0.0;
  /// Median depth of the inliers (m).
  double median_depth = 0.0;
};

/// Learns a DepthCorrection from depth images of a flat wall seen from several distances (0.5 to
/// 4 m) and angles, filling the view. Each frame's wall is fitted as a plane, which in inverse depth
/// is affine over the image; what is left, averaged per cell over all frames, is the distortion.
class DepthCalibration
{
public:
  explicit DepthCalibration(const DepthCalibrationSettings& settings = {});

  /// Fits the frame's wall and adds its residuals; a frame that is not a wall view is left out.
  DepthCalibrationFrame addFrame(const DepthImageView& depth, const CameraIntrinsics& intrinsics);

  size_t framesUsed() const { return frames_used_; }

  /// The correction of the frames so far, its affine part removed; false with `error` before
  /// min_frames frames were used or when a cell never had a reading.
  bool result(DepthCorrection* correction, std::string* error) const;

private:
  DepthCalibrationSettings settings_;
  int width_ = 0, height_ = 0;
  size_t frames_used_ = 0;
  std::vector<double> cell_sum_;
  std::vector<double> cell_count_;
};
}  // namespace kinect_mapping
