#include <kinect_mapping/simulated_scene.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

namespace kinect_mapping
{
namespace
{
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = M_PI / 180.0;

// Kinect v1 IR camera: focal length (px) and projector baseline (m) define the disparity.
constexpr double kIrFocal = 580.0;
constexpr double kBaseline = 0.075;
constexpr double kSubpixel = 8.0;

constexpr double kPathDuration = 30.0;

// Counter-based randomness: a value depends only on its key, so threads and frame order do not
// change the output.
uint64_t mix64(uint64_t x)
{
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double uniformFromKey(uint64_t key) { return (mix64(key) >> 11) * (1.0 / 9007199254740992.0); }

// Standard normal sample from a key (Box-Muller on two derived uniforms).
double gaussianFromKey(uint64_t key)
{
  const double u1 = std::max(uniformFromKey(key), 1e-300);
  const double u2 = uniformFromKey(key ^ 0xD6E8FEB86659FD93ull);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

uint64_t pixelKey(unsigned seed, unsigned frame, size_t pixel, uint64_t stream)
{
  return mix64(mix64(mix64(seed) ^ frame) ^ pixel) ^ (stream * 0x632BE59BD9B4E019ull);
}

// Deterministic generator for building scenes: same seed, same room on every platform
// (std::uniform_real_distribution is implementation-defined).
class SceneRandom
{
public:
  explicit SceneRandom(unsigned seed) : state_(mix64(seed + 0x1234567ull)) {}
  double uniform(double low, double high) { return low + (high - low) * uniformFromKey(state_++); }
  int integer(int low, int high) { return low + static_cast<int>(uniform(0.0, 1.0) * (high - low + 1) - 1e-9); }

private:
  uint64_t state_;
};

float hashUnit(int64_t ix, int64_t iy, uint64_t salt)
{
  const uint64_t key = mix64(static_cast<uint64_t>(ix) * 0x8CB92BA72F3D8DD7ull ^
                             static_cast<uint64_t>(iy) * 0x9E3779B97F4A7C15ull ^ salt);
  return static_cast<float>((key >> 40) * (1.0 / 16777216.0));
}

float valueNoise(double x, double y, uint64_t salt)
{
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const float tx = static_cast<float>(x - fx), ty = static_cast<float>(y - fy);
  const float sx = tx * tx * (3.f - 2.f * tx), sy = ty * ty * (3.f - 2.f * ty);
  const float a = hashUnit(ix, iy, salt), b = hashUnit(ix + 1, iy, salt);
  const float c = hashUnit(ix, iy + 1, salt), d = hashUnit(ix + 1, iy + 1, salt);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

struct Hit
{
  double t = kInfinity;
  int box = -1;
  int axis = 0;  // local axis of the face's normal
  double normal_sign = 1.0;
};

// Per-frame, per-box data: the camera origin in the box frame and the box's image footprint.
struct PreparedBox
{
  const SceneBox* box = nullptr;
  Eigen::Matrix3d world_to_box;
  Eigen::Vector3d origin_local;
  bool axis_aligned = true;
  int u_min = 0, u_max = -1, v_min = 0, v_max = -1;
};

PreparedBox prepareBox(const SceneBox& box, const Eigen::Vector3d& origin)
{
  PreparedBox prepared;
  prepared.box = &box;
  prepared.world_to_box = box.rotation.transpose();
  prepared.axis_aligned = box.rotation.isIdentity(1e-12);
  prepared.origin_local = prepared.world_to_box * (origin - box.center);
  return prepared;
}

// Slab test in the box frame. Solid boxes are hit where the ray enters, hollow ones where it leaves.
void intersect(const PreparedBox& prepared, int index, const Eigen::Vector3d& direction_world, Hit* hit)
{
  const SceneBox& box = *prepared.box;
  const Eigen::Vector3d direction =
      prepared.axis_aligned ? direction_world : Eigen::Vector3d(prepared.world_to_box * direction_world);
  double t_enter = -kInfinity, t_exit = kInfinity;
  int enter_axis = 0, exit_axis = 0;
  for (int a = 0; a < 3; ++a)
  {
    const double d = std::abs(direction[a]) < 1e-12 ? (direction[a] < 0 ? -1e-12 : 1e-12) : direction[a];
    const double inverse = 1.0 / d;
    double t_near = (-box.half_extents[a] - prepared.origin_local[a]) * inverse;
    double t_far = (box.half_extents[a] - prepared.origin_local[a]) * inverse;
    if (t_near > t_far)
      std::swap(t_near, t_far);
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
  if (box.hollow)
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
    hit->axis = axis;
    // Both faces types face against the ray: entering a solid, or the inside of a hollow box.
    hit->normal_sign = direction[axis] > 0 ? -1.0 : 1.0;
  }
}

float patternFactor(const SceneBox& box, double u, double v, uint64_t salt, float* channel_tint)
{
  channel_tint[0] = channel_tint[1] = channel_tint[2] = 1.f;
  const double s = std::max(box.pattern_scale, 1e-3);
  switch (box.pattern)
  {
    case SurfacePattern::kPlain:
      return 0.9f + 0.1f * valueNoise(u / 0.3, v / 0.3, salt);
    case SurfacePattern::kNoise:
      return 0.55f + 0.3f * valueNoise(u / s, v / s, salt) + 0.15f * valueNoise(u / (0.23 * s), v / (0.23 * s), salt + 1);
    case SurfacePattern::kChecker:
    {
      const int64_t iu = static_cast<int64_t>(std::floor(u / s)), iv = static_cast<int64_t>(std::floor(v / s));
      const float parity = ((iu + iv) & 1) ? 0.62f : 1.0f;
      return parity * (0.85f + 0.15f * hashUnit(iu, iv, salt)) * (0.92f + 0.08f * valueNoise(u / 0.05, v / 0.05, salt + 2));
    }
    case SurfacePattern::kStripes:
    {
      const int64_t band = static_cast<int64_t>(std::floor(u / s));
      for (int c = 0; c < 3; ++c)
        channel_tint[c] = 0.35f + 0.65f * hashUnit(band, c, salt);
      return 0.9f + 0.1f * valueNoise(u / 0.04, v / 0.04, salt + 3);
    }
  }
  return 1.f;
}

Eigen::Vector3f shadeHit(const SimulatedScene& scene, const PreparedBox& prepared, const Hit& hit,
                         const Eigen::Vector3d& origin, const Eigen::Vector3d& direction)
{
  const SceneBox& box = *prepared.box;
  const Eigen::Vector3d point_local = prepared.world_to_box * (origin + hit.t * direction - box.center);
  // Face coordinates: horizontal then vertical for walls; on horizontal faces x then y.
  const int u_axis = hit.axis == 0 ? 1 : 0;
  const int v_axis = hit.axis == 2 ? 1 : 2;
  const double u = point_local[u_axis] + box.half_extents[u_axis];
  const double v = point_local[v_axis] + box.half_extents[v_axis];
  const uint64_t salt = mix64(static_cast<uint64_t>(hit.box) * 6 + hit.axis * 2 + (hit.normal_sign > 0) +
                              (static_cast<uint64_t>(scene.texture_seed) << 32));
  float tint[3];
  const float factor = patternFactor(box, u, v, salt, tint);

  Eigen::Vector3d normal_local = Eigen::Vector3d::Zero();
  normal_local[hit.axis] = hit.normal_sign;
  const Eigen::Vector3d normal = box.rotation * normal_local;
  static const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.2, 0.93).normalized();
  const float shade = static_cast<float>(0.5 + 0.5 * std::max(0.0, normal.dot(light)));
  Eigen::Vector3f color;
  for (int c = 0; c < 3; ++c)
    color[c] = box.color[c] * tint[c] * factor * shade;
  return color;
}

// Image rectangle that can contain the box; the full image when a corner is behind the camera.
void computeFootprint(PreparedBox* prepared, const Isometry& T_camera_world, const CameraIntrinsics& intrinsics)
{
  const SceneBox& box = *prepared->box;
  prepared->u_min = 0;
  prepared->v_min = 0;
  prepared->u_max = intrinsics.width - 1;
  prepared->v_max = intrinsics.height - 1;
  if (box.hollow)
    return;
  double u_low = kInfinity, u_high = -kInfinity, v_low = kInfinity, v_high = -kInfinity;
  int behind = 0;
  for (int corner = 0; corner < 8; ++corner)
  {
    const Eigen::Vector3d local((corner & 1 ? 1 : -1) * box.half_extents.x(),
                                (corner & 2 ? 1 : -1) * box.half_extents.y(),
                                (corner & 4 ? 1 : -1) * box.half_extents.z());
    const Eigen::Vector3d p = T_camera_world * (box.center + box.rotation * local);
    if (p.z() < 1e-3)
    {
      ++behind;
      continue;
    }
    const double u = intrinsics.fx * p.x() / p.z() + intrinsics.cx;
    const double v = intrinsics.fy * p.y() / p.z() + intrinsics.cy;
    u_low = std::min(u_low, u);
    u_high = std::max(u_high, u);
    v_low = std::min(v_low, v);
    v_high = std::max(v_high, v);
  }
  if (behind == 8)
  {
    prepared->u_max = prepared->v_max = -1;
    return;
  }
  if (behind > 0)
    return;
  prepared->u_min = std::max(0, static_cast<int>(std::floor(std::max(u_low, -1e6))) - 1);
  prepared->v_min = std::max(0, static_cast<int>(std::floor(std::max(v_low, -1e6))) - 1);
  prepared->u_max = std::min(intrinsics.width - 1, static_cast<int>(std::ceil(std::min(u_high, 1e6))) + 1);
  prepared->v_max = std::min(intrinsics.height - 1, static_cast<int>(std::ceil(std::min(v_high, 1e6))) + 1);
}

void addBox(SimulatedScene* scene, const Eigen::Vector3d& center, const Eigen::Vector3d& half_extents,
            const Eigen::Vector3f& color, SurfacePattern pattern, double pattern_scale, double yaw_deg = 0.0)
{
  SceneBox box;
  box.center = center;
  box.half_extents = half_extents;
  box.color = color;
  box.pattern = pattern;
  box.pattern_scale = pattern_scale;
  if (yaw_deg != 0.0)
    box.rotation = Eigen::AngleAxisd(yaw_deg * kDegToRad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  scene->boxes.push_back(box);
}

Eigen::Vector3f randomSaturatedColor(SceneRandom* random)
{
  static const Eigen::Vector3f kPalette[] = {
    {0.80f, 0.15f, 0.12f}, {0.15f, 0.35f, 0.75f}, {0.12f, 0.55f, 0.25f}, {0.90f, 0.75f, 0.15f},
    {0.55f, 0.20f, 0.60f}, {0.95f, 0.50f, 0.10f}, {0.15f, 0.15f, 0.18f}, {0.90f, 0.90f, 0.88f},
    {0.45f, 0.25f, 0.12f}, {0.20f, 0.65f, 0.70f},
  };
  const Eigen::Vector3f base = kPalette[random->integer(0, 9)];
  return (base * static_cast<float>(random->uniform(0.8, 1.1))).cwiseMin(1.f);
}

// Books standing on a shelf board whose top is at `z`, filling x (or y) from `start` to `end`
// along `axis` (0 = x, 1 = y), backs against the wall at `back`, facing direction `facing`.
void addBookRow(SimulatedScene* scene, SceneRandom* random, int axis, double start, double end, double back,
                double facing, double z, double max_height)
{
  double position = start + random->uniform(0.0, 0.05);
  while (position < end - 0.03)
  {
    if (random->uniform(0.0, 1.0) < 0.08)
    {
      position += random->uniform(0.05, 0.15);
      continue;
    }
    const double width = random->uniform(0.02, 0.06);
    if (position + width > end)
      break;
    const double height = std::min(random->uniform(0.16, 0.30), max_height);
    const double depth = random->uniform(0.17, 0.25);
    Eigen::Vector3d center, half;
    const double along = position + 0.5 * width;
    const double across = back + facing * (0.02 + 0.5 * depth);
    center = axis == 0 ? Eigen::Vector3d(along, across, z + 0.5 * height)
                       : Eigen::Vector3d(across, along, z + 0.5 * height);
    half = axis == 0 ? Eigen::Vector3d(0.5 * width, 0.5 * depth, 0.5 * height)
                     : Eigen::Vector3d(0.5 * depth, 0.5 * width, 0.5 * height);
    addBox(scene, center, half, randomSaturatedColor(random), SurfacePattern::kPlain, 0.1);
    position += width + random->uniform(0.0, 0.006);
  }
}

// A bookshelf against a wall: `axis` is the wall's along-axis (0 = x, 1 = y), `back` the wall
// coordinate, `facing` +1/-1 the direction into the room.
void addBookshelf(SimulatedScene* scene, SceneRandom* random, int axis, double start, double end, double back,
                  double facing)
{
  const double depth = 0.35, height = 2.0, board = 0.02;
  const Eigen::Vector3f wood(0.55f, 0.38f, 0.22f);
  auto place = [&](double along_center, double along_half, double across_from_wall, double across_half,
                   double z_center, double z_half) {
    const double across = back + facing * across_from_wall;
    const Eigen::Vector3d center = axis == 0 ? Eigen::Vector3d(along_center, across, z_center)
                                             : Eigen::Vector3d(across, along_center, z_center);
    const Eigen::Vector3d half = axis == 0 ? Eigen::Vector3d(along_half, across_half, z_half)
                                           : Eigen::Vector3d(across_half, along_half, z_half);
    addBox(scene, center, half, wood, SurfacePattern::kNoise, 0.08);
  };
  const double mid = 0.5 * (start + end), half_width = 0.5 * (end - start);
  place(mid, half_width, 0.5 * board, 0.5 * board, 0.5 * height, 0.5 * height);                   // back panel
  place(start + 0.5 * board, 0.5 * board, 0.5 * depth, 0.5 * depth, 0.5 * height, 0.5 * height);  // sides
  place(end - 0.5 * board, 0.5 * board, 0.5 * depth, 0.5 * depth, 0.5 * height, 0.5 * height);
  const double shelf_z[] = {0.08, 0.46, 0.84, 1.22, 1.60, 1.98};
  for (const double z : shelf_z)
    place(mid, half_width - board, 0.5 * depth, 0.5 * depth, z, 0.5 * board);
  for (int level = 0; level < 5; ++level)
  {
    // Leave one shelf mostly empty with a couple of objects: less repetitive for features.
    if (level == 3)
    {
      const double along = start + random->uniform(0.2, 0.5) * (end - start);
      const Eigen::Vector3d center =
          axis == 0 ? Eigen::Vector3d(along, back + facing * 0.18, shelf_z[level] + 0.01 + 0.09)
                    : Eigen::Vector3d(back + facing * 0.18, along, shelf_z[level] + 0.01 + 0.09);
      addBox(scene, center, Eigen::Vector3d(0.1, 0.1, 0.09), randomSaturatedColor(random), SurfacePattern::kStripes,
             0.03, random->uniform(10.0, 40.0));
      continue;
    }
    addBookRow(scene, random, axis, start + board, end - board, back, facing, shelf_z[level] + 0.5 * board,
               shelf_z[level + 1] - shelf_z[level] - board - 0.02);
  }
}

void addTable(SimulatedScene* scene, const Eigen::Vector3d& top_center, double half_x, double half_y,
              const Eigen::Vector3f& color)
{
  const double thickness = 0.04, leg = 0.025;
  addBox(scene, top_center, Eigen::Vector3d(half_x, half_y, 0.5 * thickness), color, SurfacePattern::kNoise, 0.15);
  const double leg_height = top_center.z() - 0.5 * thickness;
  for (int corner = 0; corner < 4; ++corner)
  {
    const double x = top_center.x() + (corner & 1 ? 1 : -1) * (half_x - 0.06);
    const double y = top_center.y() + (corner & 2 ? 1 : -1) * (half_y - 0.06);
    addBox(scene, Eigen::Vector3d(x, y, 0.5 * leg_height), Eigen::Vector3d(leg, leg, 0.5 * leg_height),
           color * 0.6f, SurfacePattern::kPlain, 0.1);
  }
}

// A box resting on a surface at height `z`.
void addRestingBox(SimulatedScene* scene, double x, double y, double z, const Eigen::Vector3d& size,
                   const Eigen::Vector3f& color, SurfacePattern pattern, double scale, double yaw_deg = 0.0)
{
  addBox(scene, Eigen::Vector3d(x, y, z + 0.5 * size.z()), 0.5 * size, color, pattern, scale, yaw_deg);
}
}  // namespace

double kinectDepthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

double kinectDepthQuantum(double z) { return z * z / (kIrFocal * kBaseline * kSubpixel); }

SimulatedScene makeIndoorRoom(unsigned seed)
{
  SimulatedScene scene;
  scene.texture_seed = seed;
  SceneRandom random(seed);
  const double hx = 3.0, hy = 2.5, hz = 1.3, skin = 0.005;

  SceneBox shell;
  shell.center = Eigen::Vector3d(0, 0, hz);
  shell.half_extents = Eigen::Vector3d(hx, hy, hz);
  shell.color = Eigen::Vector3f(0.85f, 0.83f, 0.78f);
  shell.pattern = SurfacePattern::kNoise;
  shell.pattern_scale = 0.4;
  shell.hollow = true;
  scene.boxes.push_back(shell);

  // Floor tiles, ceiling and differently painted walls, as thin panels on the shell.
  addBox(&scene, {0, 0, skin}, {hx, hy, skin}, {0.70f, 0.62f, 0.50f}, SurfacePattern::kChecker, 0.5);
  addBox(&scene, {0, 0, 2 * hz - skin}, {hx, hy, skin}, {0.95f, 0.95f, 0.93f}, SurfacePattern::kNoise, 0.6);
  addBox(&scene, {hx - skin, 0, hz}, {skin, hy, hz}, {0.80f, 0.85f, 0.90f}, SurfacePattern::kNoise, 0.35);
  addBox(&scene, {-hx + skin, 0, hz}, {skin, hy, hz}, {0.90f, 0.85f, 0.70f}, SurfacePattern::kNoise, 0.45);
  addBox(&scene, {0, hy - skin, hz}, {hx, skin, hz}, {0.78f, 0.88f, 0.78f}, SurfacePattern::kNoise, 0.3);
  addBox(&scene, {0, -hy + skin, hz}, {hx, skin, hz}, {0.92f, 0.80f, 0.78f}, SurfacePattern::kNoise, 0.5);
  // Skirting boards: a step between floor and wall along every wall.
  const Eigen::Vector3f skirting(0.35f, 0.30f, 0.28f);
  addBox(&scene, {hx - 0.01, 0, 0.05}, {0.01, hy, 0.05}, skirting, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.01, 0, 0.05}, {0.01, hy, 0.05}, skirting, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {0, hy - 0.01, 0.05}, {hx, 0.01, 0.05}, skirting, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {0, -hy + 0.01, 0.05}, {hx, 0.01, 0.05}, skirting, SurfacePattern::kPlain, 0.1);

  // East wall (x = +3): bookshelf, radiator with a poster above, cabinet with drawers.
  addBookshelf(&scene, &random, 1, -1.9, -0.7, hx, -1.0);
  addBox(&scene, {hx - 0.06, -0.05, 0.45}, {0.05, 0.4, 0.3}, {0.9f, 0.9f, 0.9f}, SurfacePattern::kStripes, 0.04);
  addBox(&scene, {hx - 0.012, 0.0, 1.45}, {0.006, 0.35, 0.45}, {0.9f, 0.9f, 0.9f}, SurfacePattern::kStripes, 0.09);
  addRestingBox(&scene, hx - 0.26, 1.3, 0.0, {0.5, 0.9, 1.05}, {0.30f, 0.40f, 0.55f}, SurfacePattern::kNoise, 0.2);
  for (int drawer = 0; drawer < 3; ++drawer)
  {
    const double z = 0.2 + drawer * 0.32;
    addBox(&scene, {hx - 0.52, 1.3, z}, {0.01, 0.42, 0.14}, {0.45f, 0.55f, 0.70f}, SurfacePattern::kPlain, 0.1);
    addBox(&scene, {hx - 0.545, 1.3, z + 0.06}, {0.015, 0.08, 0.012}, {0.2f, 0.2f, 0.2f}, SurfacePattern::kPlain, 0.1);
  }
  addRestingBox(&scene, hx - 0.3, 1.2, 1.05, {0.3, 0.25, 0.35}, {0.85f, 0.35f, 0.15f}, SurfacePattern::kNoise, 0.05, 15);
  addRestingBox(&scene, hx - 0.25, 1.55, 1.05, {0.2, 0.2, 0.12}, {0.2f, 0.6f, 0.3f}, SurfacePattern::kPlain, 0.1);

  // North wall (y = +2.5): bookshelf, sofa, checker poster.
  addBookshelf(&scene, &random, 0, -2.5, -1.3, hy, -1.0);
  const Eigen::Vector3f fabric(0.45f, 0.15f, 0.18f);
  addRestingBox(&scene, 0.4, hy - 0.45, 0.0, {1.8, 0.8, 0.42}, fabric, SurfacePattern::kNoise, 0.1);
  addRestingBox(&scene, 0.4, hy - 0.12, 0.42, {1.8, 0.2, 0.45}, fabric, SurfacePattern::kNoise, 0.1);
  addRestingBox(&scene, -0.58, hy - 0.45, 0.0, {0.18, 0.8, 0.62}, fabric * 0.8f, SurfacePattern::kNoise, 0.1);
  addRestingBox(&scene, 1.38, hy - 0.45, 0.0, {0.18, 0.8, 0.62}, fabric * 0.8f, SurfacePattern::kNoise, 0.1);
  addRestingBox(&scene, 0.0, hy - 0.4, 0.42, {0.4, 0.15, 0.35}, {0.9f, 0.8f, 0.3f}, SurfacePattern::kChecker, 0.08, -12);
  addBox(&scene, {0.4, hy - 0.012, 1.6}, {0.5, 0.006, 0.35}, {0.95f, 0.95f, 0.95f}, SurfacePattern::kChecker, 0.12);
  addRestingBox(&scene, 2.2, hy - 0.3, 0.0, {0.45, 0.45, 0.75}, {0.25f, 0.25f, 0.28f}, SurfacePattern::kNoise, 0.1, 8);
  addRestingBox(&scene, 2.2, hy - 0.3, 0.75, {0.25, 0.25, 0.3}, {0.2f, 0.55f, 0.2f}, SurfacePattern::kNoise, 0.03);

  // West wall (x = -3): desk with clutter, window frame, chair (rotated).
  const Eigen::Vector3f desk(0.62f, 0.45f, 0.30f);
  addTable(&scene, {-hx + 0.45, 0.1, 0.75}, 0.4, 0.75, desk);
  addRestingBox(&scene, -hx + 0.3, -0.3, 0.77, {0.08, 0.55, 0.35}, {0.1f, 0.1f, 0.12f}, SurfacePattern::kPlain, 0.1, -10);
  addRestingBox(&scene, -hx + 0.5, 0.45, 0.77, {0.3, 0.22, 0.1}, {0.9f, 0.9f, 0.85f}, SurfacePattern::kStripes, 0.02, 25);
  addRestingBox(&scene, -hx + 0.55, 0.45, 0.87, {0.2, 0.16, 0.12}, {0.2f, 0.4f, 0.8f}, SurfacePattern::kNoise, 0.04, 5);
  addRestingBox(&scene, -hx + 0.35, 0.7, 0.77, {0.12, 0.12, 0.22}, {0.85f, 0.2f, 0.2f}, SurfacePattern::kPlain, 0.1);
  addRestingBox(&scene, -hx + 0.6, -0.1, 0.77, {0.25, 0.35, 0.03}, {0.3f, 0.3f, 0.3f}, SurfacePattern::kChecker, 0.02);
  const Eigen::Vector3f frame(0.95f, 0.95f, 0.95f);
  addBox(&scene, {-hx + 0.03, 0.1, 1.2}, {0.03, 0.7, 0.04}, frame, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.03, 0.1, 2.1}, {0.03, 0.7, 0.04}, frame, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.03, -0.56, 1.65}, {0.03, 0.04, 0.45}, frame, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.03, 0.76, 1.65}, {0.03, 0.04, 0.45}, frame, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.02, 0.1, 1.65}, {0.02, 0.02, 0.41}, frame, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-hx + 0.008, 0.1, 1.65}, {0.008, 0.62, 0.41}, {0.55f, 0.75f, 0.95f}, SurfacePattern::kNoise, 0.3);
  const double chair_yaw = 30.0;
  const Eigen::AngleAxisd chair_rotation(chair_yaw * kDegToRad, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d chair_center(-hx + 1.1, -0.6, 0.0);
  const Eigen::Vector3f chair_color(0.25f, 0.3f, 0.35f);
  addRestingBox(&scene, chair_center.x(), chair_center.y(), 0.0, {0.06, 0.06, 0.44}, chair_color * 0.5f,
                SurfacePattern::kPlain, 0.1, chair_yaw);
  addRestingBox(&scene, chair_center.x(), chair_center.y(), 0.44, {0.45, 0.45, 0.06}, chair_color,
                SurfacePattern::kNoise, 0.05, chair_yaw);
  const Eigen::Vector3d back_offset = chair_rotation * Eigen::Vector3d(0.21, 0.0, 0.0);
  addRestingBox(&scene, chair_center.x() + back_offset.x(), chair_center.y() + back_offset.y(), 0.5,
                {0.04, 0.42, 0.45}, chair_color, SurfacePattern::kNoise, 0.05, chair_yaw);

  // South wall (y = -2.5): door, table with boxes, wall shelf.
  addBox(&scene, {-1.6, -hy + 0.02, 1.0}, {0.45, 0.02, 1.0}, {0.6f, 0.42f, 0.28f}, SurfacePattern::kNoise, 0.12);
  addBox(&scene, {-1.25, -hy + 0.06, 1.0}, {0.06, 0.03, 0.015}, {0.8f, 0.8f, 0.75f}, SurfacePattern::kPlain, 0.1);
  addBox(&scene, {-1.6, -hy + 0.03, 2.03}, {0.52, 0.03, 0.03}, frame, SurfacePattern::kPlain, 0.1);
  addTable(&scene, {0.6, -hy + 0.45, 0.72}, 0.7, 0.4, {0.85f, 0.85f, 0.82f});
  addRestingBox(&scene, 0.2, -hy + 0.35, 0.74, {0.35, 0.25, 0.25}, {0.7f, 0.5f, 0.25f}, SurfacePattern::kStripes, 0.05, 0);
  addRestingBox(&scene, 0.7, -hy + 0.5, 0.74, {0.18, 0.18, 0.4}, {0.2f, 0.3f, 0.7f}, SurfacePattern::kNoise, 0.05, 35);
  addRestingBox(&scene, 1.05, -hy + 0.3, 0.74, {0.3, 0.2, 0.12}, {0.9f, 0.85f, 0.2f}, SurfacePattern::kChecker, 0.04, -20);
  addRestingBox(&scene, 1.05, -hy + 0.3, 0.86, {0.16, 0.12, 0.1}, {0.8f, 0.2f, 0.5f}, SurfacePattern::kPlain, 0.1, 10);
  addBox(&scene, {0.6, -hy + 0.13, 1.55}, {0.6, 0.12, 0.015}, {0.55f, 0.38f, 0.22f}, SurfacePattern::kNoise, 0.1);
  for (int item = 0; item < 5; ++item)
  {
    const double x = 0.1 + item * 0.24 + random.uniform(-0.04, 0.04);
    const Eigen::Vector3d size(random.uniform(0.08, 0.16), random.uniform(0.08, 0.16), random.uniform(0.08, 0.3));
    addRestingBox(&scene, x, -hy + 0.13, 1.565, size, randomSaturatedColor(&random), SurfacePattern::kNoise, 0.04,
                  random.uniform(-30, 30));
  }
  addBox(&scene, {-0.2, -hy + 0.012, 1.6}, {0.3, 0.006, 0.22}, {0.9f, 0.9f, 0.9f}, SurfacePattern::kStripes, 0.06);

  // Corners: a pillar, stacked crates (rotated), a bin.
  addBox(&scene, {-hx + 0.25, -hy + 0.25, hz}, {0.25, 0.25, hz}, {0.75f, 0.75f, 0.72f}, SurfacePattern::kNoise, 0.2);
  addRestingBox(&scene, 2.3, -1.9, 0.0, {0.6, 0.5, 0.45}, {0.65f, 0.5f, 0.3f}, SurfacePattern::kStripes, 0.07, 20);
  addRestingBox(&scene, 2.3, -1.9, 0.45, {0.4, 0.35, 0.3}, {0.6f, 0.45f, 0.25f}, SurfacePattern::kNoise, 0.05, -15);
  addRestingBox(&scene, 1.7, -2.1, 0.0, {0.3, 0.3, 0.3}, {0.3f, 0.55f, 0.6f}, SurfacePattern::kChecker, 0.06, 40);
  addRestingBox(&scene, -2.2, 1.9, 0.0, {0.35, 0.35, 0.5}, {0.3f, 0.3f, 0.3f}, SurfacePattern::kNoise, 0.05, 0);
  addRestingBox(&scene, -1.0, 2.1, 0.0, {0.5, 0.4, 0.35}, {0.7f, 0.6f, 0.4f}, SurfacePattern::kStripes, 0.05,
                random.uniform(-30, 30));

  return scene;
}

double scriptedPathDuration() { return kPathDuration; }

Isometry scriptedCameraPose(double t_seconds)
{
  const double theta = 2.0 * M_PI * t_seconds / kPathDuration;
  const double radius_x = 1.2 + 0.15 * std::sin(3.0 * theta);
  const double radius_y = 0.85 + 0.1 * std::sin(2.0 * theta + 1.0);
  const Eigen::Vector3d position(radius_x * std::cos(theta), radius_y * std::sin(theta),
                                 1.35 + 0.08 * std::sin(2.0 * theta));
  // Looking roughly outwards, swaying in yaw and pitch like a hand-held sensor.
  const double yaw = theta + 0.25 * std::sin(2.0 * theta) + 0.15 * std::sin(5.0 * theta);
  const double pitch = (-10.0 + 5.0 * std::sin(3.0 * theta + 0.5)) * kDegToRad;
  const double roll = 3.0 * std::sin(5.0 * theta) * kDegToRad;

  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch));
  const Eigen::Vector3d right(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d rotation;
  rotation << right, down, forward;
  Isometry pose = Isometry::Identity();
  pose.linear() = rotation * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = position;
  return pose;
}

double castRay(const SimulatedScene& scene, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction)
{
  Hit hit;
  for (size_t i = 0; i < scene.boxes.size(); ++i)
    intersect(prepareBox(scene.boxes[i], origin), static_cast<int>(i), direction, &hit);
  return hit.t;
}

RenderedFrame renderFrame(const SimulatedScene& scene, const Isometry& T_world_camera,
                          const SimulatedCameraSettings& settings, unsigned frame_index)
{
  const CameraIntrinsics& intrinsics = settings.intrinsics;
  const int width = intrinsics.width, height = intrinsics.height;
  RenderedFrame frame;
  frame.width = width;
  frame.height = height;
  frame.depth_mm.assign(static_cast<size_t>(width) * height, 0);
  frame.rgb.assign(static_cast<size_t>(width) * height * 3, 0);
  if (!intrinsics.valid())
    return frame;

  const Eigen::Vector3d origin = T_world_camera.translation();
  const Eigen::Matrix3d rotation = T_world_camera.linear();
  const Isometry T_camera_world = T_world_camera.inverse();
  std::vector<PreparedBox> boxes;
  boxes.reserve(scene.boxes.size());
  for (const SceneBox& box : scene.boxes)
  {
    PreparedBox prepared = prepareBox(box, origin);
    computeFootprint(&prepared, T_camera_world, intrinsics);
    if (prepared.u_max >= prepared.u_min && prepared.v_max >= prepared.v_min)
      boxes.push_back(prepared);
  }

  const size_t pixels = static_cast<size_t>(width) * height;
  // Noise-free depth (m) and cosine of incidence, kept for the discontinuity test of pass two.
  std::vector<float> clean_depth(pixels, 0.f), incidence_cos(pixels, 0.f);
  const int threads = settings.num_threads > 0 ? settings.num_threads : omp_get_max_threads();

#pragma omp parallel num_threads(threads)
  {
    std::vector<int> row_boxes;
    row_boxes.reserve(boxes.size());
#pragma omp for schedule(dynamic, 8)
    for (int v = 0; v < height; ++v)
    {
      row_boxes.clear();
      for (size_t b = 0; b < boxes.size(); ++b)
        if (boxes[b].v_min <= v && v <= boxes[b].v_max)
          row_boxes.push_back(static_cast<int>(b));
      const double y = (v - intrinsics.cy) / intrinsics.fy;
      for (int u = 0; u < width; ++u)
      {
        const Eigen::Vector3d ray_camera((u - intrinsics.cx) / intrinsics.fx, y, 1.0);
        const Eigen::Vector3d direction = rotation * ray_camera;
        Hit hit;
        for (const int b : row_boxes)
          if (boxes[b].u_min <= u && u <= boxes[b].u_max)
            intersect(boxes[b], b, direction, &hit);
        if (hit.box < 0)
          continue;
        const size_t pixel = static_cast<size_t>(v) * width + u;
        const PreparedBox& prepared = boxes[hit.box];
        // The ray's camera z component is 1, so t is the depth along the optical axis.
        clean_depth[pixel] = static_cast<float>(hit.t);
        Eigen::Vector3d normal_local = Eigen::Vector3d::Zero();
        normal_local[hit.axis] = hit.normal_sign;
        incidence_cos[pixel] = static_cast<float>(
            std::abs((prepared.box->rotation * normal_local).dot(direction)) / direction.norm());
        const Eigen::Vector3f color = shadeHit(scene, prepared, hit, origin, direction);
        for (int c = 0; c < 3; ++c)
        {
          double value = 255.0 * color[c];
          if (settings.noise)
            value += 2.0 * gaussianFromKey(pixelKey(settings.seed, frame_index, pixel, 10 + c));
          frame.rgb[3 * pixel + c] = static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
        }
      }
    }

    const double cos_dropout_start = std::cos((settings.max_incidence_deg - 6.0) * kDegToRad);
    const double cos_dropout_full = std::cos(settings.max_incidence_deg * kDegToRad);
#pragma omp for schedule(static)
    for (int v = 0; v < height; ++v)
    {
      for (int u = 0; u < width; ++u)
      {
        const size_t pixel = static_cast<size_t>(v) * width + u;
        double z = clean_depth[pixel];
        if (z <= 0.0)
          continue;
        if (settings.noise)
        {
          // Grazing surfaces return no speckle: certain loss past the limit, a ramp before it.
          const double cos_incidence = incidence_cos[pixel];
          if (cos_incidence < cos_dropout_full)
            continue;
          if (cos_incidence < cos_dropout_start)
          {
            const double loss = (cos_dropout_start - cos_incidence) / (cos_dropout_start - cos_dropout_full);
            if (uniformFromKey(pixelKey(settings.seed, frame_index, pixel, 1)) < loss)
              continue;
          }
          // The background just beside a foreground edge is shadowed from the projector.
          const double jump = std::max(0.03, 0.04 * z);
          bool behind_edge = false;
          const int du[4] = {-1, 1, 0, 0}, dv[4] = {0, 0, -1, 1};
          for (int k = 0; k < 4 && !behind_edge; ++k)
          {
            const int nu = u + du[k], nv = v + dv[k];
            if (nu < 0 || nv < 0 || nu >= width || nv >= height)
              continue;
            const float neighbour = clean_depth[static_cast<size_t>(nv) * width + nu];
            behind_edge = neighbour > 0.f && z - neighbour > jump;
          }
          if (behind_edge && uniformFromKey(pixelKey(settings.seed, frame_index, pixel, 2)) < 0.8)
            continue;
          z += kinectDepthSigma(z) * gaussianFromKey(pixelKey(settings.seed, frame_index, pixel, 3));
          const double disparity = kIrFocal * kBaseline / std::max(z, 1e-3);
          z = kIrFocal * kBaseline / (std::round(disparity * kSubpixel) / kSubpixel);
        }
        if (z < settings.min_depth || z > settings.max_depth)
          continue;
        frame.depth_mm[pixel] = static_cast<uint16_t>(std::min(std::lround(z * 1000.0), 65535L));
      }
    }
  }
  return frame;
}
}  // namespace kinect_mapping
