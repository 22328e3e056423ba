#include <kinect_mapping/normals.h>

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Eigenvalues>

#include "organized_normal.h"

namespace kinect_mapping
{
namespace
{
struct CellKey
{
  int x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct CellHash
{
  size_t operator()(const CellKey& k) const
  {
    return (static_cast<size_t>(k.x) * 73856093u) ^ (static_cast<size_t>(k.y) * 19349669u) ^
           (static_cast<size_t>(k.z) * 83492791u);
  }
};
}  // namespace

CloudNormal::Ptr computeOrganizedNormals(const Cloud& organized, const OrganizedNormalSettings& settings)
{
  auto out = std::make_shared<CloudNormal>();
  out->header = organized.header;
  out->width = organized.width;
  out->height = organized.height;
  out->is_dense = false;
  out->points.resize(organized.points.size());
  const int width = static_cast<int>(organized.width), height = static_cast<int>(organized.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (height <= 1) return out;
  const OrganizedNormalEstimator estimator(organized, settings);

#pragma omp parallel for num_threads(2) schedule(static)
  for (int v = 0; v < height; ++v)
  {
    for (int u = 0; u < width; ++u)
    {
      const Point& source = organized.points[v * width + u];
      PointNormal& q = out->points[v * width + u];
      q.getVector3fMap() = source.getVector3fMap();
      q.rgba = source.rgba;
      q.normal_x = q.normal_y = q.normal_z = q.curvature = nan;
      const Eigen::Vector3f p = source.getVector3fMap();
      Eigen::Vector3f n;
      if (!p.allFinite() || !estimator.normalAt(u, v, p, &n)) continue;
      q.getNormalVector3fMap() = n;
      q.curvature = 0.0f;
    }
  }
  return out;
}

CloudNormal::Ptr computeNormals(const Cloud& cloud, const NormalSettings& settings,
                                const Eigen::Vector3f& viewpoint, std::vector<uint32_t>* source_indices)
{
  if (source_indices) source_indices->clear();
  auto out = std::make_shared<CloudNormal>();
  out->header = cloud.header;
  const float radius = static_cast<float>(settings.radius);
  if (cloud.empty() || !(radius > 0.0f)) return out;
  const float inv_cell = 1.0f / radius;
  const float radius_sq = radius * radius;

  // Cells as contiguous index ranges: sort point indices by cell, then map cell -> range.
  const auto cellOf = [inv_cell](const Eigen::Vector3f& p) {
    return CellKey{static_cast<int>(std::floor(p.x() * inv_cell)), static_cast<int>(std::floor(p.y() * inv_cell)),
                   static_cast<int>(std::floor(p.z() * inv_cell))};
  };
  std::vector<uint32_t> valid;
  valid.reserve(cloud.size());
  for (uint32_t i = 0; i < cloud.size(); ++i)
    if (cloud.points[i].getVector3fMap().allFinite()) valid.push_back(i);
  std::unordered_map<CellKey, std::pair<uint32_t, uint32_t>, CellHash> cells;
  cells.reserve(valid.size() / 4 + 16);
  // Each point's cell entry (a map's elements stay where they are when it rehashes).
  std::vector<std::pair<uint32_t, uint32_t>*> cell_of_point(valid.size());
  for (size_t k = 0; k < valid.size(); ++k)
  {
    cell_of_point[k] = &cells[cellOf(cloud.points[valid[k]].getVector3fMap())];
    ++cell_of_point[k]->second;
  }
  uint32_t offset = 0;
  for (auto& cell : cells)
  {
    cell.second.first = offset;
    offset += cell.second.second;
    cell.second.second = cell.second.first;  // becomes the fill cursor
  }
  std::vector<Eigen::Vector3f> sorted(valid.size());
  std::vector<uint32_t> slot_of(valid.size());  // where the k-th valid point is in `sorted`
  for (size_t k = 0; k < valid.size(); ++k)
  {
    const uint32_t slot = cell_of_point[k]->second++;
    sorted[slot] = cloud.points[valid[k]].getVector3fMap();
    slot_of[k] = slot;
  }
  // After filling, .second is the end of a cell's range and .first its start.
  std::vector<std::pair<CellKey, std::pair<uint32_t, uint32_t>>> cell_list(cells.begin(), cells.end());

  const int n = static_cast<int>(valid.size());
  // By slot, as `sorted`: a cell's results are one range, written by the thread that fits it. By
  // point, the threads' results would interleave on shared cache lines.
  std::vector<Eigen::Vector4f> normals(n);  // xyz + curvature; NaN when there is no plane
  std::vector<Eigen::Vector3f> means(settings.smooth_positions ? n : 0);
  // Cell by cell: the points of a cell share their 27 neighbour cells, which are looked up once
  // for all of them.
#pragma omp parallel num_threads(std::max(1, settings.num_threads))
  {
    // Each thread's copy of a cell's candidates (see below).
    std::vector<float> xs, ys, zs;
    std::vector<uint32_t> inside;
#pragma omp for schedule(dynamic, 64)
    for (int cell_index = 0; cell_index < static_cast<int>(cell_list.size()); ++cell_index)
    {
      const CellKey c = cell_list[cell_index].first;
      std::pair<uint32_t, uint32_t> neighbour_ranges[27];
      int neighbour_cells = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz)
          {
            const auto it = cells.find(CellKey{c.x + dx, c.y + dy, c.z + dz});
            if (it != cells.end()) neighbour_ranges[neighbour_cells++] = it->second;
          }
      // The cell's candidates, copied once for all its points into one array per axis, so that
      // the distance test runs without a branch: about a third of the candidates are inside the
      // radius, unpredictably, and the mispredictions were most of the fit's time. The neighbours
      // are then summed in the candidates' order.
      xs.clear();
      ys.clear();
      zs.clear();
      for (int r = 0; r < neighbour_cells; ++r)
        for (uint32_t j = neighbour_ranges[r].first; j < neighbour_ranges[r].second; ++j)
        {
          xs.push_back(sorted[j].x());
          ys.push_back(sorted[j].y());
          zs.push_back(sorted[j].z());
        }
      const int candidates = static_cast<int>(xs.size());
      inside.resize(xs.size());
      const float *x = xs.data(), *y = ys.data(), *z = zs.data();
      uint32_t* kept = inside.data();
      const auto [begin, end] = cell_list[cell_index].second;
      for (uint32_t slot = begin; slot < end; ++slot)
      {
        const Eigen::Vector3f p = sorted[slot];
        const float px = p.x(), py = p.y(), pz = p.z();
        int count = 0;
        for (int k = 0; k < candidates; ++k)
        {
          const float dx = x[k] - px, dy = y[k] - py, dz = z[k] - pz;
          kept[count] = static_cast<uint32_t>(k);
          // As Eigen's squaredNorm() of a Vector3f sums: x^2 + (y^2 + z^2).
          count += dx * dx + (dy * dy + dz * dz) <= radius_sq ? 1 : 0;
        }
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        // The lower triangle alone (xx, yx, zx, yy, zy, zz): the solver reads no more of it.
        double xx = 0.0, yx = 0.0, zx = 0.0, yy = 0.0, zy = 0.0, zz = 0.0;
        const int neighbours = count;
        for (int i = 0; i < count; ++i)
        {
          const uint32_t k = kept[i];
          const Eigen::Vector3d q(static_cast<double>(x[k] - px), static_cast<double>(y[k] - py),
                                  static_cast<double>(z[k] - pz));
          sum += q;
          xx += q.x() * q.x();
          yx += q.y() * q.x();
          zx += q.z() * q.x();
          yy += q.y() * q.y();
          zy += q.z() * q.y();
          zz += q.z() * q.z();
        }
        normals[slot].setConstant(std::numeric_limits<float>::quiet_NaN());
        if (neighbours < settings.min_neighbours) continue;
        const Eigen::Vector3d mean = sum / neighbours;
        Eigen::Matrix3d sum_sq;
        sum_sq << xx, 0.0, 0.0, yx, yy, 0.0, zx, zy, zz;
        const Eigen::Matrix3d covariance = sum_sq / neighbours - mean * mean.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
        solver.computeDirect(covariance);
        const Eigen::Vector3d eigenvalues = solver.eigenvalues();
        const double total = eigenvalues.sum();
        if (!(total > 0.0)) continue;
        Eigen::Vector3f normal = solver.eigenvectors().col(0).cast<float>();
        if (normal.dot(viewpoint - p) < 0.0f) normal = -normal;
        normals[slot].head<3>() = normal;
        normals[slot][3] = static_cast<float>(eigenvalues[0] / total);
        if (settings.smooth_positions) means[slot] = p + mean.cast<float>();
      }
    }
  }

  out->reserve(n);
  if (source_indices) source_indices->reserve(n);
  for (int k = 0; k < n; ++k)
  {
    const uint32_t slot = slot_of[k];
    if (!normals[slot].allFinite()) continue;
    if (source_indices) source_indices->push_back(valid[k]);
    const Point& source = cloud.points[valid[k]];
    PointNormal p;
    p.getVector3fMap() = settings.smooth_positions ? means[slot] : source.getVector3fMap();
    p.rgba = source.rgba;
    p.getNormalVector3fMap() = normals[slot].head<3>();
    p.curvature = normals[slot][3];
    out->push_back(p);
  }
  out->is_dense = true;
  return out;
}
}  // namespace kinect_mapping
