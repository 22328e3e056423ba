#include <kinect_mapping/downsample.h>

#include <algorithm>
#include <cmath>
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

// Sums per voxel, found through 4x4x4 blocks of voxels: a hash of the blocks gives each one a
// dense array of 64 voxel indices. A frame touches a few thousand blocks, whose hash stays in
// cache, where a flat hash of its ~100k voxels would miss the cache on nearly every new voxel.
// Voxels stay in first-seen order, which keeps the output deterministic.
class VoxelTable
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

  /// The voxel of `key` if the table has it.
  Voxel* find(uint64_t key)
  {
    const size_t slot = slotOf(key & ~kLocalBits);
    if (blocks_[slot].key == kEmpty) return nullptr;
    const uint32_t index = block_voxels_[blocks_[slot].first + local(key)];
    return index == kNone ? nullptr : &voxels_[index];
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
  static constexpr uint32_t kNone = ~uint32_t(0);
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
  const float leaf = static_cast<float>(settings.voxel_size);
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
    return toCloud<PointNormal>({}, settings, true, organized.header);
  const float inv_leaf = 1.0f / leaf;
  const RangeFilter range(settings);
  const OrganizedNormalEstimator estimator(organized, normal_settings);
  const int width = static_cast<int>(organized.width);
  const int stride = std::max(1, settings.pixel_stride);
  // Nearer than this, pixels `stride` apart are less than a leaf apart, and the pixels between
  // them are skipped.
  const float angle = stride > 1 ? pixelAngle(organized) : 0.0f;
  const float all_pixels_from = angle > 0.0f ? leaf / (stride * angle) : 0.0f;
  const std::vector<VoxelTable>& tables = parallelTables(
      organized.height, organized.width, settings.num_threads, [&](VoxelTable* chunk, size_t begin, size_t end) {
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
  return toCloud<PointNormal>(tables, settings, true, organized.header);
}
}  // namespace kinect_mapping
