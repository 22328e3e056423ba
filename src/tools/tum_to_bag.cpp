// Converts an RGB-D dataset into a rosbag with the topics of the TUM benchmark bags and
// openni2_launch, so the mapping pipeline can replay it.
//
// Layouts read:
//   tum     DIR/rgb.txt and DIR/depth.txt ("timestamp filename" lines, '#' comments, file names
//           relative to DIR), optional DIR/groundtruth.txt ("timestamp tx ty tz qx qy qz qw").
//   frames  7-Scenes / 3DMatch: DIR/frame-NNNNNN.color.{png,jpg}, frame-NNNNNN.depth.png (mm),
//           optional frame-NNNNNN.pose.txt (4x4 camera-to-world) and camera-intrinsics.txt (3x3 K,
//           in DIR or its parent); no stamps, frame N is at N / --rate.
// Images are read by OpenCV: color in any format it decodes (PNG, JPEG, TIFF, ...), depth as
// 16-bit PNG, TIFF or PGM; raw depth values 0 and 65535 mean "no reading". Stamps below 1 s
// (rosbag cannot store 0, and ROS reads time 0 as "latest") are shifted by whole seconds.
//
// Bag written (each depth image is paired with the color image closest in time, within
// --max-difference; both messages of a pair carry the depth image's stamp so that exact-time
// synchronizers pair them):
//   /camera/depth/image        sensor_msgs/Image 32FC1, metres, NaN = no reading (as TUM bags)
//     or /camera/depth/image_raw  16UC1, millimetres, 0 = no reading (--depth-encoding 16UC1)
//   /camera/rgb/image_color    sensor_msgs/Image rgb8
//   /camera/rgb/camera_info, /camera/depth/camera_info   identical: depth is registered to color;
//                              recorded 1 us before their images, so players deliver them first
//   /tf                        tf2_msgs/TFMessage, ground truth `world` -> `camera_groundtruth`
// All images use frame_id `camera_rgb_optical_frame` (z forward, x right, y down).
// Frames: the ground truth goes to its own child frame `camera_groundtruth` (same optical-frame
// convention as TUM's groundtruth.txt) rather than to `camera_rgb_optical_frame`, so a mapping node
// that publishes its estimate as world -> camera_rgb_optical_frame does not conflict with it and
// rviz can show both. The bag is written to OUT.bag.tmp and renamed to OUT.bag only on success.
// Depth scale: a wrong one converts without a complaint and maps a scene scaled by the ratio, so
// the median depth of the first frames is checked before anything is written (checkDepthScale).
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <dirent.h>
#include <sys/stat.h>

#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: tum_to_bag --dataset DIR --output OUT.bag [options]\n"
    "\n"
    "Reads an RGB-D dataset in one of two layouts (--layout; found from the files when not given):\n"
    "  tum     DIR/rgb.txt and DIR/depth.txt ('timestamp filename' per line, '#' comments,\n"
    "          timestamps increasing, names relative to DIR) and, when present,\n"
    "          DIR/groundtruth.txt (TUM trajectory)\n"
    "  frames  7-Scenes / 3DMatch: DIR/frame-NNNNNN.color.png or .color.jpg,\n"
    "          frame-NNNNNN.depth.png (16-bit millimetres, 65535 = no reading), when present\n"
    "          frame-NNNNNN.pose.txt (4x4 camera-to-world, the ground truth) and\n"
    "          camera-intrinsics.txt (3x3 K, in DIR or its parent; else --fx.. or 7-Scenes'\n"
    "          585 585 320 240); no stamps: frame N at 1 s + N / --rate\n"
    "Color in any format OpenCV reads (PNG, JPEG, TIFF, PGM/PPM, BMP), depth as 16-bit PNG, TIFF\n"
    "or PGM. Stamps below 1 s are shifted by whole seconds (said on stderr). Writes a rosbag with\n"
    "  /camera/depth/image (32FC1 m)  or  /camera/depth/image_raw (16UC1 mm, --depth-encoding 16UC1)\n"
    "  /camera/rgb/image_color (rgb8), /camera/rgb/camera_info, /camera/depth/camera_info\n"
    "  /tf: ground truth as world -> camera_groundtruth\n"
    "all images in frame camera_rgb_optical_frame (depth registered to color, as in TUM).\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Depth scale check: the median valid depth of the first 5 depth images must lie within a depth\n"
    "camera's 0.3-10 m; with the default --depth-scale (5000, or 1000 for frames; not given on the\n"
    "command line nor in --camera-file) also within 0.8-6 m when another common scale (1000, 5000,\n"
    "1) puts it there.\n"
    "Otherwise the conversion is refused, naming the scale that fits; --force converts anyway.\n"
    "\n"
    "Exit status: 0 success, 1 bad input (the message names the file and line) or a depth scale that\n"
    "does not fit the depth images, 2 bad command line, 130 interrupted. On failure no OUT.bag is\n"
    "written (an existing one is left as it was).\n";

struct Options
{
  std::string dataset;
  std::string output;
  std::string camera_file;
  std::string depth_encoding = "32FC1";
  std::string depth_topic;
  std::string groundtruth;
  bool no_groundtruth = false;
  double max_difference = 0.02;
  long max_frames = -1;
  std::string compression = "none";
  bool force = false;
  std::string layout;  // empty: found from the files
  double rate = std::numeric_limits<double>::quiet_NaN();
  // Set from the command line; NaN = not given.
  double depth_scale = std::numeric_limits<double>::quiet_NaN();
  double fx = std::numeric_limits<double>::quiet_NaN();
  double fy = std::numeric_limits<double>::quiet_NaN();
  double cx = std::numeric_limits<double>::quiet_NaN();
  double cy = std::numeric_limits<double>::quiet_NaN();
};

struct Camera
{
  double fx = 517.3, fy = 516.5, cx = 318.6, cy = 255.3;
  double depth_scale = 5000.0;
  bool depth_scale_given = false;  // on the command line or in the camera file
  int width = 0, height = 0;  // 0 = taken from the images
};

bool parseDouble(const std::string& text, double* value)
{
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && *end == '\0' && std::isfinite(*value);
}


Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(
      kUsage,
      {Flag::text("--dataset", "DIR", "dataset directory (required)", &options.dataset),
       Flag::text("--layout", "L",
                  "tum or frames (default: tum when DIR has rgb.txt or depth.txt,\n"
                  "frames when it has frame-NNNNNN.depth.* files)",
                  &options.layout),
       Flag::number("--rate", "HZ", "frames layout: frames per second of its stamps (default 30)", &options.rate),
       Flag::text("--output", "OUT.bag", "bag to write (required); written as OUT.bag.tmp, renamed on success",
                  &options.output),
       Flag::number("--depth-scale", "S",
                    "raw depth units per metre (default 5000, TUM's; 1000, millimetres,\n"
                    "for the frames layout)",
                    &options.depth_scale),
       Flag::number("--fx", "F",
                    "intrinsics (default TUM freiburg1: 517.3 516.5 318.6 255.3; frames\n"
                    "layout: camera-intrinsics.txt, else 7-Scenes' 585 585 320 240)",
                    &options.fx)
           .shownAs("--fx F --fy F --cx C --cy C"),
       Flag::number("--fy", "F", "", &options.fy), Flag::number("--cx", "C", "", &options.cx),
       Flag::number("--cy", "C", "", &options.cy),
       Flag::text("--camera-file", "FILE",
                  "intrinsics as 'key: value' lines (a YAML subset, '#' comments), keys\n"
                  "fx, fy, cx, cy, depth_scale, and optionally width, height (checked\n"
                  "against the images); flags on the command line override the file",
                  &options.camera_file),
       Flag::text("--depth-encoding", "E", "32FC1 (default) or 16UC1", &options.depth_encoding),
       Flag::text("--depth-topic", "T",
                  "depth image topic (default /camera/depth/image, or\n"
                  "/camera/depth/image_raw for 16UC1)",
                  &options.depth_topic),
       Flag::text("--groundtruth", "FILE", "ground truth trajectory (default DIR/groundtruth.txt if it exists)",
                  &options.groundtruth),
       Flag::toggle("--no-groundtruth", "do not write /tf", &options.no_groundtruth),
       Flag::number("--max-difference", "S", "largest depth/color stamp difference of a pair (default 0.02 s)",
                    &options.max_difference),
       Flag::custom("--max-frames", "N", "stop after N frames (default: all)",
                    [&](const char* value) {
                      const double frames = numberFlag("--max-frames", value);
                      if (frames < 1 || frames != std::floor(frames))
                        throw UsageError("--max-frames expects a positive integer");
                      options.max_frames = static_cast<long>(frames);
                    }),
       Flag::text("--compression", "C", "none (default), lz4 or bz2", &options.compression),
       Flag::toggle("--force", "convert even when the depth scale does not fit the depth images\n"
                    "(see 'Depth scale check' below)",
                    &options.force)},
      kEpilogue, 25)
      .parse(argc, argv);
  if (options.dataset.empty())
    throw UsageError("--dataset DIR is required");
  if (options.output.empty())
    throw UsageError("--output OUT.bag is required");
  if (options.depth_encoding != "32FC1" && options.depth_encoding != "16UC1")
    throw UsageError("--depth-encoding must be 32FC1 or 16UC1");
  if (options.compression != "none" && options.compression != "lz4" && options.compression != "bz2")
    throw UsageError("--compression must be none, lz4 or bz2");
  if (options.max_difference <= 0.0)
    throw UsageError("--max-difference must be positive");
  if (!options.layout.empty() && options.layout != "tum" && options.layout != "frames")
    throw UsageError("--layout must be tum or frames, got '" + options.layout + "'");
  if (!std::isnan(options.rate) && options.rate <= 0.0)
    throw UsageError("--rate must be positive");
  if (!std::isnan(options.depth_scale) && options.depth_scale <= 0.0)
    throw UsageError("--depth-scale must be positive");
  for (const double focal : {options.fx, options.fy})
    if (!std::isnan(focal) && focal <= 0.0)
      throw UsageError("--fx and --fy must be positive");
  if (options.depth_topic.empty())
    options.depth_topic = options.depth_encoding == "32FC1" ? "/camera/depth/image" : "/camera/depth/image_raw";
  return options;
}

[[noreturn]] void failAt(const std::string& path, size_t line, const std::string& what)
{
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

std::string stripComment(std::string line)
{
  const size_t comment = line.find('#');
  if (comment != std::string::npos)
    line.erase(comment);
  return line;
}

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

struct ListEntry
{
  double timestamp = 0.0;
  std::string path;  // resolved against the dataset directory
  std::string list_file;  // empty for a file found by its name (frames layout)
  size_t line = 0;

  std::string where() const { return list_file.empty() ? path : list_file + ":" + std::to_string(line); }
  // What goes before a message that names the file: its list line, if it has one.
  std::string prefix() const { return list_file.empty() ? "" : where() + ": "; }
  std::string failure(const std::exception& error) const { return prefix() + error.what(); }
};

std::vector<ListEntry> readFileList(const std::string& dataset, const std::string& name)
{
  const std::string list_path = dataset + "/" + name;
  std::ifstream in(list_path);
  if (!in)
    throw std::runtime_error(list_path + ": cannot open for reading: " + std::strerror(errno));
  std::vector<ListEntry> entries;
  std::string line;
  size_t line_number = 0;
  while (std::getline(in, line))
  {
    ++line_number;
    std::istringstream tokens(stripComment(line));
    std::string stamp_text, file_name, extra;
    if (!(tokens >> stamp_text))
      continue;
    if (!(tokens >> file_name))
      failAt(list_path, line_number, "expected 'timestamp filename'");
    if (tokens >> extra)
      failAt(list_path, line_number, "unexpected '" + extra + "' after the file name");
    ListEntry entry;
    if (!parseDouble(stamp_text, &entry.timestamp))
      failAt(list_path, line_number, "timestamp is not a number: '" + stamp_text + "'");
    if (!entries.empty() && entry.timestamp <= entries.back().timestamp)
      failAt(list_path, line_number,
             "timestamps out of order: " + stamp_text + " does not follow line " + std::to_string(entries.back().line));
    entry.path = file_name[0] == '/' ? file_name : dataset + "/" + file_name;
    entry.list_file = list_path;
    entry.line = line_number;
    entries.push_back(entry);
  }
  if (entries.empty())
    throw std::runtime_error(list_path + ": no entries");
  return entries;
}

// The line number of each pose that readTumTrajectory returns: it skips the lines that hold
// nothing but blanks, commas and a '#' comment, and reads every other line as one pose.
std::vector<size_t> poseLineNumbers(const std::string& path)
{
  std::ifstream in(path);
  std::vector<size_t> lines;
  std::string line;
  for (size_t line_number = 1; std::getline(in, line); ++line_number)
    if (stripComment(line).find_first_not_of(" \t\r,") != std::string::npos)
      lines.push_back(line_number);
  return lines;
}

bool fileExists(const std::string& path)
{
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

// One depth image and its color image; the pair is written at the depth image's stamp.
struct Frame
{
  ListEntry depth;
  ListEntry color;
};

struct Dataset
{
  std::vector<Frame> frames;
  size_t depth_entries = 0;
  size_t color_entries = 0;
  Trajectory groundtruth;  // on the images' clock
  std::string depth_source;  // what the depth scale check names: depth.txt or the directory
};

Dataset readTumDataset(const Options& options)
{
  const std::vector<ListEntry> rgb_list = readFileList(options.dataset, "rgb.txt");
  const std::vector<ListEntry> depth_list = readFileList(options.dataset, "depth.txt");
  std::vector<double> rgb_stamps, depth_stamps;
  for (const ListEntry& entry : rgb_list)
    rgb_stamps.push_back(entry.timestamp);
  for (const ListEntry& entry : depth_list)
    depth_stamps.push_back(entry.timestamp);
  std::vector<Match> pairs = associateTimestamps(depth_stamps, rgb_stamps, options.max_difference);
  if (pairs.empty())
    throw std::runtime_error(options.dataset + ": no depth image has a color image within " +
                             std::to_string(options.max_difference) + " s");
  if (options.max_frames > 0 && pairs.size() > static_cast<size_t>(options.max_frames))
    pairs.resize(static_cast<size_t>(options.max_frames));

  Dataset dataset;
  dataset.depth_entries = depth_list.size();
  dataset.color_entries = rgb_list.size();
  dataset.depth_source = depth_list.front().list_file;
  for (const Match& pair : pairs)
    dataset.frames.push_back({depth_list[pair.first], rgb_list[pair.second]});
  if (options.no_groundtruth)
    return dataset;
  const std::string path = options.groundtruth.empty() ? options.dataset + "/groundtruth.txt" : options.groundtruth;
  if (options.groundtruth.empty() && !fileExists(path))
    return dataset;
  dataset.groundtruth = readTumTrajectory(path);
  const std::vector<size_t> lines = poseLineNumbers(path);
  auto lineOf = [&](size_t k) { return k < lines.size() ? lines[k] : 0; };
  for (size_t k = 1; k < dataset.groundtruth.size(); ++k)
    if (dataset.groundtruth[k].timestamp <= dataset.groundtruth[k - 1].timestamp)
      failAt(path, lineOf(k),
             "timestamps out of order: " + std::to_string(dataset.groundtruth[k].timestamp) + " does not follow line " +
                 std::to_string(lineOf(k - 1)));
  return dataset;
}

// All numbers of a whitespace-separated text file (7-Scenes' pose and intrinsics files); a word
// that is not a number is an error naming the file.
std::vector<double> readNumbers(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  std::vector<double> numbers;
  std::string word;
  while (in >> word)
  {
    char* end = nullptr;
    const double value = std::strtod(word.c_str(), &end);
    if (*end != '\0')
      throw std::runtime_error(path + ": '" + word + "' is not a number");
    numbers.push_back(value);
  }
  return numbers;
}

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

// The 7-Scenes / 3DMatch layout has no stamps: frame N is at 1 s + N / rate, so frame 0 is not at
// time 0, which rosbag cannot store.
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

// tum when the directory has a TUM list, frames when it has frame files.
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

// Stamps below 1 s, 0 above all, cannot be written as they are: rosbag refuses time 0 and ROS
// reads it as "the latest". Whole seconds keep the fractions as the files have them.
void shiftEarlyStamps(Dataset* dataset)
{
  double first = std::numeric_limits<double>::infinity();
  for (const Frame& frame : dataset->frames)
    first = std::min({first, frame.depth.timestamp, frame.color.timestamp});
  if (first >= 1.0)
    return;
  const double offset = std::ceil(1.0 - first);
  for (Frame& frame : dataset->frames)
  {
    frame.depth.timestamp += offset;
    frame.color.timestamp += offset;
  }
  for (StampedPose& pose : dataset->groundtruth)
    pose.timestamp += offset;
  std::fprintf(stderr,
               "tum_to_bag: the stamps start at %.6f s, too early for a bag (time 0 cannot be stored): all stamps, "
               "ground truth too, shifted by +%.0f s\n",
               first, offset);
}

sensor_msgs::CameraInfo makeCameraInfo(const Camera& camera, int width, int height, const std_msgs::Header& header)
{
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = static_cast<uint32_t>(width);
  info.height = static_cast<uint32_t>(height);
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  info.K = {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

sensor_msgs::Image makeDepthImage(const Image16& raw, const Camera& camera, const std::string& encoding,
                                  const std_msgs::Header& header)
{
  sensor_msgs::Image image;
  image.header = header;
  image.width = static_cast<uint32_t>(raw.width);
  image.height = static_cast<uint32_t>(raw.height);
  image.encoding = encoding;
  image.is_bigendian = 0;
  const size_t pixels = raw.data.size();
  if (encoding == "32FC1")
  {
    image.step = image.width * sizeof(float);
    image.data.resize(pixels * sizeof(float));
    float* out = reinterpret_cast<float*>(image.data.data());
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i = 0; i < pixels; ++i)
      out[i] = (raw.data[i] == 0 || raw.data[i] == 65535) ? nan : static_cast<float>(raw.data[i] / camera.depth_scale);
  }
  else
  {
    image.step = image.width * sizeof(uint16_t);
    image.data.resize(pixels * sizeof(uint16_t));
    uint16_t* out = reinterpret_cast<uint16_t*>(image.data.data());
    const double to_mm = 1000.0 / camera.depth_scale;
    for (size_t i = 0; i < pixels; ++i)
    {
      if (raw.data[i] == 0 || raw.data[i] == 65535)
      {
        out[i] = 0;
        continue;
      }
      const double mm = std::round(raw.data[i] * to_mm);
      // Depth beyond 65.5 m cannot be stored in millimetres; such a reading is no reading.
      out[i] = mm >= 65535.0 ? 0 : static_cast<uint16_t>(std::max(mm, 1.0));
    }
  }
  return image;
}

sensor_msgs::Image makeColorImage(const Image8& rgb, const std_msgs::Header& header)
{
  sensor_msgs::Image image;
  image.header = header;
  image.width = static_cast<uint32_t>(rgb.width);
  image.height = static_cast<uint32_t>(rgb.height);
  image.encoding = "rgb8";
  image.is_bigendian = 0;
  image.step = image.width * 3;
  image.data = rgb.data;
  return image;
}

geometry_msgs::TransformStamped makeTransform(const StampedPose& pose, const std::string& parent,
                                              const std::string& child)
{
  geometry_msgs::TransformStamped transform;
  transform.header.stamp = ros::Time(pose.timestamp);
  transform.header.frame_id = parent;
  transform.child_frame_id = child;
  const Eigen::Vector3d t = pose.pose.translation();
  const Eigen::Quaterniond q(pose.pose.rotation());
  transform.transform.translation.x = t.x();
  transform.transform.translation.y = t.y();
  transform.transform.translation.z = t.z();
  transform.transform.rotation.x = q.x();
  transform.transform.rotation.y = q.y();
  transform.transform.rotation.z = q.z();
  transform.transform.rotation.w = q.w();
  return transform;
}

Image16 readDepthEntry(const ListEntry& entry)
{
  try
  {
    return readDepthImage(entry.path);
  }
  catch (const std::exception& error)
  {
    throw std::runtime_error(entry.failure(error));
  }
}

Image8 readColorEntry(const ListEntry& entry)
{
  try
  {
    return readColorImage(entry.path, 3);
  }
  catch (const std::exception& error)
  {
    throw std::runtime_error(entry.failure(error));
  }
}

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

// A wrong depth scale scales the whole scene: millimetres read as TUM's unit give a room a fifth
// of its size, the odometry tracks it and the trajectory is as far off. The median of the first
// frames tells the likely units before anything is written: a median a depth camera cannot
// measure is refused whatever the scale, and an unusual one when the scale is only the default
// and another common scale puts the median where a room's is.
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

volatile std::sig_atomic_t g_interrupted = 0;

struct Interrupted : std::runtime_error
{
  Interrupted() : std::runtime_error("interrupted") {}
};

// Ctrl-C stops between frames so that the temporary bag is removed; a second one kills at once.
void installInterruptHandler()
{
  struct sigaction action;
  std::memset(&action, 0, sizeof(action));
  action.sa_handler = [](int) { g_interrupted = 1; };
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

struct Summary
{
  size_t frames = 0;
  size_t depth_entries = 0;
  size_t rgb_entries = 0;
  size_t groundtruth_poses = 0;
  int width = 0;
  int height = 0;
};

// 7-Scenes' intrinsics, which its images come without.
constexpr double kSevenScenesFocal = 585.0, kSevenScenesCx = 320.0, kSevenScenesCy = 240.0;

// Intrinsics and depth scale: the layout's defaults, then camera-intrinsics.txt (frames), then
// --camera-file, then the flags.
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

Summary convert(const Options& options, const std::string& layout, const std::string& bag_path)
{
  const Camera camera = cameraFor(options, layout);
  Dataset dataset = layout == "frames" ? readFramesDataset(options, std::isnan(options.rate) ? 30.0 : options.rate)
                                       : readTumDataset(options);
  shiftEarlyStamps(&dataset);

  if (!options.force)
    checkDepthScale(dataset, camera);

  const Trajectory& groundtruth = dataset.groundtruth;
  // Ground truth only around the frames: replaying the bag should not start seconds early.
  const double first_stamp = std::max(dataset.frames.front().depth.timestamp - 1.0, 1e-3);
  const double last_stamp = dataset.frames.back().depth.timestamp + 1.0;

  rosbag::Bag bag;
  try
  {
    bag.open(bag_path, rosbag::bagmode::Write);
  }
  catch (const rosbag::BagException&)
  {
    throw std::runtime_error(bag_path + ": cannot open for writing: " + std::strerror(errno));
  }
  if (options.compression == "lz4")
    bag.setCompression(rosbag::compression::LZ4);
  else if (options.compression == "bz2")
    bag.setCompression(rosbag::compression::BZ2);

  Summary summary;
  summary.depth_entries = dataset.depth_entries;
  summary.rgb_entries = dataset.color_entries;
  const std::string frame_id = "camera_rgb_optical_frame";
  size_t next_pose = 0;
  auto writeGroundTruthUntil = [&](double stamp) {
    for (; next_pose < groundtruth.size() && groundtruth[next_pose].timestamp <= stamp; ++next_pose)
    {
      const StampedPose& pose = groundtruth[next_pose];
      if (pose.timestamp < first_stamp || pose.timestamp > last_stamp)
        continue;
      tf2_msgs::TFMessage message;
      message.transforms.push_back(makeTransform(pose, "world", "camera_groundtruth"));
      bag.write("/tf", ros::Time(pose.timestamp), message);
      ++summary.groundtruth_poses;
    }
  };

  for (const Frame& frame : dataset.frames)
  {
    if (g_interrupted)
      throw Interrupted();
    const ListEntry& depth_entry = frame.depth;
    const ListEntry& rgb_entry = frame.color;
    const Image16 depth = readDepthEntry(depth_entry);
    const Image8 rgb = readColorEntry(rgb_entry);
    if (depth.width != rgb.width || depth.height != rgb.height)
      throw std::runtime_error(depth_entry.prefix() + "depth " + depth_entry.path + " is " +
                               std::to_string(depth.width) + "x" + std::to_string(depth.height) + " but color " +
                               rgb_entry.path + (rgb_entry.list_file.empty() ? "" : " (" + rgb_entry.where() + ")") +
                               " is " + std::to_string(rgb.width) + "x" + std::to_string(rgb.height));
    if (summary.frames == 0)
    {
      summary.width = depth.width;
      summary.height = depth.height;
      if ((camera.width > 0 && camera.width != depth.width) || (camera.height > 0 && camera.height != depth.height))
        throw std::runtime_error(options.camera_file + ": camera is " + std::to_string(camera.width) + "x" +
                                 std::to_string(camera.height) + " but " + depth_entry.path + " is " +
                                 std::to_string(depth.width) + "x" + std::to_string(depth.height));
    }
    else if (depth.width != summary.width || depth.height != summary.height)
      throw std::runtime_error(depth_entry.prefix() + depth_entry.path + " is " + std::to_string(depth.width) +
                               "x" + std::to_string(depth.height) + ", earlier frames are " +
                               std::to_string(summary.width) + "x" + std::to_string(summary.height));

    const ros::Time stamp(depth_entry.timestamp);
    writeGroundTruthUntil(depth_entry.timestamp);
    std_msgs::Header header;
    header.stamp = stamp;
    header.frame_id = frame_id;
    header.seq = static_cast<uint32_t>(summary.frames);
    const sensor_msgs::CameraInfo info = makeCameraInfo(camera, depth.width, depth.height, header);
    // A depth image that arrives before any camera_info cannot be used (DepthToCloud drops it), so
    // each camera_info is recorded 1 us before its image (same header stamp) and played first.
    const ros::Time info_time = stamp.toNSec() > 1000 ? stamp - ros::Duration(0, 1000) : stamp;
    bag.write("/camera/depth/camera_info", info_time, info);
    bag.write("/camera/rgb/camera_info", info_time, info);
    bag.write(options.depth_topic, stamp, makeDepthImage(depth, camera, options.depth_encoding, header));
    bag.write("/camera/rgb/image_color", stamp, makeColorImage(rgb, header));
    ++summary.frames;
  }
  writeGroundTruthUntil(last_stamp);
  bag.close();
  return summary;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("tum_to_bag", argc, argv, parseOptions, &options)) return 2;
  std::string layout = options.layout;
  try
  {
    if (layout.empty())
      layout = detectLayout(options.dataset);
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "tum_to_bag: %s\n", error.what());
    return 1;
  }
  const char* misplaced = nullptr;
  if (layout == "tum" && !std::isnan(options.rate))
    misplaced = "--rate applies to the frames layout: TUM lists carry their stamps";
  if (layout == "frames" && !options.groundtruth.empty())
    misplaced = "--groundtruth applies to the tum layout: the frames layout's ground truth is its frame-NNNNNN.pose.txt";
  if (misplaced)
  {
    std::fprintf(stderr, "tum_to_bag: %s (see --help)\n", misplaced);
    return 2;
  }
  const std::string temporary = options.output + ".tmp";
  installInterruptHandler();
  try
  {
    const Summary summary = convert(options, layout, temporary);
    if (std::rename(temporary.c_str(), options.output.c_str()) != 0)
      throw std::runtime_error(options.output + ": cannot rename " + temporary + ": " + std::strerror(errno));
    std::printf("%s: %zu frames %dx%d (of %zu depth, %zu color images), %zu ground-truth poses, depth %s on %s\n",
                options.output.c_str(), summary.frames, summary.width, summary.height, summary.depth_entries,
                summary.rgb_entries, summary.groundtruth_poses, options.depth_encoding.c_str(),
                options.depth_topic.c_str());
  }
  catch (const Interrupted&)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "tum_to_bag: interrupted: %s not written\n", options.output.c_str());
    return 130;
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "tum_to_bag: %s\n", error.what());
    return 1;
  }
  return 0;
}
