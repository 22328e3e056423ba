#pragma once
// A function as a callback of a ros::CallbackQueue: runs it behind everything already queued there.
#include <functional>
#include <utility>

#include <ros/callback_queue_interface.h>

namespace kinect_mapping
{
class FunctionCallback : public ros::CallbackInterface
{
public:
  explicit FunctionCallback(std::function<void()> function) : function_(std::move(function)) {}
  CallResult call() override
  {
    function_();
    return Success;
  }

private:
  std::function<void()> function_;
};
}  // namespace kinect_mapping
