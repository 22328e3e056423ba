#pragma once
// dynamic_reconfigure requests through the parameter readers the nodelets start with.
#include <map>
#include <string>
#include <vector>

#include <boost/any.hpp>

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
}  // namespace kinect_mapping
