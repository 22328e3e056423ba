#pragma once
// The simulated Kinect's readings from a noise-free render (sensor_model.cpp), as renderer.cpp
// applies them.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include <kinect_mapping/sim/sensor_model.h>

#include "random.h"

namespace kinect_mapping
{
namespace sim_internal
{
// Streams of pixelKey, one per random decision about a pixel.
constexpr uint64_t kIncidenceDropoutStream = 1;
constexpr uint64_t kEdgeShadowStream = 2;
constexpr uint64_t kDepthNoiseStream = 3;
constexpr uint64_t kEdgeDropoutStream = 4;
constexpr uint64_t kLateralStream = 5;
constexpr uint64_t kDarkDropoutStream = 6;
constexpr uint64_t kCorrelatedNoiseStream = 7;
constexpr uint64_t kColorNoiseStream = 10;

/// Whether a surface seen at `cos_incidence` returns no speckle at `pixel`: certainly at or past
/// `cos_full`, with a probability ramping up from `cos_start` before it.
inline bool grazingDropout(double cos_incidence, double cos_start, double cos_full, uint64_t frame_key, size_t pixel)
{
  if (cos_incidence < cos_full)
    return true;
  if (cos_incidence >= cos_start)
    return false;
  const double loss = (cos_start - cos_incidence) / (cos_start - cos_full);
  return uniformFromKey(pixelKey(frame_key, pixel, kIncidenceDropoutStream)) < loss;
}

/// Whether a 4-neighbour of (u, v) with a reading in `clean_depth` is nearer than `z` by more than a
/// depth discontinuity (`nearer_only`), or differs from it by more than one either way.
inline bool besideDepthJump(const float* clean_depth, int width, int height, int u, int v, double z, bool nearer_only)
{
  const double jump = std::max(0.03, 0.04 * z);
  const int du[4] = {-1, 1, 0, 0}, dv[4] = {0, 0, -1, 1};
  for (int k = 0; k < 4; ++k)
  {
    const int nu = u + du[k], nv = v + dv[k];
    if (nu < 0 || nv < 0 || nu >= width || nv >= height)
      continue;
    const float neighbour = clean_depth[static_cast<size_t>(nv) * width + nu];
    if (neighbour > 0.f && (nearer_only ? z - neighbour : std::abs(z - neighbour)) > jump)
      return true;
  }
  return false;
}

/// The RGB bytes the camera reports at `pixel` for the shaded surface color `color` (0..1):
/// pixel noise of 2 levels RMS (basic) or settings.kinect.color_noise (kinect).
inline void senseColor(const Eigen::Vector3f& color, const SimulatedCameraSettings& settings, uint64_t frame_key,
                       size_t pixel, uint8_t* rgb)
{
  double noise[3] = {0.0, 0.0, 0.0};
  if (settings.noise_model != NoiseModel::ideal)
    colorNoise(pixelKey(frame_key, pixel, kColorNoiseStream), noise);
  const double scale = settings.noise_model == NoiseModel::kinect ? settings.kinect.color_noise : 2.0;
  for (int c = 0; c < 3; ++c)
  {
    const double value = 255.0 * color[c] + scale * noise[c] + 0.5;
    rgb[c] = static_cast<uint8_t>(std::clamp(value, 0.0, 255.0));
  }
}

/// The depth image (mm, 0 = no reading) the camera reports for the noise-free `clean_depth` (m
/// along the optical axis, 0 = nothing hit) and the cosine of incidence `incidence_cos` (read only
/// where a surface was hit), both row-major width x height: the errors of NoiseModel::basic (none
/// for ideal), then the working range. Writes every pixel of `depth_mm` that has a reading and
/// leaves the others as they are. An OpenMP worksharing loop over rows: call it from every thread
/// of a parallel region (or from none).
void senseDepth(const float* clean_depth, const float* incidence_cos, int width, int height,
                const SimulatedCameraSettings& settings, uint64_t frame_key, uint16_t* depth_mm);

/// Floats of the scratch that senseKinectDepth correlates its noise in (0 for independent noise).
size_t kinectNoiseScratchSize(int width, int height, const KinectSensorSettings& settings);

/// Same for NoiseModel::kinect, which also reads the surface's mean albedo `albedo` (0..1) at
/// every hit pixel, and needs `noise_scratch` of kinectNoiseScratchSize floats, shared by the
/// threads.
void senseKinectDepth(const float* clean_depth, const float* incidence_cos, const float* albedo, int width,
                      int height, const SimulatedCameraSettings& settings, uint64_t frame_key, float* noise_scratch,
                      uint16_t* depth_mm);
}  // namespace sim_internal
}  // namespace kinect_mapping
