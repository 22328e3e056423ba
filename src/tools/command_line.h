#pragma once
// What the tools share for reading their command lines: a usage error (exit status 2), typed
// flag values with messages that name the flag, and a table of a tool's flags (CommandLine) that
// reads argv by it (boost::program_options) and writes --help from it.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <boost/make_shared.hpp>
#include <boost/program_options.hpp>

namespace kinect_mapping
{
struct UsageError : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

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
  catch (const std::exception& error)
  {
    // Not the user's mistake (out of memory, say), but the tool cannot go on either.
    std::fprintf(stderr, "%s: %s\n", tool, error.what());
    return false;
  }
}

/// One flag of a tool: how --help shows it and what it sets.
struct Flag
{
  std::string name;        ///< "--voxel"
  std::string value_name;  ///< its value in --help ("M"); empty for a switch, which takes no value
  /// Its --help text; each '\n' starts a line under the first. Empty: not listed on its own (a
  /// flag shown in another one's synopsis).
  std::string help;
  std::function<void(const char* value)> set;  ///< a switch's value is nullptr
  std::string synopsis;  ///< what --help shows in place of "name value_name", when not empty

  /// Shown as `synopsis` in --help, for flags described together.
  Flag& shownAs(std::string text)
  {
    synopsis = std::move(text);
    return *this;
  }

  static Flag text(std::string name, std::string value_name, std::string help, std::string* target)
  {
    return {std::move(name), std::move(value_name), std::move(help), [target](const char* value) { *target = value; }, {}};
  }
  /// A finite number (numberFlag).
  static Flag number(std::string name, std::string value_name, std::string help, double* target)
  {
    const std::string flag = name;
    return {std::move(name), std::move(value_name), std::move(help),
            [flag, target](const char* value) { *target = numberFlag(flag, value); }, {}};
  }
  /// A whole number >= `min` (integerFlag).
  template <typename Integer>
  static Flag integer(std::string name, std::string value_name, std::string help, Integer* target, long min)
  {
    const std::string flag = name;
    return {std::move(name), std::move(value_name), std::move(help),
            [flag, target, min](const char* value) { *target = static_cast<Integer>(integerFlag(flag, value, min)); }, {}};
  }
  /// A switch that sets `*target` to `value`.
  static Flag toggle(std::string name, std::string help, bool* target, bool value = true)
  {
    return {std::move(name), "", std::move(help), [target, value](const char*) { *target = value; }, {}};
  }
  /// A value read by `set`, which throws UsageError when the value is not one.
  static Flag custom(std::string name, std::string value_name, std::string help, std::function<void(const char*)> set)
  {
    return {std::move(name), std::move(value_name), std::move(help), std::move(set), {}};
  }
};

/// A tool's command line: its flags, read from argv by parse(), and its --help text.
class CommandLine
{
public:
  /// --help is `usage` (the synopsis and description), a row per flag with its help starting at
  /// `help_column`, the row of -h, --help, then `epilogue`.
  CommandLine(std::string usage, std::vector<Flag> flags, std::string epilogue = "", size_t help_column = 24)
    : usage_(std::move(usage)), flags_(std::move(flags)), epilogue_(std::move(epilogue)), help_column_(help_column)
  {
  }

  /// Arguments that are not flags are kept (parse() returns them) instead of being usage errors.
  /// Anything starting with '-' but a negative number is a flag still.
  CommandLine& allowArguments()
  {
    allow_arguments_ = true;
    return *this;
  }

  std::string help() const
  {
    std::string text = usage_;
    for (const Flag& flag : flags_)
      if (!flag.help.empty())
        appendRow(flag.synopsis.empty() ? flag.name + (flag.value_name.empty() ? "" : " " + flag.value_name)
                                        : flag.synopsis,
                  flag.help, &text);
    appendRow("-h, --help", "this help", &text);
    return text + epilogue_;
  }

  /// Sets the flags of argv in their order; -h or --help prints help() and exits with status 0. An
  /// unknown flag, a missing or bad value throws UsageError. Returns the other arguments.
  std::vector<std::string> parse(int argc, char** argv) const
  {
    namespace po = boost::program_options;
    // Long flags only: a short-option style would read a negative number ("-0.5") as flag "-0".
    po::options_description description;
    description.add_options()("help", "")(kArguments, po::value<std::vector<std::string>>());
    for (const Flag& flag : flags_)
      description.add(boost::make_shared<po::option_description>(
          flag.name.substr(2).c_str(),
          flag.value_name.empty() ? static_cast<po::value_semantic*>(new po::untyped_value(true))
                                  : po::value<std::string>()));
    po::positional_options_description positional;
    positional.add(kArguments, -1);
    const int style = po::command_line_style::allow_long | po::command_line_style::long_allow_adjacent |
                      po::command_line_style::long_allow_next;
    po::parsed_options parsed(&description);
    try
    {
      parsed = po::command_line_parser(argc, argv).options(description).positional(positional).style(style).run();
    }
    catch (const po::unknown_option& error)
    {
      throw UsageError((allow_arguments_ ? "unknown option " : "unknown argument ") + error.get_option_name());
    }
    catch (const po::invalid_command_line_syntax& error)
    {
      if (error.kind() == po::invalid_command_line_syntax::extra_parameter)
        throw UsageError(error.get_option_name() + " takes no value");
      throw UsageError(error.get_option_name() + " needs a value");
    }
    catch (const po::error& error)
    {
      throw UsageError(error.what());
    }

    std::vector<std::string> arguments;
    for (const po::option& option : parsed.options)
    {
      const std::string& value = option.value.empty() ? std::string() : option.value.front();
      if (option.string_key == "help" || (option.string_key == kArguments && value == "-h"))
      {
        std::fputs(help().c_str(), stdout);
        std::exit(0);
      }
    }
    for (const po::option& option : parsed.options)
    {
      if (option.string_key != kArguments)
      {
        const Flag& flag = *find("--" + option.string_key);
        flag.set(flag.value_name.empty() ? nullptr : option.value.front().c_str());
        continue;
      }
      const std::string& arg = option.value.front();
      if (!allow_arguments_)
        throw UsageError("unknown argument " + arg);
      if (arg.size() > 1 && arg[0] == '-' && !std::isdigit(static_cast<unsigned char>(arg[1])))
        throw UsageError("unknown option " + arg);
      arguments.push_back(arg);
    }
    return arguments;
  }

private:
  static constexpr const char* kArguments = "arguments";

  const Flag* find(const std::string& name) const
  {
    for (const Flag& flag : flags_)
      if (flag.name == name) return &flag;
    return nullptr;
  }

  // "  SYNOPSIS  help", continuation lines of the help under its first; a synopsis too long for
  // the column gets a line of its own.
  void appendRow(const std::string& synopsis, const std::string& help, std::string* text) const
  {
    std::string line = "  " + synopsis;
    if (line.size() + 2 > help_column_)
    {
      *text += line + "\n";
      line.clear();
    }
    line.resize(help_column_, ' ');
    for (size_t start = 0;;)
    {
      const size_t end = help.find('\n', start);
      *text += line + help.substr(start, end == std::string::npos ? std::string::npos : end - start) + "\n";
      if (end == std::string::npos) break;
      start = end + 1;
      line.assign(help_column_, ' ');
    }
  }

  std::string usage_;
  std::vector<Flag> flags_;
  std::string epilogue_;
  size_t help_column_;
  bool allow_arguments_ = false;
};

/// For the tools that are ROS nodes, whose arguments are remappings otherwise: prints `usage` on
/// stdout when -h or --help is among the arguments, and says whether it did.
inline bool printHelpIfAsked(int argc, char** argv, const char* usage)
{
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "-h" || std::string(argv[i]) == "--help")
    {
      std::fputs(usage, stdout);
      return true;
    }
  return false;
}
}  // namespace kinect_mapping
