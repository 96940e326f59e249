"""Issue 5 reliability: a bounded soak. The server takes a stream of mixed good and malformed
requests on loopback; it must not crash, every good job must complete, and its memory must stay
flat. SOAK_SECONDS (default 45; the documented long run is 300) sets the length."""

import hashlib
import os
import random
import statistics
import tempfile
import threading
import time
import unittest
import uuid

import harness
from harness import FIXTURE, grpc, pb

SECONDS = float(os.environ.get("SOAK_SECONDS", "45"))


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class SoakTest(unittest.TestCase):
    def test_mixed_traffic_memory_flat_no_crash_every_good_job_done(self):
        rnd = random.Random(7)
        data = open(FIXTURE, "rb").read()
        good_names, errors = [], []
        with harness.Server(workers=2) as s, tempfile.TemporaryDirectory() as d:
            garbage = os.path.join(d, "garbage.c3d")
            with open(garbage, "wb") as f:
                f.write(bytes(rnd.getrandbits(8) for _ in range(200000)))
            truncated = os.path.join(d, "truncated.c3d")
            with open(truncated, "wb") as f:
                f.write(data[:600])  # cut inside the parameter section
            c = s.client()
            stop = threading.Event()
            samples = []

            def sampler():
                while not stop.is_set():
                    samples.append((time.monotonic(), rss_kib(s.proc.pid)))
                    time.sleep(0.5)

            def bad_request(kind):
                h = pb.UploadHeader(upload_id=uuid.uuid4().hex, request_id=uuid.uuid4().hex,
                                    file_name="x.c3d", format=pb.RECORDING_FORMAT_AUTO)
                msgs = {
                    "no_header": [pb.UploadRecordingRequest(chunk=pb.UploadChunk(data=b"x"))],
                    "bad_format": [pb.UploadRecordingRequest(header=pb.UploadHeader(
                        upload_id=h.upload_id, request_id=h.request_id, file_name="x",
                        format=77))],
                    "gap": [pb.UploadRecordingRequest(header=h), pb.UploadRecordingRequest(
                        chunk=pb.UploadChunk(offset_bytes=10, data=b"abc"))],
                    "checksum": [pb.UploadRecordingRequest(header=h),
                                 pb.UploadRecordingRequest(chunk=pb.UploadChunk(data=data)),
                                 pb.UploadRecordingRequest(trailer=pb.UploadTrailer(
                                     total_size_bytes=len(data), sha256_hex="0" * 64))],
                    "bad_spec": [pb.UploadRecordingRequest(header=pb.UploadHeader(
                        upload_id=h.upload_id, request_id=h.request_id, file_name="x.c3d",
                        format=pb.RECORDING_FORMAT_AUTO,
                        spec=pb.AnalysisSpec(taus="per-decade:0")))],
                }[kind]
                try:
                    c.stub.UploadRecording(iter(msgs), timeout=30)
                    errors.append(f"{kind} was accepted")
                except grpc.RpcError as e:
                    if e.code() in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.INTERNAL,
                                    grpc.StatusCode.UNKNOWN):
                        errors.append(f"{kind}: {e.code()} {e.details()}")

            t = threading.Thread(target=sampler)
            t.start()
            start = time.monotonic()
            i = 0
            failing = []
            while time.monotonic() - start < SECONDS:
                i += 1
                r = rnd.random()
                try:
                    if r < 0.3:
                        good_names.append(c.upload(FIXTURE, request_id=f"good-{i}").name)
                    elif r < 0.4:
                        failing.append(c.upload(rnd.choice([garbage, truncated]),
                                                request_id=f"bad-file-{i}").name)
                    elif r < 0.75:
                        bad_request(rnd.choice(["no_header", "bad_format", "gap", "checksum",
                                                "bad_spec"]))
                    elif r < 0.8 and good_names:
                        c.stub.WaitJob(pb.WaitJobRequest(name=rnd.choice(good_names),
                                                         timeout={"nanos": 1000000}))
                    else:
                        c.list(page_size=20)
                        if good_names:
                            c.get(rnd.choice(good_names))
                except grpc.RpcError as e:
                    errors.append(f"request {i}: {e.code()} {e.details()}")
            for n in good_names:
                job = c.wait(n, timeout_s=300)
                if job.state != pb.JOB_STATE_SUCCEEDED:
                    errors.append(f"{n}: {job.state} {job.error.message}")
            for n in failing:
                job = c.wait(n, timeout_s=300)
                if job.state != pb.JOB_STATE_FAILED:
                    errors.append(f"{n} (a corrupt file) ended {job.state}")
            stop.set()
            t.join()
            self.assertIsNone(s.proc.poll(), "the server is still running")
            self.assertEqual(errors, [])
            # Memory: the median RSS of the last quarter against the second quarter (after
            # warm-up: thread pools, caches).
            n = len(samples)
            q2 = statistics.median(r for _, r in samples[n // 4:n // 2])
            q4 = statistics.median(r for _, r in samples[3 * n // 4:])
            print(f"\nsoak {SECONDS:.0f} s: {i} requests, {len(good_names)} good jobs, "
                  f"{len(failing)} corrupt files; RSS {q2 / 1024:.1f} MiB -> {q4 / 1024:.1f} MiB "
                  f"(max {max(r for _, r in samples) / 1024:.1f} MiB)")
            self.assertGreater(len(good_names), 10)
            self.assertLess(q4, q2 * 1.25 + 8 * 1024, "memory stays flat")


if __name__ == "__main__":
    unittest.main(verbosity=2)
