#pragma once
/// Ray casting of a SimulatedScene: the simulated Kinect's registered depth and color images, and
/// single rays and view measures on the noise-free geometry. Camera poses are camera-to-world,
/// optical frame (z forward, x right, y down).
#include <cstdint>
#include <functional>
#include <vector>

#include <kinect_mapping/sim/scene.h>
#include <kinect_mapping/sim/sensor_model.h>
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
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

/// Camera-to-world pose at a time (s) relative to the frame's stamp.
using PoseAtTime = std::function<Isometry(double)>;

/// Renders a moving camera: under NoiseModel::kinect each depth row at its own time over
/// KinectSensorSettings::readout_time (the middle row at time 0) and the color image
/// KinectSensorSettings::color_offset later, as a Kinect v1 does; the other models render the
/// still camera at pose_at_time(0).
RenderedFrame renderFrame(const SimulatedScene& scene, const PoseAtTime& pose_at_time,
                          const SimulatedCameraSettings& settings, unsigned frame_index = 0);
/// Same, into `output`, reusing its buffers.
void renderFrame(const SimulatedScene& scene, const PoseAtTime& pose_at_time, const SimulatedCameraSettings& settings,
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
