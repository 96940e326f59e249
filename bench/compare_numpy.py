#!/usr/bin/python3
"""OADEV and MDEV on octave taus of a 9 h, 120 Hz recording (3 888 000 samples): mocapnoise
against a per-tau numpy implementation of the same estimators, run in the same script.

Usage: /usr/bin/python3 bench/compare_numpy.py [BUILD_DIR] [N] [ROUNDS]
Prints time, peak memory and the ratio for each estimator; checks the values agree.
"""
import json, os, resource, statistics, subprocess, sys, tempfile, time
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy_reference as npref  # noqa: E402

build = sys.argv[1] if len(sys.argv) > 1 else "build"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 3_888_000
rate = 120.0
tau0 = 1.0 / rate
# This machine's timings vary by 20 % and more from run to run: both sides take their best of
# REPEATS runs, and ROUNDS such comparisons give the ratio's median and spread.
REPEATS = 3
ROUNDS = int(sys.argv[3]) if len(sys.argv) > 3 else 5
rng = np.random.default_rng(20191008)
# White + random-walk position noise in mm, like a static marker.
y = 0.02 * rng.standard_normal(n) + np.cumsum(1e-4 * rng.standard_normal(n))


def numpy_oadev(y):
    x = npref.phase(y, tau0)
    return [npref.oadev(x, m, tau0) for m in npref.octave(len(x), 4)]


def numpy_mdev(y):
    x = npref.phase(y, tau0)
    return [npref.mdev(x, m, tau0) for m in npref.octave(len(x), 4)]


def peak_rss_mib(who):
    return resource.getrusage(who).ru_maxrss / 1024.0


with tempfile.TemporaryDirectory() as tmp:
    path = os.path.join(tmp, "y.f64")
    y.astype("<f8").tofile(path)
    print(f"samples {n} ({n / rate / 3600:.2f} h at {rate:g} Hz), octave taus, {os.cpu_count()} cores")
    print(f"{ROUNDS} rounds; in each, numpy and ours (1 and 2 threads) take their best of {REPEATS} runs;")
    print("times are the medians over rounds, ratios the median [min-max] of the per-round ratios")
    print(f"{'estimator':9} {'numpy_s':>8} {'ours_1t_s':>9} {'ours_2t_s':>9} {'x(1t) [min-max]':>18}"
          f" {'x(2t) [min-max]':>18} {'py_MiB':>7} {'ours_MiB':>8} {'max_rel_diff':>12}")
    for est, fn in (("oadev", numpy_oadev), ("mdev", numpy_mdev)):
        t_np, t_1, t_2, ratio_1, ratio_2 = [], [], [], [], []
        for _ in range(ROUNDS):
            best = None
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                ref = fn(y)
                dt = time.perf_counter() - t0
                best = dt if best is None else min(best, dt)
            t_np.append(best)
            runs = {}
            for threads in (1, 2):
                # Best of REPEATS in one process, as numpy's best in this one.
                out = subprocess.run([os.path.join(build, "bench", "engine_timing"), path, str(rate),
                                      est, str(threads), str(REPEATS)],
                                     check=True, capture_output=True, text=True).stdout
                runs[threads] = json.loads(out)
            t_1.append(runs[1]["seconds"])
            t_2.append(runs[2]["seconds"])
            ratio_1.append(best / runs[1]["seconds"])
            ratio_2.append(best / runs[2]["seconds"])
        np_mem = peak_rss_mib(resource.RUSAGE_SELF)
        ours = np.array(runs[1]["dev"])
        diff = np.max(np.abs(ours / np.array(ref) - 1))
        med = statistics.median
        span = lambda r: f"{med(r):5.1f} [{min(r):4.1f}-{max(r):4.1f}]"
        print(f"{est:9} {med(t_np):8.3f} {med(t_1):9.4f} {med(t_2):9.4f} {span(ratio_1):>18}"
              f" {span(ratio_2):>18} {np_mem:7.0f} {runs[1]['peak_rss_mib']:8.0f} {diff:12.2e}")
        if diff > 1e-8:
            sys.exit(f"{est}: values differ from numpy by {diff:g}")
