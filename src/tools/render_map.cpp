// Draws a top view of a map cloud into a PNG: every point seen from above, colored by height, the
// highest drawn last.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <pcl/io/pcd_io.h>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/types.h>

using namespace kinect_mapping;

namespace
{
void usage()
{
  std::fprintf(stderr,
               "usage: render_map --map MAP.pcd --output MAP.png [--up AXIS] [--size PIXELS]\n"
               "  --up AXIS     the map's up direction: x, y, z, -x, -y or -z (default -y: the\n"
               "                optical frame of a level camera, as map_bag's maps are)\n"
               "  --size PIXELS longer side of the image (default 1000)\n");
}

// Height ramp from blue (low) through green to red (high).
Rgb heightColor(float t)
{
  t = std::min(1.0f, std::max(0.0f, t));
  const auto channel = [](float v) { return static_cast<uint8_t>(255.0f * std::min(1.0f, std::max(0.0f, v))); };
  return Rgb{channel(2.0f * t - 0.5f), channel(1.5f - std::abs(2.0f * t - 1.0f) * 1.5f), channel(1.5f - 2.0f * t)};
}
}  // namespace

int main(int argc, char** argv)
{
  std::string map_path, output_path, up = "-y";
  int size = 1000;
  for (int i = 1; i < argc; ++i)
  {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--map" && has_value) map_path = argv[++i];
    else if (arg == "--output" && has_value) output_path = argv[++i];
    else if (arg == "--up" && has_value) up = argv[++i];
    else if (arg == "--size" && has_value) size = std::atoi(argv[++i]);
    else
    {
      usage();
      return arg == "--help" || arg == "-h" ? 0 : 2;
    }
  }
  const std::string axes = "xyz";
  const bool negative = !up.empty() && up[0] == '-';
  const size_t up_axis = axes.find(up.substr(negative ? 1 : 0));
  if (map_path.empty() || output_path.empty() || up_axis == std::string::npos || up.size() > 2 || size < 16)
  {
    usage();
    return 2;
  }

  Cloud map;
  if (pcl::io::loadPCDFile(map_path, map) != 0 || map.empty())
  {
    std::fprintf(stderr, "render_map: cannot read a non-empty cloud from %s\n", map_path.c_str());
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
  Canvas canvas(width, height, Rgb{20, 20, 20});
  for (const auto& p : points)
    canvas.point(10 + static_cast<int>((p.u - u_min) * scale), height - 10 - static_cast<int>((p.v - v_min) * scale),
                 heightColor((p.height - h_min) / std::max(1e-3f, h_max - h_min)));
  canvas.text(12, 12, std::to_string(points.size()) + " points, " + std::to_string(extent).substr(0, 4) + " m across",
              Rgb{255, 255, 255}, 2);
  canvas.writePng(output_path);
  std::printf("render_map: wrote %s (%dx%d, %zu points)\n", output_path.c_str(), width, height, points.size());
  return 0;
}
