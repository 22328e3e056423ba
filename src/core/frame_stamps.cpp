#include <kinect_mapping/frame_stamps.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace kinect_mapping
{
namespace
{
constexpr size_t kRecentGaps = 9;

std::string seconds(double s)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f s", s);
  return text;
}
}  // namespace

std::string toString(StampVerdict verdict)
{
  switch (verdict)
  {
    case StampVerdict::Ok: return "ok";
    case StampVerdict::Zero: return "zero stamp";
    case StampVerdict::Duplicate: return "duplicate stamp";
    case StampVerdict::OutOfOrder: return "out-of-order stamp";
    case StampVerdict::Restart: return "time went backwards";
    case StampVerdict::FramesDropped: return "frames dropped";
    case StampVerdict::LongGap: return "long gap";
  }
  return "ok";
}

void FrameStampMonitor::reset()
{
  has_previous_ = false;
  previous_ = 0.0;
  out_of_order_in_a_row_ = 0;
  gaps_.clear();
}

double FrameStampMonitor::typicalPeriod() const
{
  if (gaps_.size() < 3) return 0.0;
  std::vector<double> sorted(gaps_.begin(), gaps_.end());
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  return sorted[sorted.size() / 2];
}

StampCheck FrameStampMonitor::check(double stamp)
{
  StampCheck result;
  const auto reject = [&result](StampVerdict verdict, const std::string& reason) {
    result.verdict = verdict;
    result.accept = false;
    result.reason = reason;
    return result;
  };
  if (!(stamp > 0.0) || !std::isfinite(stamp)) return reject(StampVerdict::Zero, "frame stamped 0 (or not a time)");
  if (!has_previous_)
  {
    has_previous_ = true;
    previous_ = stamp;
    return result;
  }
  result.gap = stamp - previous_;
  if (std::abs(result.gap) <= settings_.same_stamp)
    return reject(StampVerdict::Duplicate, "frame with the previous frame's stamp " + seconds(stamp));
  if (result.gap < 0.0)
  {
    // A frame or two delivered late is dropped; a stream that keeps going from the earlier time,
    // or jumps far back, is a bag that looped.
    if (-result.gap <= settings_.max_reorder && ++out_of_order_in_a_row_ < 2)
      return reject(StampVerdict::OutOfOrder,
                    "frame " + seconds(-result.gap) + " earlier than the previous one (out of order)");
    result.verdict = StampVerdict::Restart;
    result.reason = "time went backwards by " + seconds(-result.gap) + " (a bag looped?)";
    gaps_.clear();
    out_of_order_in_a_row_ = 0;
    previous_ = stamp;
    return result;
  }
  out_of_order_in_a_row_ = 0;
  const double period = typicalPeriod();
  if (result.gap > settings_.long_gap)
  {
    result.verdict = StampVerdict::LongGap;
    result.reason = "no frame for " + seconds(result.gap);
  }
  else
  {
    if (period > 0.0 && result.gap > settings_.dropped_gap_factor * period)
    {
      result.verdict = StampVerdict::FramesDropped;
      result.dropped = std::max(1, static_cast<int>(std::lround(result.gap / period)) - 1);
      result.reason = "about " + std::to_string(result.dropped) + " frames dropped before this one (gap " +
                      seconds(result.gap) + ", usually " + seconds(period) + "): processing slower than the camera?";
    }
    gaps_.push_back(result.gap);
    while (gaps_.size() > kRecentGaps) gaps_.pop_front();
  }
  previous_ = stamp;
  return result;
}
}  // namespace kinect_mapping
