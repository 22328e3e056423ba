#pragma once
// A method's result on one pair against the truth, and a column of them.
#include <cmath>
#include <string>
#include <vector>

#include "methods.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
constexpr double kSuccessDeg = 2.0;
constexpr double kSuccessMetres = 0.05;

struct Record
{
  double ms = 0.0;
  int inliers = 0;
  double rotation_deg = std::nan("");
  double translation_m = std::nan("");
  bool success = false;
};

/// The errors of `o` against `truth`; success within kSuccessDeg and kSuccessMetres.
Record score(const Outcome& o, const Isometry& truth);

struct Summary
{
  std::vector<Record> records;
  std::vector<double> column(double Record::*field) const
  {
    std::vector<double> v;
    for (const auto& r : records) v.push_back(r.*field);
    return v;
  }
  std::vector<double> inliers() const
  {
    std::vector<double> v;
    for (const auto& r : records) v.push_back(r.inliers);
    return v;
  }
  int successes() const
  {
    int n = 0;
    for (const auto& r : records) n += r.success ? 1 : 0;
    return n;
  }
  std::string successText() const
  {
    return std::to_string(successes()) + "/" + std::to_string(records.size()) +
           (records.empty() ? "" : " (" + format("%.0f", 100.0 * successes() / records.size()) + " %)");
  }
};
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
