#pragma once
// Counter-based randomness for the simulated Kinect: a value depends only on its key, so threads
// and frame order do not change the output. Also the lattice hash and value noise of the
// procedural textures.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace kinect_mapping
{
namespace sim_internal
{
inline uint64_t mix64(uint64_t x)
{
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Uniform in [0, 1) from the top 53 bits of the mixed key.
inline double uniformFromKey(uint64_t key) { return (mix64(key) >> 11) * (1.0 / 9007199254740992.0); }

/// Approximately standard normal sample from a key: the sum of four 16-bit uniforms (Irwin-Hall),
/// bounded at +-3.46 sigma and several times cheaper than Box-Muller.
inline double gaussianFromKey(uint64_t key)
{
  const uint64_t bits = mix64(key);
  const double sum = static_cast<double>((bits & 0xffff) + ((bits >> 16) & 0xffff) + ((bits >> 32) & 0xffff) +
                                         (bits >> 48)) *
                     (1.0 / 65536.0);
  return (sum - 2.0) * 1.7320508075688772;
}

/// Key of one rendered frame's noise.
inline uint64_t frameKey(unsigned seed, unsigned frame) { return mix64(mix64(seed) ^ frame); }

/// Keys of one pixel's samples, one `stream` per use; mix64 inside uniformFromKey /
/// gaussianFromKey does the hashing.
inline uint64_t pixelKey(uint64_t frame_key, size_t pixel, uint64_t stream)
{
  return frame_key ^ (static_cast<uint64_t>(pixel) << 8 | stream) * 0x632BE59BD9B4E019ull;
}

/// Three approximately normal samples (triangular, unit variance) for the color channels.
inline void colorNoise(uint64_t key, double* samples)
{
  const uint64_t bits = mix64(key);
  for (int c = 0; c < 3; ++c)
  {
    const double a = static_cast<double>((bits >> (20 * c)) & 0x3ff), b = static_cast<double>((bits >> (20 * c + 10)) & 0x3ff);
    samples[c] = ((a + b) * (1.0 / 1024.0) - 1.0) * 2.449489742783178;
  }
}

/// Deterministic generator for building scenes: same seed, same room on every platform
/// (std::uniform_real_distribution is implementation-defined).
class SceneRandom
{
public:
  explicit SceneRandom(unsigned seed) : state_(mix64(seed + 0x1234567ull)) {}
  double uniform(double low, double high) { return low + (high - low) * uniformFromKey(state_++); }
  int integer(int low, int high) { return low + static_cast<int>(uniform(0.0, 1.0) * (high - low + 1) - 1e-9); }

private:
  uint64_t state_;
};

/// Cheap 32-bit lattice hash for the textures, in [0, 1); quality only has to fool the eye and a
/// detector.
inline float hashUnit(int64_t ix, int64_t iy, uint64_t salt)
{
  uint32_t h = static_cast<uint32_t>(ix) * 0x8DA6B343u ^ static_cast<uint32_t>(iy) * 0xD8163841u ^
               static_cast<uint32_t>(salt ^ (salt >> 32));
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

/// floor(x) as an integer: std::floor is a library call on baseline x86-64 (no SSE4.1 round
/// instruction).
inline int64_t floorToInt(double x)
{
  const int64_t truncated = static_cast<int64_t>(x);
  return truncated - (x < static_cast<double>(truncated));
}

/// The value noise wraps every kNoiseSize lattice cells.
constexpr int kNoiseSize = 256;

/// Random lattice values for valueNoise, built once.
inline const float* noiseLattice()
{
  static const std::vector<float> lattice = [] {
    std::vector<float> values(kNoiseSize * kNoiseSize);
    for (int i = 0; i < kNoiseSize * kNoiseSize; ++i)
      values[i] = static_cast<float>(uniformFromKey(0xA5A5A5A5ull + i));
    return values;
  }();
  return lattice.data();
}

/// Smoothly interpolated lattice noise in [0, 1) at (x, y) in lattice cells; a salt shifts the
/// lattice so that faces do not share a texture.
inline float valueNoise(const float* lattice, double x, double y, uint64_t salt)
{
  const int64_t ix = floorToInt(x), iy = floorToInt(y);
  const float tx = static_cast<float>(x - ix), ty = static_cast<float>(y - iy);
  const float sx = tx * tx * (3.f - 2.f * tx), sy = ty * ty * (3.f - 2.f * ty);
  const int x0 = static_cast<int>((ix + static_cast<int64_t>(salt & 0xff)) & (kNoiseSize - 1));
  const int y0 = static_cast<int>((iy + static_cast<int64_t>((salt >> 8) & 0xff)) & (kNoiseSize - 1));
  const int x1 = (x0 + 1) & (kNoiseSize - 1), y1 = (y0 + 1) & (kNoiseSize - 1);
  const float a = lattice[y0 * kNoiseSize + x0], b = lattice[y0 * kNoiseSize + x1];
  const float c = lattice[y1 * kNoiseSize + x0], d = lattice[y1 * kNoiseSize + x1];
  const float top = a + (b - a) * sx, bottom = c + (d - c) * sx;
  return top + (bottom - top) * sy;
}
}  // namespace sim_internal
}  // namespace kinect_mapping
