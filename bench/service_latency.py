#!/usr/bin/python3
"""Service-hardening acceptance benchmarks: GetJob latency under load, upload and stream rates.

Prints figures (does not assert), each against a baseline measured in the same run on the
same machine, against real mocapnoised / mocapnoise binaries on loopback:
  1. GetJob latency under load. A server with --workers 2; 16 client threads each run
     `mocapnoise submit` in a loop (even threads a generated ~4 MB float C3D, odd threads
     tests/data/static_two_markers.c3d), so the 2 workers analyse the queued jobs, while one
     poller thread with its own channel calls GetJob on an existing job back-to-back for S s.
     Baseline: the same poller on the same server while it is idle. Also printed: uploads
     completed, and workers_busy / queue depth sampled with GetServerStatus.
     Goal: p99 <= 5 ms, max <= 50 ms. Second baseline, the machine's floor: how late a nice-0
     thread that sleeps 1 ms wakes up, measured beside the poller (a GetJob waits for at least
     two wake-ups: the server's and the client's). Third, the floor of gRPC itself:
     bench/getjob_floor_server answers GetJob with the same Job and does no work; the poller
     alternates between it and mocapnoised in 3 turns each, idle and under the same load.
  2. Upload throughput of a ~124 MB float C3D (3 888 000 frames x 2 markers, as
     earlier service throughput benchmark) with `mocapnoise submit`. Baseline: write + fsync of the
     same bytes to the same file system. Goal: >= 300 MB/s and >= 0.25 of write+fsync.
  3. StreamSamples ingest of the same frames with `mocapnoise stream --batch 4096`.
     Baseline: reading the recording locally (`mocapnoise inspect`).
     Goal: >= 2 M frames/s and >= 0.6 of the local read.
For 2 the best of N runs counts (N = 3; 1 with --quick); for 3 the best of 5 turns (1 with
--quick), each a local read and then a stream, so that both see the same machine. Each job is
cancelled right after its upload/stream, so the rates are of the transfer alone. Jobs uploaded by the
uploaders in 1 use the default analysis. The poller is a one-thread Python process of its own
and the uploaders are CLI processes, so no GIL hand-off (Python's 5 ms switch interval) is
part of the measured GetJob latency. --client-nice 19 runs the uploaders at nice 19: on a
2-core machine they stand in for clients on other machines (at nice 0 sixteen local client
processes take most of the CPU the server would answer with).
Usage: /usr/bin/python3 bench/service_latency.py [BUILD_DIR] [--seconds S] [--quick]
                                                 [--client-nice N] [--only latency|upload|stream]
                                                 [--server-session own] [--poller-session own]
       (S = seconds of polling under load, default 30; --quick: N = 1 and S = 10;
       --only: just that item, with its own baseline)
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("build", nargs="?", default=os.path.join(ROOT, "build"), help="build directory")
ap.add_argument("--seconds", type=float, default=None,
                help="seconds of GetJob polling under load (default 30, 10 with --quick)")
ap.add_argument("--quick", action="store_true", help="best of 1 and 10 s of polling")
ap.add_argument("--client-idle", action="store_true",
                help="run the 16 uploader processes under SCHED_IDLE: they only take CPU that "
                     "nothing else wants, closer still to clients on other machines")
ap.add_argument("--only", choices=["latency", "upload", "stream"],
                help="run only item 1 (latency), 2 (upload) or 3 (stream)")
ap.add_argument("--client-nice", type=int, default=0,
                help="nice value of the 16 uploader processes (19 stands in for clients on other "
                     "machines: on 2 cores, local clients otherwise take the server's CPU)")
ap.add_argument("--server-flag", action="append", default=[],
                help="extra flag of every mocapnoised the benchmark starts (repeatable), e.g. "
                     "--server-flag=--idle-timeout-s=30")
ap.add_argument("--server-session", choices=["own", "shared"], default="shared",
                help="shared (default): the latency item's mocapnoised (and the floor server) "
                     "run in the bench's session, sharing the CPU thread by thread with the 16 "
                     "clients; own: each in a session of its own, as systemd, Docker and "
                     "Kubernetes start a service, so with the kernel's autogroups it shares the "
                     "CPU as one group against every other session on the machine")
ap.add_argument("--poller-session", choices=["own", "shared"], default="shared",
                help="shared (default): the poller and the wake-up probe run in the bench's session "
                     "beside the 16 uploaders; own: each in a session of its own, as a status "
                     "query from another terminal or machine (with autogroups it then does not "
                     "queue behind the uploaders' group)")
ARGS = ap.parse_args()
BUILD = ARGS.build
os.environ.setdefault("MOCAPNOISED", os.path.join(BUILD, "server/mocapnoised"))
os.environ.setdefault("MOCAPNOISE_CLI", os.path.join(BUILD, "client/mocapnoise"))
os.environ.setdefault("MOCAPNOISE_PY_STUBS", os.path.join(BUILD, "python-stubs"))
sys.path.insert(0, os.path.join(ROOT, "tests/service"))
import harness  # noqa: E402
from harness import grpc  # noqa: E402

N = 1 if ARGS.quick else 3
STREAM_TURNS = 1 if ARGS.quick else 5  # item 3: alternating local reads and streams
SECONDS = ARGS.seconds if ARGS.seconds is not None else (10.0 if ARGS.quick else 30.0)
IDLE_SECONDS = min(SECONDS, 10.0)
CLIENTS = 16
FRAMES = 3_888_000  # 9 h at 120 Hz
LOAD_FLAGS = ["--max-queued", "100000", "--max-uploads", "64", "--max-uploads-per-room", "64"]


def best(fn, n=N):
    return min(fn() for _ in range(n))


def simulate(path, duration_s):
    subprocess.run([harness.CLI_BIN, "simulate", "--h0", "1.4e-6", "--gm", "1.58e-2,0.1",
                    "--duration", str(duration_s), "--rate", "120", "--markers", "2", "--seed",
                    "9", "-o", path], check=True, capture_output=True)


def run_json(cmd, env):
    """Runs a CLI command that prints a job as JSON; returns (seconds, job dict)."""
    t0 = time.perf_counter()
    p = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, env=env)
    return time.perf_counter() - t0, json.loads(p.stdout)


def settle(client, name):
    """Cancels a job and waits until it has ended, so the next run has the server to itself."""
    try:
        client.cancel(name)
    except grpc.RpcError:
        pass  # already finished
    client.wait(name, timeout_s=120)


def pct(sorted_vals, q):
    return sorted_vals[int(q * (len(sorted_vals) - 1))]


POLLER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import mocapnoise_client
c = mocapnoise_client.Client(sys.argv[2])
name, seconds = sys.argv[3], float(sys.argv[4])
c.get(name)  # connects
lat, errors = [], 0
end = time.perf_counter() + seconds
while True:
    t0 = time.perf_counter()
    try:
        c.get(name)
    except Exception:
        errors += 1
    t1 = time.perf_counter()
    lat.append(t1 - t0)
    if t1 >= end:
        break
json.dump({"lat": lat, "errors": errors}, sys.stdout)
"""


# The machine's own floor: how late a nice-0 thread that only sleeps 1 ms wakes up, measured
# while the poller runs. A GetJob needs at least two such wake-ups (the server's poller thread
# and the client's), so its p99 cannot be much below twice this p99 on the same machine.
WAKER = r"""
import json, sys, time
late, end = [], time.perf_counter() + float(sys.argv[1])
while time.perf_counter() < end:
    t0 = time.perf_counter()
    time.sleep(0.001)
    late.append(time.perf_counter() - t0 - 0.001)
json.dump(late, sys.stdout)
"""


def poll(addr, name, seconds):
    """GetJob back-to-back for `seconds` from a process of its own (one thread: no other
    thread's GIL hold, up to Python's 5 ms switch interval, lands in the figures), with the
    wake-up probe beside it; returns (sorted latencies s, errors, sorted wake-up lateness s)."""
    own = ARGS.poller_session == "own"
    waker = subprocess.Popen([sys.executable, "-c", WAKER, str(seconds)], stdout=subprocess.PIPE,
                             start_new_session=own)
    p = subprocess.run([sys.executable, "-c", POLLER, os.path.join(ROOT, "client", "python"),
                        addr, name, str(seconds)], check=True, stdout=subprocess.PIPE,
                       start_new_session=own)
    r = json.loads(p.stdout)
    late = json.loads(waker.communicate()[0])
    return sorted(r["lat"]), r["errors"], sorted(late)


def thread_sched(pid):
    """Per thread of `pid`: (name, nice, slice ns) -> (cpu ns, run-queue wait ns, timeslices)
    from /proc/PID/task/*/schedstat (how long the thread was runnable but not running)."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        base = f"/proc/{pid}/task/{tid}"
        try:
            name = open(f"{base}/comm").read().strip()
            nice = int(open(f"{base}/stat").read().rsplit(")", 1)[1].split()[16])
            run, wait, slices = (int(x) for x in open(f"{base}/schedstat").read().split())
            sl = next((int(line.split(":")[1]) for line in open(f"{base}/sched")
                       if line.startswith("se.slice")), 0)
        except (OSError, ValueError, StopIteration):
            continue  # the thread ended meanwhile
        out[tid] = ((name, nice, sl), (run, wait, slices))
    return out


def sched_delta(before, after):
    """thread_sched() difference by (name, nice, slice): cpu s, wait s, wait per timeslice."""
    groups = {}
    for tid, (key, (run, wait, n)) in after.items():
        r0, w0, n0 = before.get(tid, (key, (0, 0, 0)))[1]
        g = groups.setdefault(key, [0, 0, 0, 0])
        g[0] += run - r0
        g[1] += wait - w0
        g[2] += n - n0
        g[3] += 1
    return groups


ROUNDS = 3


def poll_both(server_addr, floor_addr, name, seconds):
    """The poller against mocapnoised and against the floor server (getjob_floor_server: a
    GetJob that does no work), in ROUNDS alternating turns of seconds/ROUNDS each, so both
    see the same load; returns the two poll() results, each over all its turns."""
    merged = {server_addr: ([], 0, []), floor_addr: ([], 0, [])}
    for _ in range(ROUNDS):
        for addr in (server_addr, floor_addr):
            lat, err, late = poll(addr, name, seconds / ROUNDS)
            acc = merged[addr]
            merged[addr] = (acc[0] + lat, acc[1] + err, acc[2] + late)
    return [(sorted(lat), err, sorted(late)) for lat, err, late in merged.values()]


class FloorServer:
    """bench/getjob_floor_server answering every GetJob with `job` (a Job proto), started in
    the same kind of session as mocapnoised."""

    def __init__(self, job, d):
        path = os.path.join(d, "floor-job.bin")
        with open(path, "wb") as f:
            f.write(job.SerializeToString())
        self.proc = subprocess.Popen([os.path.join(BUILD, "bench", "getjob_floor_server"), path],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     start_new_session=ARGS.server_session == "own")
        self.addr = "127.0.0.1:" + self.proc.stdout.readline().strip()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.proc.stdin.close()
        self.proc.wait(30)


def lat_line(lat):
    return (f"p50 {pct(lat, 0.5) * 1e3:.2f} ms, p99 {pct(lat, 0.99) * 1e3:.2f} ms, "
            f"max {lat[-1] * 1e3:.1f} ms over {len(lat)} calls")


def want(item):
    return ARGS.only in (None, item)


def bench_transfer(d, rec):
    """Items 2 and 3 (those --only asks for); the figures of one skipped are None."""
    size = os.path.getsize(rec)
    data = open(rec, "rb").read()

    def write_fsync():
        path = os.path.join(d, "copy.bin")
        t0 = time.perf_counter()
        with open(path, "wb") as f:
            for i in range(0, len(data), 1 << 20):
                f.write(data[i:i + (1 << 20)])
            f.flush()
            os.fsync(f.fileno())
        dt = time.perf_counter() - t0
        os.remove(path)
        return dt

    def inspect():
        t0 = time.perf_counter()
        subprocess.run([harness.CLI_BIN, "inspect", rec], check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0

    disk_s = best(write_fsync) if want("upload") else None
    del data
    dd = os.path.join(d, "transfer-server")
    os.mkdir(dd)
    with harness.Server(*ARGS.server_flag, workers=1, data_dir=dd) as server:
        env = dict(os.environ, MOCAPNOISE_SERVER=server.addr)
        c = server.client()
        runs = iter(range(1000))

        def upload():
            dt, job = run_json([harness.CLI_BIN, "submit", rec, "--request-id",
                                f"bench-upload-{next(runs)}", "--json"], env)
            settle(c, job["name"])
            return dt

        def stream():
            dt, job = run_json([harness.CLI_BIN, "stream", rec, "--batch", "4096", "--json"], env)
            if job.get("frames_received") != FRAMES:
                print(f"  (stream job reports {job.get('frames_received')} frames, not {FRAMES})")
            settle(c, job["name"])
            return dt

        upload_s = best(upload) if want("upload") else None
        read_s, stream_s = None, None
        if want("stream"):
            # Turns alternate, so the baseline and the stream see the same machine (its speed
            # here drifts by 2x within a minute); the best of each counts.
            reads, streams = [], []
            for _ in range(STREAM_TURNS):
                reads.append(inspect())
                streams.append(stream())
            read_s, stream_s = min(reads), min(streams)
        c.channel.close()
    shutil.rmtree(dd, ignore_errors=True)
    return size, disk_s, read_s, upload_s, stream_s


def bench_latency(d, small):
    big = os.path.join(d, "load-4mb.c3d")
    simulate(big, 1024)  # 122 880 frames x 2 markers, about 3.9 MB
    recs = [big, harness.FIXTURE]
    dd = os.path.join(d, "latency-server")
    os.mkdir(dd)
    with harness.Server(*LOAD_FLAGS, *ARGS.server_flag, workers=2, data_dir=dd,
                        new_session=ARGS.server_session == "own") as server:
        env = dict(os.environ, MOCAPNOISE_SERVER=server.addr)
        c0 = server.client()
        target = c0.upload(small, request_id="poll-target").name
        c0.wait(target, timeout_s=120)
        # A worker is counted busy a moment after its job's state is final.
        harness.eventually(lambda: c0.status().workers_busy == 0, timeout_s=10)
        idle_busy = c0.status().workers_busy
        floor = FloorServer(c0.get(target).proto, d)
        (idle_lat, idle_err, idle_wake), (floor_idle, _, _) = poll_both(
            server.addr, floor.addr, target, IDLE_SECONDS)
        idle_busy = max(idle_busy, c0.status().workers_busy)

        stop = threading.Event()
        lock = threading.Lock()
        done, busy_rejections, failures = [], [0], []

        def uploader(i):
            # The thread that forks and waits for the CLI stands in for the client too: at the
            # clients' nice value, so its fork+exec does not compete with the poller and the
            # server's RPC threads at nice 0 (Linux keeps a nice value per thread).
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), ARGS.client_nice)
            if ARGS.client_idle:
                os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # this thread only
            rec = recs[i % 2]
            k = 0
            while not stop.is_set():
                p = subprocess.run([harness.CLI_BIN, "submit", rec, "--request-id", f"load-{i}-{k}", "--json"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                   env=env)
                k += 1
                with lock:
                    if p.returncode == 0:
                        done.append((time.perf_counter(), os.path.getsize(rec)))
                    elif p.returncode == 5:
                        busy_rejections[0] += 1
                    else:
                        failures.append((p.returncode, p.stderr.strip()[-300:]))
                if p.returncode not in (0, 5):
                    time.sleep(0.5)

        samples = []

        def sampler():
            c = server.client()
            while not stop.is_set():
                try:
                    s = c.status()
                    samples.append((s.workers_busy, s.queue_depth))
                except grpc.RpcError:
                    pass
                stop.wait(0.25)
            c.channel.close()

        threads = [threading.Thread(target=uploader, args=(i,)) for i in range(CLIENTS)]
        threads.append(threading.Thread(target=sampler))
        for t in threads:
            t.start()
        time.sleep(1.0)  # let the uploads and the workers get going
        t_start = time.perf_counter()
        sched0 = thread_sched(server.proc.pid)
        (load_lat, load_err, load_wake), (floor_load, floor_err, _) = poll_both(
            server.addr, floor.addr, target, SECONDS)
        t_end = time.perf_counter()
        sched = sched_delta(sched0, thread_sched(server.proc.pid))
        stop.set()
        for t in threads:
            t.join(120)
        floor.__exit__()
        in_window = [sz for t, sz in done if t_start <= t <= t_end]
        c0.channel.close()
    shutil.rmtree(dd, ignore_errors=True)
    return dict(idle_lat=idle_lat, idle_err=idle_err, idle_busy=idle_busy, idle_wake=idle_wake,
                floor_idle=floor_idle, floor_load=floor_load, floor_err=floor_err, sched=sched,
                load_wake=load_wake,
                load_lat=load_lat, load_err=load_err, uploads=len(done),
                in_window=in_window, window_s=t_end - t_start, busy_rejections=busy_rejections[0], failures=failures,
                samples=samples, big_mb=os.path.getsize(big) / 1e6,
                small_mb=os.path.getsize(harness.FIXTURE) / 1e6)


def main():
    t_all = time.perf_counter()
    load = os.getloadavg()
    print(f"{os.cpu_count()} cores, load average {load[0]:.2f} at start; best of {N}; "
          f"GetJob polled {SECONDS:g} s under load, {IDLE_SECONDS:g} s idle", flush=True)
    with tempfile.TemporaryDirectory(prefix="service-latency-",
                                     dir=os.environ.get("TMPDIR")) as d:
        rec = os.path.join(d, "9h.c3d")
        size, disk_s, read_s, upload_s, stream_s = None, None, None, None, None
        if want("upload") or want("stream"):
            simulate(rec, 32400)
            size, disk_s, read_s, upload_s, stream_s = bench_transfer(d, rec)
            os.remove(rec)
        if want("latency"):
            print_latency(bench_latency(d, harness.FIXTURE))
    if want("upload"):
        print_upload(size, disk_s, upload_s)
    if want("stream"):
        print_stream(read_s, stream_s)
    print(f"\n(total {time.perf_counter() - t_all:.0f} s; load average at end "
          f"{os.getloadavg()[0]:.2f})")


def autogroups():
    try:
        return "on" if open("/proc/sys/kernel/sched_autogroup_enabled").read().strip() == "1" \
            else "off"
    except OSError:
        return "n/a"


def print_latency(r):
    lat, idle = r["load_lat"], r["idle_lat"]
    p99, mx = pct(lat, 0.99) * 1e3, lat[-1] * 1e3
    busy = [b for b, _ in r["samples"]]
    print("\n1. GetJob latency under load (--workers 2"
          + "".join(" " + f for f in ARGS.server_flag)
          + f", server in {'its own session' if ARGS.server_session == 'own' else 'the bench session'}"
          + f", poller in {'its own session' if ARGS.poller_session == 'own' else 'the bench session'}"
          + f" (autogroups {autogroups()}), "
          f"{CLIENTS} threads running `mocapnoise submit` at nice {ARGS.client_nice} in a loop: "
          f"{r['big_mb']:.1f} MB and {r['small_mb']:.2f} MB float C3D)")
    print(f"   under load: {lat_line(lat)}" + (f", {r['load_err']} errors" if r["load_err"] else ""))
    print(f"   idle baseline (same poller, same server, workers_busy {r['idle_busy']}): "
          f"{lat_line(idle)}" + (f", {r['idle_err']} errors" if r["idle_err"] else ""))
    fl = r["floor_load"]
    print(f"   floor server under load (a GetJob that does no work, same client, turns "
          f"alternating with the above): {lat_line(fl)}"
          + (f", {r['floor_err']} errors" if r["floor_err"] else ""))
    print(f"   floor server idle: {lat_line(r['floor_idle'])}")
    print(f"   mocapnoised / floor under load: p50 {pct(lat, 0.5) / pct(fl, 0.5):.2f}, "
          f"p99 {pct(lat, 0.99) / pct(fl, 0.99):.2f}, max {lat[-1] / fl[-1]:.2f}")
    for what, w in (("under load", r["load_wake"]), ("idle", r["idle_wake"])):
        print(f"   machine floor {what}: a nice-0 thread sleeping 1 ms wakes p50 "
              f"{pct(w, 0.5) * 1e3:.2f} ms, p99 {pct(w, 0.99) * 1e3:.2f} ms, "
              f"max {w[-1] * 1e3:.1f} ms late")
    print(f"   GetJob p99 / 2 x wake-up p99 under load: "
          f"{pct(lat, 0.99) / (2 * pct(r['load_wake'], 0.99)):.2f}")
    print(f"   load/idle ratio: p50 {pct(lat, 0.5) / pct(idle, 0.5):.1f}x, "
          f"p99 {pct(lat, 0.99) / pct(idle, 0.99):.1f}x, max {lat[-1] / idle[-1]:.1f}x")
    win_mb = sum(r["in_window"]) / 1e6
    print(f"   uploads completed: {r['uploads']} in all, {len(r['in_window'])} during the "
          f"{r['window_s']:.0f} s of polling ({win_mb:.0f} MB, "
          f"{win_mb / r['window_s']:.0f} MB/s aggregate); "
          f"RESOURCE_EXHAUSTED {r['busy_rejections']}, other failures {len(r['failures'])}")
    if r["failures"]:
        print(f"   first failure: exit {r['failures'][0][0]}: {r['failures'][0][1]}")
    if busy:
        print(f"   workers_busy over {len(busy)} GetServerStatus samples: mean "
              f"{sum(busy) / len(busy):.2f} of 2, both busy in "
              f"{100 * sum(b == 2 for b in busy) / len(busy):.0f}%, max queue depth "
              f"{max(q for _, q in r['samples'])}")
    print("   mocapnoised threads during the load window (/proc schedstat: runnable but "
          "waiting for a core):")
    for (name, nice, sl), (run, wait, n, count) in sorted(r["sched"].items(),
                                                          key=lambda kv: -kv[1][0]):
        if run < 1e7:
            continue  # under 10 ms of CPU: not worth a line
        print(f"     {count:3d} x {name:16s} nice {nice:3d} slice {sl / 1e3:6.0f} us: "
              f"cpu {run / 1e9:6.2f} s, waited {wait / 1e9:6.2f} s, "
              f"{wait / max(n, 1) / 1e3:7.0f} us per wait over {n} timeslices")
    print(f"   goal p99 <= 5 ms and max <= 50 ms: "
          f"{'met' if p99 <= 5 and mx <= 50 else 'NOT met'}")


def print_upload(size, disk_s, upload_s):
    mb = size / 1e6
    up_rate, disk_rate = mb / upload_s, mb / disk_s
    print(f"\n2. Upload throughput (mocapnoise submit, {mb:.1f} MB float C3D, "
          f"{FRAMES} frames x 2 markers)")
    print(f"   upload: {upload_s:.2f} s = {up_rate:.0f} MB/s")
    print(f"   baseline write+fsync of the same bytes: {disk_s:.2f} s = {disk_rate:.0f} MB/s; "
          f"ratio {disk_s / upload_s:.2f}")
    print(f"   goal >= 300 MB/s and >= 0.25 of write+fsync: "
          f"{'met' if up_rate >= 300 and disk_s / upload_s >= 0.25 else 'NOT met'}")


def print_stream(read_s, stream_s):
    fps, read_fps = FRAMES / stream_s / 1e6, FRAMES / read_s / 1e6
    print("\n3. StreamSamples ingest (mocapnoise stream --batch 4096, same recording)")
    print(f"   stream: {stream_s:.2f} s = {fps:.2f} M frames/s (incl. reading the C3D)")
    print(f"   baseline local read (mocapnoise inspect): {read_s:.2f} s = "
          f"{read_fps:.2f} M frames/s; ratio {read_s / stream_s:.2f}")
    print(f"   goal >= 2 M frames/s and >= 0.6 of the local read: "
          f"{'met' if fps >= 2 and read_s / stream_s >= 0.6 else 'NOT met'}")


if __name__ == "__main__":
    main()
