#include "dataset.h"

#include <cmath>
#include <map>
#include <regex>
#include <stdexcept>

#include <dirent.h>

#include "text_files.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
// A 4x4 camera-to-world matrix; false when it holds a non-finite value (3DMatch marks frames
// without a pose so), an error when it is not a rigid transform.
bool readPoseMatrix(const std::string& path, Isometry* pose)
{
  const std::vector<double> m = readNumbers(path);
  if (m.size() != 16)
    throw std::runtime_error(path + ": expected a 4x4 matrix (16 numbers), found " + std::to_string(m.size()));
  for (const double value : m)
    if (!std::isfinite(value))
      return false;
  Eigen::Matrix4d matrix;
  for (int row = 0; row < 4; ++row)
    for (int column = 0; column < 4; ++column)
      matrix(row, column) = m[4 * row + column];
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  if ((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() > 1e-2 || rotation.determinant() < 0.0 ||
      !matrix.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9))
    throw std::runtime_error(path + ": not a rigid transform (rotation, translation; last row 0 0 0 1)");
  // The files carry a few digits: the nearest rotation, through its quaternion.
  *pose = Isometry::Identity();
  pose->linear() = Eigen::Quaterniond(rotation).normalized().toRotationMatrix();
  pose->translation() = matrix.topRightCorner<3, 1>();
  return true;
}

const std::regex kFrameFile(R"(frame-([0-9]+)\.(color|depth|pose)\.([A-Za-z]+))");

bool isDepthExtension(const std::string& extension)
{
  return extension == "png" || extension == "tif" || extension == "tiff" || extension == "pgm";
}

bool isColorExtension(const std::string& extension)
{
  return extension == "png" || extension == "jpg" || extension == "jpeg" || extension == "tif" ||
         extension == "tiff" || extension == "ppm" || extension == "bmp";
}

// The frame files of a directory by frame number: what 7-Scenes and 3DMatch hold.
struct FrameFiles
{
  std::string color, depth, pose;
};

std::map<long, FrameFiles> listFrameFiles(const std::string& directory)
{
  DIR* dir = ::opendir(directory.c_str());
  if (!dir)
    throw std::runtime_error(directory + ": cannot open directory: " + std::strerror(errno));
  std::map<long, FrameFiles> files;
  std::string duplicate;
  while (const dirent* entry = ::readdir(dir))
  {
    const std::string name = entry->d_name;
    std::smatch match;
    if (!std::regex_match(name, match, kFrameFile))
      continue;
    const long number = std::stol(match[1]);
    const std::string kind = match[2], extension = match[3];
    FrameFiles& frame = files[number];
    std::string* slot = nullptr;
    if (kind == "color" && isColorExtension(extension))
      slot = &frame.color;
    else if (kind == "depth" && isDepthExtension(extension))
      slot = &frame.depth;
    else if (kind == "pose" && extension == "txt")
      slot = &frame.pose;
    if (!slot)
      continue;
    if (!slot->empty())
      duplicate = directory + ": two " + kind + " images of frame " + std::to_string(number) + ": " + *slot +
                  " and " + name;
    *slot = name;
  }
  ::closedir(dir);
  if (!duplicate.empty())
    throw std::runtime_error(duplicate);
  return files;
}
}  // namespace

Dataset readFramesDataset(const Options& options, double rate)
{
  const std::map<long, FrameFiles> files = listFrameFiles(options.dataset);
  Dataset dataset;
  dataset.depth_source = options.dataset;
  for (const auto& [number, frame] : files)
  {
    dataset.color_entries += !frame.color.empty();
    if (frame.depth.empty())
      continue;
    ++dataset.depth_entries;
    if (frame.color.empty())
      throw std::runtime_error(options.dataset + "/" + frame.depth + ": no color image beside it (" +
                               frame.depth.substr(0, frame.depth.find(".depth.")) + ".color.png or .color.jpg)");
    if (options.max_frames > 0 && dataset.frames.size() >= static_cast<size_t>(options.max_frames))
      continue;
    Frame pair;
    pair.depth.timestamp = pair.color.timestamp = 1.0 + number / rate;
    pair.depth.path = options.dataset + "/" + frame.depth;
    pair.color.path = options.dataset + "/" + frame.color;
    dataset.frames.push_back(pair);
    Isometry pose;
    if (!options.no_groundtruth && !frame.pose.empty() && readPoseMatrix(options.dataset + "/" + frame.pose, &pose))
      dataset.groundtruth.push_back({pair.depth.timestamp, pose});
  }
  if (dataset.frames.empty())
    throw std::runtime_error(options.dataset + ": no frame-NNNNNN.depth.png (or .tif, .pgm) file");
  return dataset;
}

std::string detectLayout(const std::string& directory)
{
  const bool tum = fileExists(directory + "/rgb.txt") || fileExists(directory + "/depth.txt");
  if (tum)
    return "tum";
  for (const auto& [number, frame] : listFrameFiles(directory))
    if (!frame.depth.empty())
      return "frames";
  throw std::runtime_error(directory + ": neither a TUM layout (rgb.txt, depth.txt) nor a frames layout "
                                       "(frame-NNNNNN.depth.png, frame-NNNNNN.color.png); see --layout");
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
