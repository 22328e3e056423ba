#pragma once
/// What the simulated Kinect sees: a static scene of oriented boxes with procedural textures.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace kinect_mapping
{
/// How a surface's color varies with position, so images have photometric texture everywhere.
enum class SurfacePattern : uint8_t
{
  kPlain,    ///< base color with faint value noise
  kNoise,    ///< blotchy multi-scale value noise (plaster, wood)
  kChecker,  ///< tiles of `pattern_scale` m with per-tile brightness (floor)
  kStripes   ///< vertical color bands `pattern_scale` m wide across each face (posters, crates)
};

/// Albedo and texture of a surface.
struct SurfaceLook
{
  /// RGB albedo, 0..1.
  Eigen::Vector3f color = Eigen::Vector3f::Constant(0.7f);
  SurfacePattern pattern = SurfacePattern::kNoise;
  double pattern_scale = 0.25;
};

/// An oriented box: the building block of the scene.
struct SceneBox
{
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Constant(0.5);
  /// Box-to-world rotation; identity for axis-aligned boxes.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  SurfaceLook look;
  /// Optional per-face looks in the order -x, +x, -y, +y, -z, +z of the box frame (faces named
  /// by their outward normal); empty = `look` everywhere.
  std::vector<SurfaceLook> face_looks;
  /// Seen from inside (the room shell): rays start inside and hit the far faces.
  bool hollow = false;
};

/// A static scene of boxes.
struct SimulatedScene
{
  std::vector<SceneBox> boxes;
  /// Salt for the procedural textures.
  unsigned texture_seed = 0;
};
}  // namespace kinect_mapping
