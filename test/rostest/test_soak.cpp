// The 2-minute soak on simulation.launch: the chain's process memory (the map accumulator's
// /diagnostics report the manager's resident bytes, once a second), the map's size and the
// odometry's per-frame latency are sampled every 5 s. Once the room is mapped (the simulated path
// is a 30 s loop) the camera only revisits it: the map adds no keyframes (they join only the pose
// graph), so the process's memory must stay flat, and the latency must not creep up.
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
// The warm-up ends at the first sample after kMinWarmup s (one loop of the path and some) at which
// the map has seen a revisit (the room is mapped: on a loaded machine the chain takes longer to get
// round it); memory is then watched for kWindow s. At most kMaxWarmup + kWindow s in all.
constexpr double kMinWarmup = 45.0;
constexpr double kMaxWarmup = 90.0;
constexpr double kWindow = 60.0;
constexpr double kSampleInterval = 5.0;  // s
// Bounds (see docs/benchmarks/memory.md for the numbers measured).
// Resident memory after the warm-up, MB/min. Measured with other builds running (load 3 to 6):
// +1.8 to +12.7 in 7 runs, the noise of loop closure's short-lived allocations (the interval
// minima still move by +-20 MB); +28 once, with a second chain soaking beside it, where queues
// fill as the chain falls behind. Before the map stopped taking the revisits' keyframes, some
// 100 MB/min; the keyframe bound below catches that sooner.
constexpr double kMaxRssSlope = 40.0;
// Keyframes the map may still add after the warm-up: views the first loop confirmed too little of.
constexpr double kMaxNewMapKeyframes = 6.0;
constexpr double kMaxLatencyIncrease = 2.0;  // late latency over the latency just after warm-up
constexpr double kLatencyAllowance = 250.0;  // ms on top of that, for a loaded machine

struct Sample
{
  double t = 0;            // s since the first odometry
  double rss_mb = 0;       // resident memory of the chain's process: the least of the interval's
                           // reports, so that a rebuild's short-lived copy of the voxels is not taken
                           // for growth
  double latency_ms = 0;   // median over the interval
  double map_points = 0;
  double map_mb = 0;       // what the map accounts for: voxels, kept keyframes (VoxelMap::bytes)
  double loop_closure_mb = 0;  // features and ICP points of the map keyframes, the pose graph
  double other_mb = 0;     // rss_mb - map_mb - loop_closure_mb: everything else
  double keyframes = 0;    // in the map
  double graph_keyframes = 0;  // in the pose graph: the map's and the revisits
  double dropped = 0;      // keyframes the map accumulator's worker could not keep up with
  size_t frames = 0;
};

double median(std::vector<double> values)
{
  if (values.empty()) return std::nan("");
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// Theil-Sen slope of y(t) per minute over the samples from `from` s: the median of the slopes
// between every two samples, which one odd sample (a rebuild, a burst of load) does not tilt.
double slopePerMinute(const std::vector<Sample>& samples, double Sample::*y, double from)
{
  std::vector<double> slopes;
  for (size_t i = 0; i < samples.size(); ++i)
    for (size_t j = i + 1; j < samples.size(); ++j)
      if (samples[i].t >= from && samples[j].t > samples[i].t)
        slopes.push_back(60.0 * (samples[j].*y - samples[i].*y) / (samples[j].t - samples[i].t));
  return slopes.size() >= 3 ? median(slopes) : std::nan("");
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
        if (value.key == "resident_bytes")
        {
          const double rss = std::stod(value.value);
          min_rss_bytes_ = min_rss_bytes_ > 0 ? std::min(min_rss_bytes_, rss) : rss;
        }
        if (value.key == "points") map_points_ = std::stod(value.value);
        if (value.key == "bytes") map_bytes_ = std::stod(value.value);
        if (value.key == "loop_closure_bytes") loop_closure_bytes_ = std::stod(value.value);
        if (value.key == "keyframes") keyframes_ = std::stod(value.value);
        if (value.key == "graph_keyframes") graph_keyframes_ = std::stod(value.value);
        if (value.key == "keyframes_dropped") dropped_ = std::stod(value.value);
        if (value.key == "loops_closed") loops_closed_ = std::stod(value.value);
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
  double min_rss_bytes_ = 0;  // since the last sample; 0: no report yet
  double map_points_ = 0, map_bytes_ = 0, loop_closure_bytes_ = 0, keyframes_ = 0, graph_keyframes_ = 0, dropped_ = 0,
         loops_closed_ = 0;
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
  double warmup = 0.0;  // s: the end of the warm-up, 0 until then
  std::printf("   t_s  rss_mb  map_mb  loop_mb  other_mb  latency_ms  map_points  keyframes  graph  dropped  frames\n");
  for (double next = kSampleInterval; warmup == 0.0 ? next <= kMaxWarmup + kWindow : next <= warmup + kWindow + 1e-6;
       next += kSampleInterval)
  {
    while ((ros::WallTime::now() - start).toSec() < next) ros::WallDuration(0.05).sleep();
    Sample sample;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sample.t = next;
      // No report in the interval (a loaded machine): the last one stands.
      sample.rss_mb = min_rss_bytes_ > 0 ? min_rss_bytes_ / 1048576.0 : samples.empty() ? 0.0 : samples.back().rss_mb;
      min_rss_bytes_ = 0;
      sample.latency_ms = median(latencies_);
      sample.map_points = map_points_;
      sample.map_mb = map_bytes_ / 1048576.0;
      sample.loop_closure_mb = loop_closure_bytes_ / 1048576.0;
      sample.other_mb = sample.rss_mb - sample.map_mb - sample.loop_closure_mb;
      sample.keyframes = keyframes_;
      sample.graph_keyframes = graph_keyframes_;
      sample.dropped = dropped_;
      sample.frames = latencies_.size();
      latencies_.clear();
    }
    std::printf("%6.0f %7.1f %7.1f %8.1f %9.1f %11.1f %11.0f %10.0f %6.0f %8.0f %7zu\n", sample.t, sample.rss_mb,
                sample.map_mb, sample.loop_closure_mb, sample.other_mb, sample.latency_ms, sample.map_points,
                sample.keyframes, sample.graph_keyframes, sample.dropped, sample.frames);
    std::fflush(stdout);
    samples.push_back(sample);
    if (warmup == 0.0 && sample.t >= kMinWarmup && sample.graph_keyframes > sample.keyframes) warmup = sample.t;
    if (warmup == 0.0 && sample.t >= kMaxWarmup) break;
  }

  {
    std::lock_guard<std::mutex> lock(mutex_);
    ASSERT_GT(frames_, 100u) << "the chain hardly ran";
    EXPECT_GT(static_cast<double>(tracked_), 0.8 * static_cast<double>(frames_)) << "the odometry lost track";
  }
  ASSERT_GT(samples.front().rss_mb, 0.0) << "no resident_bytes in the map accumulator's diagnostics";

  ASSERT_GT(warmup, 0.0) << "no revisit in " << kMaxWarmup << " s: the chain did not get round the room ("
                          << samples.back().graph_keyframes << " keyframes)";
  const auto after_warmup =
      std::find_if(samples.begin(), samples.end(), [&](const Sample& s) { return s.t >= warmup; });
  ASSERT_TRUE(after_warmup != samples.end() && samples.end() - after_warmup >= 6);
  ASSERT_GT(samples.back().graph_keyframes, 0.0) << "no graph_keyframes in the map accumulator's diagnostics";
  const double new_keyframes = samples.back().keyframes - after_warmup->keyframes;
  const double revisits = (samples.back().graph_keyframes - samples.back().keyframes) -
                          (after_warmup->graph_keyframes - after_warmup->keyframes);
  const double rss_slope = slopePerMinute(samples, &Sample::rss_mb, warmup);
  std::printf("after %.0f s: resident memory %+.2f MB/min (bound %.1f; the map's own %+.2f, loop closure %+.2f, the "
              "rest %+.2f); map keyframes %.0f -> %.0f (%.0f revisits not kept), map %.0f -> %.0f points; %.0f "
              "keyframes dropped\n",
              warmup, rss_slope, kMaxRssSlope, slopePerMinute(samples, &Sample::map_mb, warmup),
              slopePerMinute(samples, &Sample::loop_closure_mb, warmup),
              slopePerMinute(samples, &Sample::other_mb, warmup), after_warmup->keyframes, samples.back().keyframes,
              revisits, after_warmup->map_points, samples.back().map_points, samples.back().dropped);
  EXPECT_LE(rss_slope, kMaxRssSlope) << "memory grows once the room is mapped";
  EXPECT_LE(new_keyframes, kMaxNewMapKeyframes) << "the map keeps taking keyframes of a room it has mapped";
  EXPECT_GT(revisits, 0.0) << "the camera went on, but no keyframe was a revisit";
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_GT(loops_closed_, 0.0) << "the camera came round the room again, but the nodelet closed no loop";
  }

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
