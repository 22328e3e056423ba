#pragma once
// The one table of the benchmark: a row per input, method and setting.
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
/// One row; NaN (or a negative count) where a column does not apply to the input.
struct Row
{
  std::string input, method, setting;
  double ate_rmse_m = std::nan("");
  double ate_max_m = std::nan("");
  /// RPE RMSE over 1 s windows: metres and degrees per second.
  double rpe_translation_m = std::nan("");
  double rpe_rotation_deg = std::nan("");
  double frames_per_second = std::nan("");
  /// End-point error over the path length travelled, %.
  double drift_percent = std::nan("");
  /// Tracked frames (for the real checks: verified registrations) of `total`.
  long tracked = -1;
  long total = -1;
  long segments = -1;
  long loops = -1;
  /// The chained inconsistency |T_AC vs T_AB·T_BC| of the worst triple (mm, deg).
  double chain_translation_m = std::nan("");
  double chain_rotation_deg = std::nan("");
};

/// The markdown table of `rows`, header first.
std::string markdownTable(const std::vector<Row>& rows);
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
