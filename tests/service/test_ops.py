"""Issue 5 acceptance 1 and 2: /metrics moves after a submission; watch-dir submits each
completely written file exactly once, across restarts of the watcher. Real recordings: a walking
trial is reported by watch-dir instead of filed as noise, and submit --wait exits 6 for it."""

import json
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



def walking_trial(path):
    """A recording whose markers move (a 5 mm/s drift over 20 s, ~170 mm): not_static."""
    rc, out, err = harness.cli("simulate", "--h0", "1e-4", "--drift", "5", "--duration", "20",
                               "--seed", "3", "-o", path)
    assert rc == 0, err


class NotStaticTest(unittest.TestCase):
    """A walking trial is reported as motion, not filed as noise (README "Real recordings")."""

    def test_watch_dir_reports_a_walking_trial_instead_of_submitting_it(self):
        with harness.Server() as s, tempfile.TemporaryDirectory() as d:
            shutil.copy(FIXTURE, os.path.join(d, "static.c3d"))
            walking_trial(os.path.join(d, "walk.c3d"))
            args = [harness.CLI_BIN, "watch-dir", d, "--settle", "0.3", "--interval", "0.1",
                    "--once", "--server", s.addr]
            p = subprocess.run(args, capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("not static, not submitted: walk.c3d", p.stdout)
            self.assertIn("--allow-motion", p.stdout)
            self.assertIn("submitted static.c3d", p.stdout)
            c = s.client()
            self.assertEqual([j.file_name for j in c.list()], ["static.c3d"])
            with open(os.path.join(d, ".mocapnoise-submitted.jsonl")) as f:
                lines = [json.loads(line) for line in f]
            walk = [x for x in lines if x["file"] == "walk.c3d"]
            self.assertEqual(len(walk), 1)
            self.assertGreater(walk[0]["not_static"]["max_displacement_mm"], 50)
            self.assertEqual(walk[0]["not_static"]["limit_mm"], 5)
            self.assertNotIn("job", walk[0])
            # Reported once: the next pass neither reports nor submits it again.
            p = subprocess.run(args, capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertNotIn("walk.c3d", p.stdout)
            # --json: one line naming the verdict.
            os.remove(os.path.join(d, ".mocapnoise-submitted.jsonl"))
            p = subprocess.run(args + ["--json"], capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            docs = [json.loads(line) for line in p.stdout.splitlines()]
            verdicts = [x for x in docs if x.get("file") == "walk.c3d"]
            self.assertEqual(len(verdicts), 1, p.stdout)
            self.assertEqual(verdicts[0]["static_check"], "not_static")
            self.assertIn("moved", verdicts[0]["reason"])
            # With --allow-motion it is submitted like any other recording.
            os.remove(os.path.join(d, ".mocapnoise-submitted.jsonl"))
            p = subprocess.run(args + ["--allow-motion"], capture_output=True, text=True,
                               timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIn("submitted walk.c3d", p.stdout)

    def test_submit_wait_exits_6_for_a_walking_trial(self):
        with harness.Server() as s, tempfile.TemporaryDirectory() as d:
            walk = os.path.join(d, "walk.c3d")
            walking_trial(walk)
            rc, out, err = s.cli("submit", walk, "--wait", "--json")
            self.assertEqual(rc, 6, err)
            doc = json.loads(out)
            self.assertEqual(doc["static_check"]["verdict"], "not_static")
            self.assertGreater(doc["static_check"]["max_displacement_mm"], 50)
            # The static fixture exits 0; the walking trial with --allow-motion too.
            rc, _, err = s.cli("submit", FIXTURE, "--wait")
            self.assertEqual(rc, 0, err)
            rc, out, err = s.cli("submit", walk, "--wait", "--allow-motion", "--json")
            self.assertEqual(rc, 0, err)
            self.assertTrue(json.loads(out)["static_check"]["allow_motion"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
