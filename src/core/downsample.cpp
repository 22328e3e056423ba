#include <kinect_mapping/downsample.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <omp.h>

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

// A voxel of one chunk's table that an earlier chunk's table also has: its index here, and that
// table and the index there.
struct SharedVoxel
{
  uint32_t index;
  uint32_t table;
  uint32_t earlier_index;
};

// Sums per voxel, found through 4x4x4 blocks of voxels: a hash of the blocks gives each one a
// dense array of 64 voxel indices. A frame touches a few thousand blocks, whose hash stays in
// cache, where a flat hash of its ~100k voxels would miss the cache on nearly every new voxel.
// Voxels stay in first-seen order, which keeps the output deterministic. Aligned to a cache
// line: the chunks' tables sit side by side, and each thread writes its own table's members on
// every pixel.
class alignas(64) VoxelTable
{
public:
  /// Empties the table, keeping its memory: on this class of machine a fresh page costs more
  /// than the work done in it, and a frame's table would otherwise be megabytes of new pages.
  void reset(size_t expected_points)
  {
    size_t capacity = 1024;
    while (capacity < expected_points / 32) capacity <<= 1;
    if (capacity > capacity_ || blocks_.empty())
    {
      capacity_ = std::max(capacity_, capacity);
      blocks_.assign(capacity_, Block{kEmpty, 0});
    }
    else
    {
      for (const uint32_t slot : used_slots_) blocks_[slot] = Block{kEmpty, 0};
    }
    used_slots_.clear();
    block_voxels_.clear();
    voxels_.clear();
    keys_.clear();
    last_key_ = last_block_ = kEmpty;
  }

  /// The index of the voxel of `key`, or kNone if the table does not have it.
  uint32_t existingIndexOf(uint64_t key) const
  {
    const size_t slot = slotOf(key & ~kLocalBits);
    return blocks_[slot].key == kEmpty ? kNone : block_voxels_[blocks_[slot].first + local(key)];
  }

  /// The index of the voxel of `key`, created empty on first sight. Neighbouring pixels of an
  /// organized cloud mostly fall into the same voxel, and nearly always into the same block, so
  /// the last of each is remembered.
  uint32_t indexOf(uint64_t key)
  {
    if (key == last_key_) return last_voxel_;
    const uint64_t block = key & ~kLocalBits;
    if (block != last_block_)
    {
      const size_t slot = slotOf(block);
      if (blocks_[slot].key == kEmpty)
      {
        blocks_[slot] = Block{block, static_cast<uint32_t>(block_voxels_.size())};
        used_slots_.push_back(static_cast<uint32_t>(slot));
        block_voxels_.resize(block_voxels_.size() + kBlockVoxels, kNone);
        if (2 * used_slots_.size() > capacity_) grow();
        last_first_ = static_cast<uint32_t>(block_voxels_.size() - kBlockVoxels);
      }
      else
      {
        last_first_ = blocks_[slot].first;
      }
      last_block_ = block;
    }
    uint32_t& index = block_voxels_[last_first_ + local(key)];
    if (index == kNone)
    {
      index = static_cast<uint32_t>(voxels_.size());
      voxels_.emplace_back();
      keys_.push_back(key);
    }
    last_key_ = key;
    last_voxel_ = index;
    return index;
  }

  Voxel& at(uint64_t key) { return voxels_[indexOf(key)]; }
  Voxel& voxel(uint32_t index) { return voxels_[index]; }

  /// The voxels of this table that one of the `count` tables at `earlier` also has, each with
  /// the first of them that has it. Reads the tables only, so that every chunk can look for its
  /// own in parallel: chunks of an image share only the voxels along their seam.
  void findShared(const VoxelTable* earlier, int count, std::vector<SharedVoxel>* shared) const
  {
    shared->clear();
    for (uint32_t i = 0; i < voxels_.size(); ++i)
      for (int table = 0; table < count; ++table)
      {
        const uint32_t index = earlier[table].existingIndexOf(keys_[i]);
        if (index == kNone) continue;
        shared->push_back({i, static_cast<uint32_t>(table), index});
        break;
      }
  }

  const std::vector<Voxel>& voxels() const { return voxels_; }

  static constexpr uint32_t kNone = ~uint32_t(0);

private:
  static constexpr uint64_t kEmpty = ~uint64_t(0);
  static constexpr int kBlockVoxels = 64;
  // The two low bits of each axis of a voxel key (see voxelKey) index the voxel in its block.
  static constexpr uint64_t kLocalBits = 0x3ull | (0x3ull << 21) | (0x3ull << 42);
  static uint32_t local(uint64_t key)
  {
    return static_cast<uint32_t>((key & 0x3) | ((key >> 19) & 0xC) | ((key >> 38) & 0x30));
  }
  struct Block
  {
    uint64_t key;
    uint32_t first;  // of its kBlockVoxels entries in block_voxels_
  };

  // The block's slot: its own, or the empty one where it would go.
  size_t slotOf(uint64_t block) const
  {
    size_t h = static_cast<size_t>((block * 0x9E3779B97F4A7C15ull) >> 32) & (capacity_ - 1);
    while (blocks_[h].key != kEmpty && blocks_[h].key != block) h = (h + 1) & (capacity_ - 1);
    return h;
  }

  void grow()
  {
    capacity_ <<= 1;
    std::vector<Block> old;
    old.swap(blocks_);
    blocks_.assign(capacity_, Block{kEmpty, 0});
    used_slots_.clear();
    for (const Block& b : old)
    {
      if (b.key == kEmpty) continue;
      const size_t slot = slotOf(b.key);
      blocks_[slot] = b;
      used_slots_.push_back(static_cast<uint32_t>(slot));
    }
  }

  size_t capacity_ = 1024;
  std::vector<Block> blocks_;
  // The occupied slots, so that reset() empties only those.
  std::vector<uint32_t> used_slots_;
  std::vector<uint32_t> block_voxels_;
  std::vector<Voxel> voxels_;
  std::vector<uint64_t> keys_;
  uint64_t last_key_ = kEmpty, last_block_ = kEmpty;
  uint32_t last_voxel_ = 0, last_first_ = 0;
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

// False for a voxel that is left out: emptied by a merge (a count of 0), with fewer points than
// the settings ask, or, with normals, without a surface (its points had no normal between them).
bool kept(const Voxel& voxel, const DownsampleSettings& settings, bool with_normals)
{
  if (voxel.count == 0 || voxel.count < settings.min_points_per_voxel) return false;
  return !with_normals || voxel.normal.norm() > 1e-6f;
}

// The point of a kept voxel's means.
template <typename PointT>
PointT voxelPoint(const Voxel& voxel, bool with_normals)
{
  PointT q;
  q.getVector3fMap() = voxel.position / voxel.count;
  const Eigen::Vector3f color = voxel.color / voxel.count;
  // A mean of channels is in [0, 255], where adding 0.5 and truncating rounds to nearest; lround
  // would be a library call per channel of ~100k voxels a frame.
  q.r = static_cast<uint8_t>(color.x() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
  q.g = static_cast<uint8_t>(color.y() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
  q.b = static_cast<uint8_t>(color.z() + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
  q.a = 255;
  if constexpr (std::is_same<PointT, PointNormal>::value)
  {
    if (with_normals)
    {
      q.getNormalVector3fMap() = voxel.normal / voxel.normal.norm();
      q.curvature = 0.0f;
    }
  }
  return q;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr emptyCloud(const pcl::PCLHeader& header)
{
  auto out = std::make_shared<pcl::PointCloud<PointT>>();
  out->header = header;
  out->is_dense = true;
  return out;
}

// The voxel grid of `items` (rows of an image, or points) split into one contiguous chunk per
// thread: each thread runs `fill(table, begin, end)` on its chunk, finds the voxels it shares
// with earlier chunks, and writes its voxels' points; the shared ones are moved into the earlier
// chunk's in between. The points are the chunks' in order, which does not depend on scheduling.
// Each table stays with the thread that fills it, also for the output: read by another core, a
// table's megabyte would move between the cores' caches twice a frame, which cost more than the
// fill itself.
template <typename PointT, typename Fill>
typename pcl::PointCloud<PointT>::Ptr voxelize(size_t items, size_t points_per_item, const DownsampleSettings& settings,
                                               bool with_normals, const pcl::PCLHeader& header, const Fill& fill)
{
  const int chunks = static_cast<int>(std::max<size_t>(1, std::min<size_t>(std::max(1, settings.num_threads), items)));
  // The tables belong to the calling thread and are reused by its next call, keeping their memory.
  thread_local std::vector<VoxelTable> calling_thread_tables;
  thread_local std::vector<std::vector<SharedVoxel>> calling_thread_shared;
  // Named outside the parallel region: there, a thread_local would be each worker's own.
  std::vector<VoxelTable>& tables = calling_thread_tables;
  std::vector<std::vector<SharedVoxel>>& shared = calling_thread_shared;
  if (tables.size() != static_cast<size_t>(chunks)) tables.resize(chunks);
  if (shared.size() != static_cast<size_t>(chunks)) shared.resize(chunks);
  std::vector<size_t> first_point(chunks + 1, 0);
  auto out = emptyCloud<PointT>(header);
#pragma omp parallel num_threads(chunks)
  {
    // Fewer threads than chunks (in a nested region, say) take several chunks each, in the same order.
    const int threads = omp_get_num_threads(), thread = omp_get_thread_num();
    for (int c = thread; c < chunks; c += threads)
    {
      tables[c].reset(items * points_per_item / chunks);
      fill(&tables[c], items * c / chunks, items * (c + 1) / chunks);
    }
#pragma omp barrier
    for (int c = thread; c < chunks; c += threads) tables[c].findShared(tables.data(), c, &shared[c]);
#pragma omp barrier
#pragma omp single
    for (int c = 1; c < chunks; ++c)
      for (const SharedVoxel& s : shared[c])
      {
        tables[s.table].voxel(s.earlier_index).add(tables[c].voxel(s.index));
        tables[c].voxel(s.index) = Voxel();
      }
    const auto keeps = [&](const Voxel& voxel) { return kept(voxel, settings, with_normals); };
    for (int c = thread; c < chunks; c += threads)
    {
      const std::vector<Voxel>& voxels = tables[c].voxels();
      first_point[c + 1] = static_cast<size_t>(std::count_if(voxels.begin(), voxels.end(), keeps));
    }
#pragma omp barrier
#pragma omp single
    {
      for (int c = 0; c < chunks; ++c) first_point[c + 1] += first_point[c];
      out->points.resize(first_point[chunks]);
    }
    for (int c = thread; c < chunks; c += threads)
    {
      size_t k = first_point[c];
      for (const Voxel& voxel : tables[c].voxels())
        if (keeps(voxel)) out->points[k++] = voxelPoint<PointT>(voxel, with_normals);
    }
  }
  out->width = static_cast<uint32_t>(out->points.size());
  out->height = 1;
  return out;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr downsampleImpl(const pcl::PointCloud<PointT>& cloud,
                                                     const DownsampleSettings& settings)
{
  const float leaf = static_cast<float>(settings.voxel_size);
  if (!(leaf > 0.0f)) return emptyCloud<PointT>(cloud.header);
  const float inv_leaf = 1.0f / leaf;
  const RangeFilter range(settings);
  return voxelize<PointT>(
      cloud.size(), 1, settings, std::is_same<PointT, PointNormal>::value, cloud.header,
      [&](VoxelTable* chunk, size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i)
        {
          const Eigen::Vector3f p = cloud.points[i].getVector3fMap();
          if (range.accepts(p)) accumulate(&chunk->at(voxelKey(p, inv_leaf)), p, cloud.points[i]);
        }
      });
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

namespace
{
// The angle between neighbouring pixels (rad, ~1/fx), from the middle row of an organized cloud:
// for a pinhole camera x/z steps by exactly that from one pixel to the next. 0 when the row has
// too few valid neighbours to tell.
float pixelAngle(const Cloud& organized)
{
  std::vector<float> steps;
  const size_t row = organized.height / 2;
  for (size_t u = 1; u < organized.width; ++u)
  {
    const Point& a = organized.points[row * organized.width + u - 1];
    const Point& b = organized.points[row * organized.width + u];
    if (!a.getVector3fMap().allFinite() || !b.getVector3fMap().allFinite() || !(a.z > 0.0f) || !(b.z > 0.0f))
      continue;
    steps.push_back(std::abs(b.x / b.z - a.x / a.z));
  }
  if (steps.size() < 10) return 0.0f;
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  const float angle = steps[steps.size() / 2];
  return std::isfinite(angle) ? angle : 0.0f;
}
}  // namespace

CloudNormal::Ptr downsampleWithNormals(const Cloud& organized, const OrganizedNormalSettings& normal_settings,
                                       const DownsampleSettings& settings)
{
  const float leaf = static_cast<float>(settings.voxel_size);
  if (organized.height <= 1 || !(leaf > 0.0f))
    return emptyCloud<PointNormal>(organized.header);
  const float inv_leaf = 1.0f / leaf;
  const RangeFilter range(settings);
  const OrganizedNormalEstimator estimator(organized, normal_settings);
  const int width = static_cast<int>(organized.width);
  const int stride = std::max(1, settings.pixel_stride);
  // Nearer than this, pixels `stride` apart are less than a leaf apart, and the pixels between
  // them are skipped.
  const float angle = stride > 1 ? pixelAngle(organized) : 0.0f;
  const float all_pixels_from = angle > 0.0f ? leaf / (stride * angle) : 0.0f;
  return voxelize<PointNormal>(
      organized.height, organized.width, settings, true, organized.header,
      [&](VoxelTable* chunk, size_t begin, size_t end) {
        // The pixel above usually shares the voxel when the one to the left does not: remember
        // the previous row's voxels and look in the table only for the rest.
        constexpr uint64_t kNone = ~uint64_t(0);
        std::vector<uint64_t> above_key(width, kNone), row_key(width, kNone);
        std::vector<uint32_t> above_voxel(width, 0), row_voxel(width, 0);
        for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v)
        {
          const bool sampled_row = v % stride == 0;
          for (int u = 0, column = 0; u < width; ++u, column = column + 1 == stride ? 0 : column + 1)
          {
            const Point& point = organized.points[v * width + u];
            const Eigen::Vector3f p = point.getVector3fMap();
            if (!(sampled_row && column == 0) && !(p.z() >= all_pixels_from))
            {
              // Skipped: the pixel below compares against the last voxel of this column.
              row_key[u] = above_key[u];
              row_voxel[u] = above_voxel[u];
              continue;
            }
            row_key[u] = kNone;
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
}
}  // namespace kinect_mapping
