#pragma once
// Scoring the methods' results and their markdown tables per pair set.
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/kdtree/kdtree_flann.h>

#include "inputs.h"
#include "methods.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
constexpr double kSuccessDeg = 1.0;
constexpr double kSuccessMetres = 0.02;

// A method-independent score of a result: the fraction of source points within `radius` of the
// target after the transform, and the RMS point-to-plane distance of those.
struct Overlap
{
  double fraction = 0.0;
  double rms = 0.0;
};

/// The overlap of `pair`'s source moved by `T` with its target (`tree` over the target's points).
Overlap overlap(const Pair& pair, const pcl::KdTreeFLANN<pcl::PointXYZ>& tree, const Isometry& T, double radius);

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
Isometry medoid(const std::vector<Isometry>& results);

/// Appends the table of one pair set (`set`; nullptr for the "all" rows) to `md`.
void tableForSet(std::ostringstream& md, const PairSet* set, const std::string& title,
                 const std::map<std::string, Summary>& by_method, const std::vector<Method>& all, bool truth);
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
