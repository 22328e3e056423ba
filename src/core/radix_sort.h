#pragma once
// A stable sort by a 64-bit key, least significant byte first: linear in the number of items,
// where std::stable_sort's merges were most of the local model's time on large models. Bytes that
// every key shares (the high bytes of voxel keys in one room) cost one counting pass and no move.
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace kinect_mapping
{
/// Sorts `items` by `key(item)` (a uint64_t), keeping the order of equal keys.
template <typename T, typename Key>
void stableSortByKey(std::vector<T>* items, const Key& key)
{
  if (items->size() < 2) return;
  std::vector<T> buffer(items->size());
  for (int shift = 0; shift < 64; shift += 8)
  {
    std::array<size_t, 256> counts{};
    for (const T& item : *items) ++counts[(key(item) >> shift) & 0xFF];
    if (counts[(key(items->front()) >> shift) & 0xFF] == items->size()) continue;
    size_t offset = 0;
    for (size_t& count : counts) offset += std::exchange(count, offset);
    for (T& item : *items) buffer[counts[(key(item) >> shift) & 0xFF]++] = std::move(item);
    items->swap(buffer);
  }
}
}  // namespace kinect_mapping
