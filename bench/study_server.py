#!/usr/bin/python3
"""A study of many finished jobs on the server (issue 12 acceptance 3): how long CompareJobs
takes over N finished jobs (default 200) on a real mocapnoised on loopback.

Prints figures (does not assert). The N jobs are N simulated one-marker recordings (2^15
samples at 120 Hz, the default analysis: OADEV of x, y, z) labelled cameras=1..N, submitted
and analysed first (not timed). Then, in the same run:
  - CompareJobs over all N (the server reads N stored results and builds the study), best and
    median of R runs;
  - baseline: what a client that built the study itself would have to do at least, reading the
    N results with GetResult one after another (best of R), and the same for ListJobs alone.
Goal (issue 12): a study over 200 finished jobs answers within a few seconds on 2 cores.
Usage: /usr/bin/python3 bench/study_server.py [BUILD_DIR] [--jobs N] [--runs R]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("build", nargs="?", default=os.path.join(ROOT, "build"), help="build directory")
ap.add_argument("--jobs", type=int, default=200, help="finished jobs in the study")
ap.add_argument("--runs", type=int, default=3, help="timed runs of each (best and median)")
ARGS = ap.parse_args()
os.environ.setdefault("MOCAPNOISED", os.path.join(ARGS.build, "server/mocapnoised"))
os.environ.setdefault("MOCAPNOISE_CLI", os.path.join(ARGS.build, "client/mocapnoise"))
os.environ.setdefault("MOCAPNOISE_PY_STUBS", os.path.join(ARGS.build, "python-stubs"))
sys.path.insert(0, os.path.join(ROOT, "tests/service"))

import harness  # noqa: E402


def timed(fn, runs):
    seconds = []
    for _ in range(runs):
        t = time.perf_counter()
        value = fn()
        seconds.append(time.perf_counter() - t)
    return min(seconds), statistics.median(seconds), value


def main():
    with tempfile.TemporaryDirectory(prefix="study-bench-") as d, harness.Server() as server:
        files = []
        for seed in range(1, 5):  # four different recordings, cycled over the members
            path = os.path.join(d, f"rec{seed}.c3d")
            p = subprocess.run([harness.CLI_BIN, "simulate", "-o", path, "--markers", "1",
                                "--duration", str(32768 / 120), "--seed", str(seed)],
                               capture_output=True, text=True)
            if p.returncode != 0:
                sys.exit(p.stderr)
            files.append(path)
        c = server.client()
        t = time.perf_counter()
        names = [c.upload(files[k % len(files)], labels={"cameras": str(k + 1), "set": "bench"}).name
                 for k in range(ARGS.jobs)]
        for n in names:
            job = c.wait(n)
            if job.state != harness.pb.JOB_STATE_SUCCEEDED:
                sys.exit(f"{n} ended {job.state}")
        print(f"{os.cpu_count()} cores; {ARGS.jobs} jobs submitted and analysed in "
              f"{time.perf_counter() - t:.1f} s (not part of the figures)")
        labels = {"set": "bench"}
        best, med, (study, jobs, excluded) = timed(
            lambda: c.compare("cameras", labels=labels), ARGS.runs)
        assert len(jobs) == ARGS.jobs and not excluded, (len(jobs), excluded)
        result_best, result_med, docs = timed(lambda: [c.result(n) for n in names], ARGS.runs)
        list_best, _, listed = timed(lambda: c.list(label="set=bench", page_size=1000), ARGS.runs)
        assert len(listed) == ARGS.jobs
        mb = sum(len(str(x)) for x in docs) / 1e6
        print(f"CompareJobs over {ARGS.jobs} finished jobs: best {best:.2f} s, median {med:.2f} s "
              f"({len(study['channels'])} channels, {len(study['anomalies'])} anomalies)")
        print(f"baseline GetResult of the {ARGS.jobs} results one by one (~{mb:.0f} MB of JSON): "
              f"best {result_best:.2f} s, median {result_med:.2f} s; ListJobs {list_best:.3f} s")
        print(f"CompareJobs / GetResult-all: {best / result_best:.2f}")
        print(f"goal: within a few seconds on 2 cores: {'met' if med <= 5 else 'NOT met'} "
              f"(median {med:.2f} s <= 5 s)")


if __name__ == "__main__":
    main()
