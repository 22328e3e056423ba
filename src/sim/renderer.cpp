#include <kinect_mapping/sim/renderer.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

#include <omp.h>

#include <Eigen/Eigenvalues>

#include "random.h"
#include "sensing.h"
#include "texture.h"

namespace kinect_mapping
{
namespace
{
using sim_internal::frameKey;
using sim_internal::mix64;
using sim_internal::noiseLattice;
using sim_internal::patternFactor;
using sim_internal::senseColor;
using sim_internal::senseDepth;
using sim_internal::senseKinectDepth;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct Hit
{
  double t = kInfinity;
  int box = -1;
  int face = 0;  // -x, +x, -y, +y, -z, +z face of the box frame: 2 * axis + (on the + side)
};

// Per-frame, per-box data: the camera origin in the box frame, the box's image footprint, its
// distance from the camera (a lower bound on any hit's range, for early exit) and per-face
// constants of the shading.
// NOLINTNEXTLINE(bugprone-reserved-identifier): clang names the loop of the implicit copy of the array members __i0.
struct PreparedBox
{
  const SceneBox* box = nullptr;
  Eigen::Matrix3d world_to_box;
  double origin_local[3];
  double half[3];
  bool axis_aligned = true;
  bool hollow = false;
  double distance = 0.0;
  int u_min = 0, u_max = -1, v_min = 0, v_max = -1;
  Eigen::Vector3d face_normal[6];
  float face_shade[6];
  uint64_t face_salt[6];
};

// The parts of a prepared box that depend on the camera's position.
void moveOrigin(PreparedBox* prepared, const Eigen::Vector3d& origin)
{
  const SceneBox& box = *prepared->box;
  const Eigen::Vector3d origin_local = prepared->world_to_box * (origin - box.center);
  for (int a = 0; a < 3; ++a)
    prepared->origin_local[a] = origin_local[a];
  if (!box.hollow)
    prepared->distance = (origin_local.cwiseAbs() - box.half_extents).cwiseMax(0.0).norm();
}

PreparedBox prepareBox(const SceneBox& box, const Eigen::Vector3d& origin, int index = 0, unsigned texture_seed = 0)
{
  PreparedBox prepared;
  prepared.box = &box;
  prepared.world_to_box = box.rotation.transpose();
  prepared.axis_aligned = box.rotation.isIdentity(1e-12);
  prepared.hollow = box.hollow;
  for (int a = 0; a < 3; ++a)
    prepared.half[a] = box.half_extents[a];
  moveOrigin(&prepared, origin);
  static const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.2, 0.93).normalized();
  for (int face = 0; face < 6; ++face)
  {
    Eigen::Vector3d normal_local = Eigen::Vector3d::Zero();
    // Outward for solids; a hollow box is seen from inside.
    normal_local[face / 2] = ((face & 1) ? 1.0 : -1.0) * (box.hollow ? -1.0 : 1.0);
    prepared.face_normal[face] = box.rotation * normal_local;
    prepared.face_shade[face] = static_cast<float>(0.5 + 0.5 * std::max(0.0, prepared.face_normal[face].dot(light)));
    prepared.face_salt[face] = mix64(static_cast<uint64_t>(index) * 6 + face + (static_cast<uint64_t>(texture_seed) << 32));
  }
  return prepared;
}

inline double safeInverse(double d) { return 1.0 / (std::abs(d) < 1e-12 ? (d < 0 ? -1e-12 : 1e-12) : d); }

// Slab test in the box frame. Solid boxes are hit where the ray enters, hollow ones where it
// leaves. `inverse_world` is the
// per-component inverse of the world direction, shared by all axis-aligned boxes.
inline void intersect(const PreparedBox& prepared, int index, const double* direction_world,
                      const double* inverse_world, Hit* hit)
{
  double rotated[3], rotated_inverse[3];
  const double* direction = direction_world;
  const double* inverse = inverse_world;
  if (!prepared.axis_aligned)
  {
    for (int a = 0; a < 3; ++a)
    {
      rotated[a] = prepared.world_to_box(a, 0) * direction_world[0] + prepared.world_to_box(a, 1) * direction_world[1] +
                   prepared.world_to_box(a, 2) * direction_world[2];
      rotated_inverse[a] = safeInverse(rotated[a]);
    }
    direction = rotated;
    inverse = rotated_inverse;
  }
  double t_enter = -kInfinity, t_exit = kInfinity;
  int enter_axis = 0, exit_axis = 0;
  for (int a = 0; a < 3; ++a)
  {
    const double t_low = (-prepared.half[a] - prepared.origin_local[a]) * inverse[a];
    const double t_high = (prepared.half[a] - prepared.origin_local[a]) * inverse[a];
    const double t_near = std::min(t_low, t_high), t_far = std::max(t_low, t_high);
    if (t_near > t_enter)
    {
      t_enter = t_near;
      enter_axis = a;
    }
    if (t_far < t_exit)
    {
      t_exit = t_far;
      exit_axis = a;
    }
  }
  if (t_enter > t_exit)
    return;
  double t;
  int axis;
  if (prepared.hollow)
  {
    if (t_enter > 0.0 || t_exit <= 0.0)
      return;
    t = t_exit;
    axis = exit_axis;
  }
  else
  {
    if (t_enter <= 1e-9)
      return;
    t = t_enter;
    axis = enter_axis;
  }
  if (t < hit->t)
  {
    hit->t = t;
    hit->box = index;
    // A ray moving along +axis enters a solid through its - face and leaves through the + face.
    hit->face = 2 * axis + ((direction[axis] > 0) == prepared.hollow ? 1 : 0);
  }
}

Eigen::Vector3f shadeHit(const float* lattice, const PreparedBox& prepared, const Hit& hit,
                         const Eigen::Vector3d& direction)
{
  const SceneBox& box = *prepared.box;
  const SurfaceLook& look = box.face_looks.size() == 6 ? box.face_looks[hit.face] : box.look;
  const int axis = hit.face / 2;
  // Face coordinates: horizontal then vertical for walls; on horizontal faces x then y.
  const int u_axis = axis == 0 ? 1 : 0;
  const int v_axis = axis == 2 ? 1 : 2;
  const Eigen::Vector3d local_direction =
      prepared.axis_aligned ? direction : Eigen::Vector3d(prepared.world_to_box * direction);
  const double u = prepared.origin_local[u_axis] + hit.t * local_direction[u_axis] + prepared.half[u_axis];
  const double v = prepared.origin_local[v_axis] + hit.t * local_direction[v_axis] + prepared.half[v_axis];
  float tint[3];
  const float factor = patternFactor(lattice, look, u, v, prepared.face_salt[hit.face], tint) *
                       prepared.face_shade[hit.face];
  return Eigen::Vector3f(look.color[0] * tint[0] * factor, look.color[1] * tint[1] * factor,
                         look.color[2] * tint[2] * factor);
}

// First hit along `direction` over all `boxes` (prepared for the ray's origin), no culling.
Hit castPrepared(const std::vector<PreparedBox>& boxes, const Eigen::Vector3d& direction)
{
  Hit hit;
  const double inverse[3] = {safeInverse(direction[0]), safeInverse(direction[1]), safeInverse(direction[2])};
  for (size_t i = 0; i < boxes.size(); ++i)
    intersect(boxes[i], static_cast<int>(i), direction.data(), inverse, &hit);
  return hit;
}

// Image rectangle that can contain the box: the projection of the box clipped to the space in
// front of the camera (its corners there, and where its edges cross the near plane).
void computeFootprint(PreparedBox* prepared, const Isometry& T_camera_world, const CameraIntrinsics& intrinsics)
{
  const SceneBox& box = *prepared->box;
  prepared->u_min = 0;
  prepared->v_min = 0;
  prepared->u_max = intrinsics.width - 1;
  prepared->v_max = intrinsics.height - 1;
  if (box.hollow)
    return;
  constexpr double kNear = 0.05;
  Eigen::Vector3d corners[8];
  for (int corner = 0; corner < 8; ++corner)
  {
    const Eigen::Vector3d local((corner & 1 ? 1 : -1) * box.half_extents.x(),
                                (corner & 2 ? 1 : -1) * box.half_extents.y(),
                                (corner & 4 ? 1 : -1) * box.half_extents.z());
    corners[corner] = T_camera_world * (box.center + box.rotation * local);
  }
  double u_low = kInfinity, u_high = -kInfinity, v_low = kInfinity, v_high = -kInfinity;
  auto include = [&](const Eigen::Vector3d& p) {
    const double u = intrinsics.fx * p.x() / p.z() + intrinsics.cx;
    const double v = intrinsics.fy * p.y() / p.z() + intrinsics.cy;
    u_low = std::min(u_low, u);
    u_high = std::max(u_high, u);
    v_low = std::min(v_low, v);
    v_high = std::max(v_high, v);
  };
  for (int corner = 0; corner < 8; ++corner)
  {
    if (corners[corner].z() >= kNear)
      include(corners[corner]);
    for (int bit = 1; bit < 8; bit <<= 1)
    {
      const int other = corner | bit;
      if (other == corner)
        continue;
      const Eigen::Vector3d& a = corners[corner];
      const Eigen::Vector3d& b = corners[other];
      if ((a.z() < kNear) != (b.z() < kNear))
        include(a + (kNear - a.z()) / (b.z() - a.z()) * (b - a));
    }
  }
  if (!(u_low <= u_high))
  {
    prepared->u_max = prepared->v_max = -1;
    return;
  }
  prepared->u_min = std::max(0, static_cast<int>(std::max(u_low, -1e6)) - 1);
  prepared->v_min = std::max(0, static_cast<int>(std::max(v_low, -1e6)) - 1);
  prepared->u_max = std::min(intrinsics.width - 1, static_cast<int>(std::min(u_high, 1e6)) + 1);
  prepared->v_max = std::min(intrinsics.height - 1, static_cast<int>(std::min(v_high, 1e6)) + 1);
}

const SurfaceLook& lookOf(const PreparedBox& prepared, const Hit& hit)
{
  const SceneBox& box = *prepared.box;
  return box.face_looks.size() == 6 ? box.face_looks[hit.face] : box.look;
}

constexpr int kTile = 16;
// Tile rows per band of a moving camera's image that share one position.
constexpr int kBandTiles = 4;

// The boxes a view can hit and, for the tile rows [tile_row_begin, tile_row_end), the boxes each
// 16x16 tile can see, nearest first. `margin` (px) widens every footprint, for rows rendered at
// rotations slightly off the view's.
struct PreparedView
{
  std::vector<PreparedBox> boxes;
  std::vector<std::vector<int>> tile_boxes;  // tile (tx, ty) at (ty - tile_row_begin) * tiles_x + tx
  int tile_row_begin = 0;
};

// `moved`: the scene's boxes prepared for another origin, moved to this view's (cheaper than
// preparing them anew); nullptr to prepare them here.
void prepareView(const SimulatedScene& scene, const Isometry& T_world_camera, const CameraIntrinsics& intrinsics,
                 int margin, int tile_row_begin, int tile_row_end, const std::vector<PreparedBox>* moved,
                 PreparedView* view)
{
  const Eigen::Vector3d origin = T_world_camera.translation();
  const Isometry T_camera_world = T_world_camera.inverse();
  view->boxes.clear();
  view->boxes.reserve(scene.boxes.size());
  for (size_t i = 0; i < scene.boxes.size(); ++i)
  {
    PreparedBox prepared;
    if (moved)
    {
      prepared = (*moved)[i];
      moveOrigin(&prepared, origin);
    }
    else
      prepared = prepareBox(scene.boxes[i], origin, static_cast<int>(i), scene.texture_seed);
    computeFootprint(&prepared, T_camera_world, intrinsics);
    if (margin > 0 && prepared.u_max >= prepared.u_min && prepared.v_max >= prepared.v_min)
    {
      prepared.u_min = std::max(0, prepared.u_min - margin);
      prepared.v_min = std::max(0, prepared.v_min - margin);
      prepared.u_max = std::min(intrinsics.width - 1, prepared.u_max + margin);
      prepared.v_max = std::min(intrinsics.height - 1, prepared.v_max + margin);
    }
    if (prepared.u_max >= prepared.u_min && prepared.v_max >= prepared.v_min)
      view->boxes.push_back(prepared);
  }
  // Nearest boxes first: once a hit is closer than the next box, the rest of the list can't win.
  std::sort(view->boxes.begin(), view->boxes.end(),
            [](const PreparedBox& a, const PreparedBox& b) { return a.distance < b.distance; });
  const int tiles_x = (intrinsics.width + kTile - 1) / kTile;
  view->tile_row_begin = tile_row_begin;
  view->tile_boxes.assign(static_cast<size_t>(tiles_x) * std::max(tile_row_end - tile_row_begin, 0), {});
  for (size_t b = 0; b < view->boxes.size(); ++b)
    for (int ty = std::max(view->boxes[b].v_min / kTile, tile_row_begin);
         ty <= std::min(view->boxes[b].v_max / kTile, tile_row_end - 1); ++ty)
      for (int tx = view->boxes[b].u_min / kTile; tx <= view->boxes[b].u_max / kTile; ++tx)
        view->tile_boxes[static_cast<size_t>(ty - tile_row_begin) * tiles_x + tx].push_back(static_cast<int>(b));
}

// A moving camera under NoiseModel::kinect: the pose of every depth row and of every color row.
struct FrameMotion
{
  std::vector<Isometry> depth_rows;
  std::vector<Isometry> color_rows;
};

void render(const SimulatedScene& scene, const Isometry& T_world_camera, const FrameMotion* motion,
            const SimulatedCameraSettings& settings, unsigned frame_index, RenderedFrame* output);
}  // namespace

double castRay(const SimulatedScene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction)
{
  return castRay(scene, origin, direction, nullptr);
}

double castRay(const SimulatedScene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
               Eigen::Vector3d* normal)
{
  std::vector<PreparedBox> boxes;
  boxes.reserve(scene.boxes.size());
  for (const SceneBox& box : scene.boxes)
    boxes.push_back(prepareBox(box, origin));
  const Hit hit = castPrepared(boxes, direction);
  if (normal && hit.box >= 0)
    *normal = boxes[hit.box].face_normal[hit.face];
  return hit.t;
}

double viewConditioning(const SimulatedScene& scene, const Isometry& T_world_camera,
                        const SimulatedCameraSettings& settings, int pixel_step)
{
  const CameraIntrinsics& intrinsics = settings.intrinsics;
  if (!intrinsics.valid() || pixel_step < 1)
    return 0.0;
  const Eigen::Vector3d origin = T_world_camera.translation();
  const Eigen::Matrix3d rotation = T_world_camera.linear();
  // Boxes prepared once for the view: a per-ray castRay would redo this thousands of times.
  std::vector<PreparedBox> boxes;
  boxes.reserve(scene.boxes.size());
  for (const SceneBox& box : scene.boxes)
    boxes.push_back(prepareBox(box, origin));

  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> hits;
  for (int v = pixel_step / 2; v < intrinsics.height; v += pixel_step)
    for (int u = pixel_step / 2; u < intrinsics.width; u += pixel_step)
    {
      const Eigen::Vector3d direction =
          rotation * Eigen::Vector3d((u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.0);
      const Hit hit = castPrepared(boxes, direction);
      // The ray's camera z component is 1, so t is the depth.
      if (hit.box < 0 || hit.t < settings.min_depth || hit.t > settings.max_depth)
        continue;
      hits.emplace_back(origin + hit.t * direction, boxes[hit.box].face_normal[hit.face]);
    }
  if (hits.size() < 6)
    return 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& hit : hits)
    centroid += hit.first;
  centroid /= static_cast<double>(hits.size());
  double spread = 0.0;
  for (const auto& hit : hits)
    spread += (hit.first - centroid).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(hits.size()));
  if (!(spread > 1e-9))
    return 0.0;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (const auto& hit : hits)
  {
    Eigen::Matrix<double, 6, 1> J;
    J.head<3>() = ((hit.first - centroid) / spread).cross(hit.second);
    J.tail<3>() = hit.second;
    H.noalias() += J * J.transpose();
  }
  H /= static_cast<double>(hits.size());
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(H, Eigen::EigenvaluesOnly).eigenvalues()(0);
}

RenderedFrame renderFrame(const SimulatedScene& scene, const Isometry& T_world_camera,
                          const SimulatedCameraSettings& settings, unsigned frame_index)
{
  RenderedFrame frame;
  renderFrame(scene, T_world_camera, settings, frame_index, &frame);
  return frame;
}

void renderFrame(const SimulatedScene& scene, const Isometry& T_world_camera, const SimulatedCameraSettings& settings,
                 unsigned frame_index, RenderedFrame* output)
{
  render(scene, T_world_camera, nullptr, settings, frame_index, output);
}

RenderedFrame renderFrame(const SimulatedScene& scene, const PoseAtTime& pose_at_time,
                          const SimulatedCameraSettings& settings, unsigned frame_index)
{
  RenderedFrame frame;
  renderFrame(scene, pose_at_time, settings, frame_index, &frame);
  return frame;
}

void renderFrame(const SimulatedScene& scene, const PoseAtTime& pose_at_time, const SimulatedCameraSettings& settings,
                 unsigned frame_index, RenderedFrame* output)
{
  const Isometry T_world_camera = pose_at_time(0.0);
  const KinectSensorSettings& kinect = settings.kinect;
  const int height = std::max(settings.intrinsics.height, 0);
  if (settings.noise_model != NoiseModel::kinect || (kinect.readout_time == 0.0 && kinect.color_offset == 0.0) ||
      height == 0)
  {
    render(scene, T_world_camera, nullptr, settings, frame_index, output);
    return;
  }
  thread_local FrameMotion motion;
  motion.depth_rows.resize(height);
  motion.color_rows.resize(height);
  for (int v = 0; v < height; ++v)
  {
    const double row_time = kinect.readout_time * ((v + 0.5) / height - 0.5);
    motion.depth_rows[v] = pose_at_time(row_time);
    motion.color_rows[v] = kinect.color_offset == 0.0 ? motion.depth_rows[v] : pose_at_time(kinect.color_offset + row_time);
  }
  render(scene, T_world_camera, &motion, settings, frame_index, output);
}

namespace
{
// First hit of the ray through pixel (u, v) of row `row_start` + u * `column_step`, among the
// boxes of its tile in `view`.
inline Hit castPixel(const PreparedView& view, const std::vector<int>* row_tiles, const Eigen::Vector3d& direction,
                     int u)
{
  const double inverse[3] = {safeInverse(direction[0]), safeInverse(direction[1]), safeInverse(direction[2])};
  const double direction_norm = direction.norm();
  Hit hit;
  for (const int b : row_tiles[u / kTile])
  {
    if (view.boxes[b].distance > hit.t * direction_norm)
      break;
    intersect(view.boxes[b], b, direction.data(), inverse, &hit);
  }
  return hit;
}

// Views of a moving camera, one per band of kBandTiles tile rows at the pose of its middle row
// among `rows`. Rows keep their own rotation and the band's position (moving about a millimetre
// over a band's 4 ms at hand-held speeds), so footprints widen by the rotation within the band.
void prepareBands(const SimulatedScene& scene, const std::vector<Isometry>& rows, const CameraIntrinsics& intrinsics,
                  const std::vector<PreparedBox>& base, std::vector<PreparedView>* views)
{
  const int height = static_cast<int>(rows.size());
  const int tiles_y = (height + kTile - 1) / kTile;
  const int bands = (tiles_y + kBandTiles - 1) / kBandTiles;
  views->resize(bands);
  for (int band = 0; band < bands; ++band)
  {
    const int first = band * kBandTiles * kTile, last = std::min(first + kBandTiles * kTile, height) - 1;
    const Isometry& middle = rows[(first + last) / 2];
    double max_angle = 0.0;
    for (int v = first; v <= last; ++v)
      max_angle = std::max(max_angle, Eigen::AngleAxisd(middle.linear().transpose() * rows[v].linear()).angle());
    const int margin = static_cast<int>(std::ceil(2.0 * max_angle * std::max(intrinsics.fx, intrinsics.fy))) + 1;
    prepareView(scene, middle, intrinsics, margin, band * kBandTiles, std::min((band + 1) * kBandTiles, tiles_y), &base,
                &(*views)[band]);
  }
}

void render(const SimulatedScene& scene, const Isometry& T_world_camera, const FrameMotion* motion,
            const SimulatedCameraSettings& settings, unsigned frame_index, RenderedFrame* output)
{
  const CameraIntrinsics& intrinsics = settings.intrinsics;
  const int width = std::max(intrinsics.width, 0), height = std::max(intrinsics.height, 0);
  RenderedFrame& frame = *output;
  frame.width = width;
  frame.height = height;
  const size_t pixels = static_cast<size_t>(width) * height;
  frame.depth_mm.assign(pixels, 0);
  frame.rgb.assign(pixels * 3, 0);
  if (!intrinsics.valid())
    return;

  const bool kinect = settings.noise_model == NoiseModel::kinect;
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  // (Worker threads must see the caller's buffers, hence the plain references to thread_local
  // scratch, reused between calls: fresh buffers cost page faults on every frame.)
  thread_local std::vector<PreparedView> views_scratch, color_views_scratch;
  std::vector<PreparedView>& views = views_scratch;
  // A moving camera's color image is rendered apart, from the color camera's own row poses.
  std::vector<PreparedView>& color_views = color_views_scratch;
  if (!motion)
  {
    views.resize(1);
    prepareView(scene, T_world_camera, intrinsics, 0, 0, tiles_y, nullptr, &views[0]);
  }
  else
  {
    thread_local std::vector<PreparedBox> base_scratch;
    std::vector<PreparedBox>& base = base_scratch;
    base.clear();
    for (size_t i = 0; i < scene.boxes.size(); ++i)
      base.push_back(prepareBox(scene.boxes[i], T_world_camera.translation(), static_cast<int>(i), scene.texture_seed));
    prepareBands(scene, motion->depth_rows, intrinsics, base, &views);
    prepareBands(scene, motion->color_rows, intrinsics, base, &color_views);
  }

  // Noise-free depth (m), cosine of incidence and albedo: senseDepth's dropouts read them after
  // the whole image is cast, neighbours included.
  thread_local std::vector<float> depth_scratch, incidence_scratch, albedo_scratch;
  std::vector<float>& clean_depth = depth_scratch;
  std::vector<float>& incidence_cos = incidence_scratch;
  std::vector<float>& albedo = albedo_scratch;
  clean_depth.assign(pixels, 0.f);
  incidence_cos.resize(pixels);
  if (kinect)
    albedo.resize(pixels);
  thread_local std::vector<float> kinect_noise_scratch;
  std::vector<float>& noise_scratch = kinect_noise_scratch;
  if (kinect)
    noise_scratch.resize(sim_internal::kinectNoiseScratchSize(width, height, settings.kinect));
  const int threads = settings.num_threads > 0 ? settings.num_threads : omp_get_max_threads();
  const uint64_t frame_key = frameKey(settings.seed, frame_index);
  const float* lattice = noiseLattice();
  const int band_rows = motion ? kBandTiles * kTile : height;

#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(dynamic, 4)
    for (int v = 0; v < height; ++v)
    {
      const PreparedView& view = views[v / band_rows];
      const Eigen::Matrix3d rotation = motion ? motion->depth_rows[v].linear() : T_world_camera.linear();
      const std::vector<int>* row_tiles = &view.tile_boxes[static_cast<size_t>(v / kTile - view.tile_row_begin) * tiles_x];
      const Eigen::Vector3d row_start =
          rotation * Eigen::Vector3d(-intrinsics.cx / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.0);
      const Eigen::Vector3d column_step = rotation.col(0) / intrinsics.fx;
      for (int u = 0; u < width; ++u)
      {
        const Eigen::Vector3d direction = row_start + u * column_step;
        const Hit hit = castPixel(view, row_tiles, direction, u);
        if (hit.box < 0)
          continue;
        const size_t pixel = static_cast<size_t>(v) * width + u;
        const PreparedBox& prepared = view.boxes[hit.box];
        // The ray's camera z component is 1, so t is the depth along the optical axis.
        clean_depth[pixel] = static_cast<float>(hit.t);
        incidence_cos[pixel] =
            static_cast<float>(std::abs(prepared.face_normal[hit.face].dot(direction)) / direction.norm());
        if (kinect)
          albedo[pixel] = lookOf(prepared, hit).color.mean();
        if (!motion)
          senseColor(shadeHit(lattice, prepared, hit, direction), settings, frame_key, pixel, &frame.rgb[3 * pixel]);
      }
      if (!motion)
        continue;
      const PreparedView& color_view = color_views[v / band_rows];
      const Eigen::Matrix3d color_rotation = motion->color_rows[v].linear();
      const std::vector<int>* color_tiles =
          &color_view.tile_boxes[static_cast<size_t>(v / kTile - color_view.tile_row_begin) * tiles_x];
      const Eigen::Vector3d color_start =
          color_rotation * Eigen::Vector3d(-intrinsics.cx / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.0);
      const Eigen::Vector3d color_step = color_rotation.col(0) / intrinsics.fx;
      for (int u = 0; u < width; ++u)
      {
        const Eigen::Vector3d direction = color_start + u * color_step;
        const Hit hit = castPixel(color_view, color_tiles, direction, u);
        if (hit.box < 0)
          continue;
        const size_t pixel = static_cast<size_t>(v) * width + u;
        senseColor(shadeHit(lattice, color_view.boxes[hit.box], hit, direction), settings, frame_key, pixel,
                   &frame.rgb[3 * pixel]);
      }
    }

    if (kinect)
      senseKinectDepth(clean_depth.data(), incidence_cos.data(), albedo.data(), width, height, settings, frame_key,
                       noise_scratch.data(), frame.depth_mm.data());
    else
      senseDepth(clean_depth.data(), incidence_cos.data(), width, height, settings, frame_key, frame.depth_mm.data());
  }
}
}  // namespace
}  // namespace kinect_mapping
