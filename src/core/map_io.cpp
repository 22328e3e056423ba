#include <kinect_mapping/map_io.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>

#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

namespace kinect_mapping
{
namespace
{
std::string lowercase(std::string text)
{
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text;
}

// Runs `write` on a temporary path beside `path` and renames the result over `path`. `write`
// throws std::runtime_error with the reason when it fails.
SaveResult writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write)
{
  SaveResult result;
  if (path.empty())
  {
    result.message = "no path given";
    return result;
  }
  const std::string temporary = path + ".tmp";
  {
    // Opening it first gives the reason (errno) that PCL's writers do not report.
    std::ofstream probe(temporary, std::ios::binary | std::ios::trunc);
    if (!probe)
    {
      result.message = "cannot write " + temporary + ": " + std::strerror(errno);
      return result;
    }
  }
  try
  {
    write(temporary);
    if (std::rename(temporary.c_str(), path.c_str()) != 0)
      throw std::runtime_error("cannot rename " + temporary + " to " + path + ": " + std::strerror(errno));
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    result.message = error.what();
    return result;
  }
  result.success = true;
  return result;
}

void writeText(const std::string& path, const std::string& text)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

// PCL refuses to write an empty cloud; a header with zero points is still a valid file that
// PCL and other readers load.
std::string emptyPlyHeader()
{
  return "ply\nformat binary_little_endian 1.0\ncomment kinect_mapping: an empty map\nelement vertex 0\n"
         "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nproperty uchar alpha\nend_header\n";
}
}  // namespace

bool parseMapFileFormat(const std::string& name, MapFileFormat* format)
{
  const std::string lower = lowercase(name);
  if (lower == "pcd")
    *format = MapFileFormat::Pcd;
  else if (lower == "ply")
    *format = MapFileFormat::Ply;
  else
    return false;
  return true;
}

bool mapFileFormatFromPath(const std::string& path, MapFileFormat* format)
{
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return false;
  return parseMapFileFormat(path.substr(dot + 1), format);
}

std::string toString(MapFileFormat format) { return format == MapFileFormat::Pcd ? "pcd" : "ply"; }

SaveResult saveCloudAtomically(const Cloud& cloud, const std::string& path, MapFileFormat format)
{
  SaveResult result = writeAtomically(path, [&](const std::string& temporary) {
    if (cloud.empty())
    {
      if (format == MapFileFormat::Pcd)
        writeText(temporary, pcl::PCDWriter::generateHeader<Point>(cloud, 0) + "DATA binary\n");
      else
        writeText(temporary, emptyPlyHeader());
      return;
    }
    // The writers' own checks (width x height against the point count) fail on a cloud built by
    // push_back with a stale width; write an unorganized view.
    Cloud flat;
    const Cloud* out = &cloud;
    if (cloud.width * cloud.height != cloud.size())
    {
      flat.points = cloud.points;
      flat.width = static_cast<uint32_t>(cloud.size());
      flat.height = 1;
      flat.is_dense = cloud.is_dense;
      out = &flat;
    }
    const int status = format == MapFileFormat::Pcd ? pcl::io::savePCDFileBinary(temporary, *out)
                                                    : pcl::io::savePLYFileBinary(temporary, *out);
    if (status != 0) throw std::runtime_error("cannot write " + temporary + " (PCL's " + toString(format) + " writer failed)");
  });
  if (result.success)
  {
    result.count = cloud.size();
    result.message = "wrote " + std::to_string(cloud.size()) + " points to " + path;
  }
  return result;
}

SaveResult saveTrajectoryAtomically(const Trajectory& trajectory, const std::string& path)
{
  SaveResult result =
      writeAtomically(path, [&](const std::string& temporary) { writeTumTrajectory(temporary, trajectory); });
  if (result.success)
  {
    result.count = trajectory.size();
    result.message = "wrote " + std::to_string(trajectory.size()) + " poses to " + path;
  }
  return result;
}
SaveResult saveTrajectorySegments(const std::vector<Trajectory>& segments, const std::string& dir)
{
  namespace fs = std::filesystem;
  SaveResult result;
  std::error_code error;
  if (fs::is_directory(dir, error))
    for (const fs::directory_entry& entry : fs::directory_iterator(dir, error))
    {
      const std::string name = entry.path().filename().string();
      if (name.size() == 6 && std::isdigit(static_cast<unsigned char>(name[0])) &&
          std::isdigit(static_cast<unsigned char>(name[1])) && name.substr(2) == ".txt")
        fs::remove(entry.path(), error);
    }
  if (segments.empty())
  {
    if (fs::is_directory(dir, error) && fs::is_empty(dir, error)) fs::remove(dir, error);
    result.success = true;
    result.message = "no other trajectory segment";
    return result;
  }
  fs::create_directories(dir, error);
  if (!fs::is_directory(dir))
  {
    result.message = "cannot create " + dir + (error ? ": " + error.message() : "");
    return result;
  }
  for (size_t i = 0; i < segments.size(); ++i)
  {
    char name[32];
    std::snprintf(name, sizeof(name), "/%02zu.txt", i + 1);
    SaveResult saved = saveTrajectoryAtomically(segments[i], dir + name);
    if (!saved.success) return saved;
  }
  result.success = true;
  result.count = segments.size();
  result.message = "wrote " + std::to_string(segments.size()) + " other trajectory segment" +
                   (segments.size() == 1 ? "" : "s") + " to " + dir;
  return result;
}

bool loadCloud(const std::string& path, Cloud* cloud, std::string* error)
{
  cloud->clear();
  const auto fail = [&](const std::string& why) {
    cloud->clear();
    if (error) *error = why;
    return false;
  };
  MapFileFormat format;
  if (!mapFileFormatFromPath(path, &format)) return fail("cannot tell the format of '" + path + "': name it .pcd or .ply");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) return fail("cannot read " + path + ": " + std::strerror(errno));
    if (probe.peek() == std::ifstream::traits_type::eof()) return fail(path + " is empty");
  }
  // PCL's readers print their own reasons on the console and return nonzero; a binary file
  // shorter than its header says is among the failures. Read untyped first: PCL's conversion of
  // zero points indexes an empty buffer (undefined behaviour, UBSan reports it), and an empty map
  // (saveCloudAtomically writes one) has none to convert.
  pcl::PCLPointCloud2 blob;
  const int status = format == MapFileFormat::Pcd ? pcl::io::loadPCDFile(path, blob) : pcl::io::loadPLYFile(path, blob);
  if (status < 0) return fail("cannot read " + path + " as " + toString(format) + " (PCL's reader failed)");
  if (static_cast<size_t>(blob.width) * blob.height > 0) pcl::fromPCLPointCloud2(blob, *cloud);
  return true;
}
}  // namespace kinect_mapping
