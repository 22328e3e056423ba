#!/usr/bin/python3
"""A new user's first hour, as a test: the README's own commands, run as a user types them.

- Every launch file's `--ros-args` lists only the args a user must give as required, and no
  internal ones.
- `make demo`'s bag (simulate_bag's default topics and encoding, at 10 frames/s), given to replay.launch
  by a path relative to the current directory and nothing else, is mapped.
- Every command of the README's "Commands for the running chain" block runs against that chain.
- A bag that does not exist ends the launch with a message that names the file.
- The depth_correction arg of mapping.launch and replay.launch reaches depth_to_cloud.

The launches run in roslaunch processes of their own, each with its own master, in a scratch
directory, exactly as from a user's shell.
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import unittest

import rospkg

PACKAGE = "kinect_mapping"
# Launch file -> the args it may list as required.
REQUIRED_ARGS = {
    "mapping.launch": set(),
    "replay.launch": {"bag"},
    "simulation.launch": set(),
    "record.launch": set(),
    "split_machines.launch": {"robot_address", "robot_env_loader"},
}
README_BLOCK_HEADING = "### Commands for the running chain"
# A command that streams until stopped (hz, echo without -n, tf_echo) passes when it printed
# this within its time; every other command must exit 0.
STREAMING = {
    "rostopic hz": re.compile(r"average rate: *[0-9.]+"),
    "tf_echo": re.compile(r"- Translation: \["),
}
FAILURE_WORDS = re.compile(r"Unable to load type|Cannot load message class|ERROR|Traceback|not found|"
                           r"Couldn't find|ServiceException|does not exist|success: False")


def free_port():
    with socket.socket() as probe:
        probe.bind(("localhost", 0))
        return probe.getsockname()[1]


def readme_commands(readme):
    """The command lines of the first ```sh block after README_BLOCK_HEADING (comments dropped)."""
    with open(readme) as handle:
        text = handle.read()
    start = text.find(README_BLOCK_HEADING)
    if start < 0:
        raise AssertionError("README has no '%s' section" % README_BLOCK_HEADING)
    block = re.search(r"```sh\n(.*?)```", text[start:], re.S)
    if not block:
        raise AssertionError("README's '%s' has no ```sh block" % README_BLOCK_HEADING)
    commands = []
    for line in block.group(1).splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line and not line.startswith("#"):
            commands.append(line)
    return commands


class Launch(object):
    """`roslaunch ARGS` in `directory` with a master of its own on a free port."""

    def __init__(self, directory, args):
        self.port = free_port()
        self.env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % self.port)
        self.log_path = os.path.join(directory, "roslaunch_%d.log" % self.port)
        self.log = open(self.log_path, "w")
        self.process = subprocess.Popen(["roslaunch", "-p", str(self.port)] + args, cwd=directory, env=self.env,
                                        stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def output(self):
        if not self.log.closed:
            self.log.flush()
        with open(self.log_path) as handle:
            return handle.read()

    def run(self, command, directory, timeout):
        """Runs a shell command against this launch's master: (exit status or None if still running, output)."""
        process = subprocess.Popen(["bash", "-c", command], cwd=directory, env=self.env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, universal_newlines=True, start_new_session=True)
        try:
            output, _ = process.communicate(timeout=timeout)
            return process.returncode, output
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGINT)
            try:
                output, _ = process.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                output, _ = process.communicate()
            return None, output

    def wait_for(self, command, pattern, directory, timeout):
        deadline = time.time() + timeout
        output = ""
        while time.time() < deadline:
            _, output = self.run(command, directory, 10)
            if re.search(pattern, output):
                return output
            time.sleep(1)
        raise AssertionError("'%s' never printed /%s/ in %d s; last output:\n%s\nroslaunch:\n%s"
                             % (command, pattern, timeout, output, self.output()[-3000:]))

    def stop(self):
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        # A roslaunch that ended by itself (a required node died) leaves its master behind.
        try:
            os.killpg(self.process.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        self.log.close()


class NewUser(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.package_dir = rospkg.RosPack().get_path(PACKAGE)
        cls.directory = tempfile.mkdtemp(prefix="new_user_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.directory, ignore_errors=True)

    def test_ros_args_list_only_what_a_user_must_give(self):
        for launch_file, allowed in sorted(REQUIRED_ARGS.items()):
            output = subprocess.run(["roslaunch", PACKAGE, launch_file, "--ros-args"], stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, universal_newlines=True, timeout=60).stdout
            self.assertIn("Optional Arguments:", output, launch_file + ":\n" + output)
            required = set()
            if "Required Arguments:" in output:
                section = output.split("Required Arguments:")[1].split("Optional Arguments:")[0]
                required = set(re.findall(r"^  (\w+):", section, re.M))
            self.assertEqual(required, allowed, launch_file + " lists as required:\n" + output)
            self.assertNotIn("_flag", output, launch_file + " shows internal args:\n" + output)
            self.assertNotIn("undocumented", output, launch_file + " has args without doc=:\n" + output)

    def test_depth_correction_arg_reaches_depth_to_cloud(self):
        def depth_correction(*args):
            output = subprocess.run(["roslaunch", PACKAGE] + list(args) + ["--dump-params"], stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, universal_newlines=True, timeout=60).stdout
            found = re.findall(r"^/mapping/depth_to_cloud/depth_correction: (.*)$", output, re.M)
            self.assertEqual(len(found), 1, " ".join(args) + ":\n" + output)
            return found[0].strip()

        self.assertEqual(depth_correction("mapping.launch", "capture:=false", "depth_correction:=/tmp/kinect.yaml"),
                         "/tmp/kinect.yaml")
        self.assertEqual(depth_correction("replay.launch", "bag:=x.bag", "depth_correction:=/tmp/kinect.yaml"),
                         "/tmp/kinect.yaml")
        # Not given: the config file's, which is none; none: no correction whatever the config says.
        self.assertEqual(depth_correction("mapping.launch", "capture:=false"), "''")
        self.assertEqual(depth_correction("replay.launch", "bag:=x.bag", "depth_correction:=none"), "''")

    def test_missing_bag_ends_the_launch_naming_the_file(self):
        launch = Launch(self.directory, [PACKAGE, "replay.launch", "bag:=no_such.bag"])
        try:
            launch.process.wait(timeout=90)
        except subprocess.TimeoutExpired:
            self.fail("replay.launch with a missing bag is still running after 90 s:\n" + launch.output()[-3000:])
        finally:
            launch.stop()
        self.assertIn(os.path.join(self.directory, "no_such.bag"), launch.output())

    def test_demo_bag_replays_and_the_readme_commands_work(self):
        bag = os.path.join(self.directory, "simulated.bag")
        # One loop of the room at 10 frames/s: 30 s of playback, long enough for the commands to
        # see the chain working (rostopic hz and tf_echo need a clock that moves).
        subprocess.run(["rosrun", PACKAGE, "simulate_bag", "--output", bag, "--rate", "10"], check=True,
                       stdout=subprocess.DEVNULL, timeout=300)
        launch = Launch(self.directory, [PACKAGE, "replay.launch", "bag:=simulated.bag"])
        try:
            launch.wait_for("rostopic echo -n 1 /mapping/odom/header/seq", r"^\d+", self.directory, 120)
            failures = []
            for command in readme_commands(os.path.join(self.package_dir, "README.md")):
                streaming = next((pattern for key, pattern in STREAMING.items() if key in command), None)
                status, output = launch.run(command, self.directory, 6 if streaming else 60)
                if streaming:
                    # tf_echo says the frames do not exist until their first transform arrives.
                    ok = bool(streaming.search(output))
                else:
                    ok = status == 0 and not FAILURE_WORDS.search(output)
                if not ok:
                    failures.append("$ %s\n(exit %s)\n%s" % (command, status, output[-1500:]))
            self.assertEqual(failures, [], "README commands that fail:\n" + "\n".join(failures))
            self.assertTrue(os.path.getsize(os.path.join(self.directory, "map.pcd")) > 1000,
                            "the README's save_map wrote no map into the current directory")
        finally:
            launch.stop()


if __name__ == "__main__":
    import rostest
    rostest.rosrun(PACKAGE, "new_user", NewUser)
