"""Issue 5 acceptance 1 and 2: /metrics moves after a submission; watch-dir submits each
completely written file exactly once, across restarts of the watcher."""

import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest
import urllib.request

import harness
from harness import FIXTURE, pb


def scrape(port, path="/metrics"):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10) as r:
        return r.status, r.read().decode()


def metric(text, name):
    """Sum of a metric's samples (over its labels), None when absent."""
    values = [float(line.split()[-1]) for line in text.splitlines()
              if line.startswith(name + " ") or line.startswith(name + "{")]
    return sum(values) if values else None


class MetricsTest(unittest.TestCase):
    def test_job_counters_move_after_a_submission(self):
        admin = harness.free_port()
        with harness.Server("--admin-listen", f"127.0.0.1:{admin}") as s:
            status, before = scrape(admin)
            self.assertEqual(status, 200)
            self.assertEqual(metric(before, "mocapnoise_jobs_submitted_total"), 0)
            rc, out, err = s.cli("submit", FIXTURE, "--wait")
            self.assertEqual(rc, 0, err)
            _, after = scrape(admin)
            self.assertEqual(metric(after, "mocapnoise_jobs_submitted_total"), 1)
            self.assertIn('mocapnoise_jobs_finished_total{state="SUCCEEDED"} 1', after)
            self.assertIn('mocapnoise_jobs{state="SUCCEEDED"} 1', after)
            self.assertEqual(metric(after, "mocapnoise_upload_bytes_total"),
                             os.path.getsize(FIXTURE))
            self.assertIn('mocapnoise_rpcs_total{code="OK",method="UploadRecording"} 1', after)
            self.assertEqual(metric(after, "mocapnoise_analysis_duration_seconds_count"), 1)
            self.assertIn("mocapnoise_queue_depth 0", after)
            self.assertEqual(scrape(admin, "/healthz")[0], 200)
            self.assertEqual(scrape(admin, "/readyz")[0], 200)


class HealthPortTest(unittest.TestCase):
    def test_plaintext_health_only_port(self):
        import health_pb2
        import health_pb2_grpc
        port = harness.free_port()
        with harness.Server("--health-listen", f"127.0.0.1:{port}") as s:
            ch = harness.grpc.insecure_channel(f"127.0.0.1:{port}")
            stub = health_pb2_grpc.HealthStub(ch)
            for service in ("", "mocapnoise.v1.NoiseAnalysisService"):
                r = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=10)
                self.assertEqual(r.status, health_pb2.HealthCheckResponse.SERVING)
            # Only health: the API is not reachable in plaintext through it.
            api = harness.mocapnoise_client.pb_grpc.NoiseAnalysisServiceStub(ch)
            code, _ = harness.rpc_code(lambda: api.GetServerStatus(
                pb.GetServerStatusRequest(), timeout=10))
            self.assertEqual(code, harness.grpc.StatusCode.UNIMPLEMENTED)


class WatchDirTest(unittest.TestCase):
    def start_watcher(self, server, d):
        return subprocess.Popen(
            [harness.CLI_BIN, "watch-dir", d, "--settle", "1", "--interval", "0.2",
             "--server", server.addr], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def stop_watcher(self, p):
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
        self.assertEqual(p.returncode, 0, err)
        return out

    def wait_jobs(self, client, n, timeout_s=60):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            jobs = client.list()
            if len(jobs) >= n:
                return jobs
            time.sleep(0.2)
        return client.list()

    def test_each_file_once_including_a_slow_writer_and_restarts(self):
        data = open(FIXTURE, "rb").read()
        with harness.Server() as s, tempfile.TemporaryDirectory() as d:
            c = s.client()
            w = self.start_watcher(s, d)
            shutil.copy(FIXTURE, os.path.join(d, "a.c3d"))
            with open(os.path.join(d, "a.c3d.labels"), "w") as f:
                f.write("# sidecar\ncamera_set=T40x10\n")
            with open(os.path.join(d, "notes.txt"), "w") as f:
                f.write("not a recording")
            # b.c3d is written in 12 pieces 0.3 s apart (3.6 s, longer than the settle time).
            with open(os.path.join(d, "b.c3d"), "wb") as f:
                step = len(data) // 12 + 1
                for i in range(0, len(data), step):
                    f.write(data[i:i + step])
                    f.flush()
                    time.sleep(0.3)
            jobs = self.wait_jobs(c, 2)
            time.sleep(2)  # nothing more may arrive
            jobs = c.list()
            self.assertEqual(sorted(j.file_name for j in jobs), ["a.c3d", "b.c3d"])
            for j in jobs:
                self.assertEqual(j.size_bytes, len(data), f"{j.file_name} sent complete")
                self.assertEqual(c.wait(j.name).state, pb.JOB_STATE_SUCCEEDED)
            a = [j for j in jobs if j.file_name == "a.c3d"][0]
            self.assertEqual(dict(a.labels), {"camera_set": "T40x10"})
            out = self.stop_watcher(w)
            self.assertEqual(out.count("submitted"), 2, out)

            # Restart: nothing is resubmitted; a new file is.
            w = self.start_watcher(s, d)
            time.sleep(1.5)
            shutil.copy(FIXTURE, os.path.join(d, "c.c3d"))
            jobs = self.wait_jobs(c, 3)
            time.sleep(2)
            out = self.stop_watcher(w)
            self.assertEqual(out.count("submitted"), 1, out)
            self.assertIn("c.c3d", out)
            self.assertEqual(len(c.list()), 3)

            # Even with its state file lost, a watcher creates no new jobs: the request ids
            # derive from the files' contents, so the server returns the existing ones.
            os.remove(os.path.join(d, ".mocapnoise-submitted.jsonl"))
            p = subprocess.run([harness.CLI_BIN, "watch-dir", d, "--settle", "0.5", "--interval",
                                "0.2", "--once", "--server", s.addr],
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual(p.stdout.count("submitted"), 3)
            self.assertEqual(len(c.list()), 3, "exactly once")


if __name__ == "__main__":
    unittest.main(verbosity=2)
