#include <kinect_mapping/mesh.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>

#include <kinect_mapping/normals.h>

namespace kinect_mapping
{
namespace
{
double millisecondsSince(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

double radians(double degrees)
{
  return degrees * M_PI / 180.0;
}
}  // namespace

std::vector<std::string> validate(const MeshSettings& settings)
{
  std::vector<std::string> problems;
  if (!(settings.radius > 0.0) || !std::isfinite(settings.radius))
    problems.push_back("radius must be positive, got " + std::to_string(settings.radius));
  if (!(settings.mu > 0.0) || !std::isfinite(settings.mu))
    problems.push_back("mu must be positive, got " + std::to_string(settings.mu));
  if (settings.max_neighbours < 3)
    problems.push_back("max_neighbours must be at least 3, got " + std::to_string(settings.max_neighbours));
  if (!(settings.max_surface_angle_deg > 0.0 && settings.max_surface_angle_deg <= 180.0))
    problems.push_back("max_surface_angle_deg must be in (0, 180], got " +
                       std::to_string(settings.max_surface_angle_deg));
  if (!(settings.min_angle_deg >= 0.0 && settings.min_angle_deg < 60.0))
    problems.push_back("min_angle_deg must be in [0, 60), got " + std::to_string(settings.min_angle_deg));
  if (!(settings.max_angle_deg > 60.0 && settings.max_angle_deg < 180.0))
    problems.push_back("max_angle_deg must be in (60, 180), got " + std::to_string(settings.max_angle_deg));
  if (!(settings.normal_radius >= 0.0) || !std::isfinite(settings.normal_radius))
    problems.push_back("normal_radius must not be negative, got " + std::to_string(settings.normal_radius));
  return problems;
}

MeshResult meshCloud(const Cloud& cloud, const MeshSettings& settings)
{
  MeshResult result;
  result.input_points = cloud.size();
  const std::vector<std::string> problems = validate(settings);
  if (!problems.empty())
  {
    result.error = problems.front();
    return result;
  }
  Cloud finite;
  finite.reserve(cloud.size());
  for (const Point& point : cloud.points)
    if (point.getVector3fMap().allFinite())
      finite.push_back(point);
  if (finite.empty())
  {
    result.error = "the cloud has no point to mesh";
    return result;
  }

  auto start = std::chrono::steady_clock::now();
  NormalSettings normal_settings;
  normal_settings.radius = settings.normal_radius > 0.0 ? settings.normal_radius : 0.5 * settings.radius;
  normal_settings.num_threads = settings.num_threads;
  // A map has no single viewpoint; GP3 checks no normal orientation by default, so any will do.
  const CloudNormal::Ptr with_normals = computeNormals(finite, normal_settings);
  result.normals_ms = millisecondsSince(start);
  result.points_with_normals = with_normals->size();
  if (with_normals->size() < 3)
  {
    result.error = "no surface in the cloud: " + std::to_string(with_normals->size()) + " of " +
                   std::to_string(finite.size()) + " points have enough neighbours within " +
                   std::to_string(normal_settings.radius) + " m for a normal";
    return result;
  }

  start = std::chrono::steady_clock::now();
  pcl::GreedyProjectionTriangulation<PointNormal> triangulation;
  triangulation.setSearchRadius(settings.radius);
  triangulation.setMu(settings.mu);
  triangulation.setMaximumNearestNeighbors(settings.max_neighbours);
  triangulation.setMaximumSurfaceAngle(radians(settings.max_surface_angle_deg));
  triangulation.setMinimumAngle(radians(settings.min_angle_deg));
  triangulation.setMaximumAngle(radians(settings.max_angle_deg));
  triangulation.setNormalConsistency(false);
  const pcl::search::KdTree<PointNormal>::Ptr tree(new pcl::search::KdTree<PointNormal>);
  tree->setInputCloud(with_normals);
  triangulation.setInputCloud(with_normals);
  triangulation.setSearchMethod(tree);
  std::vector<pcl::Vertices> polygons;
  triangulation.reconstruct(polygons);
  result.triangulation_ms = millisecondsSince(start);

  // Only the vertices some triangle uses, renumbered in the cloud's order.
  constexpr uint32_t kUnused = UINT32_MAX;
  std::vector<uint32_t> index(with_normals->size(), kUnused);
  Mesh& mesh = result.mesh;
  mesh.triangles.reserve(polygons.size());
  for (const pcl::Vertices& polygon : polygons)
  {
    if (polygon.vertices.size() != 3)
      continue;
    std::array<uint32_t, 3> triangle;
    for (size_t corner = 0; corner < 3; ++corner)
    {
      uint32_t& vertex = index[polygon.vertices[corner]];
      if (vertex == kUnused)
      {
        const PointNormal& point = (*with_normals)[polygon.vertices[corner]];
        vertex = static_cast<uint32_t>(mesh.vertices.size());
        mesh.vertices.emplace_back(point.getVector3fMap());
        mesh.colors.push_back({point.r, point.g, point.b});
      }
      triangle[corner] = vertex;
    }
    mesh.triangles.push_back(triangle);
  }
  if (mesh.triangles.empty())
  {
    result.error = "no triangle: no points lie within " + std::to_string(settings.radius) +
                   " m of each other on a surface (raise the radius)";
    return result;
  }
  result.success = true;
  return result;
}

bool saveMeshPly(const Mesh& mesh, const std::string& path, std::string* error)
{
  const std::string temporary = path + ".tmp";
  const auto fail = [&](const std::string& why) {
    std::remove(temporary.c_str());
    if (error)
      *error = why;
    return false;
  };
  std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
  if (!out)
    return fail("cannot write " + temporary + ": " + std::strerror(errno));
  out << "ply\nformat binary_little_endian 1.0\ncomment kinect_mapping map_to_mesh\n"
      << "element vertex " << mesh.vertices.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      << "element face " << mesh.triangles.size() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
  // The PLY body is little-endian, as every machine this runs on is.
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
  {
    out.write(reinterpret_cast<const char*>(mesh.vertices[i].data()), 3 * sizeof(float));
    const std::array<uint8_t, 3> color = i < mesh.colors.size() ? mesh.colors[i] : std::array<uint8_t, 3>{255, 255, 255};
    out.write(reinterpret_cast<const char*>(color.data()), 3);
  }
  for (const std::array<uint32_t, 3>& triangle : mesh.triangles)
  {
    const uint8_t corners = 3;
    out.write(reinterpret_cast<const char*>(&corners), 1);
    const int32_t indices[3] = {static_cast<int32_t>(triangle[0]), static_cast<int32_t>(triangle[1]),
                                static_cast<int32_t>(triangle[2])};
    out.write(reinterpret_cast<const char*>(indices), sizeof(indices));
  }
  out.close();
  if (!out)
    return fail("write failed: " + temporary + ": " + std::strerror(errno));
  if (std::rename(temporary.c_str(), path.c_str()) != 0)
    return fail("cannot rename " + temporary + " to " + path + ": " + std::strerror(errno));
  return true;
}
}  // namespace kinect_mapping
