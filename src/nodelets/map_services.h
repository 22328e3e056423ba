#pragma once
// The map accumulator nodelet's services (~save_map, ~save_trajectory, ~reset, ~pause, ~resume),
// its ~load_map and its periodic ~autosave.
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nodelet/nodelet.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_srvs/Trigger.h>

#include <kinect_mapping/SaveMap.h>
#include <kinect_mapping/SaveTrajectory.h>
#include <kinect_mapping/map_accumulator.h>
#include <kinect_mapping/map_io.h>

#include "function_callback.h"

namespace kinect_mapping
{
class MapServices
{
public:
  /// Advertises the services in `pnh`'s namespace and starts their thread. ~reset calls
  /// odometry/reset (in `nh`'s namespace), then a copy of `clear` behind everything already on
  /// `keyframe_queue`, the nodelet's single-threaded queue. Logs as the nodelet `name`.
  MapServices(ros::NodeHandle& nh, const ros::NodeHandle& pnh, MapAccumulator& accumulator,
              ros::CallbackQueueInterface* keyframe_queue, std::function<void()> clear, std::string name)
    : name_(std::move(name)), accumulator_(accumulator), keyframe_queue_(keyframe_queue), clear_(std::move(clear))
  {
    // A service of another nodelet, called from this one's service thread (see resetService).
    odometry_reset_ = nh.serviceClient<std_srvs::Trigger>("odometry/reset");

    // The services on a queue and thread of this nodelet's own, not the manager's: ~reset waits
    // for the odometry nodelet and for this one's single-threaded queue, and the manager's
    // threads serve those; and a save writes files that may be large.
    ros::NodeHandle services_nh = pnh;
    services_nh.setCallbackQueue(&service_queue_);
    services_ = {services_nh.advertiseService("save_map", &MapServices::saveMap, this),
                 services_nh.advertiseService("save_trajectory", &MapServices::saveTrajectory, this),
                 services_nh.advertiseService("reset", &MapServices::resetService, this),
                 services_nh.advertiseService("pause", &MapServices::pauseService, this),
                 services_nh.advertiseService("resume", &MapServices::resumeService, this)};
    service_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &service_queue_);
    service_spinner_->start();
  }

  // The services' thread stops first, before any member goes; the members are destroyed in an
  // order that matters too: see their declarations.
  ~MapServices() { service_spinner_->stop(); }

  // ~load_map (read on a thread of its own, not to hold up onInit and the manager) and the
  // periodic ~autosave (on the services' thread, like ~save_map).
  void startLoadAndAutosave(const ros::NodeHandle& pnh)
  {
    std::string load_path;
    pnh.param<std::string>("load_map", load_path, "");
    pnh.param<std::string>("autosave_path", autosave_path_, "");
    double period = 0.0;
    pnh.param("autosave_period", period, 0.0);
    if (!load_path.empty())
    {
      prior_loaded_ = false;
      loading_ = std::async(std::launch::async, [this, load_path] { loadPrior(load_path); });
    }
    if (!std::isfinite(period) || period < 0.0)
    {
      NODELET_ERROR("~autosave_period must be 0 (off) or positive seconds, got %f: autosave is off", period);
      period = 0.0;
    }
    if (period > 0.0 && autosave_path_.empty())
      NODELET_ERROR("~autosave_period is %.1f s but ~autosave_path is empty: autosave is off", period);
    else if (period > 0.0 && !mapFileFormatFromPath(autosave_path_, &autosave_format_))
      NODELET_ERROR("~autosave_path '%s' must end in .pcd or .ply: autosave is off", autosave_path_.c_str());
    else if (period > 0.0)
    {
      ros::NodeHandle autosave_nh = pnh;
      autosave_nh.setCallbackQueue(&service_queue_);
      autosave_timer_ = autosave_nh.createWallTimer(ros::WallDuration(period), &MapServices::autosave, this);
      NODELET_INFO("Autosaving the map to %s every %.1f s", autosave_path_.c_str(), period);
    }
  }

private:
  // For the NODELET_* macros: logs under the nodelet's name.
  const std::string& getName() const { return name_; }

  // The map of an earlier run: its points become confirmed voxels that mapping continues on.
  void loadPrior(const std::string& path)
  {
    const AccumulatorPrior prior = accumulator_.loadPrior(path);
    if (!prior.success)
      NODELET_ERROR("~load_map: %s; mapping starts from an empty map", prior.error.c_str());
    else
      NODELET_INFO("~load_map: %zu points (%zu voxels) from %s in %.2f s", prior.points, prior.voxels, path.c_str(),
                   prior.seconds);
    prior_loaded_ = true;
  }

  // Saves the map when it changed since the last autosave, atomically (a kill during the save
  // leaves the previous file). Not before ~load_map is in: the file may be the one being loaded.
  void autosave(const ros::WallTimerEvent&)
  {
    SaveResult result;
    if (!prior_loaded_ || !accumulator_.autosave(autosave_path_, autosave_format_, &result)) return;
    if (result.success)
      NODELET_DEBUG("autosave: %s", result.message.c_str());
    else
      NODELET_WARN_THROTTLE(60, "autosave failed: %s", result.message.c_str());
  }

  // A relative path is relative to the manager's working directory, which the caller may not know:
  // the file is written at (and the reply names) the absolute path.
  static std::string absolutePath(const std::string& path)
  {
    if (path.empty()) return path;
    std::error_code error;
    const std::filesystem::path absolute = std::filesystem::absolute(path, error);
    return error ? path : absolute.lexically_normal().string();
  }

  bool saveMap(SaveMap::Request& request, SaveMap::Response& response)
  {
    bool refused = false;
    const SaveResult result =
        accumulator_.saveMap(absolutePath(request.path), request.format, request.voxel_size, &refused);
    response.success = result.success;
    response.message = result.message;
    response.points = result.success ? result.count : 0;
    if (!refused) logSave("~save_map", result);
    return true;
  }

  bool saveTrajectory(SaveTrajectory::Request& request, SaveTrajectory::Response& response)
  {
    const SaveResult result = accumulator_.saveTrajectory(absolutePath(request.path));
    response.success = result.success;
    response.message = result.message;
    response.poses = result.success ? static_cast<uint32_t>(result.count) : 0;
    logSave("~save_trajectory", result);
    return true;
  }

  void logSave(const char* service, const SaveResult& result)
  {
    if (result.success)
      NODELET_INFO("%s: %s", service, result.message.c_str());
    else
      NODELET_WARN("%s failed: %s", service, result.message.c_str());
  }

  // Resets the odometry first (the odometry nodelet's ~reset, which runs between two of its
  // frames), then clears the map on this nodelet's single-threaded queue, behind every keyframe of
  // the old odometry already delivered to it: none of those reaches the new map, and the first
  // frame after the reset (published a frame later) is the new map's first keyframe.
  bool resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    std::string odometry = "odometry reset";
    std_srvs::Trigger reset;
    if (!odometry_reset_.waitForExistence(ros::Duration(1.0)))
      odometry = "odometry NOT reset: " + odometry_reset_.getService() + " is not available";
    else if (!odometry_reset_.call(reset) || !reset.response.success)
      odometry = "odometry NOT reset: " + odometry_reset_.getService() + " failed " + reset.response.message;

    auto cleared = std::make_shared<std::promise<void>>();
    std::future<void> done = cleared->get_future();
    keyframe_queue_->addCallback(boost::make_shared<FunctionCallback>([clear = clear_, cleared] {
      clear();
      cleared->set_value();
    }));
    if (done.wait_for(std::chrono::seconds(10)) != std::future_status::ready)
    {
      response.message = odometry + "; the map was not cleared within 10 s";
      return true;
    }
    response.success = odometry == "odometry reset";
    response.message = "map cleared, " + odometry;
    NODELET_INFO("~reset: %s", response.message.c_str());
    return true;
  }

  bool pauseService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    const bool was = accumulator_.pause();
    response.success = true;
    response.message = was ? "already paused" : "paused: keyframes are tracked but not inserted";
    NODELET_INFO("~pause: %s", response.message.c_str());
    return true;
  }

  bool resumeService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response)
  {
    const bool was = accumulator_.resume();
    response.success = true;
    response.message = was ? "resumed: the next keyframe is inserted" : "not paused";
    NODELET_INFO("~resume: %s", response.message.c_str());
    return true;
  }

  // What the services, the autosave and the loading thread use: declared first, so destroyed last.
  const std::string name_;
  MapAccumulator& accumulator_;
  ros::CallbackQueueInterface* const keyframe_queue_;
  const std::function<void()> clear_;

  ros::CallbackQueue service_queue_;
  std::unique_ptr<ros::AsyncSpinner> service_spinner_;
  ros::ServiceClient odometry_reset_;
  std::vector<ros::ServiceServer> services_;

  std::string autosave_path_;
  MapFileFormat autosave_format_ = MapFileFormat::Pcd;
  ros::WallTimer autosave_timer_;
  std::atomic<bool> prior_loaded_{true};
  // Last, so that it is destroyed first: its destructor waits for the loading thread, which uses
  // the members above.
  std::future<void> loading_;
};
}  // namespace kinect_mapping
