// Draws a top view of a map cloud into a PNG: every point seen from above, colored by height, the
// highest drawn last. Drawn and written with OpenCV.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <kinect_mapping/map_io.h>
#include <kinect_mapping/types.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: render_map --map MAP.pcd --output MAP.png [--up AXIS] [--size PIXELS]\n"
    "\n"
    "Draws a top view of a map cloud into a PNG: every point seen from above, colored by height,\n"
    "the highest drawn last. The output's extension names its format (.png; .jpg, .tif, .bmp too).\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Exit status: 0 success, 1 unreadable or empty map or an image that cannot be written, 2 bad\n"
    "command line.\n";

struct Options
{
  std::string map_path;
  std::string output_path;
  std::string up = "z";
  int size = 1000;
  size_t up_axis = 2;  // of "xyz"
  bool negative = false;
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(kUsage,
              {Flag::text("--map", "MAP.pcd", "the map cloud, .pcd or .ply as ~save_map writes it (required)", &options.map_path),
               Flag::text("--output", "MAP.png", "the image to write (required)", &options.output_path),
               Flag::text("--up", "AXIS",
                          "the map's up direction: x, y, z, -x, -y or -z (default z: REP-105\n"
                          "`map`, as map_bag and ~save_map write maps; -y for a cloud in a\n"
                          "level camera's optical frame)",
                          &options.up),
               Flag::integer("--size", "PIXELS", "longer side of the image (default 1000)", &options.size, 16)},
              kEpilogue, 20)
      .parse(argc, argv);
  if (options.map_path.empty()) throw UsageError("--map MAP.pcd is required");
  if (options.output_path.empty()) throw UsageError("--output MAP.png is required");
  const std::string axes = "xyz";
  options.negative = !options.up.empty() && options.up[0] == '-';
  const std::string axis = options.up.substr(options.negative ? 1 : 0);
  options.up_axis = axis.size() == 1 ? axes.find(axis) : std::string::npos;
  if (options.up_axis == std::string::npos)
    throw UsageError("--up must be x, y, z, -x, -y or -z, got '" + options.up + "'");
  return options;
}

// Height ramp from blue (low) through green to red (high), in OpenCV's BGR order.
cv::Vec3b heightColor(float t)
{
  t = std::min(1.0f, std::max(0.0f, t));
  const auto channel = [](float v) { return static_cast<uint8_t>(255.0f * std::min(1.0f, std::max(0.0f, v))); };
  return cv::Vec3b(channel(1.5f - 2.0f * t), channel(1.5f - std::abs(2.0f * t - 1.0f) * 1.5f), channel(2.0f * t - 0.5f));
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("render_map", argc, argv, parseOptions, &options)) return 2;
  const std::string& map_path = options.map_path;
  const std::string& output_path = options.output_path;
  const size_t up_axis = options.up_axis;
  const bool negative = options.negative;
  const int size = options.size;

  Cloud map;
  std::string error;
  if (!loadCloud(map_path, &map, &error) || map.empty())
  {
    std::fprintf(stderr, "render_map: cannot read a non-empty cloud from %s%s\n", map_path.c_str(),
                 error.empty() ? "" : (": " + error).c_str());
    return 1;
  }
  // The two ground axes, in the order that keeps the view right-handed from above.
  const int a = negative ? (up_axis + 2) % 3 : (up_axis + 1) % 3;
  const int b = negative ? (up_axis + 1) % 3 : (up_axis + 2) % 3;
  struct Projected
  {
    float u, v, height;
  };
  std::vector<Projected> points;
  points.reserve(map.size());
  for (const auto& p : map.points)
  {
    const Eigen::Vector3f q = p.getVector3fMap();
    if (!q.allFinite()) continue;
    points.push_back({q[a], q[b], negative ? -q[up_axis] : q[up_axis]});
  }
  if (points.empty())
  {
    std::fprintf(stderr, "render_map: %s has no finite point\n", map_path.c_str());
    return 1;
  }
  const auto bounds = [&points](auto field) {
    auto [lo, hi] = std::minmax_element(points.begin(), points.end(),
                                        [field](const Projected& x, const Projected& y) { return field(x) < field(y); });
    return std::make_pair(field(*lo), field(*hi));
  };
  const auto [u_min, u_max] = bounds([](const Projected& p) { return p.u; });
  const auto [v_min, v_max] = bounds([](const Projected& p) { return p.v; });
  const auto [h_min, h_max] = bounds([](const Projected& p) { return p.height; });
  const float extent = std::max({u_max - u_min, v_max - v_min, 1e-3f});
  const float scale = (size - 20) / extent;
  const int width = static_cast<int>((u_max - u_min) * scale) + 20;
  const int height = static_cast<int>((v_max - v_min) * scale) + 20;

  std::sort(points.begin(), points.end(), [](const Projected& x, const Projected& y) { return x.height < y.height; });
  if (!cv::haveImageWriter(output_path))
  {
    std::fprintf(stderr, "render_map: %s: no image format has this extension (use .png, .jpg, .tif or .bmp)\n",
                 output_path.c_str());
    return 1;
  }
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(20, 20, 20));
  for (const auto& p : points)
  {
    const int x = 10 + static_cast<int>((p.u - u_min) * scale);
    const int y = height - 10 - static_cast<int>((p.v - v_min) * scale);
    if (x >= 0 && y >= 0 && x < width && y < height)
      image.at<cv::Vec3b>(y, x) = heightColor((p.height - h_min) / std::max(1e-3f, h_max - h_min));
  }
  cv::putText(image, std::to_string(points.size()) + " points, " + std::to_string(extent).substr(0, 4) + " m across",
              cv::Point(12, 28), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  // Encoded here and written by hand, so that a failed write says why.
  std::vector<uint8_t> bytes;
  std::string why;
  try
  {
    if (!cv::imencode(output_path.substr(output_path.find_last_of('.')), image, bytes)) why = "cannot encode the image";
  }
  catch (const cv::Exception& exception)
  {
    why = exception.msg;
  }
  if (why.empty())
  {
    std::ofstream out(output_path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) why = std::string("cannot write: ") + std::strerror(errno);
  }
  if (!why.empty())
  {
    std::fprintf(stderr, "render_map: %s: %s\n", output_path.c_str(), why.c_str());
    return 1;
  }
  std::printf("render_map: wrote %s (%dx%d, %zu points)\n", output_path.c_str(), width, height, points.size());
  return 0;
}
