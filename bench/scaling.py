#!/usr/bin/python3
"""Time and memory grow linearly with the work (issue 11 goal 5), in one run.

For 1x, 4x and 16x a base number of frames (default 3 888 000 = 9 h at 120 Hz, so 16x is
6 days), a one-marker float C3D is simulated; then, ROUNDS times each:
  - cat:     `cat FILE > /dev/null` (the page cache's speed for the same bytes: the baseline);
  - analyze: `mocapnoise analyze FILE --channels M1.x --estimator oadev,mdev --hampel off --json`.
Prints the median wall and CPU (user + sys) time and peak RSS of each size, then each against
the 1x run: the work grew by the frame ratio, so linear growth prints ratios near it. Peak RSS
is also shown beside the one channel's own bytes (8 per frame) plus 64 MiB (goal 1).
Usage: /usr/bin/python3 bench/scaling.py [BUILD_DIR] [BASE_FRAMES] [ROUNDS] [FACTORS]
(FACTORS comma-separated, default 1,4,16; the 16x file of the default base is 1 GB in $TMPDIR).
"""
import os, statistics, subprocess, sys, tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from process_timing import timed  # noqa: E402

build = sys.argv[1] if len(sys.argv) > 1 else "build"
base = int(sys.argv[2]) if len(sys.argv) > 2 else 3_888_000
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
factors = [int(f) for f in (sys.argv[4] if len(sys.argv) > 4 else "1,4,16").split(",")]
rate = 120.0
cli = os.path.join(build, "client", "mocapnoise")


# The fixed part of the RSS (the binary and its libraries): `mocapnoise --version`.
fixed = timed([cli, "--version"])[2]
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for k in factors:
        frames = base * k
        path = os.path.join(tmp, f"{k}x.c3d")
        subprocess.run([cli, "simulate", "--h0", "1.4e-6", "--hm2", "4.59e-8", "--duration",
                        str(frames / rate), "--rate", str(rate), "--markers", "1", "--storage",
                        "float", "--seed", "9", "-o", path], check=True, stderr=subprocess.DEVNULL)
        size = os.path.getsize(path)
        cat, ours = [], []
        for _ in range(rounds):
            cat.append(timed(["cat", path]))
            ours.append(timed([cli, "analyze", path, "--channels", "M1.x", "--estimator",
                               "oadev,mdev", "--hampel", "off", "--json"]))
        med = lambda runs, i: statistics.median(r[i] for r in runs)  # noqa: E731
        rows.append((k, frames, size, med(cat, 0), med(ours, 0), med(ours, 1),
                     max(r[2] for r in ours)))
        os.remove(path)

print(f"one-marker float C3D at {rate:g} Hz, analyze M1.x oadev,mdev; {os.cpu_count()} cores; "
      f"medians of {rounds} rounds")
print(f"{'size':>5}{'frames':>11}{'file_MB':>9}{'cat_s':>8}{'wall_s':>8}{'cpu_s':>8}"
      f"{'RSS_MiB':>9}{'goal_MiB':>9}")
for k, frames, size, cat_s, wall, cpu, rss in rows:
    goal = frames * 8 / 2**20 + 64
    print(f"{k:>4}x{frames:>11}{size / 1e6:>9.0f}{cat_s:>8.3f}{wall:>8.3f}{cpu:>8.3f}"
          f"{rss:>9.0f}{goal:>9.0f}")
k0, _, size0, cat0, wall0, cpu0, rss0 = rows[0]
print("against the first size (linear: the ratio of frames)")
print(f"{'size':>5}{'frames':>8}{'cat':>8}{'wall':>8}{'cpu':>8}{'RSS':>8}{'RSS-fixed':>10}"
      f"   (fixed: {fixed:.0f} MiB, the RSS of mocapnoise --version)")
for k, _, size, cat_s, wall, cpu, rss in rows:
    # The RSS less the fixed part is what should scale.
    print(f"{k:>4}x{k / k0:>8.2f}{cat_s / cat0:>8.2f}{wall / wall0:>8.2f}{cpu / cpu0:>8.2f}"
          f"{rss / rss0:>8.2f}{(rss - fixed) / (rss0 - fixed):>10.2f}")
