"""Issue 4 acceptance 2: nothing accepted is lost, nothing runs twice to completion."""

import glob
import json
import os
import re
import signal
import sqlite3
import tempfile
import threading
import time
import unittest

import harness
from harness import grpc, pb, rpc_code, strip_volatile

SPEC = {"fit": "auto", "bootstrap": 200}


def wait_all(client, names, timeout_s=300):
    deadline = time.monotonic() + timeout_s
    jobs = {}
    for n in names:
        while True:
            try:
                jobs[n] = client.wait(n, timeout_s=max(1, deadline - time.monotonic()))
                break
            except grpc.RpcError as e:  # the server may still be coming up
                if e.code() != grpc.StatusCode.UNAVAILABLE or time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
    return jobs


class DurabilityTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.recording = os.path.join(cls.tmp.name, "sim.c3d")
        rc, out, err = harness.cli("simulate", "--h0", "4e-4", "--gm", "0.01,5", "--duration",
                                   "1800", "--rate", "120", "--markers", "1", "--seed", "3",
                                   "-o", cls.recording)
        assert rc == 0, err
        # The uninterrupted reference: the same analysis run locally.
        rc, out, err = harness.cli("analyze", cls.recording, "--json", "--fit", "auto",
                                   "--bootstrap", "200")
        assert rc == 0, err
        cls.reference = strip_volatile(json.loads(out))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_sigkill_during_fits_loses_nothing_and_runs_each_job_once(self):
        server = harness.Server(workers=2).start()
        try:
            c = server.client()
            names = [c.upload(self.recording, spec=SPEC, request_id=f"durable-{i}").name
                     for i in range(50)]
            # Kill while analyses are running.
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                running = [j for j in c.list() if j.state == pb.JOB_STATE_RUNNING]
                if running and any(j.progress_fraction > 0 for j in running):
                    break
                time.sleep(0.01)
            interrupted = {j.name for j in c.list() if j.state == pb.JOB_STATE_RUNNING}
            done_before = sum(1 for j in c.list() if j.state == pb.JOB_STATE_SUCCEEDED)
            server.kill()
            self.assertLess(done_before, 50, "the kill must interrupt the queue")
            server.start()
            c = server.client()
            jobs = wait_all(c, names)
            self.assertEqual(len(jobs), 50)
            for n, job in jobs.items():
                self.assertEqual(job.state, pb.JOB_STATE_SUCCEEDED, f"{n}: {job.error.message}")
                self.assertEqual(strip_volatile(c.result(n)), self.reference, n)
            self.assertTrue(interrupted, "some job was interrupted mid-fit")
            # A SIGKILL is not the jobs' fault: the interrupted ones ran again on attempt 1.
            self.assertEqual({job.attempt for job in jobs.values()}, {1},
                             f"attempts spent by the kill (interrupted: {sorted(interrupted)})")
            server.stop()
            db = sqlite3.connect(os.path.join(server.data_dir, "jobs.db"))
            self.assertEqual(db.execute("SELECT count(*), count(DISTINCT job_id) FROM results")
                             .fetchone(), (50, 50), "exactly one result row per job")
            self.assertEqual(db.execute("SELECT count(*) FROM jobs").fetchone(), (50,))
            db.close()
            # Logged as succeeded at most once each (never run to the end twice). A job whose
            # result was committed just before the SIGKILL may lack its line (the line follows
            # the commit): at most one such job per worker.
            log = server.log()
            unlogged = []
            for n in names:
                count = log.count(f"job {n.split('/')[1]} room=default: succeeded")
                self.assertLessEqual(count, 1, n)
                if count == 0:
                    unlogged.append(n)
            self.assertLessEqual(len(unlogged), 2, f"no 'succeeded' line: {unlogged}")
        finally:
            server.close()

    def test_sigterm_requeues_without_spending_an_attempt(self):
        server = harness.Server(workers=1).start()
        try:
            c = server.client()
            job = c.upload(self.recording, spec={"fit": "sa-aco", "bootstrap": 0})
            deadline = time.monotonic() + 30
            while c.get(job.name).state != pb.JOB_STATE_RUNNING and time.monotonic() < deadline:
                time.sleep(0.01)
            self.assertEqual(server.stop(), 0, "clean exit on SIGTERM")
            self.assertIn("re-queued", server.log())
            server.start()
            c = server.client()
            done = wait_all(c, [job.name])[job.name]
            self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED)
            self.assertEqual(done.attempt, 1)
        finally:
            server.close()

    def test_poison_job_is_failed_after_the_attempt_limit(self):
        # A job whose analysis crashes the server (the test hook aborts on its analysis thread)
        # is blamed for each crash and failed once its attempts are spent.
        poison = os.path.join(self.tmp.name, "poison.c3d")
        if not os.path.exists(poison):
            os.link(self.recording, poison)
        server = harness.Server("--max-attempts", "2", workers=1,
                                env={"MOCAPNOISED_TEST_CRASH_ON_FILE": "poison.c3d"}).start()
        try:
            job = server.client().upload(poison, spec={"fit": "none"})
            for crash in range(2):
                deadline = time.monotonic() + 30
                while server.proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.02)
                self.assertEqual(server.proc.poll(), -6, f"crash {crash + 1}: died of SIGABRT")
                # The first restart runs the job (and dies) again; after the second the job
                # has spent both attempts and the server stays up.
                server.start(wait=crash == 1)
            got = server.client().get(job.name)
            self.assertEqual(got.state, pb.JOB_STATE_FAILED, server.log()[-2000:])
            self.assertIn("poison", got.error.message)
        finally:
            server.close()

    def test_kills_from_outside_spend_no_attempt(self):
        # SIGKILL (a deploy, the OOM killer, an operator) is not the job's fault: three kills
        # mid-analysis with --max-attempts 1 leave it to finish normally.
        server = harness.Server("--max-attempts", "1", workers=1).start()
        try:
            c = server.client()
            job = c.upload(self.recording, spec={"fit": "sa-aco", "bootstrap": 0})
            for _ in range(3):
                deadline = time.monotonic() + 30
                while (c.get(job.name).state != pb.JOB_STATE_RUNNING
                       and time.monotonic() < deadline):
                    time.sleep(0.01)
                self.assertEqual(c.get(job.name).state, pb.JOB_STATE_RUNNING)
                server.restart()
                c = server.client()
                self.assertNotEqual(c.get(job.name).state, pb.JOB_STATE_FAILED,
                                    "a SIGKILL spent the job's only attempt")
            done = wait_all(c, [job.name])[job.name]
            self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        finally:
            server.close()

    def test_a_stream_a_kill_ends_keeps_the_count_of_frames_it_had_stored(self):
        # A stream open when the server is killed cannot resume: its job is FAILED after the
        # restart. It read frames_received 0 although blocks of its frames had reached the
        # disk; it now keeps the count of those.
        server = harness.Server(workers=1).start()
        stop = threading.Event()
        try:
            # One marker: a block holds at most 8 MiB of doubles (349 525 frames), so two
            # blocks' worth of frames leaves at least one whole block on disk.
            frames_per_batch, batches = 10_000, 80

            def messages():
                yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                    request_id="killed-stream", markers=["A"], rate_hz=100.0, name="live"))
                for b in range(batches):
                    # Multiples of 1/8 mm: exact float32, as C3D frames are.
                    values = [((b * frames_per_batch + i) % 13) * 0.125 for i in
                              range(3 * frames_per_batch)]
                    yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                        first_frame=b * frames_per_batch, positions_mm=values))
                stop.wait(120)  # the stream stays open until the server dies

            stub = server.client().stub
            call = threading.Thread(target=lambda: rpc_code(lambda: stub.StreamSamples(
                messages(), timeout=180)))
            call.start()
            self.addCleanup(call.join)
            self.addCleanup(stop.set)
            c = server.client()
            total = frames_per_batch * batches
            got = harness.eventually(
                lambda: [j for j in c.list() if j.file_name == "live"
                         and j.frames_received == total], timeout_s=60)
            self.assertTrue(got, "the server never held all the frames sent")
            name = got[0].name
            spool = os.path.join(server.data_dir, "uploads", name.replace("jobs/", "stream-")
                                 + ".part")
            # Two whole f32 blocks (12 bytes a frame) are on disk once the spooler is done.
            harness.eventually(lambda: os.path.getsize(spool) > 2 * 349_000 * 12, timeout_s=30)
            time.sleep(0.5)  # the count is recorded after each block's write returns
            server.restart()
            stop.set()
            c = server.client()
            done = c.get(name)
            self.assertEqual(done.state, pb.JOB_STATE_FAILED)
            self.assertIn("stream them again", done.error.message)
            self.assertGreater(done.frames_received, total // 2,
                               "the frames on disk before the kill were not counted")
            self.assertLessEqual(done.frames_received, total)
        finally:
            stop.set()
            server.close()

    def test_a_stream_open_at_sigterm_is_failed_and_told_why(self):
        # A graceful stop cancelled the stream's job "the stream ended: the stream broke" (the
        # client's fault, as it read), took frames for the whole drain, and the CLI printed
        # "UNAVAILABLE: Cancelling all calls". The job is now FAILED like after a crash, the
        # call ends at its next batch with ABORTED saying the server is stopping.
        # (an idle stream, sending nothing when the stop comes, got UNAVAILABLE "Cancelling all
        # calls" at the end of the drain: the stop now ends it at once too)
        # A stream gets the drain (--drain-s) to close; one still open then ends before gRPC
        # would cancel it.
        for markers, goes_idle in ((1, False), (3, False), (1, True)):
            server = harness.Server("--drain-s", "2", workers=1).start()
            stop = threading.Event()
            try:
                def messages():
                    yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                        request_id=f"sigterm-{markers}-{goes_idle}", markers=[f"M{k}" for k in
                                                                 range(markers)],
                        rate_hz=100.0, name="live"))
                    first = 0
                    while not stop.is_set() and not (goes_idle and first >= 3000):
                        yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                            first_frame=first,
                            positions_mm=[0.25 * (first % 5), 1.0, 2.0] * markers * 100))
                        first += 100
                        time.sleep(0.01)
                    stop.wait(60)  # open and quiet until the test ends

                t, outcome = harness.stream_in_background(server.client().stub, messages(),
                                                           timeout_s=60)
                c = server.client()
                job = harness.eventually(lambda: [j for j in c.list() if j.file_name == "live"
                                                  and j.frames_received >= 2000], timeout_s=20)
                self.assertTrue(job)
                name = job[0].name
                if goes_idle:
                    time.sleep(1)  # every batch sent and handled: the call is idle
                stopped_at = time.monotonic()
                server.proc.send_signal(signal.SIGTERM)
                t.join(timeout=30)
                stop.set()
                self.assertFalse(t.is_alive())
                self.assertEqual(outcome["code"], grpc.StatusCode.ABORTED, outcome)
                self.assertIn("stopping", outcome["details"])
                self.assertIn("stream the samples again", outcome["details"])
                self.assertLess(outcome["at"] - stopped_at, 2, "ended after the drain")
                server.proc.wait(timeout=30)
                server.start()
                done = server.client().get(name)
                self.assertEqual(done.state, pb.JOB_STATE_FAILED, done.stage)
                self.assertIn("stream them again", done.error.message)
                received = int(re.search(r"FAILED with the (\d+) frames", outcome["details"])[1])
                self.assertEqual(done.frames_received, received)
                self.assertGreaterEqual(received, 2000)
                uploads = os.path.join(server.data_dir, "uploads")
                self.assertEqual([f for f in os.listdir(uploads) if f.startswith("stream-")], [])
            finally:
                stop.set()
                server.close()

    def test_a_stream_that_closes_within_the_drain_is_kept(self):
        # SIGTERM lets open calls finish: a stream whose client closes during the drain is
        # queued as usual and analysed after the restart, every frame counted.
        server = harness.Server("--drain-s", "4", workers=1).start()
        closing = threading.Event()
        try:
            def messages():
                yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                    request_id="closes-in-drain", markers=["A"], rate_hz=100.0, name="drain"))
                for first in range(0, 6000, 1000):
                    yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                        first_frame=first,
                        positions_mm=[v for i in range(1000) for v in (0.01 * (i % 7), 1, 2)]))
                closing.wait(30)

            t, outcome = harness.stream_in_background(server.client().stub, messages(),
                                                       timeout_s=60)
            c = server.client()
            self.assertTrue(harness.eventually(lambda: [
                j for j in c.list() if j.file_name == "drain" and j.frames_received == 6000]))
            server.proc.send_signal(signal.SIGTERM)
            time.sleep(1)  # within the drain
            closing.set()
            t.join(timeout=30)
            self.assertEqual(outcome.get("code"), grpc.StatusCode.OK, outcome)
            server.proc.wait(timeout=30)
            server.start()
            done = server.client().wait(outcome["name"], timeout_s=120)
            self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
            self.assertEqual(done.frames_received, 6000)
        finally:
            closing.set()
            server.close()

    def test_cut_upload_leaves_no_job_and_resumes(self):
        server = harness.Server().start()
        try:
            c = server.client()
            size = os.path.getsize(self.recording)
            cut_at = 3 * (1 << 20) // 2  # mid-chunk of the second chunk
            code, _ = rpc_code(lambda: c.upload(self.recording, request_id="cut-1",
                                                stop_after_bytes=cut_at))
            self.assertIn(code, (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN))
            self.assertFalse([j for j in c.list() if j.request_id == "cut-1"], "no job")
            uid = harness.mocapnoise_client.upload_id_for("cut-1")
            up = c.stub.GetUpload(pb.GetUploadRequest(upload_id=uid))
            self.assertEqual(up.committed_bytes, cut_at)
            self.assertEqual(up.job, "")
            spool = glob.glob(os.path.join(server.data_dir, "uploads", "*"))
            self.assertEqual(len(spool), 1, "only the tracked partial upload")
            self.assertEqual(os.path.getsize(spool[0]), cut_at)
            part = os.path.basename(spool[0])
            # Stray files nobody refers to are removed at start-up; the partial upload is kept
            # across the restart and resumes.
            open(os.path.join(server.data_dir, "uploads", "stray.part"), "wb").close()
            open(os.path.join(server.data_dir, "recordings", "stray.c3d"), "wb").close()
            server.restart()
            c = server.client()
            self.assertEqual(sorted(os.listdir(os.path.join(server.data_dir, "uploads"))),
                             [part])
            self.assertEqual(os.listdir(os.path.join(server.data_dir, "recordings")), [])
            job = c.upload(self.recording, request_id="cut-1", spec=None)
            self.assertEqual(job.size_bytes, size)
            self.assertEqual(c.wait(job.name).state, pb.JOB_STATE_SUCCEEDED)
            self.assertEqual(os.listdir(os.path.join(server.data_dir, "uploads")), [])
            up = c.stub.GetUpload(pb.GetUploadRequest(upload_id=uid))
            self.assertEqual(up.job, job.name)
            # Resending the finished upload returns the same job.
            self.assertEqual(c.upload(self.recording, request_id="cut-1").name, job.name)
            # The CLI resumes an upload the same way (same request id -> same upload id).
            code, _ = rpc_code(lambda: c.upload(self.recording, request_id="cut-2",
                                                stop_after_bytes=cut_at))
            self.assertIn(code, (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN))
            rc, out, err = server.cli("submit", self.recording, "--request-id", "cut-2", "--json")
            self.assertEqual(rc, 0, err)
            self.assertEqual(json.loads(out)["size_bytes"], size)
        finally:
            server.close()

    def test_unfinished_uploads_expire(self):
        server = harness.Server("--upload-ttl-h", "0.0003").start()  # about 1 s
        try:
            c = server.client()
            code, _ = rpc_code(lambda: c.upload(self.recording, request_id="expire-1",
                                                stop_after_bytes=1 << 20))
            self.assertIn(code, (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN))
            self.assertEqual(len(os.listdir(os.path.join(server.data_dir, "uploads"))), 1)
            time.sleep(1.5)
            server.restart()
            self.assertEqual(os.listdir(os.path.join(server.data_dir, "uploads")), [])
            code, _ = rpc_code(lambda: server.client().stub.GetUpload(pb.GetUploadRequest(
                upload_id=harness.mocapnoise_client.upload_id_for("expire-1"))))
            self.assertEqual(code, grpc.StatusCode.NOT_FOUND)
            self.assertIn("expired 1 upload", server.log())
        finally:
            server.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
