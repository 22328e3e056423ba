#pragma once
// dynamic_reconfigure requests through the parameter readers the nodelets start with.
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <boost/any.hpp>
#include <dynamic_reconfigure/server.h>

#include <kinect_mapping/parameters.h>

namespace kinect_mapping
{
/// A few named values as a ParameterSource.
class ValueParameters : public ParameterSource
{
public:
  void set(const std::string& name, double value) { doubles_[name] = value; }
  void set(const std::string& name, int value) { ints_[name] = value; }
  void set(const std::string& name, bool value) { bools_[name] = value; }
  void set(const std::string& name, const std::string& value) { strings_[name] = value; }
  bool get(const std::string& name, double* value) const override { return find(doubles_, name, value); }
  bool get(const std::string& name, int* value) const override { return find(ints_, name, value); }
  bool get(const std::string& name, bool* value) const override { return find(bools_, name, value); }
  bool get(const std::string& name, std::string* value) const override { return find(strings_, name, value); }
  bool get(const std::string&, std::vector<double>*) const override { return false; }

private:
  template <typename T>
  static bool find(const std::map<std::string, T>& values, const std::string& name, T* value)
  {
    const auto it = values.find(name);
    if (it == values.end()) return false;
    *value = it->second;
    return true;
  }
  std::map<std::string, double> doubles_;
  std::map<std::string, int> ints_;
  std::map<std::string, bool> bools_;
  std::map<std::string, std::string> strings_;
};

/// Every value of `config` by its name, as a ParameterSource: a request is read as a whole by the
/// parameter reader the nodelet starts with, so that values checked together (a range's two ends)
/// are checked against each other's new value, not one at a time against the old one.
template <class Config>
ValueParameters requestParameters(const Config& config)
{
  ValueParameters values;
  for (const auto& description : Config::__getParamDescriptions__())
  {
    boost::any value;
    description->getValue(config, value);
    if (const double* d = boost::any_cast<double>(&value)) values.set(description->name, *d);
    else if (const int* i = boost::any_cast<int>(&value)) values.set(description->name, *i);
    else if (const bool* b = boost::any_cast<bool>(&value)) values.set(description->name, *b);
    else if (const std::string* s = boost::any_cast<std::string>(&value)) values.set(description->name, *s);
  }
  return values;
}

/// A dynamic_reconfigure server on a nodelet's settings. The server's first call brings the
/// parameters the start read (and reported) already; later requests are read as a whole by the
/// start's reader on a copy of the settings in use, so that a rejected value keeps its old one;
/// every call answers with the values in use, which the server writes to the parameter server.
template <class Config, class Settings>
class Reconfigure
{
public:
  /// The start's parameter reader: the problems it found, each value it rejected left as it was.
  using Read = std::function<std::vector<std::string>(const ParameterSource&, Settings*)>;
  /// The values in use into the answer.
  using Write = std::function<void(const Settings&, Config*)>;
  /// Logs a rejected request's problem.
  using Warn = std::function<void(const std::string&)>;
  /// Applies settings a request changed, with `mutex` held (the odometry's thresholds).
  using Changed = std::function<void(const Settings&)>;

  /// `settings` are read and written under `mutex`, which the nodelet's callbacks share.
  Reconfigure(const ros::NodeHandle& private_nh, std::mutex* mutex, Settings* settings, Read read, Write write,
              Warn warn, Changed changed = nullptr)
    : mutex_(*mutex), settings_(*settings), read_(std::move(read)), write_(std::move(write)), warn_(std::move(warn)),
      changed_(std::move(changed)), server_(private_nh)
  {
    server_.setCallback([this](Config& config, uint32_t) { apply(config); });
  }

private:
  void apply(Config& config)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!first_)
    {
      Settings candidate = settings_;
      for (const std::string& problem : read_(requestParameters(config), &candidate))
        warn_("dynamic_reconfigure rejected: " + problem);
      settings_ = candidate;
      if (changed_) changed_(settings_);
    }
    first_ = false;
    write_(settings_, &config);
  }

  std::mutex& mutex_;
  Settings& settings_;
  Read read_;
  Write write_;
  Warn warn_;
  Changed changed_;
  bool first_ = true;
  // Last: its first call, in the constructor, uses the members above.
  dynamic_reconfigure::Server<Config> server_;
};
}  // namespace kinect_mapping
