"""`mocapnoise stream FILE` against the real binaries: the client sends a recording's frames
while it is still decoding them (ReadOptions::on_frames, a run every few MB of C3D data), and
what the server analyses is what the local reader reads, bit for bit: every real C3D of
../shared/refdata (Intel, DEC and MIPS, int16 and float, with model outputs, which are not
streamed) and a simulated one large enough to arrive in several runs."""

import json
import os
import random
import subprocess
import tempfile
import threading
import time
import unittest
import urllib.request
import uuid

import harness
from harness import grpc, pb

REFDATA = os.path.join(harness.ROOT, "..", "shared", "refdata", "c3d")


def real_c3d_files():
    if not os.path.isdir(REFDATA):
        if os.environ.get("MOCAPNOISE_REQUIRE_REFDATA") == "1":
            raise AssertionError(f"{REFDATA} is absent (required: MOCAPNOISE_REQUIRE_REFDATA=1)")
        return []
    return sorted(os.path.join(REFDATA, f) for f in os.listdir(REFDATA) if f.endswith(".c3d"))


def curves(result):
    """Per channel: its valid count, the Hampel filter's floor (and where it came from) and
    replacements, and every curve's (tau, deviation) points, exactly."""
    return {c["name"]: (c["valid"], c.get("hampel_floor"), c.get("hampel_floor_source"),
                        c.get("hampel_replaced"), json.dumps(c["curves"], sort_keys=True))
            for c in result["channels"]}


def simulate(path, *args):
    """A simulated float (or --storage int16) C3D at `path`: `mocapnoise simulate` with args."""
    rc, _, err = harness.cli("simulate", *args, "-o", path)
    assert rc == 0, err
    return path


def local_analysis(path, *args):
    """`mocapnoise analyze PATH --json` here, as the server analyses the same frames."""
    rc, out, err = harness.cli("analyze", path, "--json", *args)
    assert rc == 0, err
    return json.loads(out)


class StreamFilesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server().start()
        cls.c = cls.server.client()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def streamed(self, path, *args):
        rc, out, err = self.server.cli("stream", path, "--json", *args)
        self.assertEqual(rc, 0, f"{path}: {err}")
        job = json.loads(out)
        done = self.c.wait(job["name"], timeout_s=300)
        self.assertEqual(done.state, harness.pb.JOB_STATE_SUCCEEDED, f"{path}: {done.error.message}")
        return job, self.c.result(job["name"])

    def test_every_real_c3d_streams_to_the_local_analysis_bit_for_bit(self):
        files = real_c3d_files()
        if not files:
            self.skipTest("../shared/refdata is absent")
        compared = 0
        for path in files:
            # Analysed locally as the server analyses a stream: the positions only, in mm.
            rc, out, err = harness.cli("analyze", path, "--json")
            if rc != 0:
                # A file the reader refuses is refused by stream too, before any server call.
                rc2, _, err2 = self.server.cli("stream", path, "--json")
                self.assertNotEqual(rc2, 0, path)
                self.assertEqual(rc2, rc, f"{path}: {err} / {err2}")
                continue
            local = json.loads(out)
            with self.subTest(file=os.path.basename(path)):
                job, streamed = self.streamed(path)
                rc, info, err = harness.cli("inspect", path, "--json")
                self.assertEqual(rc, 0, err)
                self.assertEqual(job["frames_received"], json.loads(info)["frames"], path)
                self.assertEqual(curves(streamed), curves(local), path)
                compared += 1
        self.assertGreaterEqual(compared, 10)

    def test_a_recording_of_several_runs_streams_every_frame_in_order(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "long.c3d")
            # 4 markers x 16 bytes x 144 000 frames: 9.2 MB of data, two runs of the reader.
            simulate(path, "--h0", "1e-3", "--gm", "0.02,1", "--duration",
                     "1200", "--rate", "120", "--markers", "4", "--seed", "3")
            local = local_analysis(path)
            for batch in ("4096", "777"):
                job, streamed = self.streamed(path, "--batch", batch)
                self.assertEqual(job["frames_received"], 144000)
                self.assertEqual(curves(streamed), curves(local), f"--batch {batch}")
                self.assertEqual(streamed["pair"], local["pair"], f"--batch {batch}")

    def test_quantised_text_streams_with_the_floor_of_its_upload(self):
        # 0.1 mm text values (mostly still, single-frame 0.1 mm steps on x and z): the upload
        # takes the file's step (0.1 mm) as the Hampel floor's resolution for every channel,
        # so must a stream of the file and a stream of its rows on stdin (where a channel's own
        # smallest step would floor the constant ones at 0 and replace 3 % of the distance).
        for seed in (11, 12):
            rnd = random.Random(seed)
            rows = []
            for _ in range(20000):
                x, y, z = 100.1, 200.2, 300.3
                r = rnd.random()
                if r < 0.03:
                    x += rnd.choice([-0.1, 0.1])
                elif r < 0.06:
                    z += rnd.choice([-0.1, 0.1])
                rows.append(f"{x:.1f},{y:.1f},{z:.1f},0.0,0.0,0.0")
            with tempfile.TemporaryDirectory() as d:
                path = os.path.join(d, "q.csv")
                with open(path, "w") as f:
                    f.write("M1.x,M1.y,M1.z,M2.x,M2.y,M2.z\n" + "\n".join(rows) + "\n")
                args = ("--rate", "120", "--unit", "mm")
                local = local_analysis(path, *args)
                _, from_file = self.streamed(path, *args)
                rc, out, err = self.server.cli("stream", "-", "--markers", "M1,M2", "--json", *args,
                                               input="\n".join(rows) + "\n")
                self.assertEqual(rc, 0, err)
                job = json.loads(out)
                self.assertEqual(self.c.wait(job["name"]).state, harness.pb.JOB_STATE_SUCCEEDED)
                from_stdin = self.c.result(job["name"])
                want = curves(local)
                self.assertAlmostEqual(want["M1.y"][1], 0.1 / 12 ** 0.5, delta=1e-9)
                self.assertEqual(curves(from_file), want, f"seed {seed}: stream FILE")
                self.assertEqual(curves(from_stdin), want, f"seed {seed}: stream -")

    def test_an_int16_c3d_streams_with_its_scale_as_the_floor(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "i16.c3d")
            simulate(path, "--h0", "1e-4", "--duration", "120", "--rate",
                     "120", "--markers", "2", "--storage", "int16", "--seed", "5")
            local = local_analysis(path)
            _, streamed = self.streamed(path)
            self.assertEqual({c[2] for c in curves(local).values()}, {"scale factor"})
            self.assertEqual(curves(streamed), curves(local))

    def test_cancel_job_ends_a_live_stream_and_its_command(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "live.c3d")
            simulate(path, "--h0", "1e-4", "--duration", "120", "--rate",
                     "120", "--markers", "2", "--seed", "6")
            env = dict(os.environ, MOCAPNOISE_SERVER=self.server.addr)
            cmd = [harness.CLI_BIN, "stream", path, "--realtime", "--batch", "60", "--json"]
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    env=env)
            try:
                receiving = harness.eventually(
                    lambda: [j for j in self.c.list() if j.file_name == "live.c3d"
                             and j.state == harness.pb.JOB_STATE_RECEIVING and j.frames_received],
                    timeout_s=20)
                self.assertTrue(receiving, "the stream's job never showed up RECEIVING")
                self.c.cancel(receiving[0].name)
                t0 = time.monotonic()
                _, err = proc.communicate(timeout=30)
                ended_s = time.monotonic() - t0
            finally:
                if proc.poll() is None:
                    proc.kill()
            self.assertEqual(proc.returncode, 3, err)  # a cancelled job, as the README lists
            self.assertIn("CANCELLED", err)
            self.assertIn("CancelJob", err)
            # The recording is 120 s long: the stream ends seconds after the cancel, not with it.
            self.assertLess(ended_s, 20, "the stream went on after CancelJob")
            cancelled = self.c.get(receiving[0].name)
            self.assertEqual(cancelled.state, harness.pb.JOB_STATE_CANCELLED)
            self.assertIn("CancelJob", cancelled.stage)  # who cancelled it, not how the call ended
            # The frames it took in stay visible (they read 0 once CancelJob had ended it).
            self.assertGreaterEqual(cancelled.frames_received, receiving[0].frames_received)
            uploads = os.path.join(self.server.data_dir, "uploads")
            harness.eventually(lambda: not [f for f in os.listdir(uploads)
                                            if f.startswith("stream-")])
            self.assertEqual([f for f in os.listdir(uploads) if f.startswith("stream-")], [])

    def test_a_stream_cancelled_then_closed_is_refused_and_stores_nothing(self):
        # Outside tester, session 35: after CancelJob a client that closed without another
        # batch got OK with the CANCELLED job (frames_received 0), and the frames were stored
        # as a recording nobody owns until the next restart. CancelJob's own reply read 0 (or
        # the frames on disk) where GetJob read the frames received.
        for frames in (3000, 400_000):
            name = f"cancel-close-{frames}"
            sent = threading.Event()
            closing = threading.Event()

            def messages():
                yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                    request_id=uuid.uuid4().hex, markers=["A"], rate_hz=100.0, name=name))
                for first in range(0, frames, 10_000):
                    n = min(10_000, frames - first)
                    yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                        first_frame=first, positions_mm=[0.5, 1.0, 2.0] * n))
                sent.set()
                closing.wait(30)  # the client closes only after CancelJob

            t, outcome = harness.stream_in_background(self.c.stub, messages(), timeout_s=60)
            try:
                self.assertTrue(sent.wait(30))
                job = harness.eventually(lambda: [j for j in self.c.list() if j.file_name == name
                                                  and j.frames_received == frames])
                self.assertTrue(job, "the server never held every frame")
                reply = self.c.stub.CancelJob(pb.CancelJobRequest(name=job[0].name))
                self.assertEqual(reply.frames_received, frames)
            finally:
                closing.set()
                t.join(timeout=30)
            self.assertEqual(outcome.get("code"), grpc.StatusCode.CANCELLED, outcome)
            done = self.c.get(job[0].name)
            self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
            self.assertEqual(done.frames_received, frames)
            recordings = os.path.join(self.server.data_dir, "recordings")
            stored = job[0].name.replace("jobs/", "stream-") + ".mnframes"
            self.assertNotIn(stored, os.listdir(recordings))

    def test_cancel_job_reply_counts_what_the_job_keeps_and_ends_an_idle_stream_at_once(self):
        # Outside tester, session 35: with a fast sender one batch handled as CancelJob ran was
        # counted into the job after CancelJob's reply; and an idle stream ended only at its
        # next batch (a realtime CLI's, seconds later).
        rng = random.Random(35)
        for trial in range(12):
            idle = trial % 3 == 2
            name = f"race-{trial}"
            stop = threading.Event()

            def messages():
                yield pb.StreamSamplesRequest(header=pb.StreamHeader(
                    request_id=uuid.uuid4().hex, markers=["A", "B"], rate_hz=100.0, name=name))
                first = 0
                while not stop.is_set() and not (idle and first >= 20_000):
                    yield pb.StreamSamplesRequest(frames=pb.FrameBatch(
                        first_frame=first, positions_mm=[0.5, 1.0, 2.0, 3.0, 4.0, 5.0] * 5000))
                    first += 5000
                stop.wait(30)

            t, outcome = harness.stream_in_background(self.c.stub, messages(), timeout_s=60)
            try:
                job = harness.eventually(lambda: [j for j in self.c.list() if j.file_name == name
                                                  and j.frames_received >= 20_000])
                self.assertTrue(job)
                time.sleep(0.5 if idle else rng.uniform(0, 0.3))
                reply = self.c.stub.CancelJob(pb.CancelJobRequest(name=job[0].name))
                cancelled_at = time.monotonic()
                t.join(timeout=20)
            finally:
                stop.set()
                t.join(timeout=30)
            self.assertEqual(outcome.get("code"), grpc.StatusCode.CANCELLED, outcome)
            if idle:
                self.assertLess(outcome["at"] - cancelled_at, 2, "an idle stream waited")
            done = self.c.get(job[0].name)
            self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
            self.assertEqual(done.frames_received, reply.frames_received, f"trial {trial}")

    def test_an_idle_servers_stream_cache_goes_back_after_its_idle_time(self):
        # The blocks of ended streams are kept for --stream-cache-idle-s, then unmapped even
        # when no other stream comes (they were given back only by the next stream).
        admin = harness.free_port()
        with tempfile.TemporaryDirectory() as d, \
                harness.Server("--stream-cache-idle-s", "3", "--admin-listen",
                               f"127.0.0.1:{admin}", workers=1) as server:
            def cache_mib():
                url = f"http://127.0.0.1:{admin}/metrics"
                with urllib.request.urlopen(url, timeout=10) as r:
                    for line in r.read().decode().splitlines():
                        if line.startswith("mocapnoise_stream_cache_bytes "):
                            return float(line.split()[-1]) / (1 << 20)
                raise AssertionError("no mocapnoise_stream_cache_bytes in /metrics")

            path = simulate(os.path.join(d, "cache.c3d"), "--h0", "1e-4", "--duration", "3600",
                            "--rate", "120", "--markers", "4", "--seed", "7")
            self.assertEqual(cache_mib(), 0)
            rc, out, err = server.cli("stream", path, "--json")
            self.assertEqual(rc, 0, err)
            ended = time.monotonic()
            # 432 000 frames x 12 float32 values: about 20 MiB of blocks, kept once the call
            # is gone, and given back by the server's timer after the idle time.
            kept = harness.eventually(lambda: cache_mib() > 15, timeout_s=3)
            self.assertTrue(kept or time.monotonic() - ended > 3,
                            "the ended stream's blocks were not kept")
            self.assertTrue(harness.eventually(lambda: cache_mib() == 0, timeout_s=15),
                            f"{cache_mib():.0f} MiB still kept after the idle time")
            self.assertGreater(time.monotonic() - ended, 2.5, "given back before the idle time")

    def test_the_frame_limit_names_its_flag(self):
        with harness.Server("--max-stream-frames", "100", workers=1) as server:
            rows = "\n".join(f"{i * 0.001:.3f},0,0" for i in range(300)) + "\n"
            rc, _, err = server.cli("stream", "-", "--markers", "M1", "--rate", "120", "--batch",
                                    "50", "--json", input=rows)
            self.assertEqual(rc, 5, err)  # RESOURCE_EXHAUSTED: busy, retry later
            self.assertIn("at most 100 frames (--max-stream-frames)", err)
            self.assertIn("the 100 frames received before this batch", err)


if __name__ == "__main__":
    unittest.main()
