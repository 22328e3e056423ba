#include <kinect_mapping/sim/simulated_scene.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <omp.h>

#include <Eigen/Eigenvalues>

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

// Approximately standard normal sample from a key: the sum of four 16-bit uniforms (Irwin-Hall),
// bounded at +-3.46 sigma and several times cheaper than Box-Muller.
double gaussianFromKey(uint64_t key)
{
  const uint64_t bits = mix64(key);
  const double sum = static_cast<double>((bits & 0xffff) + ((bits >> 16) & 0xffff) + ((bits >> 32) & 0xffff) +
                                         (bits >> 48)) *
                     (1.0 / 65536.0);
  return (sum - 2.0) * 1.7320508075688772;
}

uint64_t frameKey(unsigned seed, unsigned frame) { return mix64(mix64(seed) ^ frame); }

// Keys of one pixel's samples; mix64 inside uniformFromKey / gaussianFromKey does the hashing.
uint64_t pixelKey(uint64_t frame_key, size_t pixel, uint64_t stream)
{
  return frame_key ^ (static_cast<uint64_t>(pixel) << 8 | stream) * 0x632BE59BD9B4E019ull;
}

// Three approximately normal samples (triangular, unit variance) for the color channels.
void colorNoise(uint64_t key, double* samples)
{
  const uint64_t bits = mix64(key);
  for (int c = 0; c < 3; ++c)
  {
    const double a = static_cast<double>((bits >> (20 * c)) & 0x3ff), b = static_cast<double>((bits >> (20 * c + 10)) & 0x3ff);
    samples[c] = ((a + b) * (1.0 / 1024.0) - 1.0) * 2.449489742783178;
  }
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

// Cheap 32-bit lattice hash for the textures; quality only has to fool the eye and a detector.
float hashUnit(int64_t ix, int64_t iy, uint64_t salt)
{
  uint32_t h = static_cast<uint32_t>(ix) * 0x8DA6B343u ^ static_cast<uint32_t>(iy) * 0xD8163841u ^
               static_cast<uint32_t>(salt ^ (salt >> 32));
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

// std::floor is a library call on baseline x86-64 (no SSE4.1 round instruction).
int64_t floorToInt(double x)
{
  const int64_t truncated = static_cast<int64_t>(x);
  return truncated - (x < static_cast<double>(truncated));
}

// Random lattice values for the value noise, wrapped every kNoiseSize cells; a salt shifts the
// lattice so that faces do not share a texture.
constexpr int kNoiseSize = 256;

const float* noiseLattice()
{
  static const std::vector<float> lattice = [] {
    std::vector<float> values(kNoiseSize * kNoiseSize);
    for (int i = 0; i < kNoiseSize * kNoiseSize; ++i)
      values[i] = static_cast<float>(uniformFromKey(0xA5A5A5A5ull + i));
    return values;
  }();
  return lattice.data();
}

float valueNoise(const float* lattice, double x, double y, uint64_t salt)
{
  const int64_t ix = floorToInt(x), iy = floorToInt(y);
  const float tx = static_cast<float>(x - ix), ty = static_cast<float>(y - iy);
  const float sx = tx * tx * (3.f - 2.f * tx), sy = ty * ty * (3.f - 2.f * ty);
  const int x0 = static_cast<int>((ix + static_cast<int64_t>(salt & 0xff)) & (kNoiseSize - 1));
  const int y0 = static_cast<int>((iy + static_cast<int64_t>((salt >> 8) & 0xff)) & (kNoiseSize - 1));
  const int x1 = (x0 + 1) & (kNoiseSize - 1), y1 = (y0 + 1) & (kNoiseSize - 1);
  const float a = lattice[y0 * kNoiseSize + x0], b = lattice[y0 * kNoiseSize + x1];
  const float c = lattice[y1 * kNoiseSize + x0], d = lattice[y1 * kNoiseSize + x1];
  const float top = a + (b - a) * sx, bottom = c + (d - c) * sx;
  return top + (bottom - top) * sy;
}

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

PreparedBox prepareBox(const SceneBox& box, const Eigen::Vector3d& origin, int index = 0, unsigned texture_seed = 0)
{
  PreparedBox prepared;
  prepared.box = &box;
  prepared.world_to_box = box.rotation.transpose();
  prepared.axis_aligned = box.rotation.isIdentity(1e-12);
  prepared.hollow = box.hollow;
  const Eigen::Vector3d origin_local = prepared.world_to_box * (origin - box.center);
  for (int a = 0; a < 3; ++a)
  {
    prepared.origin_local[a] = origin_local[a];
    prepared.half[a] = box.half_extents[a];
  }
  if (!box.hollow)
    prepared.distance = (origin_local.cwiseAbs() - box.half_extents).cwiseMax(0.0).norm();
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

float patternFactor(const float* lattice, const SurfaceLook& look, double u, double v, uint64_t salt,
                    float* channel_tint)
{
  channel_tint[0] = channel_tint[1] = channel_tint[2] = 1.f;
  const double inverse_scale = 1.0 / std::max(look.pattern_scale, 1e-3);
  switch (look.pattern)
  {
    case SurfacePattern::kPlain:
      return 0.9f + 0.1f * valueNoise(lattice, u * 3.3, v * 3.3, salt);
    case SurfacePattern::kNoise:
      return 0.55f + 0.3f * valueNoise(lattice, u * inverse_scale, v * inverse_scale, salt) +
             0.15f * valueNoise(lattice, u * 4.3 * inverse_scale, v * 4.3 * inverse_scale, salt >> 16);
    case SurfacePattern::kChecker:
    {
      const int64_t iu = floorToInt(u * inverse_scale), iv = floorToInt(v * inverse_scale);
      const float parity = ((iu + iv) & 1) ? 0.62f : 1.0f;
      return parity * (0.85f + 0.15f * hashUnit(iu, iv, salt)) *
             (0.92f + 0.08f * valueNoise(lattice, u * 20.0, v * 20.0, salt >> 16));
    }
    case SurfacePattern::kStripes:
    {
      const int64_t band = floorToInt(u * inverse_scale);
      for (int c = 0; c < 3; ++c)
        channel_tint[c] = 0.35f + 0.65f * hashUnit(band, c, salt);
      return 0.9f + 0.1f * valueNoise(lattice, u * 25.0, v * 25.0, salt >> 16);
    }
  }
  return 1.f;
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

void addBox(SimulatedScene* scene, const Eigen::Vector3d& center, const Eigen::Vector3d& half_extents,
            const Eigen::Vector3f& color, SurfacePattern pattern, double pattern_scale, double yaw_deg = 0.0)
{
  SceneBox box;
  box.center = center;
  box.half_extents = half_extents;
  box.look.color = color;
  box.look.pattern = pattern;
  box.look.pattern_scale = pattern_scale;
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

// A folding screen of `panels` panels standing on the floor, starting at `start` and running
// along `direction_deg`, each panel folded `fold_deg` alternately to either side of that line:
// faces at two yaws, seen head-on from the room, pin down sliding along the wall behind.
void addFoldingScreen(SimulatedScene* scene, const Eigen::Vector2d& start, double direction_deg, int panels,
                      double panel_width, double height, double fold_deg, const Eigen::Vector3f& color)
{
  Eigen::Vector2d position = start;
  for (int panel = 0; panel < panels; ++panel)
  {
    const double yaw = (direction_deg + (panel % 2 ? -fold_deg : fold_deg)) * kDegToRad;
    const Eigen::Vector2d along(std::cos(yaw), std::sin(yaw));
    const Eigen::Vector2d center = position + 0.5 * panel_width * along;
    addBox(scene, {center.x(), center.y(), 0.02 + 0.5 * height}, {0.5 * panel_width, 0.015, 0.5 * height}, color,
           SurfacePattern::kStripes, 0.09, yaw / kDegToRad);
    position += panel_width * along;
  }
}

// An office chair: a stem, a seat and a backrest on the seat's +x side (box frame turned by `yaw_deg`).
void addChair(SimulatedScene* scene, const Eigen::Vector2d& center, double yaw_deg, const Eigen::Vector3f& color)
{
  addRestingBox(scene, center.x(), center.y(), 0.0, {0.06, 0.06, 0.44}, color * 0.5f, SurfacePattern::kPlain, 0.1,
                yaw_deg);
  addRestingBox(scene, center.x(), center.y(), 0.44, {0.45, 0.45, 0.06}, color, SurfacePattern::kNoise, 0.05, yaw_deg);
  const Eigen::Vector2d back = center + Eigen::Rotation2Dd(yaw_deg * kDegToRad) * Eigen::Vector2d(0.21, 0.0);
  addRestingBox(scene, back.x(), back.y(), 0.5, {0.04, 0.42, 0.45}, color, SurfacePattern::kNoise, 0.05, yaw_deg);
}

// An upholstered armchair on the floor at `center`, its seat facing `facing_deg` (world yaw).
void addArmchair(SimulatedScene* scene, const Eigen::Vector2d& center, double facing_deg, const Eigen::Vector3f& color)
{
  const Eigen::Rotation2Dd rotation(facing_deg * kDegToRad);
  auto part = [&](double forward, double left, double z, const Eigen::Vector3d& size, float shade) {
    const Eigen::Vector2d offset = rotation * Eigen::Vector2d(forward, left);
    addRestingBox(scene, center.x() + offset.x(), center.y() + offset.y(), z, size, color * shade,
                  SurfacePattern::kNoise, 0.08, facing_deg);
  };
  part(0.05, 0.0, 0.0, {0.65, 0.56, 0.42}, 1.0f);      // seat
  part(-0.3, 0.0, 0.0, {0.16, 0.8, 0.85}, 0.85f);      // back
  part(0.02, 0.33, 0.0, {0.72, 0.14, 0.62}, 0.75f);    // arms
  part(0.02, -0.33, 0.0, {0.72, 0.14, 0.62}, 0.75f);
}

// A potted plant: a square pot turned 45 degrees and leaves as thin boxes tilted every way, so
// it shows surface normals in many directions.
void addPlant(SimulatedScene* scene, SceneRandom* random, const Eigen::Vector2d& center, double height)
{
  addRestingBox(scene, center.x(), center.y(), 0.0, {0.3, 0.3, 0.32}, {0.7f, 0.35f, 0.2f}, SurfacePattern::kNoise,
                0.05, 45.0);
  addRestingBox(scene, center.x(), center.y(), 0.32, {0.03, 0.03, height - 0.5}, {0.35f, 0.25f, 0.12f},
                SurfacePattern::kPlain, 0.1);
  for (int leaf = 0; leaf < 7; ++leaf)
  {
    const double yaw = leaf * 2.4 + random->uniform(-0.3, 0.3);
    const double z = 0.55 + (height - 0.6) * leaf / 6.0;
    const double reach = random->uniform(0.1, 0.2);
    SceneBox box;
    box.center = Eigen::Vector3d(center.x() + reach * std::cos(yaw), center.y() + reach * std::sin(yaw), z);
    box.half_extents = Eigen::Vector3d(random->uniform(0.1, 0.16), random->uniform(0.06, 0.1), 0.008);
    box.rotation = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(random->uniform(-0.6, -0.25), Eigen::Vector3d::UnitY()))
                       .toRotationMatrix();
    box.look.color = Eigen::Vector3f(0.2f, 0.5f, 0.18f) * static_cast<float>(random->uniform(0.8, 1.2));
    box.look.pattern = SurfacePattern::kNoise;
    box.look.pattern_scale = 0.05;
    scene->boxes.push_back(box);
  }
}
}  // namespace

double kinectDepthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

double kinectDepthQuantum(double z) { return z * z / (kIrFocal * kBaseline * kSubpixel); }

SimulatedScene makeIndoorRoom(unsigned seed)
{
  SimulatedScene scene;
  scene.texture_seed = seed;
  SceneRandom random(seed);
  const double hx = 3.0, hy = 2.5, hz = 1.3;

  SceneBox shell;
  shell.center = Eigen::Vector3d(0, 0, hz);
  shell.half_extents = Eigen::Vector3d(hx, hy, hz);
  shell.hollow = true;
  // Faces by outward normal: the west wall is the -x face, the floor the -z face.
  shell.face_looks = {
    {{0.90f, 0.85f, 0.70f}, SurfacePattern::kNoise, 0.45},   // west wall
    {{0.80f, 0.85f, 0.90f}, SurfacePattern::kNoise, 0.35},   // east wall
    {{0.92f, 0.80f, 0.78f}, SurfacePattern::kNoise, 0.5},    // south wall
    {{0.78f, 0.88f, 0.78f}, SurfacePattern::kNoise, 0.3},    // north wall
    {{0.70f, 0.62f, 0.50f}, SurfacePattern::kChecker, 0.5},  // floor tiles
    {{0.95f, 0.95f, 0.93f}, SurfacePattern::kNoise, 0.6},    // ceiling
  };
  shell.look = shell.face_looks.front();
  scene.boxes.push_back(shell);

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
  addRestingBox(&scene, hx - 0.3, 1.2, 1.05, {0.3, 0.25, 0.35}, {0.85f, 0.35f, 0.15f}, SurfacePattern::kNoise, 0.05, 40);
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
  addRestingBox(&scene, -hx + 0.35, -0.3, 0.77, {0.08, 0.55, 0.35}, {0.1f, 0.1f, 0.12f}, SurfacePattern::kPlain, 0.1, -35);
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
  addChair(&scene, {-hx + 1.1, -0.6}, 30.0, {0.25f, 0.3f, 0.35f});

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

  // Clutter in front of the middle of each wall, where the path faces a wall squarely: without
  // faces at other yaws such a view leaves sliding along the wall unconstrained.
  addFoldingScreen(&scene, {-1.08, -hy + 0.1}, 0.0, 3, 0.38, 1.6, 38.0, {0.85f, 0.78f, 0.6f});
  addRestingBox(&scene, -0.6, -hy + 0.6, 0.0, {0.9, 0.34, 0.42}, {0.4f, 0.28f, 0.2f}, SurfacePattern::kNoise, 0.1, 12);
  addRestingBox(&scene, -0.8, -hy + 0.6, 0.42, {0.3, 0.22, 0.16}, {0.2f, 0.45f, 0.65f}, SurfacePattern::kChecker,
                0.05, -20);
  addArmchair(&scene, {2.3, 0.05}, 205.0, {0.3f, 0.5f, 0.45f});
  addPlant(&scene, &random, {2.62, 0.62}, 1.3);
  addPlant(&scene, &random, {-2.55, 1.1}, 1.5);
  addRestingBox(&scene, -2.68, 1.65, 0.0, {0.45, 0.45, 0.5}, {0.6f, 0.5f, 0.35f}, SurfacePattern::kStripes, 0.06, 35);
  addRestingBox(&scene, -2.68, 1.65, 0.5, {0.32, 0.28, 0.3}, {0.25f, 0.4f, 0.6f}, SurfacePattern::kNoise, 0.05, -10);
  addChair(&scene, {0.9, -hy + 0.72}, 115.0, {0.5f, 0.2f, 0.2f});
  // Loose cushions on the sofa, turned and leaning back against it.
  const double cushion_yaw[] = {28.0, -32.0, 18.0};
  for (int cushion = 0; cushion < 3; ++cushion)
  {
    SceneBox box;
    box.center = Eigen::Vector3d(-0.2 + 0.55 * cushion, hy - 0.32, 0.62);
    box.half_extents = Eigen::Vector3d(0.22, 0.07, 0.2);
    box.rotation = (Eigen::AngleAxisd(cushion_yaw[cushion] * kDegToRad, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    box.look.color = randomSaturatedColor(&random);
    box.look.pattern = SurfacePattern::kStripes;
    box.look.pattern_scale = 0.06;
    scene.boxes.push_back(box);
  }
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
  // Looking roughly outwards, swaying in yaw and pitch like a hand-held sensor. Pitched down
  // enough that the floor fills the lower part of every view: a wall seen alone (with the
  // camera's height unconstrained) is what makes ICP slide.
  const double yaw = theta + 0.25 * std::sin(2.0 * theta) + 0.15 * std::sin(5.0 * theta);
  const double pitch = (-22.0 + 5.0 * std::sin(3.0 * theta + 0.5)) * kDegToRad;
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

  const Eigen::Vector3d origin = T_world_camera.translation();
  const Eigen::Matrix3d rotation = T_world_camera.linear();
  const Isometry T_camera_world = T_world_camera.inverse();
  std::vector<PreparedBox> boxes;
  boxes.reserve(scene.boxes.size());
  for (size_t i = 0; i < scene.boxes.size(); ++i)
  {
    PreparedBox prepared = prepareBox(scene.boxes[i], origin, static_cast<int>(i), scene.texture_seed);
    computeFootprint(&prepared, T_camera_world, intrinsics);
    if (prepared.u_max >= prepared.u_min && prepared.v_max >= prepared.v_min)
      boxes.push_back(prepared);
  }
  // Nearest boxes first: once a hit is closer than the next box, the rest of the list can't win.
  std::sort(boxes.begin(), boxes.end(),
            [](const PreparedBox& a, const PreparedBox& b) { return a.distance < b.distance; });
  constexpr int kTile = 16;
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  std::vector<std::vector<int>> tile_boxes(static_cast<size_t>(tiles_x) * tiles_y);
  for (size_t b = 0; b < boxes.size(); ++b)
    for (int ty = boxes[b].v_min / kTile; ty <= boxes[b].v_max / kTile; ++ty)
      for (int tx = boxes[b].u_min / kTile; tx <= boxes[b].u_max / kTile; ++tx)
        tile_boxes[static_cast<size_t>(ty) * tiles_x + tx].push_back(static_cast<int>(b));

  // Noise-free depth (m) and cosine of incidence, kept for the discontinuity test of pass two.
  // Reused between calls: fresh multi-megabyte buffers cost page faults on every frame.
  // (Worker threads must see the caller's buffers, hence the plain references.)
  thread_local std::vector<float> depth_scratch, incidence_scratch;
  std::vector<float>& clean_depth = depth_scratch;
  std::vector<float>& incidence_cos = incidence_scratch;
  clean_depth.assign(pixels, 0.f);
  incidence_cos.resize(pixels);
  const int threads = settings.num_threads > 0 ? settings.num_threads : omp_get_max_threads();
  const uint64_t frame_key = frameKey(settings.seed, frame_index);
  const float* lattice = noiseLattice();

#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(dynamic, 4)
    for (int v = 0; v < height; ++v)
    {
      const Eigen::Vector3d row_start =
          rotation * Eigen::Vector3d(-intrinsics.cx / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.0);
      const Eigen::Vector3d column_step = rotation.col(0) / intrinsics.fx;
      for (int u = 0; u < width; ++u)
      {
        const Eigen::Vector3d direction = row_start + u * column_step;
        const double inverse[3] = {safeInverse(direction[0]), safeInverse(direction[1]), safeInverse(direction[2])};
        const double direction_norm = direction.norm();
        Hit hit;
        for (const int b : tile_boxes[static_cast<size_t>(v / kTile) * tiles_x + u / kTile])
        {
          if (boxes[b].distance > hit.t * direction_norm)
            break;
          intersect(boxes[b], b, direction.data(), inverse, &hit);
        }
        if (hit.box < 0)
          continue;
        const size_t pixel = static_cast<size_t>(v) * width + u;
        const PreparedBox& prepared = boxes[hit.box];
        // The ray's camera z component is 1, so t is the depth along the optical axis.
        clean_depth[pixel] = static_cast<float>(hit.t);
        incidence_cos[pixel] =
            static_cast<float>(std::abs(prepared.face_normal[hit.face].dot(direction)) / direction_norm);
        const Eigen::Vector3f color = shadeHit(lattice, prepared, hit, direction);
        double noise[3] = {0.0, 0.0, 0.0};
        if (settings.noise)
          colorNoise(pixelKey(frame_key, pixel, 10), noise);
        for (int c = 0; c < 3; ++c)
        {
          const double value = 255.0 * color[c] + 2.0 * noise[c] + 0.5;
          frame.rgb[3 * pixel + c] = static_cast<uint8_t>(std::clamp(value, 0.0, 255.0));
        }
      }
    }

    const double cos_dropout_start = std::cos((settings.max_incidence_deg - 6.0) * kDegToRad);
    const double cos_dropout_full = std::cos(settings.max_incidence_deg * kDegToRad);
#pragma omp for schedule(dynamic, 8)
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
            if (uniformFromKey(pixelKey(frame_key, pixel, 1)) < loss)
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
          if (behind_edge && uniformFromKey(pixelKey(frame_key, pixel, 2)) < 0.8)
            continue;
          z += kinectDepthSigma(z) * gaussianFromKey(pixelKey(frame_key, pixel, 3));
          const double disparity = kIrFocal * kBaseline / std::max(z, 1e-3);
          z = kIrFocal * kBaseline / (floorToInt(disparity * kSubpixel + 0.5) / kSubpixel);
        }
        if (z < settings.min_depth || z > settings.max_depth)
          continue;
        frame.depth_mm[pixel] = static_cast<uint16_t>(std::min(z * 1000.0 + 0.5, 65535.0));
      }
    }
  }
}
}  // namespace kinect_mapping
