// Records how a running mapping chain holds up over time (scripts/soak.sh): every --interval
// seconds one CSV row with the resident memory and CPU use of the chain's process (the nodelet
// manager, found through the ROS master), the odometry's per-frame latency (arrival time minus the
// frame's stamp) and rate, and the map's size from the map accumulator's /diagnostics.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <nav_msgs/Odometry.h>
#include <ros/master.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
struct Options
{
  std::string output;
  double duration = 1800.0;  // s
  double interval = 10.0;    // s
  std::string node = "/mapping/mapping_manager";
  long pid = 0;
  std::string odom = "/mapping/odom";
  std::string map_status = "/mapping/map_accumulator: map";
};

const char* const kUsage =
    "Usage: soak_monitor --output FILE.csv [--duration S] [--interval S] [--node NAME | --pid PID]\n"
    "                    [--odom TOPIC] [--map-status NAME]\n"
    "\n"
    "Writes one CSV row every --interval s for --duration s: elapsed_s, rss_mb and cpu_percent (of\n"
    "one core) of the process of --node or --pid, frames, fps, latency_mean_ms, latency_p95_ms and\n"
    "latency_max_ms of --odom (arrival minus stamp), map_points, map_keyframes and map_mb from the\n"
    "/diagnostics status --map-status.\n"
    "\n"
    "Options:\n";

Options parse(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--output", "FILE.csv", "CSV to write (required)", &options.output),
       Flag::number("--duration", "S", "how long to watch (default 1800)", &options.duration),
       Flag::number("--interval", "S", "seconds between rows (default 10)", &options.interval),
       Flag::text("--node", "NAME", "node whose process is watched (default /mapping/mapping_manager)", &options.node),
       Flag::integer("--pid", "PID", "process to watch instead of --node's", &options.pid, 1),
       Flag::text("--odom", "TOPIC", "odometry whose latency is measured (default /mapping/odom)", &options.odom),
       Flag::text("--map-status", "NAME",
                  "diagnostics status of the map (default '/mapping/map_accumulator: map')", &options.map_status)});
  command_line.parse(argc, argv);
  if (options.output.empty()) throw UsageError("--output is required");
  if (!(options.interval > 0.0) || !(options.duration > 0.0)) throw UsageError("--interval and --duration must be positive");
  return options;
}

// The pid of a ROS node: the master gives its XML-RPC address, the node's getPid its pid.
long nodePid(const std::string& node)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  request[1] = node;
  if (!ros::master::execute("lookupNode", request, response, payload, false)) return 0;
  std::string host;
  uint32_t port = 0;
  if (!ros::network::splitURI(static_cast<std::string>(payload), host, port)) return 0;
  XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
  XmlRpc::XmlRpcValue args, result;
  args[0] = ros::this_node::getName();
  if (!client.execute("getPid", args, result) || result.getType() != XmlRpc::XmlRpcValue::TypeArray ||
      result.size() < 3 || static_cast<int>(result[0]) != 1)
    return 0;
  return static_cast<int>(result[2]);
}

// Resident memory (bytes) and CPU time (s, user + system) of a process; false once it is gone.
bool processUsage(long pid, double* rss_bytes, double* cpu_seconds)
{
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  *rss_bytes = -1.0;
  while (std::getline(status, line))
    if (line.compare(0, 6, "VmRSS:") == 0) *rss_bytes = std::stod(line.substr(6)) * 1024.0;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  // The command name may hold spaces; the fields after it start past its closing parenthesis.
  const size_t close = text.rfind(')');
  if (*rss_bytes < 0.0 || close == std::string::npos) return false;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  double utime = 0.0, stime = 0.0;
  for (int index = 3; fields >> field; ++index)
  {
    if (index == 14) utime = std::stod(field);
    if (index == 15)
    {
      stime = std::stod(field);
      break;
    }
  }
  *cpu_seconds = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  return true;
}

struct Window
{
  std::vector<double> latencies_ms;
  size_t map_points = 0, map_keyframes = 0;
  double map_bytes = 0.0;
};
}  // namespace

int main(int argc, char** argv)
{
  if (printHelpIfAsked(argc, argv, kUsage)) return 0;
  ros::init(argc, argv, "soak_monitor", ros::init_options::AnonymousName);
  Options options;
  if (!parseCommandLine("soak_monitor", argc, argv, parse, &options)) return 2;

  ros::NodeHandle nh;
  std::mutex mutex;
  Window window;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>(options.odom, 100, [&](const nav_msgs::OdometryConstPtr& odom) {
    const double latency = (ros::Time::now() - odom->header.stamp).toSec() * 1000.0;
    std::lock_guard<std::mutex> lock(mutex);
    window.latencies_ms.push_back(latency);
  });
  ros::Subscriber diagnostics_sub =
      nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArrayConstPtr& array) {
        for (const diagnostic_msgs::DiagnosticStatus& status : array->status)
        {
          if (status.name != options.map_status) continue;
          std::lock_guard<std::mutex> lock(mutex);
          for (const diagnostic_msgs::KeyValue& value : status.values)
          {
            if (value.key == "points") window.map_points = std::stoull(value.value);
            if (value.key == "keyframes") window.map_keyframes = std::stoull(value.value);
            if (value.key == "bytes") window.map_bytes = std::stod(value.value);
          }
        }
      });
  ros::AsyncSpinner spinner(1);
  spinner.start();

  long pid = options.pid;
  for (int attempt = 0; pid == 0 && attempt < 60 && ros::ok(); ++attempt)
  {
    pid = nodePid(options.node);
    if (pid == 0) ros::WallDuration(1.0).sleep();
  }
  if (pid == 0)
  {
    std::fprintf(stderr, "soak_monitor: no pid for node %s (is it running?)\n", options.node.c_str());
    return 1;
  }
  std::ofstream csv(options.output);
  if (!csv)
  {
    std::fprintf(stderr, "soak_monitor: cannot write %s\n", options.output.c_str());
    return 1;
  }
  csv << "elapsed_s,rss_mb,cpu_percent,frames,fps,latency_mean_ms,latency_p95_ms,latency_max_ms,map_points,"
         "map_keyframes,map_mb\n";
  std::printf("soak_monitor: sampling pid %ld (%s) every %.0f s for %.0f s into %s\n", pid, options.node.c_str(),
              options.interval, options.duration, options.output.c_str());
  std::fflush(stdout);

  double rss = 0.0, cpu = 0.0, last_cpu = 0.0;
  if (!processUsage(pid, &rss, &last_cpu)) return 1;
  const ros::WallTime start = ros::WallTime::now();
  ros::WallTime last = start;
  {
    std::lock_guard<std::mutex> lock(mutex);
    window.latencies_ms.clear();
  }
  while (ros::ok())
  {
    const ros::WallTime next = last + ros::WallDuration(options.interval);
    while (ros::ok() && ros::WallTime::now() < next) ros::WallDuration(0.1).sleep();
    if (!ros::ok()) break;
    const ros::WallTime now = ros::WallTime::now();
    if (!processUsage(pid, &rss, &cpu))
    {
      std::fprintf(stderr, "soak_monitor: process %ld is gone\n", pid);
      return 1;
    }
    Window sample;
    {
      std::lock_guard<std::mutex> lock(mutex);
      sample = window;
      window.latencies_ms.clear();
    }
    const double seconds = (now - last).toSec();
    std::vector<double>& latencies = sample.latencies_ms;
    std::sort(latencies.begin(), latencies.end());
    double mean = 0.0;
    for (const double l : latencies) mean += l;
    const bool any = !latencies.empty();
    if (any) mean /= static_cast<double>(latencies.size());
    const double p95 = any ? latencies[std::min(latencies.size() - 1, latencies.size() * 95 / 100)] : 0.0;
    const double max = any ? latencies.back() : 0.0;
    char row[512];
    std::snprintf(row, sizeof row, "%.1f,%.2f,%.1f,%zu,%.2f,%.2f,%.2f,%.2f,%zu,%zu,%.2f\n", (now - start).toSec(),
                  rss / 1048576.0, 100.0 * (cpu - last_cpu) / seconds, latencies.size(),
                  static_cast<double>(latencies.size()) / seconds, mean, p95, max, sample.map_points,
                  sample.map_keyframes, sample.map_bytes / 1048576.0);
    csv << row;
    csv.flush();
    std::fputs(row, stdout);
    std::fflush(stdout);
    last = now;
    last_cpu = cpu;
    if ((now - start).toSec() >= options.duration - 1e-3) break;
  }
  return 0;
}
