#!/usr/bin/python3
"""The CLI end to end against numpy from memory, in one run (issue 11 goals 1 and 4).

A 9 h, 120 Hz one-marker float C3D (3 888 000 frames, 62 MB) is simulated; then, ROUNDS times:
  - numpy: OADEV + MDEV on octave taus of the marker's x from memory (per-tau slices);
  - cat:   `cat FILE > /dev/null` (the page cache's speed for the file's bytes);
  - read:  `mocapnoise inspect FILE` (reading only);
  - ours:  `mocapnoise analyze FILE --channels M1.x --estimator oadev,mdev --hampel off --json`.
Prints the median wall and CPU (user + sys) time of each, the peak RSS of the CLI runs and the
ratio numpy/ours in both. On a shared machine wall time counts other processes' turns: the
CPU ratio is the one to quote there.
Usage: /usr/bin/python3 bench/end_to_end.py [BUILD_DIR] [FRAMES] [ROUNDS] [STORAGE]
"""
import os, resource, statistics, subprocess, sys, tempfile, time
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy_reference as npref  # noqa: E402
from process_timing import timed  # noqa: E402

build = sys.argv[1] if len(sys.argv) > 1 else "build"
frames = int(sys.argv[2]) if len(sys.argv) > 2 else 3_888_000
rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
storage = sys.argv[4] if len(sys.argv) > 4 else "float"
rate = 120.0
tau0 = 1.0 / rate
cli = os.path.join(build, "client", "mocapnoise")


def numpy_oadev_mdev(y):
    x = npref.phase(y, tau0)
    res = []
    for m in npref.octave(len(x), 4):
        res += [npref.oadev(x, m, tau0), npref.mdev(x, m, tau0)]
    return res


with tempfile.TemporaryDirectory() as tmp:
    path = os.path.join(tmp, "9h.c3d")
    subprocess.run([cli, "simulate", "--h0", "1.4e-6", "--hm2", "4.59e-8", "--duration",
                    str(frames / rate), "--rate", str(rate), "--markers", "1", "--storage", storage,
                    "--seed", "9", "-o", path], check=True, stderr=subprocess.DEVNULL)
    size = os.path.getsize(path)
    y = np.random.default_rng(1).standard_normal(frames) * 0.02
    rows = {"numpy": [], "cat": [], "inspect": [], "analyze": []}
    cpu = {"numpy": [], "cat": [], "inspect": [], "analyze": []}
    rss = {"inspect": 0.0, "analyze": 0.0}
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        numpy_oadev_mdev(y)
        rows["numpy"].append(time.perf_counter() - t0)
        cpu["numpy"].append(time.process_time() - c0)
        dt, c, _ = timed(["cat", path])
        rows["cat"].append(dt)
        cpu["cat"].append(c)
        for name, cmd in (("inspect", [cli, "inspect", path]),
                          ("analyze", [cli, "analyze", path, "--channels", "M1.x", "--estimator",
                                       "oadev,mdev", "--hampel", "off", "--json"])):
            dt, c, mib = timed(cmd)
            rows[name].append(dt)
            cpu[name].append(c)
            rss[name] = max(rss[name], mib)
    med = {k: statistics.median(v) for k, v in rows.items()}
    mcpu = {k: statistics.median(v) for k, v in cpu.items()}
    print(f"file {size / 1e6:.1f} MB {storage} C3D, {frames} frames, 1 marker; {os.cpu_count()} cores; "
          f"medians of {rounds} rounds")
    print(f"{'':37}{'wall_s':>8}{'cpu_s':>8}")
    for name, label in (("numpy", "numpy OADEV+MDEV octave from memory"), ("cat", "cat FILE >/dev/null"),
                        ("inspect", "mocapnoise inspect FILE"),
                        ("analyze", "mocapnoise analyze M1.x oadev,mdev")):
        extra = f"  peak RSS {rss[name]:.0f} MiB" if name in rss else ""
        print(f"{label:37}{med[name]:8.3f}{mcpu[name]:8.3f}{extra}")
    print(f"read GB/s (inspect, by cpu / by wall)  {size / max(mcpu['inspect'], 1e-9) / 1e9:.2f} / "
          f"{size / med['inspect'] / 1e9:.2f};  cat {size / med['cat'] / 1e9:.2f} (wall)")
    print(f"ratio numpy / analyze                  cpu {mcpu['numpy'] / mcpu['analyze']:.2f}x, "
          f"wall {med['numpy'] / med['analyze']:.2f}x")
