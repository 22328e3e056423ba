#pragma once
// What every nodelet reports on /diagnostics, through diagnostic_updater: its statuses
// "<nodelet name>: <task>" once a second, and the rate of the topic it lives on (RateMonitor):
// frames/s over the last few seconds, WARN when nothing came for a while although someone
// listens downstream, ERROR when every recent message was unusable.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

namespace kinect_mapping
{
using DiagnosticStatus = diagnostic_updater::DiagnosticStatusWrapper;

inline std::string formatSeconds(double seconds)
{
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f", seconds);
  return text;
}

/// Arrivals and outcomes of the messages of one topic, over a sliding window of wall time (a
/// paused simulated clock is exactly when nothing arrives); thread-safe.
class RateMonitor
{
public:
  /// `direction` is "input" or "output" (the keys' prefix), `what` names one message in the
  /// status's text ("depth image"); WARN after `timeout` s without one, rates over `window` s.
  RateMonitor(std::string direction, std::string what, double timeout = 5.0, double window = 5.0)
    : direction_(std::move(direction)), what_(std::move(what)), timeout_(timeout), window_(window),
      watch_start_(now())
  {
  }

  void setTopic(const std::string& topic)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    topic_ = topic;
  }

  /// A lazily subscribed nodelet: whether it subscribes now (while not, it is idle and the
  /// timeout does not run; it counts from the subscription).
  void watch(bool active)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active && !active_) watch_start_ = now();
    active_ = active;
  }

  /// One message arrived (or, for an output, went out).
  void received()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double t = now();
    arrivals_.push_back(t);
    last_arrival_ = t;
    ++count_;
    trim(t);
  }

  /// One message was used.
  void accepted()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_accepted_ = now();
  }

  /// One message could not be used, and why.
  void rejected(const std::string& reason)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_rejected_ = now();
    last_rejection_ = reason;
    ++rejected_;
  }

  /// Seconds since the last message, or since the subscription when none came after it; 0 while idle.
  double secondsWithout() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return active_ ? now() - std::max(last_arrival_, watch_start_) : 0.0;
  }

  bool active() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return active_;
  }

  /// Messages per second over the window.
  double rate() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return rateLocked(now());
  }

  /// The level and text of the topic's state (idle, rate, silence or only unusable messages)
  /// and its keys: <direction>_topic, <direction>_rate, <direction>s (since the start),
  /// seconds_since_<direction>, and inputs_rejected, last_rejection and subscribed for an input,
  /// has_subscribers for an output.
  void report(DiagnosticStatus& status) const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const double t = now();
    const double rate = rateLocked(t);
    const double silent = t - std::max(last_arrival_, watch_start_);
    const std::string on = topic_.empty() ? "" : " on " + topic_;
    if (!active_)
      status.summary(DiagnosticStatus::OK, "idle: no subscribers");
    else if (last_rejected_ > t - window_ && last_accepted_ <= t - window_)
      status.summary(DiagnosticStatus::ERROR, "every " + what_ + on + " in the last " + formatSeconds(window_) +
                                                  " s was unusable: " + last_rejection_);
    else if (silent >= timeout_)
      status.summary(DiagnosticStatus::WARN, "no " + what_ + on + " for " + formatSeconds(silent) + " s");
    else
      status.summary(DiagnosticStatus::OK, formatSeconds(rate) + " " + what_ + "s/s" + on);
    status.add(direction_ + "_topic", topic_);
    status.add(direction_ + "_rate", formatSeconds(rate));
    status.add(direction_ + "s", std::to_string(count_));
    status.add("seconds_since_" + direction_, last_arrival_ > 0.0 ? formatSeconds(t - last_arrival_) : "never");
    if (direction_ == "input")
    {
      status.add(direction_ + "s_rejected", std::to_string(rejected_));
      if (!last_rejection_.empty()) status.add("last_rejection", last_rejection_);
    }
    status.add(direction_ == "input" ? "subscribed" : "has_subscribers", active_ ? "true" : "false");
  }

private:
  static double now() { return ros::WallTime::now().toSec(); }

  void trim(double t)
  {
    while (!arrivals_.empty() && arrivals_.front() <= t - window_) arrivals_.pop_front();
  }

  // Over the window, or over the time since the subscription while that is shorter; mutex_ held.
  double rateLocked(double t) const
  {
    if (!active_) return 0.0;
    const size_t recent = std::count_if(arrivals_.begin(), arrivals_.end(), [&](double a) { return a > t - window_; });
    return recent / std::max(1.0, std::min(window_, t - watch_start_));
  }

  const std::string direction_, what_;
  const double timeout_, window_;
  mutable std::mutex mutex_;
  std::string topic_;
  double watch_start_;
  bool active_ = true;
  std::deque<double> arrivals_;
  double last_arrival_ = 0.0, last_accepted_ = 0.0, last_rejected_ = 0.0;
  size_t count_ = 0, rejected_ = 0;
  std::string last_rejection_;
};

/// One nodelet's diagnostic_updater, updated once a second on a thread of its own; destroy it
/// before what its tasks use (its destructor stops the thread).
class NodeletDiagnostics
{
public:
  /// Statuses named "<name>: <task>", `name` the nodelet's full name (getName()); `nh` and `pnh`
  /// are the nodelet's handles.
  NodeletDiagnostics(const ros::NodeHandle& nh, const ros::NodeHandle& pnh, const std::string& name,
                     const std::string& hardware_id)
    // The timer and the publishers on a queue of its own, not the nodelet's: a nodelet unloaded
    // while one of its callbacks runs is destroyed when that callback returns, after the manager
    // has freed its other queue, and a timer or publisher there could no longer be removed.
    : nh_(onQueue(nh, &callbacks_)),
      // Every nodelet of a manager publishes at the same second: the process's one /diagnostics
      // publication takes the queue of its first advertisement, and with the Updater's own (1) a
      // subscriber that reads a little late loses the statuses of all but the last nodelet.
      diagnostics_pub_(nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 50)),
      // The Updater drops the first character of the node's name (the leading slash of
      // ros::this_node::getName()); the statuses keep the nodelet's full name, which tools match.
      updater_(nh_, pnh, "/" + name)
  {
    updater_.setHardwareID(hardware_id);
    timer_ = nh_.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) {
      {
        std::lock_guard<std::mutex> lock(checks_mutex_);
        for (const auto& check : checks_) check();
      }
      updater_.force_update();
    });
    spinner_ = std::make_unique<ros::AsyncSpinner>(1, &callbacks_);
    spinner_->start();
  }
  NodeletDiagnostics(const NodeletDiagnostics&) = delete;
  NodeletDiagnostics& operator=(const NodeletDiagnostics&) = delete;
  ~NodeletDiagnostics()
  {
    timer_.stop();
    spinner_->stop();
  }

  void add(const std::string& task, std::function<void(DiagnosticStatus&)> run)
  {
    updater_.add(task, [run = std::move(run)](DiagnosticStatus& status) { run(status); });
  }

  /// A task that reports `monitor` alone.
  void add(const std::string& task, const RateMonitor& monitor)
  {
    add(task, [&monitor](DiagnosticStatus& status) { monitor.report(status); });
  }

  /// Runs `check` once a second on the diagnostics' thread, before the update.
  void everySecond(std::function<void()> check)
  {
    std::lock_guard<std::mutex> lock(checks_mutex_);
    checks_.push_back(std::move(check));
  }

private:
  static ros::NodeHandle onQueue(const ros::NodeHandle& nh, ros::CallbackQueue* queue)
  {
    ros::NodeHandle copy(nh);
    copy.setCallbackQueue(queue);
    return copy;
  }

  // First, so that it goes last: what follows is on it.
  ros::CallbackQueue callbacks_;
  ros::NodeHandle nh_;
  ros::Publisher diagnostics_pub_;
  diagnostic_updater::Updater updater_;
  std::mutex checks_mutex_;
  std::vector<std::function<void()>> checks_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::WallTimer timer_;
};
}  // namespace kinect_mapping
