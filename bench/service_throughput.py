#!/usr/bin/python3
"""Service throughput on loopback (issue 4, benchmark 6).

Uploads a 9 h two-marker recording (3 888 000 frames at 120 Hz, float C3D) with
`mocapnoise submit` and streams the same frames with `mocapnoise stream`, against a real
mocapnoised. Baselines measured in the same run on the same machine:
  * write + fsync of the same bytes to the same file system (what an upload must do anyway),
  * reading the recording locally (`mocapnoise inspect`), for the stream's frames/s.
Usage: /usr/bin/python3 bench/service_throughput.py [BUILD_DIR]   (best of 3 per figure)
"""

import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build")
os.environ.setdefault("MOCAPNOISED", os.path.join(BUILD, "server/mocapnoised"))
os.environ.setdefault("MOCAPNOISE_CLI", os.path.join(BUILD, "client/mocapnoise"))
os.environ.setdefault("MOCAPNOISE_PY_STUBS", os.path.join(BUILD, "python-stubs"))
sys.path.insert(0, os.path.join(ROOT, "tests/service"))
import harness  # noqa: E402

FRAMES = 3_888_000


def best(fn, n=3):
    return min(fn() for _ in range(n))


def timed(cmd, env=None):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def main():
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as d:
        rec = os.path.join(d, "9h.c3d")
        subprocess.run([harness.CLI_BIN, "simulate", "--h0", "1.4e-6", "--gm", "1.58e-2,0.1",
                        "--duration", "32400", "--rate", "120", "--markers", "2", "--seed", "9",
                        "-o", rec], check=True, capture_output=True)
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

        disk_s = best(write_fsync)
        read_s = best(lambda: timed([harness.CLI_BIN, "inspect", rec]))
        # A server whose queue does not run (workers busy elsewhere is not the point here):
        # one worker, and the jobs are cancelled right away so uploads are measured alone.
        with harness.Server(workers=1) as server:
            env = dict(os.environ, MOCAPNOISE_SERVER=server.addr)
            runs = iter(range(100))

            def upload():
                return timed([harness.CLI_BIN, "submit", rec, "--request-id",
                              f"bench-{next(runs)}", "--json"], env=env)

            upload_s = best(upload)

            def stream():
                return timed([harness.CLI_BIN, "stream", rec, "--batch", "4096", "--json"],
                             env=env)

            stream_s = best(stream)
        mb = size / 1e6
        print(f"recording: {mb:.1f} MB float C3D, {FRAMES} frames x 2 markers, {os.cpu_count()} cores")
        print(f"upload (mocapnoise submit, 1 MiB chunks, SHA-256 both ends, fsync): "
              f"{upload_s:.2f} s = {mb / upload_s:.0f} MB/s")
        print(f"  baseline write+fsync of the same bytes: {disk_s:.2f} s = {mb / disk_s:.0f} MB/s; "
              f"upload/baseline throughput ratio {disk_s / upload_s:.2f}")
        print(f"stream (mocapnoise stream, 4096 frames per message): {stream_s:.2f} s = "
              f"{FRAMES / stream_s / 1e6:.2f} M frames/s (incl. reading the C3D)")
        print(f"  baseline local read of the recording (mocapnoise inspect): {read_s:.2f} s = "
              f"{FRAMES / read_s / 1e6:.2f} M frames/s; stream/read ratio {read_s / stream_s:.2f}")


if __name__ == "__main__":
    main()
