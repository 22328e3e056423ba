// Meshing maps: known shapes sampled as a map is (a plane, a box's surface) must give triangles on
// the surface that cover it, with the points' colors; bad input must give a reason, not a crash.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include <kinect_mapping/mesh.h>

namespace kinect_mapping
{
namespace
{
Point makePoint(const Eigen::Vector3f& p, uint8_t r, uint8_t g, uint8_t b)
{
  Point point;
  point.getVector3fMap() = p;
  point.r = r;
  point.g = g;
  point.b = b;
  return point;
}

// A `size` x `size` m square in the plane through `origin` spanned by `u` and `v`, a point every
// `spacing` m jittered by a tenth of it (a voxel map's points are voxel means, not a lattice).
void addSquare(const Eigen::Vector3f& origin, const Eigen::Vector3f& u, const Eigen::Vector3f& v, float size_u,
               float size_v, float spacing, Cloud* cloud)
{
  unsigned seed = 7;
  const auto jitter = [&seed, spacing] {
    seed = seed * 1103515245u + 12345u;
    return spacing * 0.1f * (static_cast<float>((seed >> 16) & 0x7fff) / 32767.0f - 0.5f);
  };
  for (float a = 0.5f * spacing; a < size_u; a += spacing)
    for (float b = 0.5f * spacing; b < size_v; b += spacing)
    {
      const Eigen::Vector3f p = origin + (a + jitter()) * u + (b + jitter()) * v;
      cloud->push_back(makePoint(p, static_cast<uint8_t>(255 * a / size_u), static_cast<uint8_t>(255 * b / size_v), 40));
    }
}

double triangleArea(const Mesh& mesh, const std::array<uint32_t, 3>& t)
{
  const Eigen::Vector3f& a = mesh.vertices[t[0]];
  return 0.5 * (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a).norm();
}

double longestEdge(const Mesh& mesh, const std::array<uint32_t, 3>& t)
{
  double longest = 0.0;
  for (int i = 0; i < 3; ++i)
    longest = std::max(longest, static_cast<double>((mesh.vertices[t[i]] - mesh.vertices[t[(i + 1) % 3]]).norm()));
  return longest;
}

// Distance from `p` to the surface of the axis-aligned box [-half, half].
float boxSurfaceDistance(const Eigen::Vector3f& p, const Eigen::Vector3f& half)
{
  const Eigen::Vector3f q = p.cwiseAbs() - half;
  const float outside = q.cwiseMax(0.0f).norm();
  const float inside = std::min(q.maxCoeff(), 0.0f);
  return std::abs(outside + inside);
}

TEST(Mesh, TiltedPlaneIsCoveredByTrianglesOnIt)
{
  // 1 m x 0.8 m at 1 cm, tilted 30 deg about x: a map's floor or wall seen from a camera.
  const Eigen::Vector3f u = Eigen::Vector3f::UnitX();
  const Eigen::Vector3f v(0.0f, std::cos(0.5236f), std::sin(0.5236f));
  const Eigen::Vector3f normal = u.cross(v);
  const Eigen::Vector3f origin(0.2f, -0.3f, 1.5f);
  Cloud cloud;
  addSquare(origin, u, v, 1.0f, 0.8f, 0.01f, &cloud);

  const MeshSettings settings;
  const MeshResult result = meshCloud(cloud, settings);
  ASSERT_TRUE(result.success) << result.error;
  const Mesh& mesh = result.mesh;
  ASSERT_GT(mesh.triangles.size(), 0u);
  ASSERT_EQ(mesh.colors.size(), mesh.vertices.size());
  EXPECT_EQ(result.input_points, cloud.size());
  // Nearly every point becomes a vertex (the border keeps a few out).
  EXPECT_GT(mesh.vertices.size(), 0.95 * cloud.size());
  double area = 0.0, worst_offset = 0.0, worst_edge = 0.0;
  for (const Eigen::Vector3f& vertex : mesh.vertices)
    worst_offset = std::max(worst_offset, static_cast<double>(std::abs((vertex - origin).dot(normal))));
  for (const auto& triangle : mesh.triangles)
  {
    for (const uint32_t index : triangle) ASSERT_LT(index, mesh.vertices.size());
    area += triangleArea(mesh, triangle);
    worst_edge = std::max(worst_edge, longestEdge(mesh, triangle));
  }
  std::printf("plane: %zu points, %zu triangles, %zu vertices, area %.3f m^2; normals %.1f ms, triangulation %.1f ms\n",
              cloud.size(), mesh.triangles.size(), mesh.vertices.size(), area, result.normals_ms,
              result.triangulation_ms);
  EXPECT_LT(worst_offset, 1e-4);
  EXPECT_LE(worst_edge, settings.radius + 1e-6);
  // The square's 0.8 m^2, less the half spacing its border points lie inside of it.
  EXPECT_NEAR(area, 0.99 * 0.79, 0.04);
  // A vertex keeps its point's color: the red channel grows along u.
  size_t red_mismatches = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
  {
    const float a = (mesh.vertices[i] - origin).dot(u);
    red_mismatches += std::abs(mesh.colors[i][0] - 255.0f * a) > 4.0f;
  }
  EXPECT_EQ(red_mismatches, 0u);
}

TEST(Mesh, BoxSurfaceStaysOnTheBox)
{
  // A 1.0 x 0.6 x 0.4 m box's six faces at 1 cm, as a map of a crate.
  const Eigen::Vector3f half(0.5f, 0.3f, 0.2f);
  Cloud cloud;
  for (int axis = 0; axis < 3; ++axis)
    for (const float side : {-1.0f, 1.0f})
    {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      Eigen::Vector3f origin = -half;
      origin[axis] = side * half[axis];
      addSquare(origin, Eigen::Vector3f::Unit(a), Eigen::Vector3f::Unit(b), 2 * half[a], 2 * half[b], 0.01f, &cloud);
    }
  const MeshResult result = meshCloud(cloud, MeshSettings());
  ASSERT_TRUE(result.success) << result.error;
  const Mesh& mesh = result.mesh;
  double area = 0.0, worst_vertex = 0.0, worst_centroid = 0.0;
  for (const Eigen::Vector3f& vertex : mesh.vertices)
    worst_vertex = std::max(worst_vertex, static_cast<double>(boxSurfaceDistance(vertex, half)));
  for (const auto& triangle : mesh.triangles)
  {
    area += triangleArea(mesh, triangle);
    const Eigen::Vector3f centroid =
        (mesh.vertices[triangle[0]] + mesh.vertices[triangle[1]] + mesh.vertices[triangle[2]]) / 3.0f;
    worst_centroid = std::max(worst_centroid, static_cast<double>(boxSurfaceDistance(centroid, half)));
  }
  const double surface = 2.0 * (1.0 * 0.6 + 1.0 * 0.4 + 0.6 * 0.4);
  std::printf("box: %zu points, %zu triangles, area %.3f of %.3f m^2, vertices within %.4f m, centroids %.4f m\n",
              cloud.size(), mesh.triangles.size(), area, surface, worst_vertex, worst_centroid);
  EXPECT_LT(worst_vertex, 2e-3);
  // Triangles across an edge of the box cut its corner by less than a spacing or two.
  EXPECT_LT(worst_centroid, 0.02);
  EXPECT_GT(area, 0.9 * surface);
  EXPECT_LT(area, 1.02 * surface);
}

TEST(Mesh, EmptyAndSparseCloudsAndBadSettingsSayWhy)
{
  Cloud empty;
  MeshResult result = meshCloud(empty, MeshSettings());
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("no point"), std::string::npos) << result.error;
  EXPECT_TRUE(result.mesh.triangles.empty());

  Cloud nan_only;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  nan_only.push_back(makePoint(Eigen::Vector3f(nan, nan, nan), 0, 0, 0));
  result = meshCloud(nan_only, MeshSettings());
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("no point"), std::string::npos) << result.error;

  // Points 0.5 m apart: no neighbourhood gives a plane.
  Cloud sparse;
  for (int i = 0; i < 10; ++i) sparse.push_back(makePoint(Eigen::Vector3f(0.5f * i, 0.0f, 1.0f), 0, 0, 0));
  result = meshCloud(sparse, MeshSettings());
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("no surface"), std::string::npos) << result.error;

  MeshSettings bad;
  bad.radius = 0.0;
  EXPECT_FALSE(validate(bad).empty());
  Cloud plane;
  addSquare(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(), 0.2f, 0.2f, 0.01f, &plane);
  result = meshCloud(plane, bad);
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.error.find("radius"), std::string::npos) << result.error;
  EXPECT_TRUE(validate(MeshSettings()).empty());
}

TEST(Mesh, WritesBinaryPly)
{
  Mesh mesh;
  mesh.vertices = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, 1, 0)};
  mesh.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
  mesh.triangles = {{0, 1, 2}};
  char pattern[] = "/tmp/test_mesh.XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  const std::string path = std::string(pattern) + "/mesh.ply";
  std::string error;
  ASSERT_TRUE(saveMeshPly(mesh, path, &error)) << error;
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string end = "end_header\n";
  const size_t body = text.find(end);
  ASSERT_NE(body, std::string::npos);
  const std::string header = text.substr(0, body);
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u) << header;
  EXPECT_NE(header.find("element vertex 3\n"), std::string::npos) << header;
  EXPECT_NE(header.find("element face 1\n"), std::string::npos) << header;
  // 3 x (3 floats + 3 bytes) of vertices, then the face: a count byte and 3 ints.
  EXPECT_EQ(text.size() - body - end.size(), 3u * 15u + 13u);
  float x1;
  std::memcpy(&x1, text.data() + body + end.size() + 15, sizeof(float));
  EXPECT_EQ(x1, 1.0f);
  EXPECT_FALSE(std::ifstream(path + ".tmp").good());

  EXPECT_FALSE(saveMeshPly(mesh, std::string(pattern) + "/no/such/dir/mesh.ply", &error));
  EXPECT_NE(error.find("no/such/dir"), std::string::npos) << error;
  std::remove(path.c_str());
  ::rmdir(pattern);
}
}  // namespace
}  // namespace kinect_mapping

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
