#include "dataset.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "text_files.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
std::vector<ListEntry> readFileList(const std::string& dataset, const std::string& name)
{
  const std::string list_path = dataset + "/" + name;
  std::ifstream in(list_path);
  if (!in)
    throw std::runtime_error(list_path + ": cannot open for reading: " + std::strerror(errno));
  std::vector<ListEntry> entries;
  std::string line;
  size_t line_number = 0;
  while (std::getline(in, line))
  {
    ++line_number;
    std::istringstream tokens(stripComment(line));
    std::string stamp_text, file_name, extra;
    if (!(tokens >> stamp_text))
      continue;
    if (!(tokens >> file_name))
      failAt(list_path, line_number, "expected 'timestamp filename'");
    if (tokens >> extra)
      failAt(list_path, line_number, "unexpected '" + extra + "' after the file name");
    ListEntry entry;
    if (!parseDouble(stamp_text, &entry.timestamp))
      failAt(list_path, line_number, "timestamp is not a number: '" + stamp_text + "'");
    if (!entries.empty() && entry.timestamp <= entries.back().timestamp)
      failAt(list_path, line_number,
             "timestamps out of order: " + stamp_text + " does not follow line " + std::to_string(entries.back().line));
    entry.path = file_name[0] == '/' ? file_name : dataset + "/" + file_name;
    entry.list_file = list_path;
    entry.line = line_number;
    entries.push_back(entry);
  }
  if (entries.empty())
    throw std::runtime_error(list_path + ": no entries");
  return entries;
}

// The line number of each pose that readTumTrajectory returns: it skips the lines that hold
// nothing but blanks, commas and a '#' comment, and reads every other line as one pose.
std::vector<size_t> poseLineNumbers(const std::string& path)
{
  std::ifstream in(path);
  std::vector<size_t> lines;
  std::string line;
  for (size_t line_number = 1; std::getline(in, line); ++line_number)
    if (stripComment(line).find_first_not_of(" \t\r,") != std::string::npos)
      lines.push_back(line_number);
  return lines;
}
}  // namespace

Dataset readTumDataset(const Options& options)
{
  const std::vector<ListEntry> rgb_list = readFileList(options.dataset, "rgb.txt");
  const std::vector<ListEntry> depth_list = readFileList(options.dataset, "depth.txt");
  std::vector<double> rgb_stamps, depth_stamps;
  for (const ListEntry& entry : rgb_list)
    rgb_stamps.push_back(entry.timestamp);
  for (const ListEntry& entry : depth_list)
    depth_stamps.push_back(entry.timestamp);
  std::vector<Match> pairs = associateTimestamps(depth_stamps, rgb_stamps, options.max_difference);
  if (pairs.empty())
    throw std::runtime_error(options.dataset + ": no depth image has a color image within " +
                             std::to_string(options.max_difference) + " s");
  if (options.max_frames > 0 && pairs.size() > static_cast<size_t>(options.max_frames))
    pairs.resize(static_cast<size_t>(options.max_frames));

  Dataset dataset;
  dataset.depth_entries = depth_list.size();
  dataset.color_entries = rgb_list.size();
  dataset.depth_source = depth_list.front().list_file;
  for (const Match& pair : pairs)
    dataset.frames.push_back({depth_list[pair.first], rgb_list[pair.second]});
  if (options.no_groundtruth)
    return dataset;
  const std::string path = options.groundtruth.empty() ? options.dataset + "/groundtruth.txt" : options.groundtruth;
  if (options.groundtruth.empty() && !fileExists(path))
    return dataset;
  dataset.groundtruth = readTumTrajectory(path);
  const std::vector<size_t> lines = poseLineNumbers(path);
  auto lineOf = [&](size_t k) { return k < lines.size() ? lines[k] : 0; };
  for (size_t k = 1; k < dataset.groundtruth.size(); ++k)
    if (dataset.groundtruth[k].timestamp <= dataset.groundtruth[k - 1].timestamp)
      failAt(path, lineOf(k),
             "timestamps out of order: " + std::to_string(dataset.groundtruth[k].timestamp) + " does not follow line " +
                 std::to_string(lineOf(k - 1)));
  return dataset;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
