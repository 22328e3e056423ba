#include <kinect_mapping/sim/sensor_model.h>

#include <algorithm>
#include <cmath>

#include "random.h"
#include "sensing.h"

namespace kinect_mapping
{
namespace
{
using sim_internal::floorToInt;
using sim_internal::gaussianFromKey;
using sim_internal::pixelKey;
using sim_internal::uniformFromKey;

constexpr double kDegToRad = M_PI / 180.0;

// Kinect v1 IR camera: focal length (px) and projector baseline (m) define the disparity.
constexpr double kIrFocal = 580.0;
constexpr double kBaseline = 0.075;
constexpr double kSubpixel = 8.0;
}  // namespace

bool parseNoiseModel(const std::string& text, NoiseModel* model)
{
  for (const NoiseModel candidate : {NoiseModel::ideal, NoiseModel::basic, NoiseModel::kinect})
    if (text == noiseModelName(candidate))
    {
      *model = candidate;
      return true;
    }
  return false;
}

namespace
{
struct KinectField
{
  const char* name;
  double KinectSensorSettings::*field;
};
const KinectField kKinectFields[] = {
    {"axial_sigma", &KinectSensorSettings::axial_sigma},
    {"angle_sigma", &KinectSensorSettings::angle_sigma},
    {"noise_correlation_u_px", &KinectSensorSettings::noise_correlation_u_px},
    {"noise_correlation_v_px", &KinectSensorSettings::noise_correlation_v_px},
    {"disparity_subpixel", &KinectSensorSettings::disparity_subpixel},
    {"lateral_sigma_px", &KinectSensorSettings::lateral_sigma_px},
    {"edge_dropout", &KinectSensorSettings::edge_dropout},
    {"projector_baseline", &KinectSensorSettings::projector_baseline},
    {"dark_albedo", &KinectSensorSettings::dark_albedo},
    {"dark_dropout", &KinectSensorSettings::dark_dropout},
    {"depth_bias", &KinectSensorSettings::depth_bias},
    {"readout_time", &KinectSensorSettings::readout_time},
    {"color_offset", &KinectSensorSettings::color_offset},
    {"color_noise", &KinectSensorSettings::color_noise},
};
}  // namespace

bool setKinectSetting(const std::string& name, double value, KinectSensorSettings* settings)
{
  if (!(value >= 0.0)) return false;
  if (name == "grazing_dropout")
  {
    if (value != 0.0 && value != 1.0) return false;
    settings->grazing_dropout = value == 1.0;
    return true;
  }
  for (const KinectField& f : kKinectFields)
    if (name == f.name)
    {
      settings->*f.field = value;
      return true;
    }
  return false;
}

std::string kinectSettingNames()
{
  std::string names;
  for (const KinectField& f : kKinectFields) names += std::string(names.empty() ? "" : ", ") + f.name;
  return names + ", grazing_dropout";
}

const char* noiseModelName(NoiseModel model)
{
  switch (model)
  {
    case NoiseModel::ideal:
      return "ideal";
    case NoiseModel::basic:
      return "basic";
    case NoiseModel::kinect:
      return "kinect";
  }
  return "unknown";
}

double kinectDepthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

double kinectDepthQuantum(double z) { return z * z / (kIrFocal * kBaseline * kSubpixel); }

namespace sim_internal
{
void senseDepth(const float* clean_depth, const float* incidence_cos, int width, int height,
                const SimulatedCameraSettings& settings, uint64_t frame_key, uint16_t* depth_mm)
{
  const double cos_dropout_start = std::cos((settings.max_incidence_deg - 6.0) * kDegToRad);
  const double cos_dropout_full = std::cos(settings.max_incidence_deg * kDegToRad);
#pragma omp for schedule(dynamic, 8)
  for (int v = 0; v < height; ++v)
  {
    for (int u = 0; u < width; ++u)
    {
      const size_t pixel = static_cast<size_t>(v) * width + u;
      double z = clean_depth[pixel];
      if (z <= 0.0)
        continue;
      if (settings.noise_model != NoiseModel::ideal)
      {
        if (grazingDropout(incidence_cos[pixel], cos_dropout_start, cos_dropout_full, frame_key, pixel))
          continue;
        // The background just beside a foreground edge is shadowed from the projector.
        if (besideDepthJump(clean_depth, width, height, u, v, z, true) &&
            uniformFromKey(pixelKey(frame_key, pixel, kEdgeShadowStream)) < 0.8)
          continue;
        z += kinectDepthSigma(z) * gaussianFromKey(pixelKey(frame_key, pixel, kDepthNoiseStream));
        const double disparity = kIrFocal * kBaseline / std::max(z, 1e-3);
        z = kIrFocal * kBaseline / (floorToInt(disparity * kSubpixel + 0.5) / kSubpixel);
      }
      if (z < settings.min_depth || z > settings.max_depth)
        continue;
      depth_mm[pixel] = static_cast<uint16_t>(std::min(z * 1000.0 + 0.5, 65535.0));
    }
  }
}
}  // namespace sim_internal
}  // namespace kinect_mapping
