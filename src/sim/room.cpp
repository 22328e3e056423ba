#include <kinect_mapping/sim/room.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "random.h"

namespace kinect_mapping
{
namespace
{
using sim_internal::SceneRandom;

constexpr double kDegToRad = M_PI / 180.0;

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

SimulatedScene makeCalibrationWall(unsigned seed)
{
  SimulatedScene scene;
  scene.texture_seed = seed;
  SceneBox wall;
  wall.center = Eigen::Vector3d(-0.5, 0.0, 1.5);
  wall.half_extents = Eigen::Vector3d(0.5, 5.0, 4.0);
  wall.look = {{0.85f, 0.83f, 0.78f}, SurfacePattern::kNoise, 0.4};
  scene.boxes.push_back(wall);
  return scene;
}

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
}  // namespace kinect_mapping
