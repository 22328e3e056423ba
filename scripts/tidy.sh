#!/usr/bin/env bash
# `make tidy`: clang-tidy with the checked-in .clang-tidy on every .cpp under src/, the tools'
# folders included (the local src/tools/scratch_*.cpp debugging programs aside), through the
# compile_commands.json of the build (scripts/build.sh; CMakeLists.txt exports it). Exits 1 when
# there is any finding.
#
#   scripts/tidy.sh [FILE...]       only these files (paths under src/)
#
# KM_BUILD_DIR overrides the folder holding compile_commands.json; JOBS the parallelism (default 2).
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
build_dir="${KM_BUILD_DIR:-$KM_WS/build}"
database="$build_dir/compile_commands.json"
if [ ! -f "$database" ]; then
  echo "tidy: no $database; run make build first (or set KM_BUILD_DIR)" >&2
  exit 2
fi
# The database names the files as the build saw them (through build/ws's links): match them by
# their path inside the package.
if [ $# -gt 0 ]; then
  pattern="$(printf '%s|' "$@" | sed 's/|$//; s/\./\\./g')"
  pattern="/($pattern)\$"
else
  pattern='/src/(core|nodelets|tools|capture|sim|ros)/(?!scratch_)([^/]+/)?[^/]*\.cpp$'
fi
log="$build_dir/tidy.log"
# The package's folder as the database names it: build/ws/src/kinect_mapping (links to the
# checkout) for scripts/build.sh, the checkout itself for a build configured on it directly.
package_dir="$(python3 -c '
import json, re, sys
for entry in json.load(open(sys.argv[1])):
    match = re.match(r"(.*)/src/core/[^/]*\.cpp$", entry["file"])
    if match: print(match.group(1)); break
' "$database")"
if [ -z "$package_dir" ]; then
  echo "tidy: $database names no src/core/*.cpp" >&2
  exit 2
fi
# The build precompiles headers for GCC, which clang cannot read: a copy of the database without
# them (every file includes what it needs; the precompiled header only saves parsing time).
tidy_db_dir="$build_dir/tidy"
mkdir -p "$tidy_db_dir"
python3 -c '
import json, re, sys
entries = json.load(open(sys.argv[1]))
for entry in entries:
    entry["command"] = re.sub(r"\s-Winvalid-pch|\s-include\s+\S*cmake_pch\.hxx", "", entry["command"])
json.dump(entries, open(sys.argv[2], "w"), indent=1)
' "$database" "$tidy_db_dir/compile_commands.json"
# Our headers only, those of that folder (include/kinect_mapping and src/, one folder deep):
# never ROS, PCL, Eigen, nor the headers generated into devel/include (messages,
# dynamic_reconfigure), which HeaderFilterRegex alone cannot tell from ours when the folder is not
# named kinect_mapping.
header_filter="^$(printf '%s' "$package_dir" | sed 's/[][\.*^$+?(){}|]/\\&/g')/(include/kinect_mapping(/[^/]+)?|src/(core|nodelets|tools|capture|sim|ros)(/[^/]+)?)/[^/]*\.h$"
# -Wno-unknown-warning-option: the database holds GCC's flags. The configuration is passed in:
# build/ws's package folder links the checkout's entries but not its dot files.
run-clang-tidy -p "$tidy_db_dir" -j "${JOBS:-2}" -quiet -extra-arg=-Wno-unknown-warning-option \
  "-config=$(cat "$KM_ROOT/.clang-tidy")" "-header-filter=$header_filter" "$pattern" >"$log" 2>&1 || true
# One line per finding, each once (a header's finding repeats for every file including it).
findings="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | grep -E '^/.*:[0-9]+:[0-9]+: (warning|error):' |
  sed "s#^$package_dir/##" | sort -u || true)"
count="$(printf '%s' "$findings" | grep -c . || true)"
# A file clang-tidy could not parse has no findings of its own: that is a failure, not clean.
unparsed="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | grep -E '^Error while processing' | sort -u || true)"
if [ -n "$unparsed" ]; then
  printf '%s\n' "$unparsed"
  sed 's/\x1b\[[0-9;]*m//g' "$log" | grep -E '^error:' | sort -u | head -5
  echo "tidy: clang-tidy could not process every file; the full output is $log"
  exit 1
fi
if [ "$count" -gt 0 ]; then
  printf '%s\n' "$findings"
  echo "tidy: $count finding(s); the full output with the code is $log"
  exit 1
fi
echo "tidy: clean ($log)"
