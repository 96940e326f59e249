"""Issue 4 acceptance 4: bad uploads get the right code and an actionable message; the server
stays up and concurrent good uploads are not disturbed."""

import hashlib
import os
import threading
import unittest
import uuid

import harness
from harness import FIXTURE, grpc, pb, rpc_code

BAD_C3D = os.path.join(harness.ROOT, "..", "shared", "refdata", "c3d",
                       "bad_parameter_section.c3d")


header = harness.upload_header
chunk = harness.upload_chunk


def trailer(size, sha):
    return pb.UploadRecordingRequest(trailer=pb.UploadTrailer(total_size_bytes=size,
                                                              sha256_hex=sha))


class BadInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server("--max-upload-mb", "2").start()
        cls.c = cls.server.client()
        cls.data = open(FIXTURE, "rb").read()
        cls.good_errors = []
        cls.good_jobs = []
        cls.stop = threading.Event()

        # Runs through every test of this class, and on until 3 jobs are done (on a loaded
        # machine the tests can be over first) unless a good upload has already failed.
        def good_uploads():
            c = cls.server.client()
            i = 0
            while not (cls.stop.is_set() and (len(cls.good_jobs) >= 3 or cls.good_errors)):
                try:
                    job = c.upload(FIXTURE, request_id=f"good-{i}")
                    cls.good_jobs.append(c.wait(job.name))
                except grpc.RpcError as e:
                    cls.good_errors.append(e)
                i += 1

        cls.worker = threading.Thread(target=good_uploads)
        cls.worker.start()

    @classmethod
    def tearDownClass(cls):
        cls.stop.set()
        cls.worker.join(120)
        try:
            assert not cls.good_errors, cls.good_errors
            assert len(cls.good_jobs) >= 3, len(cls.good_jobs)
            assert all(j.state == pb.JOB_STATE_SUCCEEDED for j in cls.good_jobs)
            rc, out, err = cls.server.cli("health")
            assert out.strip() == "SERVING", (rc, out, err)
        finally:
            cls.server.close()

    def call(self, *messages):
        return rpc_code(lambda: self.c.stub.UploadRecording(iter(messages)))

    def test_chunk_out_of_order_is_aborted_with_the_committed_offset(self):
        code, msg = self.call(header(), chunk(0, self.data[:1000]), chunk(5000, self.data[5000:6000]))
        self.assertEqual(code, grpc.StatusCode.ABORTED)
        self.assertIn("send from byte 1000", msg)

    def test_resent_chunk_is_skipped(self):
        d = self.data
        job = self.c.stub.UploadRecording(iter([
            header(file_name="resend.c3d"), chunk(0, d[:4000]), chunk(2000, d[2000:6000]),
            chunk(6000, d[6000:]), trailer(len(d), hashlib.sha256(d).hexdigest())]))
        self.assertEqual(job.size_bytes, len(d))
        self.assertEqual(self.c.wait(job.name).state, pb.JOB_STATE_SUCCEEDED)

    def test_checksum_mismatch_discards_the_upload(self):
        h = header()
        code, msg = self.call(h, chunk(0, self.data), trailer(len(self.data), "0" * 64))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("checksum mismatch", msg)
        code, _ = rpc_code(lambda: self.c.stub.GetUpload(
            pb.GetUploadRequest(upload_id=h.header.upload_id)))
        self.assertEqual(code, grpc.StatusCode.NOT_FOUND)

    def test_size_mismatch_in_trailer(self):
        code, msg = self.call(header(), chunk(0, self.data[:100]),
                              trailer(200, hashlib.sha256(self.data[:100]).hexdigest()))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("100 arrived", msg)

    def test_oversize_upload_is_resource_exhausted(self):
        code, msg = self.call(header(expected_size_bytes=3 << 20))
        self.assertEqual(code, grpc.StatusCode.RESOURCE_EXHAUSTED)
        self.assertIn("--max-upload-mb", msg)
        big = b"\0" * (1 << 20)
        code, msg = self.call(header(), chunk(0, big), chunk(1 << 20, big), chunk(2 << 20, big))
        self.assertEqual(code, grpc.StatusCode.RESOURCE_EXHAUSTED)
        code, msg = self.call(header(), chunk(0, b"\0" * ((1 << 20) + 1)))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("1 MiB", msg)
        uploads = os.listdir(os.path.join(self.server.data_dir, "uploads"))
        self.assertEqual([u for u in uploads if os.path.getsize(
            os.path.join(self.server.data_dir, "uploads", u)) > (2 << 20)], [])

    def test_unknown_or_missing_format(self):
        code, msg = self.call(header(format=42))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("unknown format", msg)
        code, msg = self.call(header(format=pb.RECORDING_FORMAT_UNSPECIFIED))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("format is required", msg)
        code, msg = self.call(header(format=pb.RECORDING_FORMAT_FRAMES))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)

    def test_bad_spec_and_missing_header(self):
        code, msg = self.call(header(spec=pb.AnalysisSpec(estimators="oadev,bogus")))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("bogus", msg)
        code, msg = self.call(header(spec=pb.AnalysisSpec(taus="m:")))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        code, msg = self.call(chunk(0, b"abc"))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("header", msg)
        code, msg = self.call(header(upload_id="../../etc/passwd"))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        code, msg = self.call(header(), chunk(0, b"abc"))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("before the trailer", msg)

    @unittest.skipUnless(os.path.isdir(os.path.dirname(BAD_C3D)) or
                         os.environ.get("MOCAPNOISE_REQUIRE_REFDATA") == "1",
                         "../shared/refdata/c3d is absent")
    def test_corrupt_c3d_fails_the_job_with_the_reader_message(self):
        self.assertTrue(os.path.isfile(BAD_C3D), BAD_C3D + " is absent (required)")
        job = self.c.upload(BAD_C3D)
        done = self.c.wait(job.name)
        self.assertEqual(done.state, pb.JOB_STATE_FAILED)
        self.assertEqual(done.error.code, "INVALID_ARGUMENT")
        self.assertIn("bad_parameter_section.c3d: byte 5773", done.error.message)
        self.assertNotIn(self.server.data_dir, done.error.message, "no server paths leak")
        # INVALID_ARGUMENT for its input: exit 2, as analyze exits for the file (issue 15).
        rc, out, err = self.server.cli("submit", BAD_C3D, "--wait")
        self.assertEqual(rc, 2, err)
        self.assertIn("byte 5773", err)

    def test_a_job_failed_on_its_input_exits_2_as_analyze_does(self):
        # Outside tester, issue 15: submit --body with an unknown marker exited 3 (job failed)
        # where analyze exits 2; the job fails with INVALID_ARGUMENT naming the marker.
        rc, _, analyze_err = self.server.cli("analyze", FIXTURE, "--body", "W=M1,M2,X")
        self.assertEqual(rc, 2, analyze_err)
        rc, out, err = self.server.cli("submit", FIXTURE, "--body", "W=M1,M2,X", "--wait",
                                       "--request-id", "body-unknown-" + uuid.uuid4().hex)
        self.assertEqual(rc, 2, (out, err))
        self.assertIn("'X'", err)
        rc, out, _ = self.server.cli("submit", FIXTURE, "--body", "W=M1,M2,X", "--wait", "--json",
                                     "--request-id", "body-unknown-" + uuid.uuid4().hex)
        self.assertEqual(rc, 2, out)
        self.assertIn("INVALID_ARGUMENT", out)

    def test_bad_streams(self):
        def stream(*messages):
            return rpc_code(lambda: self.c.stub.StreamSamples(iter(messages)))

        h = pb.StreamSamplesRequest(header=pb.StreamHeader(request_id=uuid.uuid4().hex,
                                                           markers=["A", "B"], rate_hz=100))
        code, msg = stream(h, pb.StreamSamplesRequest(frames=pb.FrameBatch(
            first_frame=0, positions_mm=[1.0] * 7)))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("multiple of 3 x 2", msg)
        h.header.request_id = uuid.uuid4().hex
        code, msg = stream(h, pb.StreamSamplesRequest(frames=pb.FrameBatch(
            first_frame=5, positions_mm=[1.0] * 6)))
        self.assertEqual(code, grpc.StatusCode.ABORTED)
        code, msg = stream(pb.StreamSamplesRequest(header=pb.StreamHeader(
            request_id=uuid.uuid4().hex, markers=["A"], rate_hz=0)))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("rate_hz", msg)
        # A failed stream leaves a cancelled job, never a queued half-stream.
        states = {j.request_id: j.state for j in self.c.list()}
        self.assertEqual(states.get(h.header.request_id), pb.JOB_STATE_CANCELLED)


if __name__ == "__main__":
    unittest.main(verbosity=2)
