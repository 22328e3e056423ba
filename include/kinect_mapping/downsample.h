#pragma once
/// Range filtering and voxel-grid downsampling.
#include <kinect_mapping/normals.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct DownsampleSettings
{
  /// Edge of the voxel grid's cubes (m); the paper compared 0.005, 0.007 and 0.01.
  double voxel_size = 0.01;
  /// Points whose range (Euclidean distance from the camera centre, m; not depth) is outside
  /// [min_range, max_range] are dropped; Kinect v1 depth noise grows with the square of distance.
  double min_range = 0.3;
  double max_range = 4.5;
  /// Voxels with fewer points are dropped, which removes isolated noise.
  int min_points_per_voxel = 1;
  /// The cloud is split into this many contiguous parts, summed in parallel and merged in order.
  int num_threads = 2;
  /// Organized input only: every pixel_stride-th pixel of every pixel_stride-th row is used
  /// where pixels that far apart are still closer together than a leaf (a 1 cm voxel spans
  /// 3-9 Kinect pixels within 2 m), and every pixel beyond. 1 uses every pixel: a frame then
  /// has ~40 % more voxels, mostly slivers of surface cut by a voxel's corner, for about twice
  /// the time of the voxel pass.
  int pixel_stride = 2;
};

/// One point per occupied voxel: the mean position and color of the points in it. NaN and
/// infinite points are skipped; the result is unorganized and dense.
Cloud::Ptr downsample(const Cloud& cloud, const DownsampleSettings& settings);

/// The same on a cloud with normals, averaging and renormalizing the normals.
CloudNormal::Ptr downsample(const CloudNormal& cloud, const DownsampleSettings& settings);

/// downsample(computeOrganizedNormals(organized)) in one pass over the image, without the
/// full-resolution cloud of normals in between: the per-frame front end of the odometry.
/// Returns an empty cloud for an unorganized input.
CloudNormal::Ptr downsampleWithNormals(const Cloud& organized, const OrganizedNormalSettings& normal_settings,
                                       const DownsampleSettings& settings);
}  // namespace kinect_mapping
