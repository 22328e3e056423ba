#include "camera.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "text_files.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
const char* const kFramesIntrinsicsFile = "camera-intrinsics.txt";

// 3DMatch keeps camera-intrinsics.txt beside the sequence folders, 7-Scenes has none.
std::string findIntrinsicsFile(const std::string& dataset)
{
  for (const std::string& path : {dataset + "/" + kFramesIntrinsicsFile, dataset + "/../" + kFramesIntrinsicsFile})
    if (fileExists(path))
      return path;
  return "";
}

void readIntrinsicsMatrix(const std::string& path, Camera* camera)
{
  const std::vector<double> k = readNumbers(path);
  if (k.size() != 9)
    throw std::runtime_error(path + ": expected a 3x3 camera matrix (9 numbers), found " + std::to_string(k.size()));
  if (!(k[0] > 0.0 && k[4] > 0.0) || k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0)
    throw std::runtime_error(path + ": not a camera matrix 'fx 0 cx / 0 fy cy / 0 0 1'");
  camera->fx = k[0];
  camera->cx = k[2];
  camera->fy = k[4];
  camera->cy = k[5];
}

// 7-Scenes' intrinsics, which its images come without.
constexpr double kSevenScenesFocal = 585.0, kSevenScenesCx = 320.0, kSevenScenesCy = 240.0;
}  // namespace

Camera readCameraFile(const std::string& path, Camera camera)
{
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  std::string line;
  size_t line_number = 0;
  while (std::getline(in, line))
  {
    ++line_number;
    line = stripComment(line);
    if (line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos)
      failAt(path, line_number, "expected 'key: value'");
    auto trim = [](const std::string& text) {
      const size_t first = text.find_first_not_of(" \t\r\"'");
      const size_t last = text.find_last_not_of(" \t\r\"'");
      return first == std::string::npos ? std::string() : text.substr(first, last - first + 1);
    };
    const std::string key = trim(line.substr(0, colon));
    const std::string text = trim(line.substr(colon + 1));
    double value;
    if (!parseDouble(text, &value))
      failAt(path, line_number, "value of '" + key + "' is not a number: '" + text + "'");
    if (key == "fx")
      camera.fx = value;
    else if (key == "fy")
      camera.fy = value;
    else if (key == "cx")
      camera.cx = value;
    else if (key == "cy")
      camera.cy = value;
    else if (key == "depth_scale")
    {
      camera.depth_scale = value;
      camera.depth_scale_given = true;
    }
    else if (key == "width")
      camera.width = static_cast<int>(value);
    else if (key == "height")
      camera.height = static_cast<int>(value);
    else
      failAt(path, line_number, "unknown key '" + key + "' (expected fx, fy, cx, cy, depth_scale, width, height)");
    const bool must_be_positive = key == "fx" || key == "fy" || key == "depth_scale" || key == "width" ||
                                  key == "height";
    if (must_be_positive && value <= 0.0)
      failAt(path, line_number, "'" + key + "' must be positive");
  }
  return camera;
}

Camera cameraFor(const Options& options, const std::string& layout)
{
  Camera camera;
  bool defaults = false;
  if (layout == "frames")
  {
    camera.fx = camera.fy = kSevenScenesFocal;
    camera.cx = kSevenScenesCx;
    camera.cy = kSevenScenesCy;
    camera.depth_scale = 1000.0;
    const std::string intrinsics = findIntrinsicsFile(options.dataset);
    if (!intrinsics.empty())
      readIntrinsicsMatrix(intrinsics, &camera);
    defaults = intrinsics.empty();
  }
  if (!options.camera_file.empty())
  {
    camera = readCameraFile(options.camera_file, camera);
    defaults = false;
  }
  if (!std::isnan(options.depth_scale))
  {
    camera.depth_scale = options.depth_scale;
    camera.depth_scale_given = true;
  }
  if (!std::isnan(options.fx))
    camera.fx = options.fx;
  if (!std::isnan(options.fy))
    camera.fy = options.fy;
  if (!std::isnan(options.cx))
    camera.cx = options.cx;
  if (!std::isnan(options.cy))
    camera.cy = options.cy;
  const bool all_flags = !std::isnan(options.fx) && !std::isnan(options.fy) && !std::isnan(options.cx) &&
                         !std::isnan(options.cy);
  if (defaults && !all_flags)
    std::fprintf(stderr,
                 "tum_to_bag: no %s in %s or its parent; 7-Scenes' intrinsics where no --fx/--fy/--cx/--cy "
                 "is given: fx %g fy %g cx %g cy %g\n",
                 kFramesIntrinsicsFile, options.dataset.c_str(), camera.fx, camera.fy, camera.cx, camera.cy);
  return camera;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
