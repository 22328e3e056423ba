#include "depth_scale.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
// The common depth scales, raw units per metre.
struct DepthUnit
{
  double scale;
  const char* name;
};
constexpr std::array<DepthUnit, 3> kDepthUnits = {{{1000.0, "millimetres"},
                                                    {5000.0, "TUM's unit, 0.2 mm"},
                                                    {1.0, "metres"}}};
// What depth cameras measure at all, and what a room seen by one usually gives as the median.
constexpr double kCameraMinDepth = 0.3, kCameraMaxDepth = 10.0;
constexpr double kRoomMinDepth = 0.8, kRoomMaxDepth = 6.0;
constexpr size_t kScaleCheckFrames = 5;

std::string metres(double value)
{
  char text[32];
  std::snprintf(text, sizeof(text), value < 10.0 ? "%.3f m" : "%.0f m", value);
  return text;
}

std::string scaleText(double scale)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%g", scale);
  return text;
}

// Of the common scales other than `scale`, the one that puts `median_raw` within [low, high] and
// nearest a room's 2 m; nullptr when none does.
const DepthUnit* fittingUnit(double median_raw, double scale, double low, double high)
{
  const DepthUnit* best = nullptr;
  double best_distance = 0.0;
  for (const DepthUnit& unit : kDepthUnits)
  {
    const double depth = median_raw / unit.scale;
    const double distance = std::abs(std::log(depth / 2.0));
    if (unit.scale != scale && depth >= low && depth <= high && (!best || distance < best_distance))
      best = &unit, best_distance = distance;
  }
  return best;
}

}  // namespace

void checkDepthScale(const Dataset& dataset, const Camera& camera)
{
  std::vector<size_t> histogram(65536, 0);
  size_t valid = 0;
  const size_t frames = std::min(dataset.frames.size(), kScaleCheckFrames);
  for (size_t k = 0; k < frames; ++k)
    for (const uint16_t raw : readDepthEntry(dataset.frames[k].depth).data)
      if (raw != 0 && raw != 65535)
      {
        ++histogram[raw];
        ++valid;
      }
  // Images without a reading say nothing of the units; map_bag reports them.
  if (valid == 0)
    return;
  size_t below = 0, raw = 0;
  while (below + histogram[raw] <= valid / 2)
    below += histogram[raw++];
  const double median_raw = raw;
  const double median = median_raw / camera.depth_scale;
  const std::string given = camera.depth_scale_given ? "--depth-scale " + scaleText(camera.depth_scale)
                                                     : "the default --depth-scale " + scaleText(camera.depth_scale);
  const std::string where = "median depth " + metres(median) + " of the first " + std::to_string(frames) +
                            " depth images (" + dataset.depth_source + ") with " + given;
  const auto suggestion = [&](const DepthUnit& unit) {
    return "this looks like --depth-scale " + scaleText(unit.scale) + " (" + unit.name + "): median " +
           metres(median_raw / unit.scale);
  };
  const std::string escape = ". Give the right --depth-scale, or --force to convert anyway";
  if (median < kCameraMinDepth || median > kCameraMaxDepth)
  {
    const DepthUnit* unit = fittingUnit(median_raw, camera.depth_scale, kCameraMinDepth, kCameraMaxDepth);
    throw std::runtime_error(where + ": outside a depth camera's 0.3-10 m" +
                             (unit ? "; " + suggestion(*unit) : std::string("; no common scale fits it")) + escape);
  }
  if (camera.depth_scale_given || (median >= kRoomMinDepth && median <= kRoomMaxDepth))
    return;
  if (const DepthUnit* unit = fittingUnit(median_raw, camera.depth_scale, kRoomMinDepth, kRoomMaxDepth))
    throw std::runtime_error(where + ": outside the 0.8-6 m of a room seen by a depth camera; " + suggestion(*unit) +
                             ". Give the scale explicitly (--depth-scale " + scaleText(unit->scale) + ", or --depth-scale " +
                             scaleText(camera.depth_scale) + " if the images are in TUM's unit), or --force");
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
