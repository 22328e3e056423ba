// The 2-minute soak on simulation.launch: the chain's process memory (the map accumulator's
// /diagnostics report the manager's resident bytes), the map's size and the odometry's per-frame
// latency are sampled every 5 s. Once the room is mapped (the simulated path is a 30 s loop) the
// memory may grow only with the keyframes (the map and loop closure keep every keyframe's points:
// a known growth, at most kMaxMbPerKeyframe each), nothing else may grow, and the latency must not
// creep up.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>

namespace
{
constexpr double kDuration = 120.0;      // s, from the first odometry
constexpr double kWarmup = 45.0;         // s: one loop of the path and some
constexpr double kSampleInterval = 5.0;  // s
// Bounds (see the README's soak section for the numbers measured).
constexpr double kMaxMbPerKeyframe = 12.0;   // memory a keyframe may add (measured: 8.5 to 10.5 MB)
constexpr double kMaxRssSlope = 10.0;        // MB/min after the warm-up, beyond the keyframes' share
constexpr double kMaxLatencyIncrease = 2.0;  // late latency over the latency just after warm-up
constexpr double kLatencyAllowance = 250.0;  // ms on top of that, for a loaded machine

struct Sample
{
  double t = 0;            // s since the first odometry
  double rss_mb = 0;       // resident memory of the chain's process
  double latency_ms = 0;   // median over the interval
  double map_points = 0;
  double map_mb = 0;       // what the map accounts for: voxels, kept keyframes (VoxelMap::bytes)
  double other_mb = 0;     // rss_mb - map_mb: everything but the map
  double unexplained_mb = 0;  // rss_mb - keyframes * kMaxMbPerKeyframe
  double keyframes = 0;
  size_t frames = 0;
};

double median(std::vector<double> values)
{
  if (values.empty()) return std::nan("");
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// Least-squares slope of y(t) per minute over the samples from `from` s.
double slopePerMinute(const std::vector<Sample>& samples, double Sample::*y, double from)
{
  double n = 0, st = 0, sy = 0, stt = 0, sty = 0;
  for (const Sample& s : samples)
  {
    if (s.t < from) continue;
    n += 1;
    st += s.t;
    sy += s.*y;
    stt += s.t * s.t;
    sty += s.t * (s.*y);
  }
  const double denominator = n * stt - st * st;
  return n >= 3 && denominator > 0 ? 60.0 * (n * sty - st * sy) / denominator : std::nan("");
}

class SoakTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    diagnostics_sub_ = nh_.subscribe("/diagnostics", 10, &SoakTest::diagnosticsCallback, this);
    odom_sub_ = nh_.subscribe("/mapping/odom", 100, &SoakTest::odomCallback, this);
  }

  void diagnosticsCallback(const diagnostic_msgs::DiagnosticArrayConstPtr& array)
  {
    for (const diagnostic_msgs::DiagnosticStatus& status : array->status)
    {
      if (status.name != "/mapping/map_accumulator: map") continue;
      std::lock_guard<std::mutex> lock(mutex_);
      for (const diagnostic_msgs::KeyValue& value : status.values)
      {
        if (value.key == "resident_bytes") rss_bytes_ = std::stod(value.value);
        if (value.key == "points") map_points_ = std::stod(value.value);
        if (value.key == "bytes") map_bytes_ = std::stod(value.value);
        if (value.key == "keyframes") keyframes_ = std::stod(value.value);
      }
    }
  }

  void odomCallback(const nav_msgs::OdometryConstPtr& odom)
  {
    const double latency = (ros::Time::now() - odom->header.stamp).toSec() * 1000.0;
    std::lock_guard<std::mutex> lock(mutex_);
    if (first_odom_.isZero()) first_odom_ = ros::WallTime::now();
    latencies_.push_back(latency);
    ++frames_;
    tracked_ += odom->pose.covariance[0] < 1.0;
  }

  ros::NodeHandle nh_;
  ros::Subscriber diagnostics_sub_, odom_sub_;
  std::mutex mutex_;
  ros::WallTime first_odom_;
  std::vector<double> latencies_;
  double rss_bytes_ = 0, map_points_ = 0, map_bytes_ = 0, keyframes_ = 0;
  size_t frames_ = 0, tracked_ = 0;
};
}  // namespace

TEST_F(SoakTest, MemoryAndLatencyStayFlatOnceTheRoomIsMapped)
{
  const ros::WallTime wait_start = ros::WallTime::now();
  while (true)
  {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_odom_.isZero()) break;
    }
    ASSERT_LT((ros::WallTime::now() - wait_start).toSec(), 40.0) << "no odometry on /mapping/odom";
    ros::WallDuration(0.1).sleep();
  }
  ros::WallTime start;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    start = first_odom_;
    latencies_.clear();
  }

  std::vector<Sample> samples;
  std::printf("   t_s  rss_mb  map_mb  other_mb  latency_ms  map_points  keyframes  frames\n");
  for (double next = kSampleInterval; next <= kDuration + 1e-6; next += kSampleInterval)
  {
    while ((ros::WallTime::now() - start).toSec() < next) ros::WallDuration(0.05).sleep();
    Sample sample;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sample.t = next;
      sample.rss_mb = rss_bytes_ / 1048576.0;
      sample.latency_ms = median(latencies_);
      sample.map_points = map_points_;
      sample.map_mb = map_bytes_ / 1048576.0;
      sample.other_mb = sample.rss_mb - sample.map_mb;
      sample.keyframes = keyframes_;
      sample.unexplained_mb = sample.rss_mb - sample.keyframes * kMaxMbPerKeyframe;
      sample.frames = latencies_.size();
      latencies_.clear();
    }
    std::printf("%6.0f %7.1f %7.1f %9.1f %11.1f %11.0f %10.0f %7zu\n", sample.t, sample.rss_mb, sample.map_mb,
                sample.other_mb, sample.latency_ms, sample.map_points, sample.keyframes, sample.frames);
    std::fflush(stdout);
    samples.push_back(sample);
  }

  {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSERT_GT(frames_, 200u) << "the chain hardly ran";
    EXPECT_GT(static_cast<double>(tracked_), 0.8 * static_cast<double>(frames_)) << "the odometry lost track";
  }
  ASSERT_GT(samples.front().rss_mb, 0.0) << "no resident_bytes in the map accumulator's diagnostics";

  const auto after_warmup =
      std::find_if(samples.begin(), samples.end(), [](const Sample& s) { return s.t >= kWarmup; });
  ASSERT_TRUE(after_warmup != samples.end() && samples.end() - after_warmup >= 6);
  const double minutes = (samples.back().t - after_warmup->t) / 60.0;
  const double keyframes = samples.back().keyframes - after_warmup->keyframes;
  const double rss_slope = slopePerMinute(samples, &Sample::rss_mb, kWarmup);
  const double unexplained_slope = slopePerMinute(samples, &Sample::unexplained_mb, kWarmup);
  std::printf("after %.0f s: resident memory %+.2f MB/min (the map's own %+.2f, the rest %+.2f), %.0f keyframes in "
              "%.1f min (%.1f MB each); beyond %.0f MB per keyframe: %+.2f MB/min (bound %.1f); map %.0f -> %.0f points\n",
              kWarmup, rss_slope, slopePerMinute(samples, &Sample::map_mb, kWarmup),
              slopePerMinute(samples, &Sample::other_mb, kWarmup), keyframes, minutes,
              keyframes > 0 ? (samples.back().rss_mb - after_warmup->rss_mb) / keyframes : 0.0, kMaxMbPerKeyframe,
              unexplained_slope, kMaxRssSlope, after_warmup->map_points, samples.back().map_points);
  EXPECT_LE(unexplained_slope, kMaxRssSlope) << "memory grows beyond what the keyframes explain";

  // Latency: the mean of the interval medians, the first third after the warm-up against the last.
  const auto third = (samples.end() - after_warmup) / 3;
  const auto meanLatency = [](auto begin, auto end) {
    double sum = 0, n = 0;
    for (auto s = begin; s != end; ++s)
      if (std::isfinite(s->latency_ms)) sum += s->latency_ms, n += 1;
    return n > 0 ? sum / n : std::nan("");
  };
  const double early_latency = meanLatency(after_warmup, after_warmup + third);
  const double late_latency = meanLatency(samples.end() - third, samples.end());
  std::printf("latency: %.1f ms after the warm-up, %.1f ms at the end\n", early_latency, late_latency);
  EXPECT_LE(late_latency, kMaxLatencyIncrease * early_latency + kLatencyAllowance) << "the latency creeps up";
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_soak");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
