// The simulator's paths and noise models as the benchmark lists them.
#include <stdexcept>

#include "simulated.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
std::vector<RegistrationMethod> benchmarkedMethods() { return {RegistrationMethod::Icp, RegistrationMethod::FbrIcp}; }

namespace
{
constexpr SimulatedPath kPaths[] = {SimulatedPath::loop, SimulatedPath::desk_sweep, SimulatedPath::fast_rotation};
constexpr NoiseModel kNoiseModels[] = {NoiseModel::ideal, NoiseModel::basic, NoiseModel::kinect};
}  // namespace

std::vector<std::string> simulatedPathNames()
{
  std::vector<std::string> names;
  for (SimulatedPath path : kPaths) names.emplace_back(simulatedPathName(path));
  return names;
}

std::vector<std::string> noiseModelNames()
{
  std::vector<std::string> names;
  for (NoiseModel model : kNoiseModels)
    names.emplace_back(noiseModelName(model));
  return names;
}

std::vector<std::string> defaultNoiseModels() { return {quickNoiseModel()}; }

std::string quickNoiseModel() { return noiseModelName(SimulatedCameraSettings().noise_model); }

PathChoice simulatedPath(const std::string& name, const std::string& noise_model)
{
  SimulatedPath path;
  if (!parseSimulatedPath(name, &path)) throw std::invalid_argument("unknown simulated path '" + name + "'");
  const NoiseModel model = cameraWithNoise(noise_model).noise_model;
  return {name, [path, model](double t) { return simulatedCameraPose(path, t, model); }, simulatedPathDuration(path)};
}

SimulatedCameraSettings cameraWithNoise(const std::string& noise_model)
{
  SimulatedCameraSettings camera;
  if (!parseNoiseModel(noise_model, &camera.noise_model))
    throw std::invalid_argument("unknown noise model '" + noise_model + "'");
  return camera;
}
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
