#pragma once
// The progress of a run on stderr.
#include <chrono>
#include <cstddef>
#include <string>

namespace kinect_mapping
{
namespace map_bag
{
/// H:MM:SS or M:SS; "--:--" when not finite.
std::string formatDuration(double seconds);

// A redrawn bar on a terminal; on a pipe or a log file, a plain line every two seconds.
class Progress
{
public:
  explicit Progress(size_t total);

  void update(size_t done, size_t lost, bool force = false);

  /// A message that must not be overwritten by the bar.
  void message(const std::string& text);

  void finish();

private:
  using Clock = std::chrono::steady_clock;
  size_t total_;
  bool terminal_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_ = Clock::time_point();
  std::string line_;
};
}  // namespace map_bag
}  // namespace kinect_mapping
