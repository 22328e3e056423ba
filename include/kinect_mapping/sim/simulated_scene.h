#pragma once
/// A simulated Kinect v1 in a procedurally built room: the data source when no camera is attached.
/// World frame: z up, the room spans x in [-3, 3], y in [-2.5, 2.5], z in [0, 2.6] m.
/// Camera poses are optical-frame (z forward, x right, y down).
#include <cstdint>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct SimulatedCameraSettings
{
  CameraIntrinsics intrinsics;
  /// Kinect v1 working range (m); depth outside it reads 0.
  double min_depth = 0.5;
  double max_depth = 4.5;
  /// Kinect v1 errors: Gaussian depth noise growing with z^2, disparity quantization (1/8 px),
  /// no depth at grazing incidence or just behind depth discontinuities, and pixel noise on color.
  bool noise = true;
  /// Noise is a pure function of (seed, frame index, pixel): runs repeat exactly.
  unsigned seed = 1;
  /// Rate at which a driver should publish frames (Hz); rendering itself has no clock.
  double rate_hz = 30.0;
  /// Depth dropped where the ray meets the surface at more than this angle from its normal (deg).
  double max_incidence_deg = 78.0;
  /// OpenMP threads over image rows; 0 = OpenMP default.
  int num_threads = 2;
};

/// Standard deviation (m) of the simulated depth noise at depth z (m), before quantization
/// (Nguyen et al. 2012 axial model for Kinect v1).
double kinectDepthSigma(double z);
/// Depth step (m) of the 1/8-pixel disparity quantization at depth z (m).
double kinectDepthQuantum(double z);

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

/// The default room: walls, floor, ceiling, two bookshelves with books, tables with boxes, a
/// cabinet, crates (some rotated), a pillar, posters, a door, and turned clutter (a folding screen,
/// chairs, an armchair, plants, cushions, a bench) so that every view of the scripted path
/// constrains all six degrees of freedom. Same seed, same room.
SimulatedScene makeIndoorRoom(unsigned seed = 1);

/// Camera-to-world pose at time t (s) on the scripted hand-held path: a smooth closed loop
/// around the room's center looking outwards and down, periodic with scriptedPathDuration().
Isometry scriptedCameraPose(double t_seconds);
/// Period of the scripted path (s).
double scriptedPathDuration();

/// One registered RGB-D frame.
struct RenderedFrame
{
  int width = 0;
  int height = 0;
  /// Row-major depth along the optical axis (mm); 0 = no reading.
  std::vector<uint16_t> depth_mm;
  /// Row-major RGB, 3 bytes per pixel, registered to the depth.
  std::vector<uint8_t> rgb;
};

/// Ray-casts the scene from camera pose `T_world_camera`; `frame_index` selects the noise sample.
RenderedFrame renderFrame(const SimulatedScene& scene, const Isometry& T_world_camera,
                          const SimulatedCameraSettings& settings, unsigned frame_index = 0);
/// Same, into `output`, reusing its buffers (no allocation at a steady frame size).
void renderFrame(const SimulatedScene& scene, const Isometry& T_world_camera, const SimulatedCameraSettings& settings,
                 unsigned frame_index, RenderedFrame* output);

/// Distance along the ray (world frame, `direction` need not be unit) to the first surface, in
/// units of |direction|; +inf when nothing is hit. The exact depth the noise-free render uses.
double castRay(const SimulatedScene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction);
/// Same, also writing the unit normal of the surface hit to `normal` (left unchanged on a miss).
double castRay(const SimulatedScene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
               Eigen::Vector3d* normal);

/// How well a view constrains a rigid motion under point-to-plane ICP: the smallest eigenvalue of
/// H = mean(J J^T), J = [((p - c) / L) x n, n], over the noise-free hits p (normals n) of every
/// `pixel_step`-th pixel within the depth range, c their centroid and L their RMS distance from c.
/// The same measure as the ICP's degeneracy check: ~0 for a single plane, ~0.1 and more for a
/// box corner; 0 when fewer than 6 pixels hit.
double viewConditioning(const SimulatedScene& scene, const Isometry& T_world_camera,
                        const SimulatedCameraSettings& settings, int pixel_step = 8);
}  // namespace kinect_mapping
