#pragma once
// What the tools share for reading their command lines: a usage error (exit status 2) and typed
// flag values with messages that name the flag.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace kinect_mapping
{
struct UsageError : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

/// The argument after flag `argv[*i]`, advancing `*i` past it.
inline const char* flagValue(int argc, char** argv, int* i, const std::string& flag)
{
  if (*i + 1 >= argc) throw UsageError(flag + " needs a value");
  return argv[++*i];
}

inline double numberFlag(const std::string& flag, const char* text)
{
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (*text == '\0' || *end != '\0' || !std::isfinite(value))
    throw UsageError(flag + " expects a number, got '" + text + "'");
  return value;
}

inline long integerFlag(const std::string& flag, const char* text, long min)
{
  const double value = numberFlag(flag, text);
  if (value != std::floor(value) || value < min || value > std::numeric_limits<int>::max())
    throw UsageError(flag + " expects an integer >= " + std::to_string(min) + ", got '" + text + "'");
  return static_cast<long>(value);
}

/// Fills `*options` with `parse(argc, argv)`; a usage error is printed as "tool: message (see
/// --help)" and gives false, for the tool to exit with status 2.
template <typename Options, typename Parse>
bool parseCommandLine(const char* tool, int argc, char** argv, const Parse& parse, Options* options)
{
  try
  {
    *options = parse(argc, argv);
    return true;
  }
  catch (const UsageError& error)
  {
    std::fprintf(stderr, "%s: %s (see --help)\n", tool, error.what());
    return false;
  }
}
}  // namespace kinect_mapping
