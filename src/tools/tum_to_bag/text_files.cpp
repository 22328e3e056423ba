#include "text_files.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <sys/stat.h>

namespace kinect_mapping
{
namespace tum_to_bag
{
bool parseDouble(const std::string& text, double* value)
{
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && *end == '\0' && std::isfinite(*value);
}

[[noreturn]] void failAt(const std::string& path, size_t line, const std::string& what)
{
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

std::string stripComment(std::string line)
{
  const size_t comment = line.find('#');
  if (comment != std::string::npos)
    line.erase(comment);
  return line;
}

std::vector<double> readNumbers(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot open for reading: " + std::strerror(errno));
  std::vector<double> numbers;
  std::string word;
  while (in >> word)
  {
    char* end = nullptr;
    const double value = std::strtod(word.c_str(), &end);
    if (*end != '\0')
      throw std::runtime_error(path + ": '" + word + "' is not a number");
    numbers.push_back(value);
  }
  return numbers;
}

bool fileExists(const std::string& path)
{
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
