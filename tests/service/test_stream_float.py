"""StreamSamples' float32 path (FrameBatch.positions_mm_f32) against the real binaries: a
stream's result does not depend on the field its values came in, `mocapnoise stream` sends
float C3D markers (occlusions included) as float32 and values that are not exact floats as
double, and float32 batches are checked like double ones."""

import json
import os
import random
import re
import struct
import tempfile
import threading
import unittest

import harness
from harness import FIXTURE, grpc, pb
from hardening_support import code_of, stream_header

INVALID = grpc.StatusCode.INVALID_ARGUMENT


def as_float32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def occlude(path, samples):
    """Marks (frame, point) samples of a float Intel C3D invalid in place (fourth word -1.0,
    as C3D writers do); its points are 16-byte x, y, z, word records, no analog data."""
    data = bytearray(open(path, "rb").read())
    points = struct.unpack_from("<H", data, 2)[0]
    data_start = (struct.unpack_from("<H", data, 16)[0] - 1) * 512
    for f, p in samples:
        struct.pack_into("<f", data, data_start + (f * points + p) * 16 + 12, -1.0)
    open(path, "wb").write(bytes(data))


def batch_fields(server, job_name):
    """(float32 batches, double batches) the server logged when the stream closed."""
    job_id = job_name.split("/")[1]
    pattern = rf"job {job_id}: stream closed after \d+ frames \((\d+) batches float32, (\d+) double\)"
    m = harness.eventually(lambda: re.search(pattern, server.log()))
    assert m, f"no close line for {job_name} in the server log"
    return int(m.group(1)), int(m.group(2))


class StreamFloatTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server().start()
        cls.c = cls.server.client()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def run_cli(self, *args):
        rc, out, err = self.server.cli(*args)
        self.assertEqual(rc, 0, err)
        return json.loads(out)

    def test_cli_streams_float_c3d_with_occlusions_as_float32_and_equals_its_upload(self):
        rnd = random.Random(5)
        with tempfile.TemporaryDirectory() as d:
            rec = os.path.join(d, "occluded.c3d")
            rc, _, err = harness.cli("simulate", "--h0", "1e-3", "--gm", "0.02,1", "--duration",
                                     "120", "--rate", "120", "--markers", "2", "--seed", "11",
                                     "-o", rec)
            self.assertEqual(rc, 0, err)
            # Scattered occlusions on both markers and a long one on the second.
            hidden = {(rnd.randrange(14400), rnd.randrange(2)) for _ in range(300)}
            hidden |= {(f, 1) for f in range(5000, 5400)}
            occlude(rec, hidden)
            uploaded = self.run_cli("submit", rec, "--wait", "--json")
            job = self.run_cli("stream", rec, "--json", "--batch", "1000")
        self.assertEqual(job["frames_received"], 14400)
        self.assertEqual(batch_fields(self.server, job["name"]), (15, 0))
        streamed = self.c.result(self.c.wait(job["name"]).name)
        self.assertEqual(streamed["channels"], uploaded["channels"])
        self.assertEqual(streamed["pair"], uploaded["pair"])
        # The occlusions reached the server as occlusions (NaN), not as values.
        valid = {c["name"]: c["valid"] for c in streamed["channels"]}
        self.assertEqual(valid["M1.x"], 14400 - sum(1 for _, p in hidden if p == 0))
        self.assertEqual(valid["M2.x"], 14400 - sum(1 for _, p in hidden if p == 1))

    def test_cli_sends_values_that_are_not_exact_floats_as_double(self):
        # int16 C3D: coordinates are k x 0.01 mm, which float32 does not hold exactly.
        job = self.run_cli("stream", FIXTURE, "--json", "--batch", "5000")
        self.assertEqual(job["frames_received"], 36000)
        self.assertEqual(batch_fields(self.server, job["name"]), (0, 8))
        local = json.loads(harness.cli("analyze", FIXTURE, "--json")[1])
        streamed = self.c.result(self.c.wait(job["name"]).name)
        self.assertEqual(streamed["channels"][0]["curves"], local["channels"][0]["curves"])

    def stream_result(self, batches, markers=("A",)):
        """Streams batches [(first_frame, values, as_float32)]; returns the job and result."""
        msgs = [stream_header(markers=list(markers))]
        for first, values, f32 in batches:
            b = (pb.FrameBatch(first_frame=first, positions_mm_f32=values) if f32 else
                 pb.FrameBatch(first_frame=first, positions_mm=values))
            msgs.append(pb.StreamSamplesRequest(frames=b))
        job = self.c.stub.StreamSamples(iter(msgs), timeout=60)
        done = self.c.wait(job.name)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        return job, self.c.result(job.name)

    def test_float32_double_and_mixed_batches_of_the_same_values_give_one_result(self):
        for seed in range(3):
            rnd = random.Random(seed)
            frames, per = 4000, 6
            values = [as_float32(rnd.gauss(100.0 * (i % 3), 0.05)) for i in range(frames * per)]
            for i in rnd.sample(range(frames * per), 200):
                values[i] = float("nan")  # occlusions (the server marks the whole sample)
            size = rnd.choice([97, 500, 1024])
            cuts = [(f, values[f * per:min(frames, f + size) * per])
                    for f in range(0, frames, size)]
            results = []
            for mode in ("f32", "f64", "mixed"):
                batches = [(f, v, mode == "f32" or (mode == "mixed" and k % 2 == 0))
                           for k, (f, v) in enumerate(cuts)]
                job, r = self.stream_result(batches, markers=("A", "B"))
                n32, n64 = batch_fields(self.server, job.name)
                self.assertEqual(n32 + n64, len(cuts))
                self.assertEqual(n32 == 0, mode == "f64", mode)
                results.append(r)
            for r in results[1:]:
                self.assertEqual(r["channels"], results[0]["channels"], f"seed {seed}")
                self.assertEqual(r["pair"], results[0]["pair"], f"seed {seed}")
            self.assertLess(results[0]["channels"][0]["valid"], frames)

    def test_bad_float32_batches_are_refused_naming_the_field(self):
        def call(*batches):
            return code_of(lambda: self.c.stub.StreamSamples(
                iter([stream_header()] + [pb.StreamSamplesRequest(frames=b) for b in batches]),
                timeout=15))

        code, msg, _ = call(pb.FrameBatch(first_frame=0, positions_mm=[1.0] * 3,
                                          positions_mm_f32=[1.0] * 3))
        self.assertEqual(code, INVALID, msg)
        self.assertIn("both positions_mm and positions_mm_f32", msg)
        code, msg, _ = call(pb.FrameBatch(first_frame=0, positions_mm_f32=[1.0] * 7))
        self.assertEqual(code, INVALID, msg)
        self.assertIn("frames.positions_mm_f32 has 7 values", msg)
        code, msg, _ = call(pb.FrameBatch(first_frame=0, positions_mm_f32=[1.0] * 3),
                            pb.FrameBatch(first_frame=1,
                                          positions_mm_f32=[1.0, 2.0, 3.0, 4.0, float("-inf"),
                                                            6.0]))
        self.assertEqual(code, INVALID, msg)
        self.assertIn("frames.positions_mm_f32[4] (frame 2) is infinite", msg)
        # The sequence check counts float32 frames like double ones.
        code, msg, _ = call(pb.FrameBatch(first_frame=0, positions_mm_f32=[1.0] * 6),
                            pb.FrameBatch(first_frame=1, positions_mm=[1.0] * 3))
        self.assertEqual(code, grpc.StatusCode.ABORTED, msg)
        self.assertIn("batch starts at frame 1 but 2 frames were received", msg)

    def test_a_bad_batch_anywhere_in_concurrent_streams_cancels_its_job_and_leaves_no_spool(self):
        # Batches of frames are handled on the thread that received them, the header and the
        # close on disk threads: a refusal from either must undo the same way, with streams
        # in flight beside it.
        frames_per_batch = 500

        def run(seed, results):
            rnd = random.Random(seed)
            request_id = f"bad-batch-{seed}"
            bad_at = rnd.randrange(0, 40)  # the batch that is refused
            msgs = [stream_header(markers=["A", "B"], request_id=request_id)]
            for k in range(40):
                values = [as_float32(rnd.gauss(10.0, 0.1)) for _ in range(frames_per_batch * 6)]
                first = k * frames_per_batch
                if k == bad_at:
                    if seed % 2:
                        values[rnd.randrange(len(values))] = float("inf")
                    else:
                        first += 1  # out of sequence
                msgs.append(pb.StreamSamplesRequest(
                    frames=pb.FrameBatch(first_frame=first, positions_mm_f32=values)))
            code, msg, _ = code_of(lambda: self.c.stub.StreamSamples(iter(msgs), timeout=60))
            results[seed] = (code, msg, request_id)

        results = {}
        threads = [threading.Thread(target=run, args=(seed, results)) for seed in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for seed, (code, msg, request_id) in sorted(results.items()):
            expected = INVALID if seed % 2 else grpc.StatusCode.ABORTED
            self.assertEqual(code, expected, f"seed {seed}: {msg}")
            jobs = [j for j in self.c.list() if j.request_id == request_id]
            self.assertEqual(len(jobs), 1, f"seed {seed}")
            state = harness.eventually(lambda: self.c.get(jobs[0].name).state.final
                                       and self.c.get(jobs[0].name).state)
            self.assertEqual(state, pb.JOB_STATE_CANCELLED, f"seed {seed}")
        uploads = os.path.join(self.server.data_dir, "uploads")
        harness.eventually(lambda: not [f for f in os.listdir(uploads) if f.startswith("stream-")])
        self.assertEqual([f for f in os.listdir(uploads) if f.startswith("stream-")], [])
        # The server goes on: a good stream after them succeeds.
        rec = os.path.join(tempfile.mkdtemp(), "after.c3d")
        rc, _, err = self.server.cli("simulate", "--h0", "1e-6", "--duration", "60", "--rate", "120",
                                     "--markers", "2", "--seed", "3", "-o", rec)
        self.assertEqual(rc, 0, err)
        job = self.run_cli("stream", rec, "--wait", "--json")
        self.assertGreaterEqual(len(job["channels"]), 6)  # x, y, z of both markers (+ pair)


if __name__ == "__main__":
    unittest.main()
