#!/usr/bin/env bash
# Evidence for the bounded map: its memory grows with the explored volume, not with time.
# Renders two simulated bags into build/memory/ (MEMORY_WORK=DIR: there instead; the bags are
# deleted at the end unless KEEP_BAGS=1):
#   still  the camera standing still for STILL_FRAMES frames (default 1800, a minute at 30 Hz):
#          the scripted path sampled once per 30 s period, so every frame has the same pose and
#          fresh sensor noise (simulate_bag --rate 1 --every 30)
#   loops  the scripted loop driven LOOPS times around (default 4) at LOOP_RATE Hz (default 10),
#          mapped twice: with loop closure (map_bag's default) and with --no-loop-closure
# maps each with map_bag while sampling its resident memory (VmRSS) twice a second, and writes
# docs/benchmarks/memory.md: map points over the run (stats.csv), resident memory over the run,
# the map's and loop closure's memory every 15 s of the bag (summary.json "memory", map_bag's
# "memory at" lines), and the map's points and bytes after the first tenth / the first loop (a
# second map_bag run cut there with --duration) and at the end.
# Usage: scripts/memory_evidence.sh
#   KM_WORKSPACE=DIR  use the build in DIR (with DIR/devel) instead of build/ws
#   STILL_FRAMES=N, LOOPS=N, LOOP_RATE=HZ, KEEP_BAGS=1, OUTPUT=FILE.md (default docs/benchmarks/memory.md)
#   SKIP_EXISTING=1   keep the map_bag runs already in build/memory/ (e.g. after changing only LOOPS)
set -euo pipefail
source "$(dirname "$0")/ros_env.sh"
KM_WS="${KM_WORKSPACE:-$KM_WS}"
km_source_workspace

still_frames="${STILL_FRAMES:-1800}"
loops="${LOOPS:-4}"
loop_rate="${LOOP_RATE:-10}"
output="${OUTPUT:-$KM_ROOT/docs/benchmarks/memory.md}"
work="${MEMORY_WORK:-$KM_ROOT/build/memory}"
mkdir -p "$work"
if [ -z "${MEMORY_WORK:-}" ]; then touch "$KM_ROOT/build/CATKIN_IGNORE"; fi
simulate_bag="$(catkin_find --first-only --libexec kinect_mapping simulate_bag)"
map_bag="$(catkin_find --first-only --libexec kinect_mapping map_bag)"
export OMP_WAIT_POLICY=passive

cleanup() { [ "${KEEP_BAGS:-0}" = 1 ] || rm -f "$work"/*.bag "$work"/*.bag.tmp; }
trap cleanup EXIT

# map_bag NAME BAG [flags]: maps BAG into $work/NAME/, its progress lines (every 2 s on a pipe)
# time-stamped in NAME/progress.txt and its VmRSS (kB) every 0.5 s in NAME/rss.txt.
done_already() { [ "${SKIP_EXISTING:-0}" = 1 ] && [ -f "$work/$1/summary.json" ]; }

run_map_bag() {
  local name="$1" bag="$2"
  shift 2
  local dir="$work/$name"
  if done_already "$name"; then
    echo "memory_evidence: reusing $dir"
    return
  fi
  rm -rf "$dir"
  mkdir -p "$dir"
  : >"$dir/rss.txt"
  "$map_bag" --bag "$bag" --output "$dir" --method icp "$@" \
    2> >(while IFS= read -r line; do echo "$(date +%s.%N) $line"; done >"$dir/progress.txt") \
    >"$dir/stdout.txt" &
  local pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    rss="$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)"
    [ -n "$rss" ] && echo "$(date +%s.%N) $rss" >>"$dir/rss.txt"
    sleep 0.5
  done
  wait "$pid"
  cat "$dir/stdout.txt"
}

still_bag="$work/still.bag"
loops_bag="$work/loops.bag"
period=30  # seconds of the scripted path (scriptedPathDuration)
if ! { done_already still && done_already still_first; }; then
  echo "memory_evidence: rendering $still_frames frames of a still camera"
  "$simulate_bag" --output "$still_bag" --rate 1 --every "$period" --duration $((still_frames * period)) >/dev/null
fi
if ! { done_already loops && done_already loops_odometry && done_already loops_first; }; then
  echo "memory_evidence: rendering $loops loops at $loop_rate Hz"
  "$simulate_bag" --output "$loops_bag" --rate "$loop_rate" --duration $((loops * period)) >/dev/null
fi

still_cut=$((still_frames / 10))
run_map_bag still "$still_bag"
run_map_bag still_first "$still_bag" --duration $((still_cut * period - period / 2))
run_map_bag loops "$loops_bag"
run_map_bag loops_odometry "$loops_bag" --no-loop-closure
run_map_bag loops_first "$loops_bag" --duration "$period"

/usr/bin/python3 - "$work" "$output" "$still_frames" "$loops" "$loop_rate" <<'PY'
import bisect, csv, json, os, re, subprocess, sys, time

work, output, still_frames, loops, loop_rate = sys.argv[1:6]
still_frames, loops, loop_rate = int(still_frames), int(loops), float(loop_rate)

def load(name):
    d = os.path.join(work, name)
    summary = json.load(open(os.path.join(d, "summary.json")))
    points = [int(r["map_points"]) for r in csv.DictReader(open(os.path.join(d, "stats.csv")))]
    progress = []  # (time, frames done)
    for line in open(os.path.join(d, "progress.txt")):
        m = re.match(r"(\S+) map_bag: (\d+)/(\d+) frames", line)
        if m:
            progress.append((float(m.group(1)), int(m.group(2))))
    rss = [(float(t), int(kb)) for t, kb in (l.split() for l in open(os.path.join(d, "rss.txt")) if l.strip())]
    return summary, points, progress, rss

def rss_at(progress, rss, frame, total):
    """Resident memory (MB) when the run passed `frame`: progress lines interpolated in time."""
    marks = [(rss[0][0], 0)] + progress + [(rss[-1][0], total)] if rss else []
    t = None
    for (t0, f0), (t1, f1) in zip(marks, marks[1:]):
        if f0 <= frame <= f1 and f1 > f0:
            t = t0 + (t1 - t0) * (frame - f0) / (f1 - f0)
            break
    if t is None:
        return float("nan")
    times = [s[0] for s in rss]
    i = min(bisect.bisect_left(times, t), len(rss) - 1)
    return rss[i][1] / 1024.0

def series(name, rows_at):
    """(label, frame, map points, resident MB) at the frames rows_at(total) picks."""
    summary, points, progress, rss = load(name)
    total = len(points)
    rows = []
    for row_label, frame in rows_at(total):
        frame = max(1, min(frame, total))
        rows.append((row_label, frame, points[frame - 1], rss_at(progress, rss, frame, total)))
    peak = max(kb for _, kb in rss) / 1024.0 if rss else float("nan")
    return rows, summary, peak

def table(name, rows_at, label):
    rows, summary, peak = series(name, rows_at)
    out = [f"| {label} | frame | map points | resident memory (MB) |", "|---|---:|---:|---:|"]
    out += [f"| {l} | {f} | {p} | {r:.0f} |" for l, f, p, r in rows]
    return out, summary, peak

def mb(b):
    return f"{b / 1e6:.1f}"

# The same script's run before the map stopped taking the revisits' keyframes (2026-12-15, commit 8afce2a).
BEFORE = [
    "",
    "## Before: every keyframe into the map",
    "",
    "This script's run at commit 8afce2a, before revisits were kept out of the map and before loop closure kept "
    "features and an ICP subsample instead of each keyframe's cloud (the same bags and settings):",
    "",
    "| | after loop 1 | after loop 4 | after loop 4, odometry only |",
    "|---|---:|---:|---:|",
    "| map points | 515977 | 802093 | 1189520 |",
    "| map bytes (MB) | 77.2 | 195.9 | 216.7 |",
    "| map keyframes | 25 | 97 | 97 |",
    "| ATE RMSE (mm) | 2.2 | 1.8 | 9.5 |",
    "| peak resident memory (MB) | – | 768 | 368 |",
    "",
    "From loop 1 to loop 4 the map's points went +55 % with loop closure and +128 % without, and resident "
    "memory grew by about 156 MB per loop with loop closure (8 MB per keyframe: loop closure held each "
    "keyframe's whole cloud with normals, 3.5 MB, its features, and the map its own 16 bytes per point) and "
    "51 MB per loop without.",
    "",
    "The same comparison on one day, one machine: map_bag built at 8afce2a and with this change, on one bag "
    "each (`simulate_bag --output loops4.bag --rate 10 --duration 120`, and the demo's `simulate_bag --output "
    "demo.bag`: one loop at 30 Hz), `map_bag --bag BAG --output DIR --method icp [--no-loop-closure]`, peak "
    "VmRSS sampled twice a second. The ATE is map_bag's, against the bag's ground truth; the runs with the "
    "change shared the machine with compiles (load 7 to 11), so their fps is not comparable.",
    "",
    "| run | map points | map MB | map keyframes (pose graph) | loops closed | ATE RMSE / max (mm) | peak resident MB |",
    "|---|---:|---:|---:|---:|---:|---:|",
    "| demo, before | 532773 | 77.7 | 25 (25) | 1 | 2.9 / 7.2 | 295 |",
    "| demo, after | 532773 | 80.0 | 25 (25) | 1 | 2.9 / 7.2 | 243 |",
    "| demo, odometry only, before | 538725 | 78.0 | 25 (25) | 0 | 7.7 / 15.9 | 204 |",
    "| demo, odometry only, after | 538725 | 80.3 | 25 (25) | 0 | 7.7 / 15.9 | 223 |",
    "| 4 loops, before | 792417 | 195.5 | 97 (97) | 142 | 1.5 / 4.7 | 769 |",
    "| 4 loops, after | 516853 | 79.7 | 25 (97) | 129 | 1.5 / 5.4 | 261 |",
    "| 4 loops, odometry only, after | 520776 | 79.9 | 25 (97) | 0 | 12.6 / 22.8 | 217 |",
    "",
    "The demo's map and ATE are unchanged (one loop: no revisits); its map bytes grew by 2.3 MB, the revisit "
    "check's coverage cells. The odometry alone drifts more today than in the run at the top of this section "
    "(12.6 against 9.5 mm after 4 loops, the per-frame path changed meanwhile; the same with and without this "
    "change).",
]

still_rows, still_summary, still_peak = table(
    "still", lambda n: [(f"{p} %", n * p // 100) for p in (5, 10, 20, 40, 60, 80, 100)], "run")
still_first = json.load(open(os.path.join(work, "still_first", "summary.json")))
per_loop = int(round(30 * loop_rate))
half_loops = lambda n: [(f"{h / 2:g}", int(h * per_loop / 2)) for h in range(1, 2 * loops + 1)]
closed_rows, loop_summary, loop_peak = series("loops", half_loops)
odometry_rows, odometry_summary, odometry_peak = series("loops_odometry", half_loops)
loop_rows = ["| loops driven | frame | map points | resident memory (MB) | map points, odometry only | "
             "resident memory (MB), odometry only |", "|---|---:|---:|---:|---:|---:|"]
for (l, f, p, r), (_, _, po, ro) in zip(closed_rows, odometry_rows):
    loop_rows.append(f"| {l} | {f} | {p} | {r:.0f} | {po} | {ro:.0f} |")
loops_first = json.load(open(os.path.join(work, "loops_first", "summary.json")))

def ate(summary):
    return f"{summary['ate_rmse'] * 1000:.1f}" if "ate_rmse" in summary else "–"

cpu = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
loadavg = open("/proc/loadavg").read().split()[0]
lines = [
    "# Map memory over time",
    "",
    "`scripts/memory_evidence.sh` on " + time.strftime("%Y-%m-%d") + f" ({cpu} hardware threads, load average {loadavg} "
    "at the end; other processes shared the machine). `map_bag --method icp` with the default config "
    "(1 cm map voxels, `min_hits` 2, pruning after 5 keyframes) on bags from `simulate_bag`; resident memory "
    "is map_bag's VmRSS sampled twice a second, placed on the frames by map_bag's progress lines "
    "(every 2 s), so a row's memory is within a couple of seconds of its frame.",
    "",
    f"## A camera standing still: {still_frames} frames",
    "",
    "The same pose in every frame, fresh Kinect noise in each (the scripted path sampled once per period). "
    "The map's points come from `stats.csv`, the bytes (voxels and kept keyframes, `VoxelMap::bytes()`) from "
    f"`summary.json` of this run and of one cut after the first {still_frames // 10} frames.",
    "",
] + still_rows + [
    "",
    "| | first tenth | whole run |",
    "|---|---:|---:|",
    f"| frames | {still_first['frames']} | {still_summary['frames']} |",
    f"| tracked | {still_first['tracked']} | {still_summary['tracked']} |",
    f"| map points | {still_first['map_points']} | {still_summary['map_points']} |",
    f"| map bytes (MB) | {mb(still_first['map_bytes'])} | {mb(still_summary['map_bytes'])} |",
    f"| peak resident memory (MB) | – | {still_peak:.0f} |",
    "",
    f"## The scripted loop driven {loops} times around, {loop_rate:g} Hz",
    "",
    "After the first loop the room is covered; the later loops see it again. Mapped with loop closure "
    "(map_bag's default) and with `--no-loop-closure` (odometry alone). The odometry still makes a keyframe "
    "every 0.3 m or 20°, but one that revisits what the map covers (an older map keyframe within "
    "`revisit_radius` 0.3 m and `revisit_max_angle_deg` 20°, and at least `revisit_min_overlap` 90 % of its "
    "points near confirmed voxels) joins only the pose graph: it closes loops, and its features and points "
    "are dropped.",
    "",
] + loop_rows + [
    "",
    "Every 15 s of the bag (map_bag's `memory at` lines, summary.json `memory`), with loop closure:",
    "",
    "| bag time (s) | frames | map points | map MB | map keyframes | pose graph keyframes | loop closure MB | "
    "resident MB |",
    "|---:|---:|---:|---:|---:|---:|---:|---:|",
] + [f"| {m['seconds']:.0f} | {m['frames']} | {m['map_points']} | {mb(m['map_bytes'])} | {m['map_keyframes']} | "
     f"{m['graph_keyframes']} | {mb(m['loop_closure_bytes'])} | {m['resident_bytes'] / 1048576:.0f} |"
     for m in loop_summary.get("memory", [])] + [
    "",
    "| | after loop 1 | after loop " + str(loops) + " | after loop " + str(loops) + ", odometry only |",
    "|---|---:|---:|---:|",
    f"| frames | {loops_first['frames']} | {loop_summary['frames']} | {odometry_summary['frames']} |",
    f"| tracked | {loops_first['tracked']} | {loop_summary['tracked']} | {odometry_summary['tracked']} |",
    f"| map points | {loops_first['map_points']} | {loop_summary['map_points']} | {odometry_summary['map_points']} |",
    f"| map bytes (MB) | {mb(loops_first['map_bytes'])} | {mb(loop_summary['map_bytes'])} | "
    f"{mb(odometry_summary['map_bytes'])} |",
    f"| map keyframes | {loops_first['keyframes']} | {loop_summary['keyframes']} | {odometry_summary['keyframes']} |",
    f"| pose graph keyframes (revisits) | {loops_first.get('graph_keyframes', '–')} ({loops_first.get('revisits', '–')}) | "
    f"{loop_summary.get('graph_keyframes', '–')} ({loop_summary.get('revisits', '–')}) | "
    f"{odometry_summary.get('graph_keyframes', '–')} ({odometry_summary.get('revisits', '–')}) |",
    f"| loop closure MB | {mb(loops_first.get('loop_closure_bytes', 0))} | {mb(loop_summary.get('loop_closure_bytes', 0))} | "
    f"{mb(odometry_summary.get('loop_closure_bytes', 0))} |",
    f"| loops closed | {loops_first.get('loops_closed', '–')} | {loop_summary.get('loops_closed', '–')} | "
    f"{odometry_summary.get('loops_closed', '–')} |",
    f"| ATE RMSE (mm) | {ate(loops_first)} | {ate(loop_summary)} | {ate(odometry_summary)} |",
    f"| peak resident memory (MB) | – | {loop_peak:.0f} | {odometry_peak:.0f} |",
]
def growth(before, after):
    return f"{100.0 * (after - before) / before:+.0f} %" if before else "–"

per_loop_rss = lambda rows: (rows[-1][3] - rows[1][3]) / max(loops - 1, 1)
# Resident memory from the first tenth on, at 50 points of the run.
still_rss = [r[3] for r in series("still", lambda n: [("", n // 10 + k * (n - n // 10) // 50) for k in range(51)])[0]]
lines += [
    "",
    "## Reading",
    "",
    f"- Standing still, nothing grows: from frame {still_frames // 10} to frame {still_frames} the map's points "
    f"went {growth(still_first['map_points'], still_summary['map_points'])}, its bytes "
    f"{growth(still_first['map_bytes'], still_summary['map_bytes'])}, and resident memory stayed between "
    f"{min(still_rss):.1f} and {max(still_rss):.1f} MB: a camera that does not move makes no keyframe after "
    "the first (the keyframe thresholds are the odometry's), and only keyframes reach the map.",
    f"- Moving over a covered scene, the map stays as the first loop left it: from loop 1 to loop {loops} "
    f"its points went {growth(closed_rows[1][2], closed_rows[-1][2])} with loop closure and "
    f"{growth(odometry_rows[1][2], odometry_rows[-1][2])} with the odometry alone, its bytes "
    f"{growth(loops_first['map_bytes'], loop_summary['map_bytes'])}: the later loops' keyframes were revisits "
    f"({loop_summary.get('revisits', '–')} of {loop_summary.get('graph_keyframes', '–')}), which add no points, "
    "so neither the drift between passes nor the noise reaches new voxels.",
    f"- Resident memory changed by about {per_loop_rss(closed_rows):+.1f} MB per loop with loop closure and "
    f"{per_loop_rss(odometry_rows):+.1f} MB per loop without, after the first; what still grows with time is a "
    "pose per keyframe (a revisit's graph node and edges, under a kilobyte) and per frame (the trajectory).",
] + BEFORE
lines.append("")
open(output, "w").write("\n".join(lines))
print("\n".join(lines))
print(f"memory_evidence: wrote {output}")
PY
