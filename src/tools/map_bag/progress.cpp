#include "progress.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <unistd.h>

namespace kinect_mapping
{
namespace map_bag
{
std::string formatDuration(double seconds)
{
  if (!std::isfinite(seconds)) return "--:--";
  const long s = std::lround(seconds);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(text, sizeof(text), "%ld:%02ld", s / 60, s % 60);
  return text;
}

Progress::Progress(size_t total) : total_(total), terminal_(::isatty(STDERR_FILENO) == 1) {}

void Progress::update(size_t done, size_t lost, bool force)
{
  const auto now = Clock::now();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  if (!force && since_draw < (terminal_ ? 0.1 : 2.0)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double fps = elapsed > 0.0 ? done / elapsed : 0.0;
  const double eta = fps > 0.0 ? (total_ - std::min(done, total_)) / fps : std::numeric_limits<double>::infinity();
  char stats[160];
  std::snprintf(stats, sizeof(stats), "%zu/%zu frames  %.1f fps  ETA %s%s", done, total_, fps,
                formatDuration(eta).c_str(), lost > 0 ? ("  lost " + std::to_string(lost)).c_str() : "");
  if (terminal_)
  {
    constexpr int kWidth = 30;
    const int filled = total_ > 0 ? static_cast<int>(kWidth * std::min(done, total_) / total_) : kWidth;
    line_ = "[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] " + stats;
    std::fprintf(stderr, "\r%s\033[K", line_.c_str());
  }
  else
    std::fprintf(stderr, "map_bag: %s\n", stats);
  std::fflush(stderr);
}

void Progress::message(const std::string& text)
{
  if (terminal_ && !line_.empty())
    std::fprintf(stderr, "\r\033[K%s\n%s", text.c_str(), line_.c_str());
  else
    std::fprintf(stderr, "%s\n", text.c_str());
  std::fflush(stderr);
}

void Progress::finish()
{
  if (terminal_ && !line_.empty()) std::fputc('\n', stderr);
  line_.clear();
}
}  // namespace map_bag
}  // namespace kinect_mapping
