#pragma once
// Warnings throttled per problem rather than per line of code: a frame rejected for one reason
// must not hide the next frame rejected for another, and a problem repeating at the camera's rate
// is reported once a period, with the count of repeats in between.
#include <map>
#include <string>

#include <ros/time.h>

namespace kinect_mapping
{
class ThrottledWarnings
{
public:
  explicit ThrottledWarnings(double period = 5.0) : period_(period) {}

  /// The text to log for a warning of kind `key` now, or empty while `key` is throttled.
  std::string operator()(const std::string& key, const std::string& text)
  {
    const double now = ros::WallTime::now().toSec();
    Entry& entry = entries_[key];
    if (entry.reported && now - entry.last < period_)
    {
      ++entry.suppressed;
      return "";
    }
    std::string message = text;
    if (entry.suppressed > 0) message += " (" + std::to_string(entry.suppressed) + " more since the last report)";
    entry = Entry{true, now, 0};
    return message;
  }

private:
  struct Entry
  {
    bool reported = false;
    double last = 0.0;
    int suppressed = 0;
  };
  double period_;
  std::map<std::string, Entry> entries_;
};
}  // namespace kinect_mapping

// Logs `text` as the nodelet's warning unless its kind `key` is throttled.
#define KM_WARN_THROTTLED(warnings, key, text)                                  \
  do                                                                            \
  {                                                                             \
    const std::string km_warning_ = (warnings)((key), (text));                  \
    if (!km_warning_.empty()) NODELET_WARN("%s", km_warning_.c_str());          \
  } while (false)
