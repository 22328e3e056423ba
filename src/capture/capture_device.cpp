// The backend-independent part of the capture device layer: modes, default intrinsics, the
// factory and camera_calibration files.
#include <kinect_mapping/capture_device.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include <yaml-cpp/yaml.h>

#include "capture_backends.h"

namespace kinect_mapping
{
bool parseCaptureMode(const std::string& text, CaptureMode* mode, std::string* error)
{
  int width = 0, height = 0, fps = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%dx%d@%d%c", &width, &height, &fps, &tail) != 3 || width <= 0 || height <= 0 ||
      fps <= 0)
  {
    *error = "'" + text + "' is not a mode of the form WIDTHxHEIGHT@FPS (e.g. 640x480@30, 320x240@60)";
    return false;
  }
  *mode = CaptureMode{width, height, fps};
  return true;
}

std::string toString(const CaptureMode& mode)
{
  return std::to_string(mode.width) + "x" + std::to_string(mode.height) + "@" + std::to_string(mode.fps);
}

StreamIntrinsics defaultIntrinsics(FrameKind kind, int width, int height, bool registered)
{
  // openni_camera's constants for the Kinect v1; the Xtion's differ by about 1%.
  const double focal_at_640 = (kind == FrameKind::Color || registered) ? 525.0 : 575.8157;
  StreamIntrinsics k;
  k.fx = k.fy = focal_at_640 * width / 640.0;
  k.cx = width / 2.0 - 0.5;
  k.cy = height / 2.0 - 0.5;
  return k;
}

std::unique_ptr<CaptureDevice> makeCaptureDevice(const std::string& backend, std::string* error)
{
#ifdef KINECT_MAPPING_HAVE_OPENNI2
  if (backend == "openni2") return makeOpenNI2Device();
#endif
#ifdef KINECT_MAPPING_HAVE_FREENECT
  if (backend == "libfreenect") return makeFreenectDevice();
#endif
  std::string built;
  for (const std::string& name : captureBackends()) built += (built.empty() ? "" : ", ") + name;
  if (backend == "openni2" || backend == "libfreenect")
    *error = "backend '" + backend + "' was not built in (its development package was missing at build time); built: " +
             (built.empty() ? "none" : built);
  else
    *error = "unknown backend '" + backend + "' (openni2 | libfreenect; built: " + (built.empty() ? "none" : built) + ")";
  return nullptr;
}

std::vector<std::string> captureBackends()
{
  std::vector<std::string> names;
#ifdef KINECT_MAPPING_HAVE_OPENNI2
  names.emplace_back("openni2");
#endif
#ifdef KINECT_MAPPING_HAVE_FREENECT
  names.emplace_back("libfreenect");
#endif
  return names;
}

namespace
{
template <size_t N>
bool readMatrix(const YAML::Node& node, const char* name, std::array<double, N>* out, std::string* error)
{
  const YAML::Node data = node[name] ? node[name]["data"] : YAML::Node();
  if (!data || !data.IsSequence() || data.size() != N)
  {
    *error = std::string("'") + name + "/data' must hold " + std::to_string(N) + " numbers";
    return false;
  }
  for (size_t i = 0; i < N; ++i) (*out)[i] = data[i].as<double>();
  return true;
}
}  // namespace

bool readCameraCalibration(const std::string& path, CameraCalibration* calibration, std::string* error)
{
  const std::string file = path.rfind("file://", 0) == 0 ? path.substr(7) : path;
  if (!std::ifstream(file).good())
  {
    *error = "cannot read calibration file '" + file + "'";
    return false;
  }
  try
  {
    const YAML::Node root = YAML::LoadFile(file);
    CameraCalibration c;
    if (!root["image_width"] || !root["image_height"])
    {
      *error = "'" + file + "' has no image_width / image_height (not a camera_calibration file?)";
      return false;
    }
    c.width = root["image_width"].as<int>();
    c.height = root["image_height"].as<int>();
    if (root["camera_name"]) c.camera_name = root["camera_name"].as<std::string>();
    if (root["distortion_model"]) c.distortion_model = root["distortion_model"].as<std::string>();
    if (root["distortion_coefficients"] && root["distortion_coefficients"]["data"])
      c.D = root["distortion_coefficients"]["data"].as<std::vector<double>>();
    c.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::string problem;
    if (!readMatrix(root, "camera_matrix", &c.K, &problem) ||
        (root["rectification_matrix"] && !readMatrix(root, "rectification_matrix", &c.R, &problem)))
    {
      *error = "'" + file + "': " + problem;
      return false;
    }
    if (root["projection_matrix"])
    {
      if (!readMatrix(root, "projection_matrix", &c.P, &problem))
      {
        *error = "'" + file + "': " + problem;
        return false;
      }
    }
    else
      c.P = {c.K[0], c.K[1], c.K[2], 0, c.K[3], c.K[4], c.K[5], 0, c.K[6], c.K[7], c.K[8], 0};
    if (c.width <= 0 || c.height <= 0 || !(c.K[0] > 0) || !(c.K[4] > 0))
    {
      *error = "'" + file + "': image size and focal lengths must be positive";
      return false;
    }
    *calibration = c;
    return true;
  }
  catch (const YAML::Exception& e)
  {
    *error = "'" + file + "' is not valid YAML: " + e.what();
    return false;
  }
}

bool scaleCalibration(const CameraCalibration& calibration, int width, int height, CameraCalibration* scaled)
{
  const double sx = static_cast<double>(width) / calibration.width;
  const double sy = static_cast<double>(height) / calibration.height;
  if (std::abs(sx - sy) > 1e-6) return false;
  *scaled = calibration;
  scaled->width = width;
  scaled->height = height;
  for (int i : {0, 1, 2}) scaled->K[i] *= sx;
  for (int i : {3, 4, 5}) scaled->K[i] *= sy;
  for (int i : {0, 1, 2, 3}) scaled->P[i] *= sx;
  for (int i : {4, 5, 6, 7}) scaled->P[i] *= sy;
  return true;
}
}  // namespace kinect_mapping
