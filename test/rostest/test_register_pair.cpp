// register_pair through its command line, as benchmark scripts call it: one JSON line on stdout
// with the documented keys, the Stanford bunny pair registered near its ground truth by icp, fbr
// and fbr_icp, every PCD flavour of the data accepted, and bad input refused with a non-zero exit.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace fs = std::filesystem;

namespace
{
std::string dataPath(const std::string& relative)
{
  const char* override_dir = std::getenv("KINECT_MAPPING_DATA");
  return std::string(override_dir ? override_dir : KINECT_MAPPING_DATA_DIR) + "/" + relative;
}

// The tools are built next to this test, in the package's devel lib directory.
std::string toolPath(const std::string& name)
{
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

std::string readFile(const fs::path& path)
{
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct ToolRun
{
  int code = -1;
  std::string out;
  std::string err;
};

// The parsed JSON line: the matrix, and the other keys as their raw text.
struct Reply
{
  bool parsed = false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  int matrix_entries = 0;
  std::map<std::string, std::string> values;
  std::vector<std::string> keys;  // in order

  double number(const std::string& key) const
  {
    const auto found = values.find(key);
    return found == values.end() ? std::nan("") : std::atof(found->second.c_str());
  }
  std::string text(const std::string& key) const
  {
    const auto found = values.find(key);
    return found == values.end() ? std::string() : found->second;
  }
  bool flag(const std::string& key) const
  {
    const auto found = values.find(key);
    return found != values.end() && found->second == "true";
  }
};

Reply parse(const std::string& line)
{
  Reply reply;
  std::smatch match;
  if (!std::regex_search(line, match, std::regex("^\\{\"T_target_source\": \\[([^\\]]*)\\]"))) return reply;
  std::istringstream numbers(std::regex_replace(match[1].str(), std::regex(","), " "));
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  double value;
  while (numbers >> value)
  {
    if (reply.matrix_entries < 16) M(reply.matrix_entries / 4, reply.matrix_entries % 4) = value;
    ++reply.matrix_entries;
  }
  reply.T.matrix() = M;
  reply.keys.push_back("T_target_source");
  const std::regex pair("\"([a-z_]+)\": (\"(?:[^\"\\\\]|\\\\.)*\"|[-+0-9.eE]+|true|false|null)");
  const std::string rest = match.suffix();
  for (auto it = std::sregex_iterator(rest.begin(), rest.end(), pair); it != std::sregex_iterator(); ++it)
  {
    reply.keys.push_back((*it)[1]);
    reply.values[(*it)[1]] = (*it)[2];
  }
  reply.parsed = line.back() == '}';
  return reply;
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b)
{
  return Eigen::AngleAxisd((a.linear().transpose() * b.linear()).eval()).angle() * 180.0 / M_PI;
}

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b)
{
  return (a.translation() - b.translation()).norm();
}

std::string rowMajor(const Eigen::Isometry3d& T)
{
  std::ostringstream text;
  text.precision(10);
  for (int i = 0; i < 16; ++i) text << (i ? " " : "") << T.matrix()(i / 4, i % 4);
  return text.str();
}

Eigen::Isometry3d bunnyTruth()
{
  std::ifstream in(dataPath("pcl/objects/GT_bun0_to_bun4.txt"));
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  std::string line;
  int row = 0;
  while (row < 4 && std::getline(in, line))
  {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream numbers(line);
    for (int c = 0; c < 4; ++c) numbers >> M(row, c);
    ++row;
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (row == 4) T.matrix() = M;
  return T;
}

class RegisterPairTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    char pattern[] = "/tmp/test_register_pair.XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
    ASSERT_TRUE(fs::exists(toolPath("register_pair")))
        << toolPath("register_pair") << " is missing: build it first (make register_pair)";
  }

  void TearDown() override
  {
    if (HasFailure())
      std::printf("outputs kept in %s\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }

  ToolRun run(const std::string& arguments)
  {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    const std::string command =
        toolPath("register_pair") + " " + arguments + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(command.c_str());
    ToolRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = readFile(out);
    r.err = readFile(err);
    std::printf("$ %s\n%s%s(exit status %d)\n", command.c_str(), r.out.c_str(), r.err.c_str(), r.code);
    return r;
  }

  // Runs a registration that must succeed and checks the form of its one line of output.
  Reply registration(const std::string& arguments)
  {
    const ToolRun r = run(arguments);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_FALSE(r.out.empty());
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "exactly one line on stdout:\n" << r.out;
    const std::string line = r.out.substr(0, r.out.find('\n'));
    const Reply reply = parse(line);
    EXPECT_TRUE(reply.parsed) << line;
    EXPECT_EQ(reply.matrix_entries, 16) << line;
    const std::vector<std::string> documented = {"T_target_source", "converged", "time_ms", "preprocess_ms",
                                                 "inliers",         "fitness",   "degenerate"};
    EXPECT_GE(reply.keys.size(), documented.size()) << line;
    for (size_t i = 0; i < documented.size() && i < reply.keys.size(); ++i)
      EXPECT_EQ(reply.keys[i], documented[i]) << "the documented keys come first, in order: " << line;
    for (const char* key : {"converged", "degenerate"})
      EXPECT_TRUE(reply.values.count(key) && (reply.values.at(key) == "true" || reply.values.at(key) == "false"))
          << key << " must be true or false: " << line;
    for (const char* key : {"time_ms", "preprocess_ms", "inliers", "fitness"})
    {
      EXPECT_TRUE(std::isfinite(reply.number(key))) << key << ": " << line;
      EXPECT_GE(reply.number(key), 0.0) << key;
    }
    EXPECT_TRUE(reply.T.matrix().allFinite());
    EXPECT_TRUE(reply.T.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)));
    EXPECT_LT((reply.T.linear().transpose() * reply.T.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-6);
    return reply;
  }

  fs::path writeText(const std::string& name, const std::string& text)
  {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  fs::path dir_;
};

// The bunny scans are sparse (~7 mm between points, ~400 points): with the defaults (1 cm voxel,
// the Kinect's plane refit of the target) FBR finds too few inliers and ICP settles about
// 4 degrees off. A 5 mm voxel keeps every point, ICP keeps the target's own normals, and the
// feature radii are the bunny's size (the derived ones suit a room: 15 voxels would be 7.5 cm).
const char* const kBunnyConfig =
    "features:\n"
    "  keypoint_radius: 0.005\n"
    "  descriptor_radius: 0.025\n"
    "odometry:\n"
    "  icp:\n"
    "    target_plane_radius: 0.0\n";

TEST_F(RegisterPairTest, BunnyWithEveryMethod)
{
  const Eigen::Isometry3d truth = bunnyTruth();
  ASSERT_FALSE(truth.isApprox(Eigen::Isometry3d::Identity()));
  const std::string pair = "--source " + dataPath("pcl/objects/bun0.pcd") + " --target " +
                           dataPath("pcl/objects/bun4.pcd") + " --voxel 0.005 --config " +
                           writeText("bunny.yaml", kBunnyConfig).string();

  // ICP from the ground truth perturbed by 5 degrees and 1.7 cm.
  Eigen::Isometry3d perturbation = Eigen::Isometry3d::Identity();
  perturbation.linear() = Eigen::AngleAxisd(5.0 * M_PI / 180.0, Eigen::Vector3d(1, 1, 0).normalized()).matrix();
  perturbation.translation() = Eigen::Vector3d(0.01, -0.01, 0.01);
  const Eigen::Isometry3d init = perturbation * truth;
  for (const std::string method : {"icp", "fbr", "fbr_icp"})
  {
    SCOPED_TRACE(method);
    const Reply reply =
        registration(pair + " --method " + method + (method == "icp" ? " --init \"" + rowMajor(init) + "\"" : ""));
    EXPECT_TRUE(reply.flag("converged")) << reply.text("reason");
    EXPECT_FALSE(reply.flag("degenerate"));
    EXPECT_GT(reply.number("inliers"), method == "fbr" ? 10 : 100);
    EXPECT_NE(reply.text("method"), "") << "extra keys follow the documented ones";
    const double rotation = rotationErrorDeg(reply.T, truth), translation = translationError(reply.T, truth);
    std::printf("[bunny %s] error %.2f deg %.2f cm, %s ms registration, %s ms preprocessing\n", method.c_str(),
                rotation, translation * 100, reply.text("time_ms").c_str(),
                reply.text("preprocess_ms").c_str());
    EXPECT_LT(rotation, 3.0);
    EXPECT_LT(translation, 0.02);
  }
}

TEST_F(RegisterPairTest, ReadsOrganizedAndUnorganizedXyzXyzrgbXyzrgbaClouds)
{
  // Organized XYZRGBA Kinect frames 0.25 s apart: the motion is about 1 degree and 1 cm.
  const std::string grabber = dataPath("pcl/grabber_sequences/pcd/frame_20121214T142255");
  const Reply frames = registration("--source " + dataPath("pcl/grabber_sequences/pcd/frame_20121214T142256.068683.pcd") +
                                    " --target " + grabber + ".814212.pcd");
  EXPECT_TRUE(frames.flag("converged")) << frames.text("reason");
  EXPECT_LT(rotationErrorDeg(frames.T, Eigen::Isometry3d::Identity()), 3.0);
  EXPECT_LT(translationError(frames.T, Eigen::Isometry3d::Identity()), 0.05);

  // An unorganized XYZ crop against its organized XYZRGBA scene: the answer is the identity.
  Eigen::Isometry3d shifted = Eigen::Isometry3d::Identity();
  shifted.translation() = Eigen::Vector3d(0.01, -0.005, 0.0);
  const Reply milk = registration("--source " + dataPath("pcl/objects/milk.pcd") + " --target " +
                                  dataPath("pcl/objects/milk_cartoon_all_small_clorox.pcd") +
                                  " --voxel 0.005 --init \"" + rowMajor(shifted) + "\" --config " +
                                  writeText("milk.yaml", kBunnyConfig).string());
  EXPECT_TRUE(milk.flag("converged")) << milk.text("reason");
  EXPECT_LT(rotationErrorDeg(milk.T, Eigen::Isometry3d::Identity()), 0.5);
  EXPECT_LT(translationError(milk.T, Eigen::Isometry3d::Identity()), 0.005);

  // An organized XYZRGB frame against itself.
  const std::string office = dataPath("pcl/objects/office1.pcd");
  const Reply self = registration("--source " + office + " --target " + office + " --voxel 0.02");
  EXPECT_LT(translationError(self.T, Eigen::Isometry3d::Identity()), 0.01);
}

TEST_F(RegisterPairTest, BadInputFailsWithAMessageAndNoOutput)
{
  const std::string bunny = dataPath("pcl/objects/bun0.pcd");
  const fs::path empty = writeText("empty.pcd", "");
  const fs::path garbage = writeText("garbage.pcd", "this is not a point cloud\n");
  const fs::path no_points = writeText("no_points.pcd",
                                       "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                       "WIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
  const fs::path nans = writeText("nans.pcd",
                                  "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                  "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\nnan nan nan\n"
                                  "nan nan nan\n");
  const std::string cases[] = {(dir_ / "missing.pcd").string(), empty.string(), garbage.string(),
                               no_points.string(), nans.string(), dir_.string()};
  for (const std::string& bad : cases)
  {
    SCOPED_TRACE(bad);
    for (const std::string& arguments : {"--source " + bad + " --target " + bunny,
                                         "--source " + bunny + " --target " + bad})
    {
      const ToolRun r = run(arguments);
      EXPECT_EQ(r.code, 1);
      EXPECT_TRUE(r.out.empty()) << "nothing on stdout for a script to mistake for a result";
      EXPECT_NE(r.err.find(bad), std::string::npos) << "the message names the file: " << r.err;
    }
  }

  const std::string pair = "--source " + bunny + " --target " + bunny;
  for (const std::string& arguments :
       {pair + " --init \"1 0 0\"", pair + " --init \"2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"",
        pair + " --init \"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 7\"", pair + " --init \"1 0 0 x 0 1 0 0 0 0 1 0 0 0 0 1\"",
        pair + " --method ndt", pair + " --voxel 0", "--source " + bunny, pair + " --frobnicate"})
  {
    const ToolRun r = run(arguments);
    EXPECT_EQ(r.code, 2) << arguments;
    EXPECT_TRUE(r.out.empty());
    EXPECT_FALSE(r.err.empty());
  }
  const ToolRun config = run(pair + " --config " + (dir_ / "missing.yaml").string());
  EXPECT_EQ(config.code, 1);
  const ToolRun invalid = run(pair + " --config " +
                          writeText("bad.yaml", "odometry:\n  icp:\n    max_iterations: -3\n").string());
  EXPECT_EQ(invalid.code, 1);
  EXPECT_NE(invalid.err.find("max_iterations"), std::string::npos) << invalid.err;
  // The odometry section's former name is still read, and said to be the former one.
  const ToolRun former = run(pair + " --config " +
                         writeText("former.yaml", "registration:\n  icp:\n    max_iterations: -3\n").string());
  EXPECT_EQ(former.code, 1);
  EXPECT_NE(former.err.find("max_iterations"), std::string::npos) << former.err;
  EXPECT_NE(former.err.find("now called odometry"), std::string::npos) << former.err;
}
}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
