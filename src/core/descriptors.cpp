// Local shape descriptors (FPFH, PFH, NARF) of keypoints, and computeFeatures, which chains the
// keypoint detectors of keypoints.cpp with them.
#include <kinect_mapping/features.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>
#include <omp.h>

#include <pcl/features/narf.h>
#include <pcl/range_image/range_image_planar.h>

#include "feature_stages.h"

namespace kinect_mapping
{
namespace
{
constexpr int kNarfDescriptorSize = 36;
constexpr int kFpfhBins = 11;
constexpr int kPfhSplits = 5;
/// PFH pairs every neighbour with every other: its cost grows with the square of their count, so only
/// the nearest this many take part.
constexpr int kMaxPfhNeighbours = 48;
constexpr float kPi = 3.14159265358979f;

using grid::cellKey;
using grid::cellOf;
using grid::NeighbourGrid;
using grid::Vectors;
using feature_stages::detectKeypoints;
using feature_stages::kMinNeighbours;
using feature_stages::makeRangeImage;
using feature_stages::threadCount;

/// atan2 to about 1e-5 rad, cheaper than std::atan2: it only picks one of a few bins.
inline float fastAtan2(float y, float x)
{
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float hi = std::max(ax, ay);
  if (hi == 0.0f) return 0.0f;
  const float a = std::min(ax, ay) / hi;
  const float s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  if (ay > ax) r = 0.5f * kPi - r;
  if (x < 0.0f) r = kPi - r;
  return y < 0.0f ? -r : r;
}

/// The angular features of PCL's computePairFeatures: a Darboux frame (u, v, w) at the point whose
/// normal is nearer to the line joining the two; f1 = angle of the other normal in the u-w plane,
/// f2 = its v component, f3 = cosine between u and the line. False when they are undefined.
/// Only f2 and f3 need unit vectors (the angle does not), so d and v stay unnormalized: two square
/// roots and three divisions per pair, which is most of what the histograms cost.
inline bool pairFeatures(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2,
                         const Eigen::Vector3f& n2, float* f1, float* f2, float* f3)
{
  const Eigen::Vector3f d = p2 - p1;
  const float length_sq = d.squaredNorm();
  if (!(length_sq > 0.0f)) return false;
  const float a1 = n1.dot(d);
  const float a2 = n2.dot(d);
  // PCL swaps when acos|a1| > acos|a2|, i.e. |a1| < |a2|; the line then runs the other way.
  const bool swap = std::fabs(a1) < std::fabs(a2);
  const Eigen::Vector3f& u = swap ? n2 : n1;
  const Eigen::Vector3f& other = swap ? n1 : n2;
  const Eigen::Vector3f line = swap ? Eigen::Vector3f(-d) : d;
  const Eigen::Vector3f v = line.cross(u);
  const float v_sq = v.squaredNorm();
  if (!(v_sq > 1e-12f * length_sq)) return false;
  const float v_norm = std::sqrt(v_sq);
  *f3 = (swap ? -a2 : a1) / std::sqrt(length_sq);
  *f2 = v.dot(other) / v_norm;
  // w = u x v / |v|; the common factor 1 / |v| cancels in the angle.
  *f1 = fastAtan2(u.cross(v).dot(other), v_norm * u.dot(other));
  return true;
}

inline int binOf(float value, float low, float inv_span, int bins)
{
  // Truncation is floor here: the argument is non-negative but for rounding, which the clamp absorbs.
  const int b = static_cast<int>(static_cast<float>(bins) * (value - low) * inv_span);
  return std::min(bins - 1, std::max(0, b));
}

/// The cloud averaged over cubes of edge `spacing` (positions and normals): the surface the histograms
/// are built from. A histogram needs a few dozen neighbours, not the hundreds a 1 cm cloud has within a
/// radius wide enough to be distinctive, and averaging removes much of a Kinect's depth noise.
void thinSurface(const Vectors& points, const Vectors& normals, double spacing, Vectors* thin_points,
                 Vectors* thin_normals)
{
  const float inv_cell = static_cast<float>(1.0 / spacing);
  std::unordered_map<uint64_t, int> cell_of;
  cell_of.reserve(points.size() / 4 + 16);
  std::vector<Eigen::Vector3f> sum_p, sum_n;
  std::vector<int> count;
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    const auto it = cell_of.emplace(cellKey(cellOf(points[i], inv_cell)), static_cast<int>(count.size()));
    if (it.second)
    {
      sum_p.emplace_back(Eigen::Vector3f::Zero());
      sum_n.emplace_back(Eigen::Vector3f::Zero());
      count.push_back(0);
    }
    const int c = it.first->second;
    sum_p[c] += points[i];
    sum_n[c] += normals[i];
    ++count[c];
  }
  thin_points->clear();
  thin_normals->clear();
  for (std::size_t c = 0; c < count.size(); ++c)
  {
    const float norm = sum_n[c].norm();
    if (!(norm > 0.0f)) continue;
    thin_points->push_back(sum_p[c] / static_cast<float>(count[c]));
    thin_normals->push_back(sum_n[c] / norm);
  }
}

/// Reorders points (and normals) cube by cube of edge `cell`, so that neighbours in space are
/// neighbours in memory: the histograms' inner loops then stay in cache. Stable within a cube.
void sortByCell(double cell, Vectors* points, Vectors* normals)
{
  const float inv_cell = static_cast<float>(1.0 / cell);
  std::vector<std::pair<uint64_t, int>> keyed(points->size());
  for (std::size_t i = 0; i < points->size(); ++i)
    keyed[i] = {cellKey(cellOf((*points)[i], inv_cell)), static_cast<int>(i)};
  std::sort(keyed.begin(), keyed.end());
  Vectors sorted_points(points->size()), sorted_normals(points->size());
  for (std::size_t k = 0; k < keyed.size(); ++k)
  {
    sorted_points[k] = (*points)[keyed[k].second];
    sorted_normals[k] = (*normals)[keyed[k].second];
  }
  points->swap(sorted_points);
  normals->swap(sorted_normals);
}

/// Normals refitted over `radius` (the plane of the neighbours, oriented like the given normal): a
/// Kinect frame's per-pixel normals are too noisy to build histograms of angles from. Points with too
/// few neighbours keep their normal.
void fitNormals(const Vectors& points, const NeighbourGrid& grid, double radius, int threads, Vectors* normals)
{
  const int n = static_cast<int>(points.size());
  const float radius_sq = static_cast<float>(radius * radius);
  Vectors fitted(*normals);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256)
  for (int i = 0; i < n; ++i)
  {
    const Eigen::Vector3f p = points[i];
    // Offsets from the query are small, so float sums lose nothing a plane fit needs.
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    float xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    int count = 0;
    grid.near(i, radius_sq, [&](int j, float) {
      const Eigen::Vector3f d = points[j] - p;
      sum += d;
      xx += d.x() * d.x(), xy += d.x() * d.y(), xz += d.x() * d.z();
      yy += d.y() * d.y(), yz += d.y() * d.z(), zz += d.z() * d.z();
      ++count;
    });
    if (count < kMinNeighbours) continue;
    const Eigen::Vector3d mean = sum.cast<double>() / count;
    Eigen::Matrix3d second;
    second << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(second / count - mean * mean.transpose());
    Eigen::Vector3f normal = solver.eigenvectors().col(0).cast<float>();
    if (!normal.allFinite()) continue;
    fitted[i] = normal.dot((*normals)[i]) < 0.0f ? Eigen::Vector3f(-normal) : normal;
  }
  normals->swap(fitted);
}

/// The points the histograms are built from: the cloud itself, or a thinned copy of it.
struct Surface
{
  const Vectors* points = nullptr;
  const Vectors* normals = nullptr;
  const NeighbourGrid* grid = nullptr;
};

/// Neighbours of each keypoint on the surface within `radius`, as (surface index, squared distance).
std::vector<std::vector<std::pair<int, float>>> keypointNeighbourhoods(const Surface& surface, const Vectors& keypoints,
                                                                       double radius, int threads)
{
  const int m = static_cast<int>(keypoints.size());
  const float radius_sq = static_cast<float>(radius * radius);
  std::vector<std::vector<std::pair<int, float>>> neighbourhoods(m);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
  for (int k = 0; k < m; ++k)
    surface.grid->near(keypoints[k], radius_sq, [&](int j, float d) { neighbourhoods[k].emplace_back(j, d); });
  return neighbourhoods;
}

/// FPFH (Rusu 2009) as pcl::FPFHEstimation computes it, but with the simplified point feature
/// histograms (SPFH) built only for the surface points within the radius of some keypoint, each pair
/// once for both of its points, and each keypoint's histogram the sum of its neighbours' SPFH weighted
/// by 1 / max(squared distance, squared spacing); each of the three 11-bin parts is scaled to sum to
/// 100. Rows of keypoints with too few neighbours stay zero.
FeatureSet::Descriptors fpfhDescriptors(const Surface& surface, const Vectors& keypoints, double radius,
                                        double spacing, int threads)
{
  const float floor_sq = static_cast<float>(spacing * spacing);
  const int m = static_cast<int>(keypoints.size());
  const auto neighbourhoods = keypointNeighbourhoods(surface, keypoints, radius, threads);

  const int n = static_cast<int>(surface.points->size());
  std::vector<int> row_of(n, -1);
  std::vector<int> needed;
  for (const auto& neighbourhood : neighbourhoods)
    if (static_cast<int>(neighbourhood.size()) >= kMinNeighbours)
      for (const auto& neighbour : neighbourhood)
        if (row_of[neighbour.first] < 0)
        {
          row_of[neighbour.first] = static_cast<int>(needed.size());
          needed.push_back(neighbour.first);
        }

  const Vectors& points = *surface.points;
  const Vectors& normals = *surface.normals;
  const float radius_sq = static_cast<float>(radius * radius);
  const float inv_two_pi = 1.0f / (2.0f * kPi);
  constexpr int kSize = 3 * kFpfhBins;
  const int rows_needed = static_cast<int>(needed.size());
  // A pair's features are the same from either end, so each pair of needed points is computed once
  // and counted in both histograms; each thread counts into its own copy, summed at the end.
  const std::size_t count_size = static_cast<std::size_t>(rows_needed) * kSize;
  std::vector<std::vector<float>> counts(threads, std::vector<float>(count_size, 0.0f));
  std::vector<int> neighbour_count(rows_needed, 0);
#pragma omp parallel num_threads(threads)
  {
    std::vector<float>& local = counts[omp_get_thread_num()];
#pragma omp for schedule(dynamic, 128)
    for (int r = 0; r < rows_needed; ++r)
    {
      const int i = needed[r];
      int count = 0;
      const Eigen::Vector3f& p = points[i];
      const Eigen::Vector3f& np = normals[i];
      float* own = &local[static_cast<std::size_t>(r) * kSize];
      surface.grid->near(i, radius_sq, [&](int j, float) {
        if (j == i) return;
        ++count;
        const int rj = row_of[j];
        if (rj >= 0 && j < i) return;
        float f1, f2, f3;
        if (!pairFeatures(p, np, points[j], normals[j], &f1, &f2, &f3)) return;
        const int b1 = binOf(f1, -kPi, inv_two_pi, kFpfhBins);
        const int b2 = kFpfhBins + binOf(f2, -1.0f, 0.5f, kFpfhBins);
        const int b3 = 2 * kFpfhBins + binOf(f3, -1.0f, 0.5f, kFpfhBins);
        ++own[b1];
        ++own[b2];
        ++own[b3];
        if (rj < 0) return;
        float* other = &local[static_cast<std::size_t>(rj) * kSize];
        ++other[b1];
        ++other[b2];
        ++other[b3];
      });
      neighbour_count[r] = count;
    }
  }
  Eigen::Matrix<float, Eigen::Dynamic, kSize, Eigen::RowMajor> spfh(rows_needed, kSize);
  std::vector<char> spfh_valid(rows_needed, 0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int r = 0; r < rows_needed; ++r)
  {
    const float scale = neighbour_count[r] > 0 ? 100.0f / static_cast<float>(neighbour_count[r]) : 0.0f;
    for (int b = 0; b < kSize; ++b)
    {
      float total = 0.0f;
      for (int t = 0; t < threads; ++t) total += counts[t][static_cast<std::size_t>(r) * kSize + b];
      spfh(r, b) = total * scale;
    }
    spfh_valid[r] = neighbour_count[r] + 1 >= kMinNeighbours;
  }

  FeatureSet::Descriptors rows = FeatureSet::Descriptors::Zero(m, kSize);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
  for (int k = 0; k < m; ++k)
  {
    if (static_cast<int>(neighbourhoods[k].size()) < kMinNeighbours) continue;
    Eigen::Matrix<float, 1, kSize> sum = Eigen::Matrix<float, 1, kSize>::Zero();
    for (const auto& neighbour : neighbourhoods[k])
    {
      const int r = row_of[neighbour.first];
      // The keypoint itself (distance 0) is skipped, as PCL does.
      if (!(neighbour.second > 0.0f) || !spfh_valid[r]) continue;
      // PCL weighs by 1 / squared distance, which lets the surface point that happens to lie nearest
      // the keypoint outweigh all others; bounded at the surface's spacing, a keypoint's histogram
      // changes less with where the thinning grid falls.
      const float w = 1.0f / std::max(neighbour.second, floor_sq);
      sum.noalias() += spfh.row(r) * w;
    }
    for (int h = 0; h < 3; ++h)
    {
      const auto part = sum.segment<kFpfhBins>(h * kFpfhBins);
      const float total = part.sum();
      if (total > 0.0f) rows.row(k).segment<kFpfhBins>(h * kFpfhBins) = part * (100.0f / total);
    }
  }
  return rows;
}

/// PFH (Rusu 2008) as pcl::PFHEstimation: a 5x5x5 histogram of the pair features of every pair of
/// points in the keypoint's neighbourhood, the nearest kMaxPfhNeighbours of them so that the quadratic
/// cost stays bounded (the nearest, not an even thinning, as those are the same points whatever the
/// frame). Rows of keypoints with too few neighbours stay zero.
FeatureSet::Descriptors pfhDescriptors(const Surface& surface, const Vectors& keypoints, double radius, int threads)
{
  const int m = static_cast<int>(keypoints.size());
  const float radius_sq = static_cast<float>(radius * radius);
  const float inv_two_pi = 1.0f / (2.0f * kPi);
  constexpr int kSize = kPfhSplits * kPfhSplits * kPfhSplits;
  const Vectors& points = *surface.points;
  const Vectors& normals = *surface.normals;
  FeatureSet::Descriptors rows = FeatureSet::Descriptors::Zero(m, kSize);
#pragma omp parallel num_threads(threads)
  {
    std::vector<std::pair<float, int>> near;
    std::vector<int> neighbours;
#pragma omp for schedule(dynamic, 16)
    for (int k = 0; k < m; ++k)
    {
      near.clear();
      surface.grid->near(keypoints[k], radius_sq, [&](int j, float d) { near.emplace_back(d, j); });
      if (static_cast<int>(near.size()) < kMinNeighbours) continue;
      if (near.size() > static_cast<std::size_t>(kMaxPfhNeighbours))
      {
        std::nth_element(near.begin(), near.begin() + kMaxPfhNeighbours, near.end());
        near.resize(kMaxPfhNeighbours);
      }
      neighbours.clear();
      for (const auto& n : near) neighbours.push_back(n.second);
      const int count = static_cast<int>(neighbours.size());
      const float increment = 100.0f / (0.5f * static_cast<float>(count) * static_cast<float>(count - 1));
      float histogram[kSize] = {};
      for (int a = 0; a < count; ++a)
        for (int b = a + 1; b < count; ++b)
        {
          float f1, f2, f3;
          const int i = neighbours[a], j = neighbours[b];
          if (!pairFeatures(points[i], normals[i], points[j], normals[j], &f1, &f2, &f3)) continue;
          const int h = binOf(f1, -kPi, inv_two_pi, kPfhSplits) + kPfhSplits * binOf(f2, -1.0f, 0.5f, kPfhSplits) +
                        kPfhSplits * kPfhSplits * binOf(f3, -1.0f, 0.5f, kPfhSplits);
          histogram[h] += increment;
        }
      for (int b = 0; b < kSize; ++b) rows(k, b) = histogram[b];
    }
  }
  return rows;
}

/// One row per dominant orientation of each keypoint's patch about its normal, `owner` naming the
/// keypoint of each row: with only the single best orientation, patches with two similar orientations
/// (the corner of a box) pick different ones in the two clouds and never match.
FeatureSet::Descriptors narfDescriptors(const pcl::RangeImagePlanar& image, const Vectors& keypoints,
                                        double support_size, int threads, std::vector<int>* owner)
{
  const int n = static_cast<int>(keypoints.size());
  std::vector<std::vector<Eigen::VectorXf>> per_keypoint(keypoints.size());
#pragma omp parallel for num_threads(threads) schedule(dynamic, 16)
  for (int i = 0; i < n; ++i)
  {
    std::vector<pcl::Narf*> narfs;
    pcl::Narf::extractFromRangeImageAndAddToList(image, keypoints[i], kNarfDescriptorSize,
                                                 static_cast<float>(support_size), true, narfs);
    for (pcl::Narf* narf : narfs)
    {
      per_keypoint[i].push_back(Eigen::Map<const Eigen::VectorXf>(narf->getDescriptor(), kNarfDescriptorSize));
      // PCL allocated it with pcl::Narf's Eigen operator new, which in libpcl_features (C++14,
      // glibc, 16-byte alignment) is plain malloc. In this C++17 file Eigen compiles that operator
      // out, so `delete` would hand malloc'ed memory to the global operator delete (ASan:
      // alloc-dealloc-mismatch); Eigen's own aligned_free here is no match either (under ASan it
      // expects its handmade alignment). free() is what PCL's operator delete does.
      narf->~Narf();
      std::free(narf);
    }
  }
  std::size_t total = 0;
  for (const auto& d : per_keypoint) total += d.size();
  FeatureSet::Descriptors rows(static_cast<Eigen::Index>(total), kNarfDescriptorSize);
  owner->clear();
  owner->reserve(total);
  for (int i = 0; i < n; ++i)
    for (const auto& d : per_keypoint[i])
    {
      rows.row(static_cast<Eigen::Index>(owner->size())) = d.transpose();
      owner->push_back(i);
    }
  return rows;
}
}  // namespace

bool parseDescriptorType(const std::string& name, DescriptorType* type)
{
  if (name == "fpfh") *type = DescriptorType::Fpfh;
  else if (name == "pfh") *type = DescriptorType::Pfh;
  else if (name == "narf") *type = DescriptorType::Narf;
  else return false;
  return true;
}

std::string toString(DescriptorType type)
{
  switch (type)
  {
    case DescriptorType::Fpfh: return "fpfh";
    case DescriptorType::Pfh: return "pfh";
    case DescriptorType::Narf: return "narf";
  }
  return "unknown";
}

int descriptorSize(DescriptorType type)
{
  switch (type)
  {
    case DescriptorType::Fpfh: return 3 * kFpfhBins;
    case DescriptorType::Pfh: return kPfhSplits * kPfhSplits * kPfhSplits;
    case DescriptorType::Narf: return kNarfDescriptorSize;
  }
  return 0;
}

double descriptorRadius(const FeatureSettings& settings)
{
  if (settings.descriptor_radius > 0.0) return settings.descriptor_radius;
  switch (settings.descriptor_type)
  {
    case DescriptorType::Fpfh:
    case DescriptorType::Pfh: return 15.0 * settings.voxel_size;
    case DescriptorType::Narf: return 20.0 * settings.voxel_size;
  }
  return 15.0 * settings.voxel_size;
}

double normalRadius(const FeatureSettings& settings)
{
  if (settings.normal_radius > 0.0) return settings.normal_radius;
  return 0.5 * descriptorRadius(settings);
}

double descriptorSpacing(const FeatureSettings& settings)
{
  if (settings.descriptor_spacing > 0.0) return settings.descriptor_spacing;
  // About 80 points per radius on a plane: enough for a histogram, and a radius set for a small object
  // keeps the whole cloud.
  return std::max(settings.voxel_size, descriptorRadius(settings) / 5.0);
}

FeatureSet computeFeatures(const CloudNormal& input, const FeatureSettings& settings)
{
  FeatureSet features;
  features.keypoint_type = settings.keypoint_type;
  features.descriptor_type = settings.descriptor_type;
  features.descriptors.resize(0, descriptorSize(settings.descriptor_type));
  if (input.empty() || !(settings.voxel_size > 0.0)) return features;

  // Only finite points with finite normals take part.
  const bool histogram = settings.descriptor_type != DescriptorType::Narf;
  const bool needs_image = settings.keypoint_type == KeypointType::Narf || !histogram;
  CloudNormal cloud;
  Vectors points, normals;
  points.reserve(input.size());
  normals.reserve(input.size());
  for (const auto& p : input)
  {
    const Eigen::Vector3f x = p.getVector3fMap(), n = p.getNormalVector3fMap();
    if (!x.allFinite() || !n.allFinite()) continue;
    if (needs_image) cloud.push_back(p);
    points.push_back(x);
    normals.push_back(n);
  }
  if (points.size() < 3) return features;
  const int threads = threadCount(settings);

  // An object of its own, not on the heap: libpcl_common's deleting destructor frees with
  // pcl::RangeImage's Eigen operator delete (free), which this C++17 file's `new` does not pair
  // with (ASan: alloc-dealloc-mismatch).
  pcl::RangeImagePlanar image;
  if (needs_image && !makeRangeImage(cloud, settings, &image)) return features;

  const double descriptor_radius = descriptorRadius(settings);
  const std::vector<int> indices = detectKeypoints(points, image, settings);
  if (indices.empty()) return features;
  Vectors keypoints;
  keypoints.reserve(indices.size());
  for (int i : indices) keypoints.push_back(points[i]);

  FeatureSet::Descriptors rows;
  std::vector<int> owner;
  if (histogram)
  {
    Vectors surface_points, surface_normals;
    const double spacing = descriptorSpacing(settings);
    const bool thinned = spacing > 1.2 * settings.voxel_size;
    if (thinned)
      thinSurface(points, normals, spacing, &surface_points, &surface_normals);
    else
    {
      surface_points = points;
      surface_normals = normals;
    }
    sortByCell(descriptor_radius, &surface_points, &surface_normals);
    const double normal_radius = normalRadius(settings);
    if (normal_radius > 0.0)
    {
      const NeighbourGrid normal_grid(surface_points, normal_radius);
      fitNormals(surface_points, normal_grid, normal_radius, threads, &surface_normals);
    }
    const NeighbourGrid surface_grid(surface_points, descriptor_radius, true);
    const Surface surface{&surface_points, &surface_normals, &surface_grid};
    const double weight_floor = thinned ? spacing : settings.voxel_size;
    rows = settings.descriptor_type == DescriptorType::Fpfh
               ? fpfhDescriptors(surface, keypoints, descriptor_radius, weight_floor, threads)
               : pfhDescriptors(surface, keypoints, descriptor_radius, threads);
  }
  else
    rows = narfDescriptors(image, keypoints, descriptor_radius, threads, &owner);
  if (owner.empty())
  {
    owner.resize(static_cast<std::size_t>(rows.rows()));
    for (std::size_t i = 0; i < owner.size(); ++i) owner[i] = static_cast<int>(i);
  }

  // Keypoints without a usable neighbourhood have a zero (or, from NARF, non-finite) row: dropping
  // them keeps every row usable.
  std::vector<Eigen::Index> keep;
  keep.reserve(static_cast<std::size_t>(rows.rows()));
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
    if (rows.row(i).allFinite() && rows.row(i).squaredNorm() > 0.0f) keep.push_back(i);

  features.keypoints.reserve(keep.size());
  features.descriptors.resize(static_cast<Eigen::Index>(keep.size()), rows.cols());
  for (std::size_t k = 0; k < keep.size(); ++k)
  {
    features.keypoints.push_back(keypoints[owner[keep[k]]]);
    features.descriptors.row(static_cast<Eigen::Index>(k)) = rows.row(keep[k]);
  }
  return features;
}
}  // namespace kinect_mapping
