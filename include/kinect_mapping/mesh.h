#pragma once
/// Triangle meshes of maps: normals estimated on the map's points, then greedy projection
/// triangulation (PCL's GP3), which keeps the map's points as the vertices and joins neighbours on
/// each local surface; holes stay holes rather than being closed over.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct MeshSettings
{
  /// Longest edge a triangle may have (m): gaps wider than this stay open. About three voxels of
  /// the map (map_bag's maps: 0.01 m) bridges the spacing of a surface seen from a distance.
  double radius = 0.05;
  /// An edge is at most this many times the distance to the point's nearest neighbour (GP3's mu):
  /// lets the mesh follow a density that changes over the map.
  double mu = 3.0;
  /// Neighbours searched per point when it is joined to the mesh.
  int max_neighbours = 100;
  /// Neighbours whose normals differ by more than this lie on another surface (a corner).
  double max_surface_angle_deg = 45.0;
  double min_angle_deg = 10.0;   ///< smallest triangle angle aimed for
  double max_angle_deg = 120.0;  ///< largest triangle angle allowed
  /// Neighbours within this distance shape each point's normal (m); 0: half of `radius`.
  double normal_radius = 0.0;
  int num_threads = 2;
};

/// A triangle mesh; each triangle indexes three vertices, counter-clockwise about its normal.
struct Mesh
{
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<uint8_t, 3>> colors;  ///< r, g, b of each vertex
  std::vector<std::array<uint32_t, 3>> triangles;
};

struct MeshResult
{
  bool success = false;
  std::string error;  ///< why there is no mesh
  Mesh mesh;
  size_t input_points = 0;
  size_t points_with_normals = 0;  ///< points whose neighbourhood gave a plane
  double normals_ms = 0.0;
  double triangulation_ms = 0.0;
};

/// Meshes `cloud` (a map: unorganized, NaN points ignored). Vertices no triangle uses are left out.
/// An empty cloud, one with too few points for a plane, or bad settings give success false with
/// the reason.
MeshResult meshCloud(const Cloud& cloud, const MeshSettings& settings);

/// Checks the settings; returns what is wrong, empty when they are usable.
std::vector<std::string> validate(const MeshSettings& settings);

/// Writes `mesh` as binary little-endian PLY (vertex x y z, red green blue; face vertex_indices)
/// to a temporary file renamed over `path` once complete; false with the reason in `error`.
bool saveMeshPly(const Mesh& mesh, const std::string& path, std::string* error);
}  // namespace kinect_mapping
