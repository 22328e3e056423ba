// NoiseModel::kinect's depth errors: what a real Kinect v1 does to the noise-free depth.
#include <kinect_mapping/sim/sensor_model.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "random.h"
#include "sensing.h"

namespace kinect_mapping
{
namespace
{
using sim_internal::floorToInt;
using sim_internal::gaussianFromKey;
using sim_internal::mix64;
using sim_internal::pixelKey;
using sim_internal::uniformFromKey;

constexpr double kDegToRad = M_PI / 180.0;
// Kinect v1 IR camera: focal length (px) and projector baseline (m) define the disparity the
// quantization acts on (as in sensor_model.cpp).
constexpr double kIrFocalBaseline = 580.0 * 0.075;
// KinectSensorSettings::depth_bias is the bias at 2 m (squared here).
constexpr double kBiasDepth2 = 4.0;
// Steepest incidence the angle term is evaluated at: it diverges at 90 degrees.
constexpr double kMaxNoiseIncidence = 85.0 * kDegToRad;

// The fixed bias field of one camera seed: a radial bowl plus two products of low-frequency
// cosines, in units of KinectSensorSettings::depth_bias at 2 m. Separable, so an image of it
// costs a few cosines per row and column.
struct BiasField
{
  explicit BiasField(unsigned seed)
  {
    const uint64_t key = mix64(static_cast<uint64_t>(seed) ^ 0xB1A5F1E1Dull);
    for (int k = 0; k < 4; ++k)
    {
      frequency[k] = 0.25 + 0.35 * uniformFromKey(key + 2 * k);
      phase[k] = 2.0 * M_PI * uniformFromKey(key + 2 * k + 1);
    }
    sign = uniformFromKey(key + 9) < 0.5 ? -1.0 : 1.0;
  }
  // Per-axis factors at the normalized coordinate x in [-1, 1].
  double wave(int k, double x) const { return std::cos(M_PI * frequency[k] * x + phase[k]); }
  double combine(double x, double y, const double* wx, const double* wy) const
  {
    const double radial = 0.5 * (x * x + y * y);
    return sign * (0.7 * radial + 0.15 * (wx[0] * wy[1] + wx[2] * wy[3]));
  }

  double frequency[4];
  double phase[4];
  double sign = 1.0;
};

// theta^2 / (pi/2 - theta)^2 of the angle term against cos(theta), tabulated: acos per pixel
// would cost a third of the sensing.
constexpr int kSteepTable = 1024;
const std::vector<float>& steepnessTable()
{
  static const std::vector<float> table = [] {
    std::vector<float> values(kSteepTable + 2);
    for (int i = 0; i <= kSteepTable + 1; ++i)
    {
      const double theta = std::min(std::acos(std::min(1.0, static_cast<double>(i) / kSteepTable)), kMaxNoiseIncidence);
      const double steep = theta / (0.5 * M_PI - theta);
      values[i] = static_cast<float>(steep * steep);
    }
    return values;
  }();
  return table;
}

inline double steepness(const std::vector<float>& table, double cos_theta)
{
  const double x = std::clamp(cos_theta, 0.0, 1.0) * kSteepTable;
  const int i = static_cast<int>(x);
  return table[i] + (x - i) * (table[i + 1] - table[i]);
}

// A Gaussian kernel of `sigma` (px) out to three sigmas, its squares summing to 1: white noise of
// unit variance stays of unit variance. sigma 0 is the single tap 1.
std::vector<float> noiseKernel(double sigma)
{
  const int radius = sigma > 0.0 ? static_cast<int>(std::ceil(3.0 * sigma)) : 0;
  std::vector<float> taps(2 * radius + 1);
  double squares = 0.0;
  for (int k = -radius; k <= radius; ++k)
  {
    const double tap = radius > 0 ? std::exp(-0.5 * k * k / (sigma * sigma)) : 1.0;
    taps[k + radius] = static_cast<float>(tap);
    squares += tap * tap;
  }
  for (float& tap : taps) tap = static_cast<float>(tap / std::sqrt(squares));
  return taps;
}

bool correlatedNoise(const KinectSensorSettings& settings)
{
  return settings.noise_correlation_u_px > 0.0 || settings.noise_correlation_v_px > 0.0;
}

double normalizedX(const CameraIntrinsics& intrinsics, double u) { return (u - intrinsics.cx) / std::max(intrinsics.cx, 1.0); }
double normalizedY(const CameraIntrinsics& intrinsics, double v) { return (v - intrinsics.cy) / std::max(intrinsics.cy, 1.0); }
}  // namespace

double kinectAxialSigma(const KinectSensorSettings& settings, double z, double incidence_rad)
{
  const double theta = std::min(std::abs(incidence_rad), kMaxNoiseIncidence);
  const double steep = theta / (0.5 * M_PI - theta);
  return settings.axial_sigma * z * z + settings.angle_sigma / std::sqrt(std::max(z, 1e-3)) * steep * steep;
}

double kinectDepthBias(const SimulatedCameraSettings& settings, double u, double v, double z)
{
  const BiasField field(settings.seed);
  const double x = normalizedX(settings.intrinsics, u), y = normalizedY(settings.intrinsics, v);
  const double wx[4] = {field.wave(0, x), 0.0, field.wave(2, x), 0.0};
  const double wy[4] = {0.0, field.wave(1, y), 0.0, field.wave(3, y)};
  return settings.kinect.depth_bias * (z * z / kBiasDepth2) * field.combine(x, y, wx, wy);
}

namespace sim_internal
{
size_t kinectNoiseScratchSize(int width, int height, const KinectSensorSettings& settings)
{
  if (!correlatedNoise(settings)) return 0;
  const size_t pad_u = noiseKernel(settings.noise_correlation_u_px).size() - 1;
  const size_t pad_v = noiseKernel(settings.noise_correlation_v_px).size() - 1;
  // The white field over the image and the kernels' margins, then its rows filtered.
  return (width + pad_u) * (height + pad_v) + static_cast<size_t>(width) * (height + pad_v);
}

void senseKinectDepth(const float* clean_depth, const float* incidence_cos, const float* albedo, int width,
                      int height, const SimulatedCameraSettings& settings, uint64_t frame_key, float* noise_scratch,
                      uint16_t* depth_mm)
{
  const KinectSensorSettings& kinect = settings.kinect;
  const CameraIntrinsics& intrinsics = settings.intrinsics;
  const double cos_dropout_start = std::cos((settings.max_incidence_deg - 6.0) * kDegToRad);
  const double cos_dropout_full = std::cos(settings.max_incidence_deg * kDegToRad);
  const double projector_disparity = intrinsics.fx * kinect.projector_baseline;
  const BiasField field(settings.seed);
  const std::vector<float>& steep = steepnessTable();
  // Column factors of the bias field (x, then the waves at 4u + 0 and 4u + 2), for every row.
  std::vector<double> column_waves(4 * static_cast<size_t>(width));
  for (int u = 0; u < width; ++u)
  {
    const double x = normalizedX(intrinsics, u);
    column_waves[4 * u + 1] = x;
    for (int k = 0; k < 4; k += 2)
      column_waves[4 * u + k] = field.wave(k, x);
  }
  // Correlated noise: a white field over the image and the kernels' margins (so that the border
  // pixels' noise has the same variance), filtered along the rows here and along the columns at
  // each pixel read.
  const bool correlated = correlatedNoise(kinect);
  const std::vector<float> kernel_u = noiseKernel(kinect.noise_correlation_u_px);
  const std::vector<float> kernel_v = noiseKernel(kinect.noise_correlation_v_px);
  const int padded_width = width + static_cast<int>(kernel_u.size()) - 1;
  const int padded_height = height + static_cast<int>(kernel_v.size()) - 1;
  float* const white = noise_scratch;
  float* const filtered_rows = correlated ? noise_scratch + static_cast<size_t>(padded_width) * padded_height : nullptr;
  if (correlated)
  {
#pragma omp for schedule(static)
    for (int v = 0; v < padded_height; ++v)
      for (int u = 0; u < padded_width; ++u)
      {
        const size_t i = static_cast<size_t>(v) * padded_width + u;
        white[i] = static_cast<float>(gaussianFromKey(pixelKey(frame_key, i, kCorrelatedNoiseStream)));
      }
#pragma omp for schedule(static)
    for (int v = 0; v < padded_height; ++v)
      for (int u = 0; u < width; ++u)
      {
        const float* in = white + static_cast<size_t>(v) * padded_width + u;
        float sum = 0.f;
        for (size_t k = 0; k < kernel_u.size(); ++k) sum += kernel_u[k] * in[k];
        filtered_rows[static_cast<size_t>(v) * width + u] = sum;
      }
  }
  const auto axialNoise = [&](int u, int v, size_t pixel) {
    if (!correlated) return gaussianFromKey(pixelKey(frame_key, pixel, kDepthNoiseStream));
    const float* in = filtered_rows + static_cast<size_t>(v) * width + u;
    float sum = 0.f;
    for (size_t k = 0; k < kernel_v.size(); ++k) sum += kernel_v[k] * in[k * width];
    return static_cast<double>(sum);
  };
  std::vector<uint8_t> shadowed(width);
#pragma omp for schedule(dynamic, 8)
  for (int v = 0; v < height; ++v)
  {
    const float* row = clean_depth + static_cast<size_t>(v) * width;
    // Projector shadows (projector and camera rectified along the rows): the projector's ray to
    // the point at column u, disparity d = f b / z, has disparity d + (u' - u) at column u' > u;
    // a surface nearer than that, d(u') - u' > d - u, hides the point.
    std::fill(shadowed.begin(), shadowed.end(), 0);
    if (projector_disparity > 0.0)
    {
      double reach = -1e300;  // max over the columns to the right of d(u') - u'
      for (int u = width - 1; u >= 0; --u)
      {
        if (!(row[u] > 0.f))
          continue;
        const double disparity = projector_disparity / row[u];
        shadowed[u] = reach > disparity - u + 0.01;
        reach = std::max(reach, disparity - u);
      }
    }
    const double y = normalizedY(intrinsics, v);
    const double row_waves[4] = {0.0, field.wave(1, y), 0.0, field.wave(3, y)};
    for (int u = 0; u < width; ++u)
    {
      const size_t pixel = static_cast<size_t>(v) * width + u;
      double z = row[u];
      if (!(z > 0.0) || shadowed[u])
        continue;
      const double cos_incidence = incidence_cos[pixel];
      if (kinect.grazing_dropout &&
          grazingDropout(cos_incidence, cos_dropout_start, cos_dropout_full, frame_key, pixel))
        continue;
      if (kinect.dark_dropout > 0.0 && albedo[pixel] < kinect.dark_albedo)
      {
        const double loss = kinect.dark_dropout * (1.0 - albedo[pixel] / kinect.dark_albedo);
        if (uniformFromKey(pixelKey(frame_key, pixel, kDarkDropoutStream)) < loss)
          continue;
      }
      // Depth discontinuities: mixed speckle, then ragged edges.
      if (besideDepthJump(clean_depth, width, height, u, v, z, false))
      {
        if (uniformFromKey(pixelKey(frame_key, pixel, kEdgeDropoutStream)) < kinect.edge_dropout)
          continue;
        if (kinect.lateral_sigma_px > 0.0)
        {
          const uint64_t key = pixelKey(frame_key, pixel, kLateralStream);
          const int su = u + static_cast<int>(floorToInt(kinect.lateral_sigma_px * gaussianFromKey(key) + 0.5));
          const int sv = v + static_cast<int>(floorToInt(kinect.lateral_sigma_px * gaussianFromKey(~key) + 0.5));
          if (su >= 0 && sv >= 0 && su < width && sv < height)
            z = clean_depth[static_cast<size_t>(sv) * width + su];
          if (!(z > 0.0))
            continue;
        }
      }
      const double sigma = kinect.axial_sigma * z * z +
                           (kinect.angle_sigma > 0.0 ? kinect.angle_sigma / std::sqrt(z) * steepness(steep, cos_incidence) : 0.0);
      z += sigma * axialNoise(u, v, pixel);
      if (kinect.depth_bias != 0.0)
        z += kinect.depth_bias * (z * z / kBiasDepth2) *
             field.combine(column_waves[4 * u + 1], y, &column_waves[4 * u], row_waves);
      if (kinect.disparity_subpixel > 0.0)
      {
        const double disparity = kIrFocalBaseline / std::max(z, 1e-3);
        z = kIrFocalBaseline /
            (std::max<int64_t>(floorToInt(disparity * kinect.disparity_subpixel + 0.5), 1) / kinect.disparity_subpixel);
      }
      if (z < settings.min_depth || z > settings.max_depth)
        continue;
      depth_mm[pixel] = static_cast<uint16_t>(std::min(z * 1000.0 + 0.5, 65535.0));
    }
  }
}
}  // namespace sim_internal
}  // namespace kinect_mapping
