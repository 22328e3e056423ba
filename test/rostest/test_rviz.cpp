// The mapping view: rviz as replay.launch rviz:=true starts it (its command line from roslaunch
// --args, so the launch files and rviz/mapping.rviz are what is tested), on simulation.launch's
// chain, under an Xvfb of the test's own. rviz must stay up without errors, subscribe to what the
// config shows and draw the map; the screenshot and rviz's output are kept beside the test's
// result XML (printed at the end), or in $ROS_HOME when rostest gives no result file.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <ros/master.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/PointCloud2.h>

#include <kinect_mapping/image_io.h>

namespace
{
// The directory of gtest's XML result (rostest passes --gtest_output=xml:DIR/NAME.xml).
std::string outputDirectory()
{
  const std::string output = ::testing::GTEST_FLAG(output);
  if (output.compare(0, 4, "xml:") == 0)
  {
    const std::string path = output.substr(4);
    const size_t slash = path.rfind('/');
    if (slash != std::string::npos) return path.substr(0, slash);
  }
  const char* ros_home = std::getenv("ROS_HOME");
  const char* home = std::getenv("HOME");
  return ros_home ? ros_home : std::string(home ? home : "/tmp") + "/.ros";
}

std::string which(const std::string& program)
{
  if (program.find('/') != std::string::npos) return program;
  std::istringstream path(std::getenv("PATH") ? std::getenv("PATH") : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(path, dir, ':'))
    if (::access((dir + "/" + program).c_str(), X_OK) == 0) return dir + "/" + program;
  return "";
}

std::vector<std::string> splitWords(const std::string& text)
{
  std::istringstream in(text);
  std::vector<std::string> words;
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

// The standard output of a shell command, or "" when it fails.
std::string commandOutput(const std::string& command)
{
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return "";
  std::string output;
  char buffer[512];
  while (size_t n = std::fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  return ::pclose(pipe) == 0 ? output : "";
}

// A child process with its output in a file, interrupted (then killed) when it goes out of scope.
class Child
{
public:
  /// Starts argv[0] (a path) with `extra_env` added to this process's environment; `keep_fd` is
  /// passed on as file descriptor 3.
  Child(const std::vector<std::string>& argv, const std::string& log_path,
        const std::vector<std::string>& extra_env = {}, int keep_fd = -1)
  {
    std::vector<char*> args, env;
    for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    for (const std::string& variable : extra_env) env.push_back(const_cast<char*>(variable.c_str()));
    for (char** e = environ; *e; ++e)
    {
      bool replaced = false;
      for (const std::string& extra : extra_env)
        replaced |= std::string(*e).compare(0, extra.find('=') + 1, extra.substr(0, extra.find('=') + 1)) == 0;
      if (!replaced) env.push_back(*e);
    }
    env.push_back(nullptr);
    const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = ::fork();
    if (pid_ == 0)
    {
      // Only async-signal-safe calls until exec.
      ::setpgid(0, 0);
      if (log >= 0) ::dup2(log, 1), ::dup2(log, 2);
      if (keep_fd == 3)
        ::fcntl(3, F_SETFD, 0);
      else if (keep_fd >= 0)
        ::dup2(keep_fd, 3);
      ::execve(args[0], args.data(), env.data());
      ::_exit(127);
    }
    if (log >= 0) ::close(log);
  }

  ~Child() { stop(); }

  bool running()
  {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == 0) return true;
    exit_status_ = status;
    pid_ = -1;
    return false;
  }

  int exitStatus() const { return exit_status_; }

  /// SIGINT, as Ctrl-C in roslaunch; SIGKILL to its process group after `patience`.
  void stop(double patience = 5.0)
  {
    if (!running()) return;
    ::kill(pid_, SIGINT);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(patience);
    while (running() && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    if (!running()) return;
    ::kill(-pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

private:
  pid_t pid_ = -1;
  int exit_status_ = -1;
};

// The topics each node subscribes to, from the master.
std::set<std::string> subscriptionsOf(const std::string& node)
{
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  std::set<std::string> topics;
  if (!ros::master::execute("getSystemState", args, result, payload, true)) return topics;
  XmlRpc::XmlRpcValue& subscribers = payload[1];
  for (int i = 0; i < subscribers.size(); ++i)
    for (int j = 0; j < subscribers[i][1].size(); ++j)
      if (static_cast<std::string>(subscribers[i][1][j]) == node) topics.insert(static_cast<std::string>(subscribers[i][0]));
  return topics;
}

bool isErrorLine(const std::string& line)
{
  return line.find("[ERROR]") != std::string::npos || line.find("[ FATAL]") != std::string::npos;
}
}  // namespace

TEST(Rviz, MappingViewRunsWithoutErrorsAndDrawsTheMap)
{
  ros::NodeHandle nh, pnh("~");
  std::string replay_launch;
  ASSERT_TRUE(pnh.getParam("replay_launch", replay_launch)) << "~replay_launch (path of replay.launch) is not set";
  const double seconds = pnh.param("seconds", 6.0);
  const std::string out_dir = outputDirectory();
  ::mkdir(out_dir.c_str(), 0755);
  const std::string screenshot = out_dir + "/test_rviz_screenshot.png";
  const std::string rviz_log = out_dir + "/test_rviz_output.log";
  std::remove(screenshot.c_str());

  // rviz's command line as replay.launch rviz:=true would run it.
  const std::string rviz_command =
      commandOutput("roslaunch --args /rviz '" + replay_launch + "' bag:=unused.bag rviz:=true 2>/dev/null");
  std::vector<std::string> rviz_argv = splitWords(rviz_command);
  ASSERT_FALSE(rviz_argv.empty()) << "roslaunch --args /rviz " << replay_launch << " rviz:=true gave no rviz node";
  EXPECT_NE(rviz_command.find("rviz/mapping.rviz"), std::string::npos) << rviz_command;
  rviz_argv[0] = which(rviz_argv[0]);
  std::string node_name = "/rviz";
  for (const std::string& arg : rviz_argv)
    if (arg.compare(0, 8, "__name:=") == 0) node_name = "/" + arg.substr(8);

  std::mutex mutex;
  std::vector<std::string> rosout_errors;
  ros::Subscriber rosout_sub = nh.subscribe<rosgraph_msgs::Log>(
      "/rosout", 100, [&](const rosgraph_msgs::LogConstPtr& log) {
        if (log->name != node_name || log->level < rosgraph_msgs::Log::ERROR) return;
        std::lock_guard<std::mutex> lock(mutex);
        rosout_errors.push_back(log->msg);
      });
  std::atomic<size_t> map_points{0};
  ros::Subscriber map_sub = nh.subscribe<sensor_msgs::PointCloud2>(
      "/mapping/map_cloud", 1, [&](const sensor_msgs::PointCloud2ConstPtr& map) { map_points = map->width * map->height; });

  // The X server picks a free display itself and writes its number to fd 3 when it is ready.
  const std::string xvfb = which("Xvfb");
  ASSERT_FALSE(xvfb.empty()) << "Xvfb is not installed (Debian: xvfb)";
  int display_pipe[2];
  ASSERT_EQ(::pipe2(display_pipe, O_CLOEXEC), 0);
  Child x_server({xvfb, "-displayfd", "3", "-screen", "0", "1200x800x24", "-nolisten", "tcp"},
                 out_dir + "/test_rviz_xvfb.log", {}, display_pipe[1]);
  ::close(display_pipe[1]);
  std::string display;
  {
    char c;
    while (::read(display_pipe[0], &c, 1) == 1 && c != '\n') display += c;
    ::close(display_pipe[0]);
  }
  ASSERT_FALSE(display.empty()) << "Xvfb did not start, see " << out_dir << "/test_rviz_xvfb.log";
  ROS_INFO("Xvfb on display :%s", display.c_str());

  const ros::WallTime started = ros::WallTime::now();
  Child rviz(rviz_argv, rviz_log, {"DISPLAY=:" + display});

  // rviz subscribes to every display's topic once its window is up; the map comes at 1 Hz, but
  // with other tests beside this one the chain may take most of a minute to publish it.
  const std::set<std::string> wanted = {"/mapping/map_cloud", "/mapping/registered_cloud", "/mapping/path", "/tf",
                                        "/tf_static"};
  std::set<std::string> subscribed;
  const ros::WallTime deadline = started + ros::WallDuration(90);
  while (ros::WallTime::now() < deadline && rviz.running())
  {
    subscribed = subscriptionsOf(node_name);
    bool all = true;
    for (const std::string& topic : wanted) all &= subscribed.count(topic) > 0;
    if (all && map_points > 10000) break;
    ros::WallDuration(0.2).sleep();
  }
  for (const std::string& topic : wanted) EXPECT_TRUE(subscribed.count(topic)) << node_name << " never subscribed to " << topic;
  EXPECT_GT(map_points.load(), 10000u) << "the chain published no map";
  ROS_INFO("rviz up and subscribed after %.1f s; the map has %zu points", (ros::WallTime::now() - started).toSec(),
           map_points.load());

  // A few seconds of drawing the growing map.
  const ros::WallTime drawing_end = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < drawing_end && rviz.running()) ros::WallDuration(0.1).sleep();
  ASSERT_TRUE(rviz.running()) << "rviz exited (status " << rviz.exitStatus() << "), see " << rviz_log;
  ASSERT_TRUE(ros::ok()) << "the test's node was shut down (by a node of the same name?)";

  const std::string import = which("import");
  ASSERT_FALSE(import.empty()) << "ImageMagick's import is not installed";
  {
    Child shot({import, "-display", ":" + display, "-window", "root", screenshot}, out_dir + "/test_rviz_import.log");
    const ros::WallTime shot_deadline = ros::WallTime::now() + ros::WallDuration(20);
    while (shot.running() && ros::WallTime::now() < shot_deadline) ros::WallDuration(0.05).sleep();
  }
  EXPECT_TRUE(rviz.running()) << "rviz exited while the screenshot was taken";
  rviz.stop();
  x_server.stop();

  // The map, not a black or empty view: the room's points cover part of the 3D view, which is the
  // right part of the window (the displays panel is on the left). The background is (48, 48, 48),
  // the grid lines gray, the current frame orange (255, 170, 0): the map is none of them.
  kinect_mapping::Image8 image;
  try
  {
    image = kinect_mapping::readPng8(screenshot, 3);
  }
  catch (const std::exception& error)
  {
    FAIL() << "no screenshot: " << error.what();
  }
  size_t view_pixels = 0, map_pixels = 0, frame_pixels = 0;
  for (int y = image.height / 10; y < image.height * 9 / 10; ++y)
    for (int x = image.width * 4 / 10; x < image.width * 95 / 100; ++x)
    {
      ++view_pixels;
      const int r = image.at(x, y, 0), g = image.at(x, y, 1), b = image.at(x, y, 2);
      const bool gray = std::abs(r - g) < 8 && std::abs(g - b) < 8 && r < 130;
      const bool orange = r > 225 && std::abs(g - 170) < 40 && b < 60;
      frame_pixels += orange;
      map_pixels += !gray && !orange;
    }
  const double map_fraction = view_pixels ? static_cast<double>(map_pixels) / view_pixels : 0.0;
  ROS_INFO("3D view: %.1f %% map, %.1f %% current frame", 100.0 * map_fraction,
           view_pixels ? 100.0 * frame_pixels / view_pixels : 0.0);
  EXPECT_GT(map_fraction, 0.01) << "the map is not visible in " << screenshot;

  std::ifstream log(rviz_log);
  for (std::string line; std::getline(log, line);) EXPECT_FALSE(isErrorLine(line)) << "rviz: " << line;
  std::lock_guard<std::mutex> lock(mutex);
  for (const std::string& error : rosout_errors) ADD_FAILURE() << "rviz logged an error: " << error;

  std::printf("test_rviz: screenshot %s\ntest_rviz: rviz output %s\n", screenshot.c_str(), rviz_log.c_str());
  ROS_INFO("screenshot: %s", screenshot.c_str());
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_rviz");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
