// Writes a triangle mesh of a map cloud (map_bag's map.pcd, ~save_map's .pcd or .ply) as PLY, for
// viewers that show surfaces (MeshLab, Blender, CloudCompare): normals estimated on the map, then
// greedy projection triangulation (see kinect_mapping/mesh.h).
#include <cstdio>
#include <string>
#include <vector>

#include <kinect_mapping/map_io.h>
#include <kinect_mapping/mesh.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: map_to_mesh --map MAP.pcd|MAP.ply --output MESH.ply [options]\n"
    "\n"
    "Meshes a map cloud: normals from each point's neighbours, then greedy projection triangulation,\n"
    "which keeps the map's points as vertices (with their colors) and joins neighbours on each\n"
    "surface; gaps wider than --radius stay open. Writes binary PLY, in the map's frame.\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Exit status: 0 success, 1 unreadable map, a map without a surface to mesh or an unwritable\n"
    "output (MESH.ply is written as MESH.ply.tmp and renamed: never half-written), 2 bad command line.\n";

struct Options
{
  std::string map_path;
  std::string output_path;
  MeshSettings mesh;
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  MeshSettings& mesh = options.mesh;
  CommandLine(kUsage,
              {Flag::text("--map", "MAP", "the map cloud, .pcd or .ply (required)", &options.map_path),
               Flag::text("--output", "MESH.ply", "the mesh to write (required)", &options.output_path),
               Flag::number("--radius", "R",
                            "longest triangle edge in m (default 0.05: about 3 voxels of\n"
                            "map_bag's 0.01 m map)",
                            &mesh.radius),
               Flag::number("--mu", "M",
                            "an edge is at most M times the distance to the point's\n"
                            "nearest neighbour (default 3)",
                            &mesh.mu),
               Flag::integer("--max-neighbours", "N", "neighbours searched per point (default 100)",
                             &mesh.max_neighbours, 3),
               Flag::number("--max-surface-angle", "DEG",
                            "neighbours whose normals differ more lie on another surface\n(default 45)",
                            &mesh.max_surface_angle_deg),
               Flag::number("--normal-radius", "R", "neighbours for each normal within R m (default radius / 2)",
                            &mesh.normal_radius),
               Flag::integer("--threads", "N", "threads for the normals (default 2)", &mesh.num_threads, 1)},
              kEpilogue, 26)
      .parse(argc, argv);
  if (options.map_path.empty()) throw UsageError("--map MAP.pcd is required");
  if (options.output_path.empty()) throw UsageError("--output MESH.ply is required");
  const std::vector<std::string> problems = validate(mesh);
  if (!problems.empty()) throw UsageError(problems.front());
  return options;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("map_to_mesh", argc, argv, parseOptions, &options)) return 2;
  Cloud map;
  std::string error;
  if (!loadCloud(options.map_path, &map, &error))
  {
    std::fprintf(stderr, "map_to_mesh: cannot read %s: %s\n", options.map_path.c_str(), error.c_str());
    return 1;
  }
  const MeshResult result = meshCloud(map, options.mesh);
  if (!result.success)
  {
    std::fprintf(stderr, "map_to_mesh: %s (%zu points): %s\n", options.map_path.c_str(), map.size(),
                 result.error.c_str());
    return 1;
  }
  if (!saveMeshPly(result.mesh, options.output_path, &error))
  {
    std::fprintf(stderr, "map_to_mesh: %s\n", error.c_str());
    return 1;
  }
  std::printf("map_to_mesh: wrote %s: %zu triangles over %zu vertices (of %zu points, %zu with normals); "
              "normals %.1f s, triangulation %.1f s\n",
              options.output_path.c_str(), result.mesh.triangles.size(), result.mesh.vertices.size(),
              result.input_points, result.points_with_normals, result.normals_ms / 1000.0,
              result.triangulation_ms / 1000.0);
  return 0;
}
