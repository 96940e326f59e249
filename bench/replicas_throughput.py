#!/usr/bin/python3
"""Jobs per minute with one and with two mocapnoised replicas on one PostgreSQL (issue 6).

Each run submits JOBS recordings (the repository's 36 000-frame two-marker fixture, default
analysis: 7 channels, Hampel, octave OADEV) from 4 client threads spread over the replicas and
waits until all are done. Configurations, all in the same run on this machine:
  sqlite x1 (2 workers)   — the embedded store, the baseline
  pg 1 replica x 2 workers
  pg 2 replicas x 1 worker
  pg 2 replicas x 2 workers
Usage: /usr/bin/python3 bench/replicas_throughput.py [BUILD_DIR] [JOBS]
"""

import os
import shutil
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build")
JOBS = int(sys.argv[2]) if len(sys.argv) > 2 else 120
os.environ.setdefault("MOCAPNOISED", os.path.join(BUILD, "server/mocapnoised"))
os.environ.setdefault("MOCAPNOISE_CLI", os.path.join(BUILD, "client/mocapnoise"))
os.environ.setdefault("MOCAPNOISE_PY_STUBS", os.path.join(BUILD, "python-stubs"))
sys.path.insert(0, os.path.join(ROOT, "tests/service"))
sys.path.insert(0, os.path.join(ROOT, "tests/support"))
import harness  # noqa: E402
import pg_cluster  # noqa: E402


def run(label, servers):
    clients = [s.client() for s in servers]
    tag = "".join(ch for ch in label if ch.isalnum())
    names, lock = [], threading.Lock()
    t0 = time.perf_counter()

    def submit(k):
        c = clients[k % len(clients)]
        for i in range(k, JOBS, 4):
            n = c.upload(harness.FIXTURE, request_id=f"{tag}-{i}").name
            with lock:
                names.append(n)

    threads = [threading.Thread(target=submit, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    submitted = time.perf_counter() - t0
    for n in names:
        job = clients[0].wait(n)
        assert job.state == harness.pb.JOB_STATE_SUCCEEDED, job
    total = time.perf_counter() - t0
    print(f"{label:28s} {JOBS / total * 60:7.0f} jobs/min  ({total:.1f} s; all submitted after "
          f"{submitted:.1f} s)")
    return JOBS / total * 60


def main():
    print(f"{JOBS} jobs per configuration, {os.cpu_count()} cores")
    results = {}
    with harness.Server(workers=2) as s:
        results["sqlite"] = run("sqlite, 1 server x 2 workers", [s])
    with pg_cluster.PgCluster() as pg:
        for replicas, workers in ((1, 2), (2, 1), (2, 2)):
            data = tempfile.mkdtemp()
            servers = [harness.Server("--store", pg.dsn, data_dir=data, workers=workers).start()
                       for _ in range(replicas)]
            try:
                label = f"pg, {replicas} replica(s) x {workers}"
                results[label] = run(label, servers)
            finally:
                for s in servers:
                    s.stop()
                shutil.rmtree(data, ignore_errors=True)
    base = results["sqlite"]
    print("ratios to the SQLite server: " +
          ", ".join(f"{k}: {v / base:.2f}" for k, v in results.items() if k != "sqlite"))


if __name__ == "__main__":
    main()
