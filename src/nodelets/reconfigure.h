#pragma once
// dynamic_reconfigure requests through the parameter readers the nodelets start with: a value the
// reader rejects is reported and the previous one kept, in the settings and in the config handed
// back to the client (and written to the parameter server).
#include <map>
#include <string>
#include <vector>

#include <boost/any.hpp>
#include <dynamic_reconfigure/Config.h>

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

/// Reads each parameter of `*config` into `*settings` with `read(source, settings)` (returning
/// the problems, as the readers of parameters.h do), one at a time, so that a rejected value
/// leaves the others applied; a rejected one is set back to its value in `previous`.
template <class Config, class Settings, class Read>
std::vector<std::string> applyReconfigure(Config* config, const Config& previous, Settings* settings, const Read& read)
{
  dynamic_reconfigure::Config previous_message;
  previous.__toMessage__(previous_message);
  std::vector<std::string> problems;
  for (const auto& description : Config::__getParamDescriptions__())
  {
    boost::any value;
    description->getValue(*config, value);
    ValueParameters one;
    if (const double* d = boost::any_cast<double>(&value)) one.set(description->name, *d);
    else if (const int* i = boost::any_cast<int>(&value)) one.set(description->name, *i);
    else if (const bool* b = boost::any_cast<bool>(&value)) one.set(description->name, *b);
    else if (const std::string* s = boost::any_cast<std::string>(&value)) one.set(description->name, *s);
    Settings candidate = *settings;
    const std::vector<std::string> rejected = read(one, &candidate);
    if (rejected.empty())
    {
      *settings = candidate;
      continue;
    }
    problems.insert(problems.end(), rejected.begin(), rejected.end());
    description->fromMessage(previous_message, *config);
  }
  return problems;
}
}  // namespace kinect_mapping
