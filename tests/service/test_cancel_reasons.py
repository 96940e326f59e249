"""A job cancelled before it ran says why: the stream that went idle, the stream that ended in
an error, the client that called CancelJob. (Its stage said only "cancelled".)"""

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)


def receiving_job(stub):
    """The one job of the server that is receiving a stream, once it exists."""
    deadline = time.monotonic() + 20 * TIME_SCALE
    while time.monotonic() < deadline:
        for j in stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs:
            if j.state == pb.JOB_STATE_RECEIVING:
                return j
        time.sleep(0.05)
    raise AssertionError("no stream job ever showed up as RECEIVING")


class CancelReasonTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = start_server("--idle-timeout-s", "1", workers=1)
        cls.ch, cls.stub = stub_for(cls.server.addr)

    @classmethod
    def tearDownClass(cls):
        cls.ch.close()
        cls.server.shutdown()

    def test_an_idle_stream_leaves_a_job_that_names_the_timeout(self):
        gate = threading.Event()
        self.addCleanup(gate.set)
        call = IdleCall(self.stub.StreamSamples,
                        [stream_header(markers=["A"]), frames(0, [1.0, 2.0, 3.0] * 20)], gate)
        job = receiving_job(self.stub)
        code, msg, _ = call.outcome(15 * TIME_SCALE)
        self.assertEqual(code, DE, msg)
        done = wait_final(self.stub, job.name)
        self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
        self.assertTrue(done.stage.startswith("cancelled: "), done.stage)
        self.assertIn("idle", done.stage, "the stage names the idle timeout")
        self.assertIn("1 s", done.stage, "and how long it was")

    def test_a_stream_that_sends_a_bad_message_leaves_a_job_that_names_the_error(self):
        def gen():
            yield stream_header(markers=["A", "B"])
            yield frames(0, [1.0] * 60)
            yield pb.StreamSamplesRequest()  # neither header nor frames
        code, msg, _ = code_of(lambda: self.stub.StreamSamples(gen(), timeout=10))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, msg)
        jobs = [j for j in self.stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs
                if j.state == pb.JOB_STATE_CANCELLED and "empty message" in j.stage]
        self.assertEqual(len(jobs), 1, "one cancelled job whose stage quotes the error: "
                         + repr([j.stage for j in self.stub.ListJobs(
                             pb.ListJobsRequest(), timeout=10).jobs]))

    def test_cancel_job_says_it_was_requested(self):
        gate = threading.Event()
        self.addCleanup(gate.set)
        IdleCall(self.stub.StreamSamples,
                 [stream_header(markers=["A"]), frames(0, [1.0, 2.0, 3.0] * 20)], gate)
        job = receiving_job(self.stub)
        self.stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=10)
        done = self.stub.GetJob(pb.GetJobRequest(name=job.name), timeout=10)
        self.assertEqual(done.state, pb.JOB_STATE_CANCELLED)
        self.assertEqual(done.stage, "cancelled: requested with CancelJob")


if __name__ == "__main__":
    unittest.main()
