#pragma once
// The procedural textures of the simulated room's surfaces, as the renderer shades them.
#include <algorithm>
#include <cstdint>

#include <kinect_mapping/sim/scene.h>

#include "random.h"

namespace kinect_mapping
{
namespace sim_internal
{
/// Brightness factor of `look`'s pattern at face coordinates (u, v) (m), and in `channel_tint`
/// the per-channel tint (1 unless the pattern colors bands).
inline float patternFactor(const float* lattice, const SurfaceLook& look, double u, double v, uint64_t salt,
                           float* channel_tint)
{
  channel_tint[0] = channel_tint[1] = channel_tint[2] = 1.f;
  const double inverse_scale = 1.0 / std::max(look.pattern_scale, 1e-3);
  switch (look.pattern)
  {
    case SurfacePattern::kPlain:
      return 0.9f + 0.1f * valueNoise(lattice, u * 3.3, v * 3.3, salt);
    case SurfacePattern::kNoise:
      return 0.55f + 0.3f * valueNoise(lattice, u * inverse_scale, v * inverse_scale, salt) +
             0.15f * valueNoise(lattice, u * 4.3 * inverse_scale, v * 4.3 * inverse_scale, salt >> 16);
    case SurfacePattern::kChecker:
    {
      const int64_t iu = floorToInt(u * inverse_scale), iv = floorToInt(v * inverse_scale);
      const float parity = ((iu + iv) & 1) ? 0.62f : 1.0f;
      return parity * (0.85f + 0.15f * hashUnit(iu, iv, salt)) *
             (0.92f + 0.08f * valueNoise(lattice, u * 20.0, v * 20.0, salt >> 16));
    }
    case SurfacePattern::kStripes:
    {
      const int64_t band = floorToInt(u * inverse_scale);
      for (int c = 0; c < 3; ++c)
        channel_tint[c] = 0.35f + 0.65f * hashUnit(band, c, salt);
      return 0.9f + 0.1f * valueNoise(lattice, u * 25.0, v * 25.0, salt >> 16);
    }
  }
  return 1.f;
}
}  // namespace sim_internal
}  // namespace kinect_mapping
