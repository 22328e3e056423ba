#include "results.h"

#include <cmath>
#include <limits>

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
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
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
