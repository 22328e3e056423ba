// The plots through their tools' command lines: evaluate_trajectory --plot and plot_soak write
// PNGs drawn by matplotlib (nodes/plot_*) with the numbers in the title, and plot_soak's bounds
// still decide its exit status. Also the tools' flag parsing (command_line.h) through
// evaluate_trajectory.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>

#include <gtest/gtest.h>

namespace fs = std::filesystem;

namespace
{
// The tools are built (or linked, for the Python ones) next to this test, in the package's devel
// lib directory.
std::string toolPath(const std::string& name)
{
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

std::string readFile(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct Outcome
{
  int code = -1;
  std::string output;  // stdout and stderr
};

Outcome run(const std::string& tool, const std::string& arguments, const fs::path& dir)
{
  const fs::path log = dir / (tool + ".log");
  const int status = std::system((toolPath(tool) + " " + arguments + " >" + log.string() + " 2>&1").c_str());
  Outcome result;
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.output = readFile(log);
  return result;
}

struct Png
{
  bool valid = false;
  unsigned width = 0, height = 0;
  std::string bytes;
};

// Width and height from the IHDR chunk, which a PNG starts with after its signature.
Png readPng(const fs::path& path)
{
  Png png;
  png.bytes = readFile(path);
  const std::string& b = png.bytes;
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0) return png;
  auto be32 = [&](size_t at) {
    return (unsigned(static_cast<unsigned char>(b[at])) << 24) | (unsigned(static_cast<unsigned char>(b[at + 1])) << 16) |
           (unsigned(static_cast<unsigned char>(b[at + 2])) << 8) | unsigned(static_cast<unsigned char>(b[at + 3]));
  };
  png.width = be32(16);
  png.height = be32(20);
  png.valid = true;
  return png;
}

class Plots : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = fs::temp_directory_path() / ("kinect_mapping_test_plots_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // An ellipse and the same path turned by 90 degrees about z, shifted and drifting: the
  // alignment takes the turn and the shift away, the drift stays as the error.
  void writeTrajectories()
  {
    std::ofstream gt(dir_ / "gt.txt"), est(dir_ / "est.txt");
    gt << "# timestamp tx ty tz qx qy qz qw\n";
    for (int i = 0; i < 200; ++i)
    {
      const double t = 1000.0 + 0.05 * i, a = 0.03 * i, drift = 0.002 * i;
      const double x = 2.0 * std::cos(a), y = 1.5 * std::sin(a), z = 0.1 * std::sin(3 * a);
      gt << std::fixed << t << " " << x << " " << y << " " << z << " 0 0 0 1\n";
      est << std::fixed << t + 0.001 << " " << 1.0 - y - drift << " " << x + 0.5 * drift << " " << z << " 0 0 0 1\n";
    }
  }

  // soak_monitor's columns; resident memory flat through the warm-up, then growing 3 MB/min.
  void writeSoakCsv(const fs::path& path)
  {
    std::ofstream csv(path);
    csv << "elapsed_s,rss_mb,map_mb,cpu_percent,latency_mean_ms,latency_p95_ms\n";
    for (int i = 0; i < 60; ++i)
    {
      const double t = 5.0 * i;
      csv << t << "," << 300.0 + (t > 120 ? 0.05 * (t - 120) : 0.0) << ",50," << 80 + 5 * std::sin(i) << ","
          << 30 + 0.001 * t << ",45\n";
    }
  }

  fs::path dir_;
};

TEST_F(Plots, EvaluateTrajectoryPlotsWithMatplotlib)
{
  writeTrajectories();
  const std::string files = (dir_ / "gt.txt").string() + " " + (dir_ / "est.txt").string();
  const fs::path plot = dir_ / "trajectory.png";
  const Outcome r = run("evaluate_trajectory", files + " --plot " + plot.string(), dir_);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("plot               " + plot.string()), std::string::npos) << r.output;
  const Png png = readPng(plot);
  ASSERT_TRUE(png.valid) << plot;
  EXPECT_GE(png.width, 600u);
  EXPECT_LE(png.width, 2000u);
  EXPECT_GE(png.height, 400u);
  EXPECT_LE(png.height, 2000u);
  EXPECT_GT(png.bytes.size(), 10000u) << "an empty figure";
  EXPECT_NE(png.bytes.find("Matplotlib"), std::string::npos) << "not drawn by matplotlib";
  EXPECT_NE(png.bytes.find("ATE RMSE"), std::string::npos) << "the title names the ATE";

  // Each plane, with --json: the JSON line alone on stdout.
  for (const char* axes : {"xy", "xz", "yz"})
  {
    const fs::path plane = dir_ / (std::string(axes) + ".png");
    const Outcome j = run("evaluate_trajectory", files + " --json --plot-axes " + axes + " --plot " + plane.string(), dir_);
    EXPECT_EQ(j.code, 0) << axes << ": " << j.output;
    EXPECT_EQ(j.output.find("plot "), std::string::npos) << j.output;
    EXPECT_TRUE(readPng(plane).valid) << axes;
  }
  EXPECT_EQ(run("evaluate_trajectory", files + " --plot-axes zz --plot " + plot.string(), dir_).code, 2);
  // A plot that cannot be written is bad input.
  const Outcome unwritable = run("evaluate_trajectory", files + " --plot " + (dir_ / "no" / "such" / "p.png").string(), dir_);
  EXPECT_EQ(unwritable.code, 1) << unwritable.output;
  EXPECT_NE(unwritable.output.find("evaluate_trajectory: the plot was not written"), std::string::npos)
      << unwritable.output;
}

// The tools' flags are read by boost::program_options (src/tools/command_line.h): "--flag=value"
// as well as "--flag value", and the usage errors of the tools' own table.
TEST_F(Plots, ToolFlagsThroughProgramOptions)
{
  writeTrajectories();
  const std::string files = (dir_ / "gt.txt").string() + " " + (dir_ / "est.txt").string();
  const Outcome adjacent = run("evaluate_trajectory", files + " --json --delta=0.5 --max-difference 0.01", dir_);
  ASSERT_EQ(adjacent.code, 0) << adjacent.output;
  EXPECT_NE(adjacent.output.find("\"delta_s\":0.5,"), std::string::npos) << adjacent.output;
  EXPECT_NE(adjacent.output.find("\"max_difference_s\":0.01,"), std::string::npos) << adjacent.output;
  // A negative number is a value, not a flag.
  EXPECT_EQ(run("evaluate_trajectory", files + " --offset -0.001", dir_).code, 0);

  const std::pair<const char*, const char*> errors[] = {
      {" --json=1", "evaluate_trajectory: --json takes no value (see --help)"},
      {" --delta", "evaluate_trajectory: --delta needs a value (see --help)"},
      {" --delta soon", "evaluate_trajectory: --delta expects a number, got 'soon' (see --help)"},
      {" --delt 1", "evaluate_trajectory: unknown option --delt (see --help)"},
      {" -x", "evaluate_trajectory: unknown option -x (see --help)"},
      {" extra.txt", "evaluate_trajectory: expected GROUNDTRUTH.txt and ESTIMATE.txt, got 3 file argument(s)"}};
  for (const auto& [arguments, message] : errors)
  {
    const Outcome r = run("evaluate_trajectory", files + arguments, dir_);
    EXPECT_EQ(r.code, 2) << arguments << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << arguments << ": " << r.output;
  }
  const Outcome help = run("evaluate_trajectory", files + " --help", dir_);
  EXPECT_EQ(help.code, 0);
  EXPECT_EQ(help.output.rfind("Usage: evaluate_trajectory GROUNDTRUTH.txt ESTIMATE.txt [options]\n", 0), 0u) << help.output;
  EXPECT_NE(help.output.find("\n  --max-difference S  largest stamp difference of a match (default 0.02 s)\n"),
            std::string::npos)
      << help.output;
  EXPECT_NE(help.output.find("\n  -h, --help          this help\n"), std::string::npos) << help.output;
}

TEST_F(Plots, PlotSoakWritesThePlotAndChecksTheBounds)
{
  const fs::path csv = dir_ / "soak.csv";
  writeSoakCsv(csv);
  const Outcome plain = run("plot_soak", csv.string() + " --warmup 120", dir_);
  ASSERT_EQ(plain.code, 0) << plain.output;
  EXPECT_NE(plain.output.find("resident memory +3.000 MB/min"), std::string::npos) << plain.output;
  const Png png = readPng(dir_ / "soak.png");  // the default output: the input with .png
  ASSERT_TRUE(png.valid);
  EXPECT_GE(png.width, 600u);
  EXPECT_LE(png.width, 2000u);
  EXPECT_GE(png.height, 600u);
  EXPECT_LE(png.height, 2000u);
  EXPECT_GT(png.bytes.size(), 10000u);
  EXPECT_NE(png.bytes.find("Matplotlib"), std::string::npos) << "not drawn by matplotlib";
  EXPECT_NE(png.bytes.find("MB/min"), std::string::npos) << "the title gives the slopes";

  const fs::path out = dir_ / "bounded.png";
  const Outcome over = run("plot_soak", csv.string() + " --output " + out.string() + " --max-rss-slope 1", dir_);
  EXPECT_EQ(over.code, 1) << over.output;
  EXPECT_NE(over.output.find("plot_soak: FAIL: resident memory grows 3.000 MB/min (bound 1.000)"), std::string::npos)
      << over.output;
  EXPECT_TRUE(readPng(out).valid) << "the plot is written when a bound fails too";
  const Outcome latency = run("plot_soak", csv.string() + " --output " + out.string() + " --max-latency-slope 0.01", dir_);
  EXPECT_EQ(latency.code, 1) << latency.output;
  EXPECT_NE(latency.output.find("FAIL: mean latency grows"), std::string::npos) << latency.output;
  EXPECT_EQ(run("plot_soak", csv.string() + " --output " + out.string() + " --max-rss-slope 5 --max-latency-slope 1",
                dir_).code,
            0);

  EXPECT_EQ(run("plot_soak", "", dir_).code, 2);
  EXPECT_EQ(run("plot_soak", csv.string() + " --warmup soon", dir_).code, 2);
  EXPECT_EQ(run("plot_soak", csv.string() + " --bogus", dir_).code, 2);
  const Outcome help = run("plot_soak", "--help", dir_);
  EXPECT_EQ(help.code, 0);
  EXPECT_EQ(help.output.rfind("Usage: plot_soak INPUT.csv", 0), 0u) << help.output;
  const Outcome missing = run("plot_soak", (dir_ / "missing.csv").string(), dir_);
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.output.find("plot_soak: cannot read"), std::string::npos) << missing.output;
  std::ofstream(dir_ / "short.csv") << "elapsed_s,rss_mb\n0,1\n";
  const Outcome columns = run("plot_soak", (dir_ / "short.csv").string(), dir_);
  EXPECT_EQ(columns.code, 1);
  EXPECT_NE(columns.output.find("has no column cpu_percent"), std::string::npos) << columns.output;
}
}  // namespace

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
