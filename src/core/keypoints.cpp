// Keypoint detectors: a uniform grid, ISS and NARF, the first stage of computeFeatures.
#include <kinect_mapping/keypoints.h>
#include <kinect_mapping/features.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>
#include <omp.h>

#include <pcl/features/range_image_border_extractor.h>
#include <pcl/keypoints/narf_keypoint.h>
#include <pcl/range_image/range_image_planar.h>

#include "feature_stages.h"

namespace kinect_mapping
{
namespace
{
/// ISS's bounds on the ratios of consecutive eigenvalues of a keypoint's scatter matrix.
constexpr double kIssRatio21 = 0.975;
constexpr double kIssRatio32 = 0.975;

using grid::cellKey;
using grid::cellOf;
using grid::NeighbourGrid;
using grid::Vectors;
using feature_stages::kMinNeighbours;
using feature_stages::threadCount;

/// Keypoint positions -> the index of the nearest point within `max_distance`, each point kept once.
std::vector<int> nearestIndices(const NeighbourGrid& grid, const Vectors& positions, double max_distance, int n)
{
  std::vector<int> indices;
  std::vector<char> taken(n, 0);
  const float max_sq = static_cast<float>(max_distance * max_distance);
  for (const auto& p : positions)
  {
    const int j = grid.nearest(p, max_sq);
    if (j < 0 || taken[j]) continue;
    taken[j] = 1;
    indices.push_back(j);
  }
  return indices;
}

/// One point per cube of edge `cell`: the one nearest the cube's centre, as pcl::UniformSampling.
std::vector<int> uniformSample(const Vectors& points, double cell)
{
  const float inv_cell = static_cast<float>(1.0 / cell);
  std::unordered_map<uint64_t, std::pair<int, float>> best;
  best.reserve(points.size() / 4 + 16);
  for (int i = 0; i < static_cast<int>(points.size()); ++i)
  {
    const Eigen::Vector3i c = cellOf(points[i], inv_cell);
    const Eigen::Vector3f centre = (c.cast<float>() + Eigen::Vector3f::Constant(0.5f)) / inv_cell;
    const float d = (points[i] - centre).squaredNorm();
    const auto it = best.emplace(cellKey(c), std::make_pair(i, d));
    if (!it.second && d < it.first->second.second) it.first->second = {i, d};
  }
  std::vector<int> indices;
  indices.reserve(best.size());
  for (const auto& cell_best : best) indices.push_back(cell_best.second.first);
  std::sort(indices.begin(), indices.end());
  return indices;
}

/// A uniform grid of keypoints, coarsened until there are at most `max_keypoints` (0 = no bound):
/// matching costs the product of the two frames' counts, and a coarser grid keeps them spread.
std::vector<int> uniformKeypoints(const Vectors& points, double cell, int max_keypoints)
{
  std::vector<int> indices = uniformSample(points, cell);
  for (int round = 0; round < 8 && max_keypoints > 0 && static_cast<int>(indices.size()) > max_keypoints; ++round)
  {
    // The count of a surface's grid cells falls with the square of the cell size.
    cell *= 1.02 * std::sqrt(static_cast<double>(indices.size()) / max_keypoints);
    indices = uniformSample(points, cell);
  }
  return indices;
}

/// Intrinsic shape signatures (Zhong 2009, as pcl::ISSKeypoint3D): points whose neighbourhood
/// scatter has three distinct eigenvalues, the locally largest smallest eigenvalue winning.
std::vector<int> issKeypoints(const Vectors& points, const NeighbourGrid& grid, double salient_radius,
                              double non_max_radius, int threads)
{
  const int n = static_cast<int>(points.size());
  const float salient_sq = static_cast<float>(salient_radius * salient_radius);
  const float non_max_sq = static_cast<float>(non_max_radius * non_max_radius);
  std::vector<double> saliency(n, 0.0);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256)
  for (int i = 0; i < n; ++i)
  {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
    int count = 0;
    const Eigen::Vector3f p = points[i];
    grid.near(i, salient_sq, [&](int j, float) {
      const Eigen::Vector3d d = (points[j] - p).cast<double>();
      sum += d;
      sum_sq.noalias() += d * d.transpose();
      ++count;
    });
    if (count < kMinNeighbours) continue;
    const Eigen::Vector3d mean = sum / count;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(sum_sq / count - mean * mean.transpose(), Eigen::EigenvaluesOnly);
    const Eigen::Vector3d e = solver.eigenvalues();  // ascending
    if (e[0] > 0.0 && e[1] / e[2] < kIssRatio21 && e[0] / e[1] < kIssRatio32) saliency[i] = e[0];
  }
  std::vector<char> is_max(n, 0);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256)
  for (int i = 0; i < n; ++i)
  {
    if (!(saliency[i] > 0.0)) continue;
    bool best = true;
    int count = 0;
    grid.near(i, non_max_sq, [&](int j, float) {
      ++count;
      // Ties go to the lower index, so exactly one of two equal neighbours survives.
      if (saliency[j] > saliency[i] || (saliency[j] == saliency[i] && j < i)) best = false;
    });
    is_max[i] = best && count >= kMinNeighbours;
  }
  std::vector<int> indices;
  for (int i = 0; i < n; ++i)
    if (is_max[i]) indices.push_back(i);
  return indices;
}

Vectors narfKeypointPositions(const pcl::RangeImagePlanar& image, const FeatureSettings& settings, double support_size)
{
  pcl::RangeImageBorderExtractor border_extractor;
  pcl::NarfKeypoint detector(&border_extractor);
  detector.setRangeImage(&image);
  detector.getParameters().support_size = static_cast<float>(support_size);
  detector.getParameters().max_no_of_threads = threadCount(settings);
  pcl::PointCloud<int> image_indices;
  detector.compute(image_indices);
  Vectors positions;
  positions.reserve(image_indices.size());
  for (int index : image_indices)
  {
    const auto& p = image[index];
    if (std::isfinite(p.range)) positions.push_back(p.getVector3fMap());
  }
  return positions;
}
}  // namespace

bool parseKeypointType(const std::string& name, KeypointType* type)
{
  if (name == "narf") *type = KeypointType::Narf;
  else if (name == "iss") *type = KeypointType::Iss;
  else if (name == "uniform") *type = KeypointType::Uniform;
  else return false;
  return true;
}

std::string toString(KeypointType type)
{
  switch (type)
  {
    case KeypointType::Narf: return "narf";
    case KeypointType::Iss: return "iss";
    case KeypointType::Uniform: return "uniform";
  }
  return "unknown";
}

double keypointRadius(const FeatureSettings& settings)
{
  if (settings.keypoint_radius > 0.0) return settings.keypoint_radius;
  switch (settings.keypoint_type)
  {
    case KeypointType::Uniform: return 5.0 * settings.voxel_size;
    case KeypointType::Iss: return 3.0 * settings.voxel_size;
    case KeypointType::Narf: return 10.0 * settings.voxel_size;
  }
  return settings.voxel_size;
}

int maxKeypoints(const FeatureSettings& settings)
{
  if (settings.max_keypoints > 0) return settings.max_keypoints;
  switch (settings.descriptor_type)
  {
    case DescriptorType::Fpfh: return 4000;
    case DescriptorType::Pfh: return 2000;
    case DescriptorType::Narf: return 1500;
  }
  return 4000;
}

namespace feature_stages
{
int threadCount(const FeatureSettings& settings) { return std::max(1, settings.num_threads); }

bool makeRangeImage(const CloudNormal& cloud, const FeatureSettings& settings, pcl::RangeImagePlanar* image)
{
  std::vector<float> depths;
  depths.reserve(cloud.size());
  for (const auto& p : cloud)
    if (p.z > 0.0f) depths.push_back(p.z);
  if (depths.empty() || !settings.intrinsics.valid()) return false;
  const std::size_t near = depths.size() / 10;
  std::nth_element(depths.begin(), depths.begin() + near, depths.end());
  const double near_depth = depths[near];

  const CameraIntrinsics& k = settings.intrinsics;
  const double scale = std::min(1.0, near_depth / (settings.voxel_size * 0.5 * (k.fx + k.fy)));
  const int width = std::max(1, static_cast<int>(std::lround(k.width * scale)));
  const int height = std::max(1, static_cast<int>(std::lround(k.height * scale)));

  image->createFromPointCloudWithFixedSize(cloud, width, height, static_cast<float>((k.cx + 0.5) * scale - 0.5),
                                           static_cast<float>((k.cy + 0.5) * scale - 0.5),
                                           static_cast<float>(k.fx * scale), static_cast<float>(k.fy * scale),
                                           Eigen::Affine3f::Identity(), pcl::RangeImage::CAMERA_FRAME);
  // Unseen pixels are beyond the sensor's range (or cropped away): treating them as far makes the
  // outline of an object a border in a crop and in the full frame alike.
  image->setUnseenToMaxRange();
  return true;
}

std::vector<int> detectKeypoints(const Vectors& points, const pcl::RangeImagePlanar& image,
                                 const FeatureSettings& settings)
{
  const int threads = threadCount(settings);
  const double keypoint_radius = keypointRadius(settings);
  std::vector<int> indices;
  switch (settings.keypoint_type)
  {
    case KeypointType::Uniform: indices = uniformKeypoints(points, keypoint_radius, maxKeypoints(settings)); break;
    case KeypointType::Iss:
    {
      const NeighbourGrid grid(points, 1.5 * keypoint_radius);
      indices = issKeypoints(points, grid, 1.5 * keypoint_radius, keypoint_radius, threads);
      break;
    }
    case KeypointType::Narf:
    {
      // Range image points sit on pixel rays, up to half a pixel (about half a voxel) off the cloud.
      const double match_distance = 2.0 * settings.voxel_size;
      const NeighbourGrid grid(points, match_distance);
      indices = nearestIndices(grid, narfKeypointPositions(image, settings, keypoint_radius), match_distance,
                               static_cast<int>(points.size()));
      break;
    }
  }
  return indices;
}
}  // namespace feature_stages
}  // namespace kinect_mapping
