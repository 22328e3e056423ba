#pragma once
// Small helpers of the core's reports: elapsed milliseconds and numbers in failure reasons.
#include <chrono>
#include <cstdio>
#include <string>

namespace kinect_mapping
{
namespace report_text
{
inline double millisecondsSince(std::chrono::steady_clock::time_point since)
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

/// Three significant digits, as reasons quote thresholds and measures.
inline std::string number(double value)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", value);
  return text;
}
}  // namespace report_text
}  // namespace kinect_mapping
