"""Issue 6 acceptance 2-4: several mocapnoised replicas on one PostgreSQL (started here on
127.0.0.1), sharing a data directory; nginx grpc_pass in front of them."""

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
import unittest

import harness
from harness import FIXTURE, grpc, pb

sys.path.insert(0, os.path.join(harness.ROOT, "tests", "support"))
import pg_cluster  # noqa: E402

LEASE_S = "3"
LONG_SPEC = {"fit": "sa-aco", "bootstrap": 400}  # several seconds of fitting
# Sanitized builds fit several times slower (scripts/test-sanitize.sh); the waits for a job
# scale with them, within ctest's 900 s.
JOB_WAIT_S = 120 * min(float(os.environ.get("MOCAPNOISE_TEST_TIME_SCALE", "1")), 6)


def results_by_job(pg):
    import subprocess as sp
    out = sp.run(["/usr/lib/postgresql/15/bin/psql", pg.dsn, "-At", "-c",
                  "SELECT job_id, count(*) FROM results GROUP BY job_id"],
                 capture_output=True, text=True, check=True).stdout
    return {int(a): int(b) for a, b in (l.split("|") for l in out.split())}


def succeeded_on(server):
    return set(int(m) for m in re.findall(r"job (\d+) room=\S+: succeeded", server.log()))


@unittest.skipUnless(pg_cluster.available(), "PostgreSQL 15 is not installed")
class ReplicasTest(unittest.TestCase):
    def setUp(self):
        self.pg = pg_cluster.PgCluster().start()
        self.data = tempfile.mkdtemp(prefix="mocapnoise-shared-")
        self.servers = []

    def tearDown(self):
        for s in self.servers:
            try:
                s.stop()
            except Exception:
                pass
        self.pg.stop()
        shutil.rmtree(self.data, ignore_errors=True)

    def replica(self, *flags, workers=1, env=None, lease_s=LEASE_S):
        s = harness.Server("--store", self.pg.dsn, "--lease-s", lease_s, *flags,
                           data_dir=self.data, workers=workers, env=env)
        s.log_path = os.path.join(self.data, f"server-{s.port}.log")
        self.servers.append(s.start())
        return s

    def running_on(self, job_name, timeout_s=30):
        """The replica whose worker runs the job (from its log)."""
        job_id = job_name.split("/")[1]
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for s in self.servers:
                if re.search(rf"job {job_id} room=\S+ attempt=\d+: analysing", s.log()):
                    return s
            time.sleep(0.05)
        raise AssertionError(f"{job_name} never started")

    def test_two_hundred_jobs_each_completed_once_on_both_replicas(self):
        a, b = self.replica(), self.replica()
        ca, cb = a.client(), b.client()
        names = []
        for i in range(200):
            c = ca if i % 2 else cb
            names.append(c.upload(FIXTURE, spec={"taus": "decade"}, request_id=f"bulk-{i}").name)
        self.assertEqual(len(set(names)), 200)
        for n in names:
            self.assertEqual(ca.wait(n).state, pb.JOB_STATE_SUCCEEDED, n)
        counts = results_by_job(self.pg)
        self.assertEqual(len(counts), 200)
        self.assertEqual(set(counts.values()), {1}, "one result row per job")
        harness.eventually(lambda: len(succeeded_on(a) | succeeded_on(b)) >= 200)
        on_a, on_b = succeeded_on(a), succeeded_on(b)
        self.assertEqual(len(on_a & on_b), 0, "no job completed on both")
        self.assertEqual(len(on_a | on_b), 200)
        self.assertGreater(len(on_a), 20, "work spread over both replicas")
        self.assertGreater(len(on_b), 20, "work spread over both replicas")
        print(f"\n200 jobs: {len(on_a)} on replica A, {len(on_b)} on replica B")

    def test_sigkill_mid_fit_is_finished_by_the_other_replica_once(self):
        a, b = self.replica(), self.replica()
        job = a.client().upload(FIXTURE, spec=LONG_SPEC, request_id="killed")
        victim = self.running_on(job.name)
        survivor = b if victim is a else a
        c = survivor.client()
        # Progress of the job running on the victim is visible through the survivor.
        deadline = time.monotonic() + 30
        while c.get(job.name).progress_fraction <= 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertGreater(c.get(job.name).progress_fraction, 0)
        victim.kill()
        done = c.wait(job.name, timeout_s=JOB_WAIT_S)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        self.assertEqual(done.attempt, 2)
        self.assertEqual(results_by_job(self.pg), {int(job.name.split("/")[1]): 1})
        self.assertIn("whose worker stopped renewing its lease", survivor.log())

    def test_a_stream_open_on_a_killed_replica_ends_failed_not_receiving(self):
        # A stream's job is RECEIVING while its replica takes the frames; with a shared store
        # nothing ended it when that replica died (only RUNNING jobs had a lease), so it stayed
        # RECEIVING for ever. The receiving replica now renews a lease the survivor rescues.
        a, b = self.replica(), self.replica()
        header = pb.StreamSamplesRequest(header=pb.StreamHeader(
            request_id="stream-on-a", markers=["A"], rate_hz=100.0, name="live"))
        batches = threading.Event()

        def messages():
            yield header
            first = 0
            while not batches.is_set():
                yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                    first_frame=first, positions_mm=[0.1 * (first % 7), 1.0, 2.0] * 10))
                first += 10
                time.sleep(0.2)

        stub = a.client().stub
        call = threading.Thread(target=lambda: self._ignore(lambda: stub.StreamSamples(
            messages(), timeout=120)))
        call.start()
        self.addCleanup(call.join)
        self.addCleanup(batches.set)
        c = b.client()
        job = harness.eventually(lambda: [j for j in c.list() if j.file_name == "live"],
                                 timeout_s=20)
        self.assertTrue(job, "the stream's job never showed up")
        name = job[0].name
        # Held past several leases while its replica lives: renewed, not rescued.
        time.sleep(3 * float(LEASE_S))
        self.assertEqual(c.get(name).state, pb.JOB_STATE_RECEIVING, c.get(name).error.message)
        a.kill()
        batches.set()
        deadline = time.monotonic() + 10 * float(LEASE_S) + 30
        while c.get(name).state == pb.JOB_STATE_RECEIVING and time.monotonic() < deadline:
            time.sleep(0.2)
        done = c.get(name)
        self.assertEqual(done.state, pb.JOB_STATE_FAILED, "still RECEIVING after its replica died")
        self.assertIn("stream", done.error.message)
        self.assertIn("again", done.error.message)
        # Its spool in the shared data directory went with no replica (outside tester,
        # session 35: stream-N.part outlived restarts); a replica's start sweeps it.
        spool = os.path.join(self.data, "uploads", name.replace("jobs/", "stream-") + ".part")
        a.start()
        harness.eventually(lambda: not os.path.exists(spool), timeout_s=20)
        self.assertFalse(os.path.exists(spool), "the ended stream's spool stayed")

    def test_a_replica_that_lost_its_streams_lease_ends_the_stream(self):
        # Outside tester, session 35: A frozen (SIGSTOP) past its lease, B failed the stream's
        # job; A, resumed, took more frames and its close returned OK with the FAILED job (and
        # stored a recording for it). A now sees that the job is no longer RECEIVING.
        a, b = self.replica(), self.replica()
        stop = threading.Event()

        def messages():
            yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                request_id="frozen-a", markers=["A"], rate_hz=100.0, name="frozen"))
            first = 0
            while not stop.is_set() and first < 100_000:
                yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                    first_frame=first, positions_mm=[0.1 * (first % 7), 1.0, 2.0] * 10))
                first += 10
                time.sleep(0.05)

        t, outcome = harness.stream_in_background(a.client().stub, messages(), timeout_s=180)
        self.addCleanup(t.join)
        self.addCleanup(stop.set)
        job = harness.eventually(lambda: [j for j in a.client().list()
                                          if j.file_name == "frozen" and j.frames_received],
                                 timeout_s=20)
        self.assertTrue(job)
        name = job[0].name
        c = b.client()
        a.proc.send_signal(signal.SIGSTOP)
        try:
            deadline = time.monotonic() + 10 * float(LEASE_S) + 30
            while c.get(name).state == pb.JOB_STATE_RECEIVING and time.monotonic() < deadline:
                time.sleep(0.2)
        finally:
            a.proc.send_signal(signal.SIGCONT)
        self.assertEqual(c.get(name).state, pb.JOB_STATE_FAILED)
        t.join(timeout=10 * float(LEASE_S) + 30)
        self.assertFalse(t.is_alive(), "A went on taking the stream of a job B had failed")
        self.assertEqual(outcome["code"], grpc.StatusCode.ABORTED, outcome)
        self.assertIn("no longer receiving", outcome["details"])
        self.assertEqual(c.get(name).state, pb.JOB_STATE_FAILED)
        recording = os.path.join(self.data, "recordings",
                                 name.replace("jobs/", "stream-") + ".mnframes")
        self.assertFalse(os.path.exists(recording))

    def test_cancel_job_on_another_replica_ends_the_stream(self):
        # CancelJob through B marked the job CANCELLED, while A went on taking the stream's
        # frames for 45 s and, at the close, stored its recording for the cancelled job.
        a, b = self.replica(lease_s="30"), self.replica(lease_s="30")
        stop = threading.Event()

        def messages():
            yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                request_id="cancel-via-b", markers=["A"], rate_hz=100.0, name="live-b"))
            first = 0
            while not stop.is_set() and first < 200_000:
                yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                    first_frame=first, positions_mm=[0.1 * (first % 7), 1.0, 2.0] * 100))
                first += 100
                time.sleep(0.02)

        t, outcome = harness.stream_in_background(a.client().stub, messages(), timeout_s=120)
        self.addCleanup(t.join)
        self.addCleanup(stop.set)
        cb = b.client()
        # A (receiving) counts the frames in memory; B reads the store, which has them once a
        # block is on disk or the stream has ended.
        job = harness.eventually(lambda: [j for j in a.client().list() if j.file_name == "live-b"
                                          and j.frames_received > 0], timeout_s=20)
        self.assertTrue(job, "the stream's job never showed up")
        cancelled_at = time.monotonic()
        cb.cancel(job[0].name)
        t.join(timeout=30)
        self.assertFalse(t.is_alive(), "A kept taking the stream after CancelJob on B")
        self.assertEqual(outcome["code"], grpc.StatusCode.CANCELLED, outcome)
        self.assertIn("CancelJob", outcome["details"])
        # Well within a lease (30 s): B's cancel reaches A as a notification.
        self.assertLess(outcome["at"] - cancelled_at, 10)
        done = cb.get(job[0].name)
        self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
        self.assertGreater(done.frames_received, 0)
        recording = os.path.join(self.data, "recordings",
                                 job[0].name.replace("jobs/", "stream-") + ".mnframes")
        self.assertFalse(os.path.exists(recording), "a cancelled stream's recording was stored")

    @staticmethod
    def _ignore(call):
        try:
            call()
        except grpc.RpcError:
            pass  # the replica was killed under it

    def test_a_replica_killed_from_outside_spends_no_attempt(self):
        # With --max-attempts 1 the SIGKILLed replica's expired lease used to fail the job
        # ("stopped answering 1 times"): a kill is not the job's fault.
        a, b = self.replica("--max-attempts", "1"), self.replica("--max-attempts", "1")
        job = a.client().upload(FIXTURE, spec=LONG_SPEC, request_id="killed-once")
        victim = self.running_on(job.name)
        survivor = b if victim is a else a
        victim.kill()
        done = survivor.client().wait(job.name, timeout_s=JOB_WAIT_S)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        self.assertEqual(done.attempt, 2)

    def test_a_job_that_crashes_every_replica_is_failed_after_its_attempts(self):
        # The poison-job guard still holds on a shared store: each replica the job crashes
        # records it, and the rescue of its lease counts the attempt.
        poison = os.path.join(self.data, "poison.c3d")
        shutil.copyfile(FIXTURE, poison)
        env = {"MOCAPNOISED_TEST_CRASH_ON_FILE": "poison.c3d"}
        a = self.replica("--max-attempts", "2", env=env)
        b = self.replica("--max-attempts", "2", env=env)
        try:
            job_name = a.client().upload(poison, spec={"fit": "none"}, request_id="poison").name
        except harness.mocapnoise_client.Unavailable:
            # The job is stored before the reply leaves, and a worker may crash the replica
            # first: then the name is read back below, once a replica runs again.
            job_name = None
        deadline = time.monotonic() + 60
        while (a.proc.poll() is None or b.proc.poll() is None) and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertEqual((a.proc.poll(), b.proc.poll()), (-6, -6),
                         "the job crashed the first replica, then the one that rescued it")
        a.start()  # rescues the second lease once it expires: the last attempt is spent
        c = a.client()
        if job_name is None:
            job_name = [j.name for j in c.list() if j.file_name == "poison.c3d"][0]
        deadline = time.monotonic() + 30
        got = c.get(job_name)
        while got.state != pb.JOB_STATE_FAILED and time.monotonic() < deadline:
            time.sleep(0.1)
            self.assertIsNone(a.proc.poll(), "the job crashed a third time:\n" + a.log()[-3000:])
            got = c.get(job_name)
        self.assertEqual(got.state, pb.JOB_STATE_FAILED, a.log()[-2000:])
        self.assertIn("poison", got.error.message)
        self.assertEqual(got.attempt, 2)

    def test_cancel_on_one_replica_stops_the_fit_on_the_other(self):
        a, b = self.replica(), self.replica()
        job = a.client().upload(FIXTURE, spec=LONG_SPEC, request_id="cancel-me")
        runner = self.running_on(job.name)
        other = b if runner is a else a
        events = []
        watch = threading.Thread(target=lambda: events.extend(
            ev.job for ev in other.client().stub.WatchJob(pb.WatchJobRequest(name=job.name))))
        watch.start()
        time.sleep(0.5)
        t0 = time.monotonic()
        self.assertTrue(other.client().cancel(job.name).cancel_requested)
        done = other.client().wait(job.name, timeout_s=60)
        stopped_s = time.monotonic() - t0
        self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
        self.assertLess(stopped_s, 30)
        line = f"job {job.name.split('/')[1]} room=default: cancelled"
        harness.eventually(lambda: line in runner.log())
        self.assertIn(line, runner.log())
        watch.join(30)
        self.assertEqual(events[-1].state, pb.JOB_STATE_CANCELLED,
                         "a watcher on the other replica sees the end")
        self.assertTrue(any(e.state == pb.JOB_STATE_RUNNING for e in events))

    @unittest.skipUnless(shutil.which("nginx"), "nginx is not installed")
    def test_nginx_in_front_is_one_service_and_survives_a_replica(self):
        a, b = self.replica(), self.replica()
        port = harness.free_port()
        d = tempfile.mkdtemp(prefix="mocapnoise-nginx-")
        conf = os.path.join(d, "nginx.conf")
        user = "user root;" if os.geteuid() == 0 else ""
        with open(conf, "w") as f:
            f.write(textwrap.dedent(f"""
                {user}
                daemon off;
                master_process off;
                worker_processes 1;
                pid {d}/nginx.pid;
                error_log {d}/error.log warn;
                events {{ worker_connections 256; }}
                http {{
                  access_log off;
                  client_body_temp_path {d}/body;
                  upstream mocapnoised {{
                    server {a.addr} max_fails=1 fail_timeout=5s;
                    server {b.addr} max_fails=1 fail_timeout=5s;
                  }}
                  server {{
                    listen 127.0.0.1:{port} http2;
                    client_max_body_size 0;
                    grpc_read_timeout 600s;
                    grpc_send_timeout 600s;
                    location / {{
                      grpc_pass grpc://mocapnoised;
                      grpc_next_upstream error timeout;
                    }}
                  }}
                }}"""))
        nginx = subprocess.Popen(["nginx", "-c", conf, "-p", d], stderr=subprocess.PIPE)
        try:
            time.sleep(0.5)
            self.assertIsNone(nginx.poll(), "nginx runs")
            front = f"127.0.0.1:{port}"
            rc, out, err = harness.cli("submit", FIXTURE, "--server", front, "--wait", "--json")
            self.assertEqual(rc, 0, err)
            c = harness.mocapnoise_client.Client(front)
            names = [c.upload(FIXTURE, request_id=f"via-nginx-{i}").name for i in range(6)]
            for n in names:
                self.assertEqual(c.wait(n).state, pb.JOB_STATE_SUCCEEDED)
            a.kill()
            ok = 0
            for i in range(20):
                c.get(names[i % len(names)])
                c.status()
                ok += 1
            self.assertEqual(ok, 20, "status queries keep working with one replica down")
            job = c.upload(FIXTURE, request_id="after-kill")
            self.assertEqual(c.wait(job.name).state, pb.JOB_STATE_SUCCEEDED)
        finally:
            nginx.terminate()
            nginx.wait(10)
            shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    unittest.main(verbosity=2)
