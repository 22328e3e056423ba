#include <kinect_mapping/downsample.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "organized_normal.h"
#include "voxel_key.h"

namespace kinect_mapping
{
namespace
{
struct Voxel
{
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  Eigen::Vector3f color = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  int count = 0;

  void add(const Voxel& other)
  {
    position += other.position;
    color += other.color;
    normal += other.normal;
    count += other.count;
  }
};

// Sums per voxel in an open-addressing table of (key, voxel) pairs, so that a probe touches one
// cache line. The table grows as voxels appear, since a frame fills only a fraction of its
// points' worth of voxels. Voxels stay in first-seen order, which keeps the output deterministic.
class VoxelTable
{
public:
  /// Empties the table, keeping its memory: on this class of machine a fresh page costs more
  /// than the work done in it, and a frame's table would otherwise be megabytes of new pages.
  void reset(size_t expected_points)
  {
    size_t capacity = 1024;
    while (capacity < expected_points / 4) capacity <<= 1;
    capacity_ = std::max(capacity_, capacity);
    table_.assign(capacity_, Slot{kEmpty, 0});
    voxels_.clear();
    keys_.clear();
    voxels_.reserve(capacity_ / 2);
    keys_.reserve(capacity_ / 2);
    last_key_ = kEmpty;
    seen_.assign(kSeenWords, 0);
  }

  /// The voxel of `key` if the table has it. A small bit filter of the keys seen answers most
  /// misses without touching the table.
  Voxel* find(uint64_t key)
  {
    const uint32_t bit = seenBit(key);
    if (!(seen_[bit >> 6] & (uint64_t(1) << (bit & 63)))) return nullptr;
    size_t h = bucket(key);
    while (table_[h].key != kEmpty)
    {
      if (table_[h].key == key) return &voxels_[table_[h].voxel];
      h = (h + 1) & (capacity_ - 1);
    }
    return nullptr;
  }

  /// The index of the voxel of `key`, created empty on first sight. Neighbouring pixels of an
  /// organized cloud mostly fall into the same voxel, so the last one is remembered.
  uint32_t indexOf(uint64_t key)
  {
    if (key == last_key_) return last_voxel_;
    size_t h = bucket(key);
    while (table_[h].key != kEmpty && table_[h].key != key) h = (h + 1) & (capacity_ - 1);
    if (table_[h].key == kEmpty)
    {
      table_[h] = Slot{key, static_cast<uint32_t>(voxels_.size())};
      voxels_.emplace_back();
      keys_.push_back(key);
      const uint32_t bit = seenBit(key);
      seen_[bit >> 6] |= uint64_t(1) << (bit & 63);
      if (2 * voxels_.size() > capacity_) grow();
      last_voxel_ = static_cast<uint32_t>(voxels_.size() - 1);
    }
    else
    {
      last_voxel_ = table_[h].voxel;
    }
    last_key_ = key;
    return last_voxel_;
  }

  Voxel& at(uint64_t key) { return voxels_[indexOf(key)]; }
  Voxel& voxel(uint32_t index) { return voxels_[index]; }

  /// Moves the sums of the voxels that `earlier` also has into it and empties them here. Chunks
  /// of an image share only the voxels along their seam, so `earlier` is searched, never grown.
  void mergeSharedInto(VoxelTable* earlier)
  {
    for (size_t i = 0; i < voxels_.size(); ++i)
    {
      if (voxels_[i].count == 0) continue;
      Voxel* shared = earlier->find(keys_[i]);
      if (!shared) continue;
      shared->add(voxels_[i]);
      voxels_[i] = Voxel();
    }
  }

  const std::vector<Voxel>& voxels() const { return voxels_; }

private:
  static constexpr uint64_t kEmpty = ~uint64_t(0);
  static constexpr uint32_t kSeenBits = 19;  // 64 KB: stays in the core's cache
  static constexpr size_t kSeenWords = (size_t(1) << kSeenBits) / 64;
  static uint32_t seenBit(uint64_t key) { return static_cast<uint32_t>((key * 0xD6E8FEB86659FD93ull) >> (64 - kSeenBits)); }
  struct Slot
  {
    uint64_t key;
    uint32_t voxel;
  };

  // Voxels of one 4x4x4 block share 64 consecutive slots, so that the next voxel of a scan line
  // is usually in a cache line already loaded instead of a random one.
  size_t bucket(uint64_t key) const
  {
    constexpr uint64_t kLow = 0x3ull | (0x3ull << 21) | (0x3ull << 42);
    const uint64_t block = key & ~kLow;
    const uint64_t local = (key & 0x3) | ((key >> 19) & 0xC) | ((key >> 38) & 0x30);
    const int block_bits = __builtin_ctzll(capacity_) - 6;
    return static_cast<size_t>(((block * 0x9E3779B97F4A7C15ull) >> (64 - block_bits)) << 6 | local);
  }

  void grow()
  {
    capacity_ <<= 1;
    table_.assign(capacity_, Slot{kEmpty, 0});
    for (uint32_t i = 0; i < keys_.size(); ++i)
    {
      size_t h = bucket(keys_[i]);
      while (table_[h].key != kEmpty) h = (h + 1) & (capacity_ - 1);
      table_[h] = Slot{keys_[i], i};
    }
  }

  size_t capacity_ = 1024;
  std::vector<Slot> table_;
  std::vector<Voxel> voxels_;
  std::vector<uint64_t> keys_;
  std::vector<uint64_t> seen_;
  uint64_t last_key_ = kEmpty;
  uint32_t last_voxel_ = 0;
};

class RangeFilter
{
public:
  explicit RangeFilter(const DownsampleSettings& settings)
    : min_sq_(static_cast<float>(settings.min_range * settings.min_range))
    , max_sq_(static_cast<float>(settings.max_range * settings.max_range))
  {
  }
  bool accepts(const Eigen::Vector3f& p) const
  {
    if (!p.allFinite()) return false;
    const float sq = p.squaredNorm();
    return sq >= min_sq_ && sq <= max_sq_;
  }

private:
  float min_sq_, max_sq_;
};

void accumulate(Voxel* voxel, const Eigen::Vector3f& p, const Point& color)
{
  voxel->position += p;
  voxel->color += Eigen::Vector3f(color.r, color.g, color.b);
  ++voxel->count;
}
void accumulate(Voxel* voxel, const Eigen::Vector3f& p, const PointNormal& point)
{
  voxel->position += p;
  voxel->color += Eigen::Vector3f(point.r, point.g, point.b);
  const Eigen::Vector3f n = point.getNormalVector3fMap();
  if (n.allFinite()) voxel->normal += n;
  ++voxel->count;
}

// Runs `fill(table, begin, end)` over `items` split into one contiguous chunk per thread, then
// moves each voxel that two chunks share into the earlier one: the voxels are the chunks' in
// order, which does not depend on scheduling. The tables belong to the calling thread and are
// reused by its next call; the result is valid until then.
template <typename Fill>
const std::vector<VoxelTable>& parallelTables(size_t items, size_t points_per_item, int num_threads, const Fill& fill)
{
  const int chunks = static_cast<int>(std::max<size_t>(1, std::min<size_t>(std::max(1, num_threads), items)));
  thread_local std::vector<VoxelTable> calling_thread_tables;
  // Named outside the parallel region: there, the thread_local would be each worker's own.
  std::vector<VoxelTable>& tables = calling_thread_tables;
  if (tables.size() != static_cast<size_t>(chunks)) tables.resize(chunks);
  for (int c = 0; c < chunks; ++c) tables[c].reset(items * points_per_item / chunks);
#pragma omp parallel for num_threads(chunks) schedule(static, 1)
  for (int c = 0; c < chunks; ++c) fill(&tables[c], items * c / chunks, items * (c + 1) / chunks);
  for (int c = 1; c < chunks; ++c)
    for (int earlier = 0; earlier < c; ++earlier) tables[c].mergeSharedInto(&tables[earlier]);
  return tables;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr toCloud(const std::vector<VoxelTable>& tables, const DownsampleSettings& settings,
                                              bool with_normals, const pcl::PCLHeader& header)
{
  auto out = std::make_shared<pcl::PointCloud<PointT>>();
  out->header = header;
  size_t total = 0;
  for (const VoxelTable& table : tables) total += table.voxels().size();
  out->reserve(total);
  for (const VoxelTable& table : tables)
  {
    for (const Voxel& voxel : table.voxels())
    {
      // A voxel emptied by a merge has a count of 0.
      if (voxel.count == 0 || voxel.count < settings.min_points_per_voxel) continue;
      PointT q;
      q.getVector3fMap() = voxel.position / voxel.count;
      const Eigen::Vector3f color = voxel.color / voxel.count;
      q.r = static_cast<uint8_t>(color.x() + 0.5f);
      q.g = static_cast<uint8_t>(color.y() + 0.5f);
      q.b = static_cast<uint8_t>(color.z() + 0.5f);
      q.a = 255;
      if constexpr (std::is_same<PointT, PointNormal>::value)
      {
        if (with_normals)
        {
          // A voxel whose points had no normal between them has no surface to register against.
          const float norm = voxel.normal.norm();
          if (!(norm > 1e-6f)) continue;
          q.getNormalVector3fMap() = voxel.normal / norm;
          q.curvature = 0.0f;
        }
      }
      out->push_back(q);
    }
  }
  out->is_dense = true;
  return out;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr downsampleImpl(const pcl::PointCloud<PointT>& cloud,
                                                     const DownsampleSettings& settings)
{
  const float leaf = static_cast<float>(settings.leaf_size);
  if (!(leaf > 0.0f)) return toCloud<PointT>({}, settings, false, cloud.header);
  const float inv_leaf = 1.0f / leaf;
  const RangeFilter range(settings);
  const std::vector<VoxelTable>& tables =
      parallelTables(cloud.size(), 1, settings.num_threads, [&](VoxelTable* chunk, size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i)
        {
          const Eigen::Vector3f p = cloud.points[i].getVector3fMap();
          if (range.accepts(p)) accumulate(&chunk->at(voxelKey(p, inv_leaf)), p, cloud.points[i]);
        }
      });
  return toCloud<PointT>(tables, settings, std::is_same<PointT, PointNormal>::value, cloud.header);
}
}  // namespace

Cloud::Ptr downsample(const Cloud& cloud, const DownsampleSettings& settings)
{
  return downsampleImpl(cloud, settings);
}

CloudNormal::Ptr downsample(const CloudNormal& cloud, const DownsampleSettings& settings)
{
  return downsampleImpl(cloud, settings);
}

CloudNormal::Ptr downsampleWithNormals(const Cloud& organized, const OrganizedNormalSettings& normal_settings,
                                       const DownsampleSettings& settings)
{
  const float leaf = static_cast<float>(settings.leaf_size);
  if (organized.height <= 1 || !(leaf > 0.0f))
    return toCloud<PointNormal>({}, settings, true, organized.header);
  const float inv_leaf = 1.0f / leaf;
  const RangeFilter range(settings);
  const OrganizedNormalEstimator estimator(organized, normal_settings);
  const int width = static_cast<int>(organized.width);
  const std::vector<VoxelTable>& tables = parallelTables(
      organized.height, organized.width, settings.num_threads, [&](VoxelTable* chunk, size_t begin, size_t end) {
        // The pixel above usually shares the voxel when the one to the left does not: remember
        // the previous row's voxels and look in the table only for the rest.
        constexpr uint64_t kNone = ~uint64_t(0);
        std::vector<uint64_t> above_key(width, kNone), row_key(width, kNone);
        std::vector<uint32_t> above_voxel(width, 0), row_voxel(width, 0);
        for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v)
        {
          for (int u = 0; u < width; ++u)
          {
            row_key[u] = kNone;
            const Point& point = organized.points[v * width + u];
            const Eigen::Vector3f p = point.getVector3fMap();
            if (!range.accepts(p)) continue;
            const uint64_t key = voxelKey(p, inv_leaf);
            const uint32_t index = key == above_key[u] ? above_voxel[u] : chunk->indexOf(key);
            row_key[u] = key;
            row_voxel[u] = index;
            Voxel& voxel = chunk->voxel(index);
            accumulate(&voxel, p, point);
            Eigen::Vector3f n;
            if (estimator.normalAt(u, v, p, &n)) voxel.normal += n;
          }
          above_key.swap(row_key);
          above_voxel.swap(row_voxel);
        }
      });
  return toCloud<PointNormal>(tables, settings, true, organized.header);
}
}  // namespace kinect_mapping
