#pragma once
// Reading the datasets' text files: numbers, comments, errors that name the file and line.
#include <cstddef>
#include <string>
#include <vector>

namespace kinect_mapping
{
namespace tum_to_bag
{
/// `text` as a finite number; false when it is not one.
bool parseDouble(const std::string& text, double* value);

/// Throws "path:line: what".
[[noreturn]] void failAt(const std::string& path, size_t line, const std::string& what);

/// `line` without its '#' comment.
std::string stripComment(std::string line);

// All numbers of a whitespace-separated text file (7-Scenes' pose and intrinsics files); a word
// that is not a number is an error naming the file.
std::vector<double> readNumbers(const std::string& path);

/// Whether `path` exists.
bool fileExists(const std::string& path);
}  // namespace tum_to_bag
}  // namespace kinect_mapping
