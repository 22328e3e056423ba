#!/usr/bin/env bash
# Runs every gtest and rostest of the package and prints the summaries.
set -uo pipefail
source "$(dirname "$0")/ros_env.sh"
km_source_workspace
cd "$KM_WS"
rm -rf build/test_results
# Every test program is built before the first test starts: a compiler beside a rostest's live
# chain takes the core the chain's timing depends on.
make -C build tests -j"${JOBS:-2}" >"$KM_WS/run_tests.log" 2>&1 &&
  make -C build run_tests -j"${JOBS:-2}" >>"$KM_WS/run_tests.log" 2>&1
run_status=$?
grep -E '^\[ *(RUN|OK|FAILED|PASSED) *\]|^\[ROSTEST\]|^\[ROSUNIT\]|^SUMMARY|^ \* RESULT|^\[Testcase' "$KM_WS/run_tests.log" || true
echo
catkin_test_results --verbose build/test_results
results_status=$?
# One plain closing line for CI: count the test cases of every result file.
python3 - "$KM_WS/build/test_results" <<'PY'
import glob, sys, xml.etree.ElementTree as ET
passed = failed = skipped = 0
for path in glob.glob(sys.argv[1] + "/**/*.xml", recursive=True):
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        failed += 1
        continue
    for case in root.iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            failed += 1
        elif case.find("skipped") is not None:
            skipped += 1
        else:
            passed += 1
print(f"{passed} passed, {failed} failed, {skipped} skipped")
PY
if [ $run_status -ne 0 ] || [ $results_status -ne 0 ]; then
  echo "Tests failed; the full log is $KM_WS/run_tests.log" >&2
  exit 1
fi
