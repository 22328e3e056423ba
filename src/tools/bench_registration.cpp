// Side-by-side benchmark of pairwise registration: the core's ICP (point-to-plane and generalized)
// against pcl::IterativeClosestPoint, pcl::IterativeClosestPointWithNormals,
// pcl::GeneralizedIterativeClosestPoint and Open3D's point-to-plane ICP, in one process, on the same
// downsampled clouds with the same correspondence distance, iteration cap and tolerances. Then the
// per-stage timing of the per-frame odometry path on 640x480 simulated frames.
//
// Not a test: the numbers depend on what else the machine is doing. Prints markdown.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#ifdef KINECT_MAPPING_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#endif

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "bench_common.h"
#include "command_line.h"

using namespace kinect_mapping;
using namespace kinect_mapping::bench;

namespace
{
const char* const kUsage =
    "Usage: bench_registration [--data DIR] [--out FILE.md] [options]\n"
    "\n"
    "Registers the same pairs with our ICP (point_to_plane, generalized), PCL's ICP, ICP with normals and\n"
    "GICP, and Open3D's point-to-plane ICP (when built with it); prints markdown tables of time, error\n"
    "against ground truth and success rate per pair set, then per-stage timing of the odometry path.\n"
    "\n"
    "Options:\n";

// One iteration cap and one pair of update tolerances for every method (PCL and Open3D express
// them differently; see the conversions at each call).
// PCL's own default is 10 iterations, Open3D's 30; frame-to-frame ICP that needs more is lost anyway.
int g_max_iterations = 20;
constexpr double kTranslationTolerance = 5e-4;  // m
constexpr double kRotationTolerance = 5e-4;     // rad
constexpr double kSuccessDeg = 1.0;
constexpr double kSuccessMetres = 0.02;


// A motion by `degrees` about `axis` through `pivot`, then by `shift`.
Isometry motionAbout(const Eigen::Vector3d& pivot, const Eigen::Vector3d& axis, double degrees,
                     const Eigen::Vector3d& shift)
{
  Isometry M = Isometry::Identity();
  M.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  M.translation() = pivot + shift - M.linear() * pivot;
  return M;
}

// ---- Inputs ---------------------------------------------------------------------------------

struct Pair
{
  std::string name;
  CloudNormal::Ptr target;
  CloudNormal::Ptr source;
  Isometry init = Isometry::Identity();
  bool has_truth = false;
  Isometry truth = Isometry::Identity();
};

// Settings every method shares within a set of pairs.
struct PairSet
{
  std::string name;
  std::string description;
  double voxel = 0.01;
  double max_correspondence_distance = 0.10;
  // Our ICP refits the target's planes over this radius (its setting for the resolution).
  double target_plane_radius = 0.04;
  std::vector<Pair> pairs;
};

// The chain's preprocessing of a camera frame: image-neighbour normals, then the voxel grid.
CloudNormal::Ptr prepareOrganized(const Cloud& organized, double voxel)
{
  DownsampleSettings down;
  down.leaf_size = voxel;
  return downsampleWithNormals(organized, OrganizedNormalSettings(), down);
}

// An unorganized cloud: the voxel grid, then normals from a neighbour search.
CloudNormal::Ptr prepareUnorganized(const Cloud& cloud, double voxel)
{
  DownsampleSettings down;
  down.leaf_size = voxel;
  down.min_range = 0.0;
  down.max_range = 1e9;
  NormalSettings normals;
  normals.radius = 2.5 * voxel;
  return computeNormals(*downsample(cloud, down), normals);
}

CloudNormal::Ptr transformed(const CloudNormal& cloud, const Isometry& T)
{
  auto out = std::make_shared<CloudNormal>();
  pcl::transformPointCloudWithNormals(cloud, *out, T.matrix().cast<float>());
  return out;
}

PairSet grabberPairs(const std::string& data, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "grabber";
  set.description = "pcl/grabber_sequences/pcd: 3 consecutive Kinect frames 0.25 s apart, pairs 1→2, 2→3, 1→3";
  const std::string dir = data + "/pcl/grabber_sequences/pcd/";
  const char* const files[] = {"frame_20121214T142255.814212.pcd", "frame_20121214T142256.068683.pcd",
                               "frame_20121214T142256.332395.pcd"};
  std::vector<CloudNormal::Ptr> frames;
  for (const char* file : files) frames.push_back(prepareOrganized(*loadPcd(dir + file), set.voxel));
  for (auto [a, b] : {std::pair<int, int>{0, 1}, {1, 2}, {0, 2}})
  {
    Pair pair;
    pair.name = std::to_string(a + 1) + "→" + std::to_string(b + 1);
    pair.target = frames[a];
    pair.source = frames[b];
    set.pairs.push_back(pair);
  }
  return set;
}

PairSet pairwisePairs(const std::string& data, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "pairwise";
  set.description = "pcl/pairwise: 5 Kinect captures of a room, camera turning; consecutive pairs 1→2 … 4→5";
  std::vector<CloudNormal::Ptr> frames;
  for (int i = 1; i <= 5; ++i)
    frames.push_back(
        prepareOrganized(*loadPcd(data + "/pcl/pairwise/capture000" + std::to_string(i) + ".pcd"), set.voxel));
  for (int i = 0; i + 1 < 5; ++i)
  {
    Pair pair;
    pair.name = std::to_string(i + 1) + "→" + std::to_string(i + 2);
    pair.target = frames[i];
    pair.source = frames[i + 1];
    set.pairs.push_back(pair);
  }
  return set;
}

PairSet milkPairs(const std::string& data)
{
  PairSet set;
  set.name = "milk";
  set.description = "pcl/objects/milk.pcd moved by known motions (2–10°, 2–20 cm, about its centroid) "
                    "against its scene milk_cartoon_all_small_clorox.pcd";
  set.voxel = 0.005;
  // The largest motion moves the carton 20 cm: every method must be able to reach that far.
  set.max_correspondence_distance = 0.25;
  // Three voxels: the Kinect default (4 cm) would round off the carton.
  set.target_plane_radius = 0.015;
  const CloudNormal::Ptr scene =
      prepareUnorganized(*loadPcd(data + "/pcl/objects/milk_cartoon_all_small_clorox.pcd"), set.voxel);
  const CloudNormal::Ptr model = prepareUnorganized(*loadPcd(data + "/pcl/objects/milk.pcd"), set.voxel);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : *model) centroid += p.getVector3fMap().cast<double>();
  centroid /= std::max<size_t>(1, model->size());
  struct Motion
  {
    double degrees;
    Eigen::Vector3d axis;
    double centimetres;
    Eigen::Vector3d direction;
  };
  const Motion motions[] = {{2, {0, 1, 0}, 2, {1, 0, 0}},      {4, {1, 0, 0}, 5, {0, 1, 1}},
                            {6, {0, 0, 1}, 8, {1, -1, 0}},     {8, {1, 1, 0}, 12, {-1, 0, 1}},
                            {10, {0, 1, 1}, 15, {1, 1, -1}},   {10, {1, 0, 1}, 20, {-1, 1, 0}}};
  for (const Motion& m : motions)
  {
    const Isometry moved = motionAbout(centroid, m.axis, m.degrees, m.direction.normalized() * m.centimetres / 100.0);
    Pair pair;
    char name[64];
    std::snprintf(name, sizeof(name), "%.0f° %.0f cm", m.degrees, m.centimetres);
    pair.name = name;
    pair.target = scene;
    pair.source = transformed(*model, moved);
    pair.has_truth = true;
    pair.truth = moved.inverse();
    set.pairs.push_back(pair);
  }
  return set;
}

struct SimulatedFrames
{
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  RenderedFrame frame;

  // The organized cloud of frame `index` of the scripted path at 30 Hz.
  Cloud::Ptr cloud(int index, double* depth_to_cloud_ms = nullptr)
  {
    renderFrame(scene, pose(index), camera, static_cast<unsigned>(index), &frame);
    const DepthImageView view{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                              2 * frame.width, DepthEncoding::Millimetres16};
    std::string error;
    const auto start = Clock::now();
    // Without color, as the chain runs by default (depth_to_cloud/use_color: false).
    Cloud::Ptr cloud = depthToCloud(view, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
    if (depth_to_cloud_ms) *depth_to_cloud_ms = millisecondsSince(start);
    if (!cloud) throw std::runtime_error("simulated frame " + std::to_string(index) + ": " + error);
    return cloud;
  }

  static Isometry pose(int index) { return scriptedCameraPose(index / 30.0); }
};

PairSet simulatedPairs(SimulatedFrames& sim, int gap, int count, double voxel)
{
  PairSet set;
  set.voxel = voxel;
  set.name = "sim gap " + std::to_string(gap);
  set.description = "simulated Kinect (noise on), frames i → i+" + std::to_string(gap) +
                    " at 30 Hz, starts spread over the loop; exact ground truth";
  const int period = static_cast<int>(scriptedPathDuration() * 30.0);
  for (int k = 0; k < count; ++k)
  {
    const int start = (k * period) / count + 7 * gap;  // not the same starts for every gap
    Pair pair;
    pair.name = std::to_string(start) + "→" + std::to_string(start + gap);
    pair.target = prepareOrganized(*sim.cloud(start), set.voxel);
    pair.source = prepareOrganized(*sim.cloud(start + gap), set.voxel);
    pair.has_truth = true;
    pair.truth = SimulatedFrames::pose(start).inverse() * SimulatedFrames::pose(start + gap);
    set.pairs.push_back(pair);
  }
  return set;
}

// ---- Methods --------------------------------------------------------------------------------

struct Outcome
{
  Isometry T = Isometry::Identity();
  double ms = 0.0;
  // Ours: the part of `ms` spent preparing the target (plane refit, kd-tree).
  double prepare_ms = std::nan("");
  bool reported_converged = false;
};

// Every method gets the pair's clouds in its own types, converted before the clock starts.
struct PreparedPair
{
  const Pair* pair = nullptr;
  pcl::PointCloud<pcl::PointXYZ>::Ptr target_xyz, source_xyz;
  pcl::PointCloud<pcl::PointNormal>::Ptr target_normals, source_normals;
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  std::shared_ptr<open3d::geometry::PointCloud> target_o3d, source_o3d;
#endif
};

struct Method
{
  std::string name;
  bool ours = false;
  std::function<Outcome(const PairSet&, const PreparedPair&)> run;
};

IcpSettings ourSettings(const PairSet& set, IcpVariant variant)
{
  IcpSettings s;
  s.variant = variant;
  s.max_iterations = g_max_iterations;
  s.max_correspondence_distance = set.max_correspondence_distance;
  s.translation_tolerance = kTranslationTolerance;
  s.rotation_tolerance = kRotationTolerance;
  s.target_plane_radius = set.target_plane_radius;
  return s;
}

Outcome runOurs(const PairSet& set, const PreparedPair& prepared, IcpVariant variant, bool all_source_points)
{
  IcpSettings settings = ourSettings(set, variant);
  if (all_source_points) settings.max_source_points = 0;
  const auto start = Clock::now();
  // The target's search structures are part of the registration, as they are for the peers.
  const IcpTarget target(prepared.pair->target, settings);
  Outcome out;
  out.prepare_ms = millisecondsSince(start);
  const RegistrationResult result = alignIcp(target, *prepared.pair->source, prepared.pair->init, settings);
  out.ms = millisecondsSince(start);
  out.T = result.T_target_source;
  out.reported_converged = result.converged;
  return out;
}

template <class Registration, class CloudPtr>
Outcome runPcl(Registration& registration, const CloudPtr& target, const CloudPtr& source, const Isometry& init)
{
  typename Registration::PointCloudSource aligned;
  const auto start = Clock::now();
  registration.setInputTarget(target);
  registration.setInputSource(source);
  registration.align(aligned, init.matrix().cast<float>());
  Outcome out;
  out.ms = millisecondsSince(start);
  const Eigen::Matrix4d M = registration.getFinalTransformation().template cast<double>();
  out.T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(M.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  out.T.translation() = M.topRightCorner<3, 1>();
  out.reported_converged = registration.hasConverged();
  return out;
}

Outcome runPclIcp(const PairSet& set, const PreparedPair& p)
{
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  icp.setMaximumIterations(g_max_iterations);
  // PCL compares the squared translation of an update, and the cosine of its rotation.
  icp.setTransformationEpsilon(kTranslationTolerance * kTranslationTolerance);
  icp.setTransformationRotationEpsilon(std::cos(kRotationTolerance));
  return runPcl(icp, p.target_xyz, p.source_xyz, p.pair->init);
}

Outcome runPclIcpNormals(const PairSet& set, const PreparedPair& p)
{
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  icp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  icp.setMaximumIterations(g_max_iterations);
  icp.setTransformationEpsilon(kTranslationTolerance * kTranslationTolerance);
  icp.setTransformationRotationEpsilon(std::cos(kRotationTolerance));
  return runPcl(icp, p.target_normals, p.source_normals, p.pair->init);
}

Outcome runPclGicp(const PairSet& set, const PreparedPair& p)
{
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  gicp.setMaximumIterations(g_max_iterations);
  // GICP compares the update's translation and rotation-matrix entries themselves.
  gicp.setTransformationEpsilon(kTranslationTolerance);
  gicp.setRotationEpsilon(kRotationTolerance);
  return runPcl(gicp, p.target_xyz, p.source_xyz, p.pair->init);
}

#ifdef KINECT_MAPPING_HAVE_OPEN3D
std::shared_ptr<open3d::geometry::PointCloud> toOpen3d(const CloudNormal& cloud)
{
  auto out = std::make_shared<open3d::geometry::PointCloud>();
  out->points_.reserve(cloud.size());
  out->normals_.reserve(cloud.size());
  for (const auto& p : cloud)
  {
    out->points_.emplace_back(p.getVector3fMap().cast<double>());
    out->normals_.emplace_back(p.getNormalVector3fMap().cast<double>());
  }
  return out;
}

Outcome runOpen3d(const PairSet& set, const PreparedPair& p)
{
  namespace reg = open3d::pipelines::registration;
  // Open3D stops on the relative change of fitness and RMSE rather than on the update's size;
  // its defaults (1e-6) are as strict as ours.
  const reg::ICPConvergenceCriteria criteria(1e-6, 1e-6, g_max_iterations);
  const auto start = Clock::now();
  const reg::RegistrationResult result =
      reg::RegistrationICP(*p.source_o3d, *p.target_o3d, set.max_correspondence_distance, p.pair->init.matrix(),
                           reg::TransformationEstimationPointToPlane(), criteria);
  Outcome out;
  out.ms = millisecondsSince(start);
  const Eigen::Matrix4d M = result.transformation_;
  out.T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(M.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  out.T.translation() = M.topRightCorner<3, 1>();
  out.reported_converged = result.fitness_ > 0.0;
  return out;
}
#endif

std::vector<Method> methods()
{
  std::vector<Method> all = {
      {"ours point_to_plane", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::PointToPlane, false); }},
      {"ours generalized", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::Generalized, false); }},
      // Ours thins the source to 6000 points by default; this row shows what that buys.
      {"ours point_to_plane, all source points", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::PointToPlane, true); }},
      {"pcl::IterativeClosestPoint", false, runPclIcp},
      {"pcl::IterativeClosestPointWithNormals", false, runPclIcpNormals},
      {"pcl::GeneralizedIterativeClosestPoint", false, runPclGicp},
  };
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  all.push_back({"Open3D RegistrationICP point-to-plane", false, runOpen3d});
#endif
  return all;
}

PreparedPair prepareForMethods(const Pair& pair)
{
  PreparedPair p;
  p.pair = &pair;
  p.target_xyz.reset(new pcl::PointCloud<pcl::PointXYZ>);
  p.source_xyz.reset(new pcl::PointCloud<pcl::PointXYZ>);
  p.target_normals.reset(new pcl::PointCloud<pcl::PointNormal>);
  p.source_normals.reset(new pcl::PointCloud<pcl::PointNormal>);
  pcl::copyPointCloud(*pair.target, *p.target_xyz);
  pcl::copyPointCloud(*pair.source, *p.source_xyz);
  pcl::copyPointCloud(*pair.target, *p.target_normals);
  pcl::copyPointCloud(*pair.source, *p.source_normals);
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  p.target_o3d = toOpen3d(*pair.target);
  p.source_o3d = toOpen3d(*pair.source);
#endif
  return p;
}

// A method-independent score of a result: the fraction of source points within `radius` of the
// target after the transform, and the RMS point-to-plane distance of those.
struct Overlap
{
  double fraction = 0.0;
  double rms = 0.0;
};

Overlap overlap(const Pair& pair, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, const Isometry& T, double radius)
{
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  std::vector<int> index(1);
  std::vector<float> squared(1);
  size_t inside = 0;
  double sum = 0.0;
  for (const auto& s : *pair.source)
  {
    const Eigen::Vector3f p = R * s.getVector3fMap() + t;
    pcl::PointXYZ query(p.x(), p.y(), p.z());
    if (tree.nearestKSearch(query, 1, index, squared) != 1 || squared[0] > radius * radius) continue;
    const auto& q = (*pair.target)[index[0]];
    const double d = q.getNormalVector3fMap().dot(p - q.getVector3fMap());
    sum += d * d;
    ++inside;
  }
  Overlap out;
  out.fraction = pair.source->empty() ? 0.0 : static_cast<double>(inside) / pair.source->size();
  out.rms = inside ? std::sqrt(sum / inside) : 0.0;
  return out;
}

// ---- Statistics and markdown ----------------------------------------------------------------


struct Record
{
  double ms = 0.0;
  double prepare_ms = std::nan("");
  double rotation_deg = std::nan("");
  double translation_m = std::nan("");
  bool success = false;
  bool reported_converged = false;
  Overlap overlap;
};

// Results of one method on one set of pairs.
struct Summary
{
  std::vector<Record> records;
  std::vector<double> times() const
  {
    std::vector<double> v;
    for (const auto& r : records) v.push_back(r.ms);
    return v;
  }
};

// Per pair set (and "all"), per method.
using Results = std::map<std::string, std::map<std::string, Summary>>;

// The per-pair result that is closest to all others (by rotation in degrees + translation in cm):
// without ground truth, the reference the other methods' results are compared with.
Isometry medoid(const std::vector<Isometry>& results)
{
  double best = std::numeric_limits<double>::infinity();
  Isometry chosen = Isometry::Identity();
  for (const Isometry& a : results)
  {
    double cost = 0.0;
    for (const Isometry& b : results) cost += rotationErrorDeg(a, b) + 100.0 * translationError(a, b);
    if (cost < best) best = cost, chosen = a;
  }
  return chosen;
}

void tableForSet(std::ostringstream& md, const PairSet* set, const std::string& title,
                 const std::map<std::string, Summary>& by_method, const std::vector<Method>& all, bool truth)
{
  md << "\n### " << title << "\n\n";
  if (set)
    md << set->description << ". " << set->pairs.size() << " pairs; voxel " << set->voxel * 100
       << " cm, max correspondence distance " << set->max_correspondence_distance * 100 << " cm, start: identity.\n\n";
  const char* error_kind = truth ? "error vs ground truth" : "deviation from the consensus (no ground truth)";
  md << "Rotation / translation: " << error_kind << ". Success: < " << kSuccessDeg << "° and < " << kSuccessMetres * 100
     << " cm. Overlap: fraction of source points within 2 voxels of the target after the transform, and the RMS "
        "point-to-plane distance of those (the same measure for every method).\n\n";
  md << "| method | median ms | p90 ms | of which target prep. | median rot. (°) | median transl. (cm) | success | "
        "overlap | overlap RMS (mm) | ours p2pl faster by | ours GICP faster by |\n";
  md << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  const double ours_p2pl = median(by_method.at("ours point_to_plane").times());
  const double ours_gicp = median(by_method.at("ours generalized").times());
  for (const Method& method : all)
  {
    const auto found = by_method.find(method.name);
    if (found == by_method.end()) continue;
    const Summary& s = found->second;
    std::vector<double> rot, trans, fraction, rms, prepare;
    int successes = 0;
    for (const Record& r : s.records)
    {
      rot.push_back(r.rotation_deg);
      trans.push_back(r.translation_m * 100.0);
      fraction.push_back(r.overlap.fraction);
      rms.push_back(r.overlap.rms * 1000.0);
      if (std::isfinite(r.prepare_ms)) prepare.push_back(r.prepare_ms);
      successes += r.success ? 1 : 0;
    }
    const double ms = median(s.times());
    md << "| " << method.name << " | " << format("%.1f", ms) << " | " << format("%.1f", percentile(s.times(), 0.9))
       << " | " << (prepare.empty() ? std::string("–") : format("%.1f", median(prepare))) << " | "
       << format("%.3f", median(rot)) << " | " << format("%.2f", median(trans)) << " | " << successes << "/"
       << s.records.size() << " | " << format("%.3f", median(fraction)) << " | " << format("%.2f", median(rms))
       << " | " << (method.ours ? "–" : format("%.1fx", ms / ours_p2pl)) << " | "
       << (method.ours ? "–" : format("%.1fx", ms / ours_gicp)) << " |\n";
  }
}

// ---- Odometry path --------------------------------------------------------------------------

struct OdometryStageTimes
{
  std::vector<double> depth_to_cloud, downsample, registration, odometry_path, total, keyframe_registration;
  // CPU time of the whole process per frame (both threads): unlike the wall clock, barely
  // inflated when other processes share the cores.
  std::vector<double> cpu;
  std::vector<double> error_m, error_deg;
  double path_length_m = 0.0;
  size_t map_points = 0;
  int frames = 0;
  int keyframes = 0;
  int lost = 0;
};

double processCpuMs()
{
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

// The per-frame path exactly as the nodelets and map_bag run it: the mapping pipeline (depth
// image to cloud, normals and voxel grid in one pass, odometry against the keyframe with a
// constant-velocity guess, map insertion on keyframes). Frames that became keyframes also
// prepared the next target and are shown apart as well as in the totals.
OdometryStageTimes odometryPath(SimulatedFrames& sim, int frames, const PipelineSettings& settings)
{
  OdometryStageTimes t;
  MappingPipeline pipeline{settings};
  const Isometry first = SimulatedFrames::pose(0);
  for (int i = 0; i < frames; ++i)
  {
    renderFrame(sim.scene, SimulatedFrames::pose(i), sim.camera, static_cast<unsigned>(i), &sim.frame);
    const DepthImageView view{reinterpret_cast<const uint8_t*>(sim.frame.depth_mm.data()), sim.frame.width,
                              sim.frame.height, 2 * sim.frame.width, DepthEncoding::Millimetres16};
    const double cpu_start = processCpuMs();
    const PipelineFrameResult result = pipeline.process(view, sim.camera.intrinsics, nullptr, i / 30.0);
    t.cpu.push_back(processCpuMs() - cpu_start);
    if (result.skipped) throw std::runtime_error("simulated frame " + std::to_string(i) + ": " + result.reason);
    ++t.frames;
    t.depth_to_cloud.push_back(result.times.depth_to_cloud);
    t.downsample.push_back(result.times.downsample);
    t.registration.push_back(result.times.registration);
    t.odometry_path.push_back(result.times.depth_to_cloud + result.times.downsample + result.times.registration);
    t.total.push_back(result.times.total);
    if (result.odometry.keyframe)
    {
      ++t.keyframes;
      if (i > 0) t.keyframe_registration.push_back(result.times.registration);
    }
    if (!result.odometry.tracked) ++t.lost;
    const Isometry truth = first.inverse() * SimulatedFrames::pose(i);
    if (i > 0)
      t.path_length_m += (SimulatedFrames::pose(i).translation() - SimulatedFrames::pose(i - 1).translation()).norm();
    t.error_m.push_back(translationError(result.odometry.T_odom_camera, truth));
    t.error_deg.push_back(rotationErrorDeg(result.odometry.T_odom_camera, truth));
  }
  t.map_points = pipeline.map().size();
  return t;
}

struct OdometryConfiguration
{
  std::string name;
  PipelineSettings settings;
};

// The defaults, and the denser, slower voxel pass over every pixel, side by side on the same frames.
std::vector<OdometryConfiguration> odometryConfigurations()
{
  OdometryConfiguration defaults{"defaults (pixel_stride 2)", PipelineSettings()};
  OdometryConfiguration every_pixel{"downsample/pixel_stride 1", PipelineSettings()};
  every_pixel.settings.downsample.pixel_stride = 1;
  return {defaults, every_pixel};
}

void stageTable(std::ostringstream& md, const std::vector<OdometryConfiguration>& configurations,
                const std::vector<OdometryStageTimes>& times, int frames)
{
  md << "\n## Per-frame odometry path (640x480 simulated frames)\n\n"
     << frames << " frames of the scripted loop (noise on), the first " << format("%.0f", frames / 30.0)
     << " s, through the mapping pipeline, as map_bag and the nodelets run it (2 threads). Rendering is not "
        "timed. Each cell: median / p90 ms per frame, wall clock; the CPU row is the process's CPU time per frame "
        "over both threads, which other processes on the machine inflate much less than the wall clock. Drift: "
        "the odometry's position error against ground truth (no alignment, no loop closure) over the distance "
        "travelled.\n\n";
  md << "| stage |";
  for (const OdometryConfiguration& c : configurations) md << " " << c.name << " |";
  md << "\n|---|";
  for (size_t i = 0; i < configurations.size(); ++i) md << "---:|";
  md << "\n";
  const auto row = [&](const char* name, std::vector<double> OdometryStageTimes::*field) {
    md << "| " << name << " |";
    for (const OdometryStageTimes& t : times)
    {
      const std::vector<double>& v = t.*field;
      md << " " << (v.empty() ? std::string("–") : format("%.2f", median(v)) + " / " + format("%.2f", percentile(v, 0.9)))
         << " |";
    }
    md << "\n";
  };
  row("depth_to_cloud", &OdometryStageTimes::depth_to_cloud);
  row("downsample (image-grid normals + voxel grid 1 cm, one pass)", &OdometryStageTimes::downsample);
  row("registration (ICP against the keyframe)", &OdometryStageTimes::registration);
  row("**odometry path** (the three above)", &OdometryStageTimes::odometry_path);
  row("pipeline total (with map insertion on keyframes)", &OdometryStageTimes::total);
  row("CPU time per frame, both threads", &OdometryStageTimes::cpu);
  row("frames that became keyframes: registration + target preparation", &OdometryStageTimes::keyframe_registration);
  const auto line = [&](const char* name, const std::function<std::string(const OdometryStageTimes&)>& cell) {
    md << "| " << name << " |";
    for (const OdometryStageTimes& t : times) md << " " << cell(t) << " |";
    md << "\n";
  };
  line("keyframes / frames lost", [](const OdometryStageTimes& t) {
    return std::to_string(t.keyframes) + " / " + std::to_string(t.lost);
  });
  line("pose error median / max (mm, deg)", [](const OdometryStageTimes& t) {
    return format("%.1f", median(t.error_m) * 1e3) + " / " +
           format("%.1f", *std::max_element(t.error_m.begin(), t.error_m.end()) * 1e3) + " mm, " +
           format("%.2f", median(t.error_deg)) + " / " +
           format("%.2f", *std::max_element(t.error_deg.begin(), t.error_deg.end())) + "°";
  });
  line("drift: final / max error over the path", [](const OdometryStageTimes& t) {
    const double path = std::max(1e-9, t.path_length_m);
    return format("%.2f", 100.0 * t.error_m.back() / path) + " % / " +
           format("%.2f", 100.0 * *std::max_element(t.error_m.begin(), t.error_m.end()) / path) + " % of " +
           format("%.2f", path) + " m";
  });
  line("map points at the end", [](const OdometryStageTimes& t) { return std::to_string(t.map_points); });
}

struct Options
{
  std::string data = "../shared/data";
  std::string out;
  bool quick = false;
  double room_voxel = 0.01;
  std::string only;  // comma-separated set names; empty = all
  int frames = 0;    // of the odometry path; 0 = the default for the run
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--data", "DIR", "the real captures (default: ../shared/data)", &options.data),
       Flag::text("--out", "FILE.md", "also write the markdown there", &options.out),
       Flag::toggle("--quick", "fewer simulated pairs and frames (a smoke run)", &options.quick),
       Flag::number("--voxel", "M",
                    "voxel edge of the Kinect and simulated pairs (default 0.01, the chain's; milk: 0.005)",
                    &options.room_voxel),
       Flag::integer("--iterations", "N", "iteration cap of every method (default 20)", &g_max_iterations, 1),
       Flag::text("--only", "LIST",
                  "comma-separated parts: grabber,pairwise,milk,sim1,sim5,sim15 (pair sets) and odometry\n"
                  "(the per-frame path; default all)",
                  &options.only),
       Flag::integer("--frames", "N",
                     "frames of the simulated loop for the odometry path (default 900, the whole loop; --quick 30)",
                     &options.frames, 2)},
      "", 17);
  command_line.parse(argc, argv);
  return options;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("bench_registration", argc, argv, parseOptions, &options)) return 2;
  try
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const auto run_start = Clock::now();
    std::fprintf(stderr, "bench_registration: preparing pairs\n");
    SimulatedFrames sim;
    std::vector<PairSet> sets;
    const auto wanted = [&](const std::string& name) {
      return options.only.empty() || ("," + options.only + ",").find("," + name + ",") != std::string::npos;
    };
    if (wanted("grabber")) sets.push_back(grabberPairs(options.data, options.room_voxel));
    if (wanted("pairwise")) sets.push_back(pairwisePairs(options.data, options.room_voxel));
    if (wanted("milk")) sets.push_back(milkPairs(options.data));
    const int sim_pairs = options.quick ? 2 : 4;
    for (int gap : {1, 5, 15})
      if (wanted("sim" + std::to_string(gap))) sets.push_back(simulatedPairs(sim, gap, sim_pairs, options.room_voxel));

    const std::vector<Method> all = methods();
    Results results;
    for (const PairSet& set : sets)
    {
      for (const Pair& pair : set.pairs)
      {
        const PreparedPair prepared = prepareForMethods(pair);
        pcl::KdTreeFLANN<pcl::PointXYZ> tree;
        tree.setInputCloud(prepared.target_xyz);
        std::vector<Outcome> outcomes;
        for (const Method& method : all)
        {
          outcomes.push_back(method.run(set, prepared));
          const Outcome& o = outcomes.back();
          std::fprintf(stderr, "  %-10s %-10s %-38s %8.1f ms  %6.3f deg %6.2f cm from %s (%zu / %zu points)\n",
                       set.name.c_str(), pair.name.c_str(), method.name.c_str(), o.ms,
                       rotationErrorDeg(o.T, pair.truth), translationError(o.T, pair.truth) * 100,
                       pair.has_truth ? "truth" : "identity", pair.source->size(), pair.target->size());
        }
        std::vector<Isometry> estimates;
        estimates.reserve(outcomes.size());
        for (const Outcome& o : outcomes) estimates.push_back(o.T);
        const Isometry reference = pair.has_truth ? pair.truth : medoid(estimates);
        for (size_t m = 0; m < all.size(); ++m)
        {
          Record r;
          r.ms = outcomes[m].ms;
          r.prepare_ms = outcomes[m].prepare_ms;
          r.reported_converged = outcomes[m].reported_converged;
          r.rotation_deg = rotationErrorDeg(outcomes[m].T, reference);
          r.translation_m = translationError(outcomes[m].T, reference);
          r.success = r.rotation_deg < kSuccessDeg && r.translation_m < kSuccessMetres;
          r.overlap = overlap(pair, tree, outcomes[m].T, 2.0 * set.voxel);
          results[set.name][all[m].name].records.push_back(r);
          (pair.has_truth ? results["all with ground truth"] : results["all without ground truth"])[all[m].name]
              .records.push_back(r);
        }
      }
    }

    std::ostringstream md;
    std::string command = "rosrun kinect_mapping bench_registration";
    for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
    std::string load = "unknown";
    {
      std::ifstream loadavg("/proc/loadavg");
      std::string one, five;
      if (loadavg >> one >> five) load = one + " / " + five;
    }
    md << "# Registration benchmark\n\n"
       << "`" << command << "` on " << std::thread::hardware_concurrency() << " hardware threads (OMP_WAIT_POLICY="
       << (std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "unset")
       << "); load average when the tables were written (1 / 5 min): " << load
       << ", so other processes shared the cores and every time is inflated by them.\n\n"
       << "Every method registers the same downsampled clouds (with the normals of the mapping chain) from the same "
          "start, with the same correspondence distance, at most "
       << g_max_iterations << " iterations and update tolerances of " << kTranslationTolerance * 1000
       << " mm / " << kRotationTolerance * 1000
       << " mrad (PCL ICP: squared translation and cosine; PCL GICP: translation and rotation entries; Open3D: its "
          "relative fitness / RMSE change of 1e-6, as it has no update tolerance). Times are wall clock per pair and "
          "include each method's own target preparation (kd-tree; for GICP the covariances; for ours the plane refit "
          "of the target and its kd-tree, shown apart as \"of which target prep.\": the odometry prepares a keyframe "
          "once and reuses it, see the last table); converting the clouds into each library's types is not timed. Ours uses 2 threads and "
          "at most 6000 source points (its default), PCL is single-threaded, Open3D uses OpenMP. Our ICP shrinks the "
          "correspondence distance over the iterations from the common maximum towards 2 cm; the peers keep it "
          "fixed. Without ground truth the rotation / translation columns give the deviation from the consensus: per "
          "pair, the method's result closest to all the others (a medoid), so they measure agreement, not "
          "accuracy.\n";
    if (!sets.empty()) md << "\n## Results per pair set\n";
    for (const PairSet& set : sets)
      tableForSet(md, &set, set.name, results[set.name], all, set.pairs.front().has_truth);
    if (!sets.empty()) md << "\n## All pairs\n";
    // With --only, one of the two kinds may have no pair at all.
    if (results.count("all with ground truth"))
      tableForSet(md, nullptr, "all with ground truth (milk, sim)", results["all with ground truth"], all, true);
    if (results.count("all without ground truth"))
      tableForSet(md, nullptr, "all without ground truth (grabber, pairwise)", results["all without ground truth"],
                  all, false);

    if (wanted("odometry"))
    {
      const int frames = options.frames > 0 ? options.frames : (options.quick ? 30 : 900);
      const std::vector<OdometryConfiguration> configurations = odometryConfigurations();
      std::vector<OdometryStageTimes> times;
      for (const OdometryConfiguration& c : configurations)
      {
        std::fprintf(stderr, "bench_registration: odometry path over %d frames, %s\n", frames, c.name.c_str());
        times.push_back(odometryPath(sim, frames, c.settings));
      }
      stageTable(md, configurations, times, frames);
    }
    md << "\nTotal benchmark run time: " << format("%.0f", millisecondsSince(run_start) / 1000.0) << " s.\n";

    const std::string text = md.str();
    std::fputs(text.c_str(), stdout);
    if (!options.out.empty())
    {
      std::ofstream out(options.out);
      out << text;
      if (!out) throw std::runtime_error(options.out + ": cannot write");
    }
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "bench_registration: %s\n", error.what());
    return 1;
  }
}
