"""Hardening, amplification: a small input must not cost large resources. Declared rates,
columns and channels, one stream's size and all open streams' memory together. Black-box,
against the real binaries."""

import random
import re

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

# ---------------------------------------------------------------------------------------------
# 5: amplification.


class AmplificationTest(unittest.TestCase):
    """Default limits (--max-rate-hz 100000, --max-channels 3000)."""

    def setUp(self):
        self.server = start_server(workers=1)
        self.addCleanup(self.server.shutdown)
        self.ch, self.stub = stub_for(self.server.addr)
        self.addCleanup(self.ch.close)

    def cancel(self, name):
        code_of(lambda: self.stub.CancelJob(pb.CancelJobRequest(name=name), timeout=5))

    def test_stream_rate_above_max_rate_hz_is_invalid_argument_at_header(self):
        watch = RssWatch(self.server.proc, kill_above_mib=1500)

        def msgs(rate):
            yield stream_header(rate_hz=rate, name="fast")
            for b in range(4):
                yield frames(b * 500, [1.0, 2.0, 3.0] * 500)

        code, msg, job = code_of(lambda: self.stub.StreamSamples(msgs(1e8), timeout=30))
        if job is not None:
            self.cancel(job.name)
        time.sleep(2)
        growth = watch.stop()
        self.assertFalse(watch.killed, "the server passed 1.5 GB RSS and was killed")
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT,
                         f"rate_hz 1e8 stream: {code} {msg}")
        self.assertTrue(names_limit(msg, RATE_WORDS), f"message {msg!r} names no rate limit")
        self.assertLess(growth, 100, f"RSS grew {growth:.0f} MiB")
        for rate in (-5.0, float("inf"), float("nan"), 100000.5, 1e-300, 0.0009):
            code, msg, job = code_of(lambda: self.stub.StreamSamples(msgs(rate), timeout=30))
            if job is not None:
                self.cancel(job.name)
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, f"rate_hz {rate}: {code}")
            self.assertIn("min_rate_hz", msg, f"rate_hz {rate}: {msg}")
        # The limits themselves are allowed.
        for rate in (100000.0, 0.001):
            code, msg, job = code_of(lambda: self.stub.StreamSamples(msgs(rate), timeout=30))
            self.assertEqual(code, OK, f"rate_hz {rate} (a limit) was refused: {msg}")
            self.cancel(job.name)

    def test_file_rate_out_of_range_fails_the_job_as_invalid_input(self):
        # As a stream's header is refused (INVALID_ARGUMENT): the rate is the file's fault, not
        # a cost (an outside tester saw RESOURCE_EXHAUSTED for a file and INVALID_ARGUMENT for
        # a stream of the same rate).
        data = ("\n".join(["x"] + [str(i % 7) for i in range(300)]) + "\n").encode()
        for rate in (1e-300, 0.0009, 100000.5, 1e8, 1e12):
            code, msg, job = code_of(lambda: upload(
                self.stub, data, file_name="odd-rate.csv", format=pb.RECORDING_FORMAT_CSV,
                spec=pb.AnalysisSpec(rate_hz=rate), timeout=30))
            if code == OK:  # the rate is the file's: its job fails
                done = wait_final(self.stub, job.name, timeout_s=30)
                self.assertEqual(done.state, pb.JOB_STATE_FAILED, f"a {rate} Hz recording ran")
                self.assertIn("odd-rate.csv", done.error.message)
                code, msg = done.error.code, done.error.message
            else:  # or refused with the request
                code = code.name
            self.assertEqual(code, "INVALID_ARGUMENT", f"{rate} Hz: {msg}")
            self.assertIn("min_rate_hz", msg)
            self.assertIn("max-rate-hz", msg)

    def test_max_channels_counts_only_the_selected_channels(self):
        # 5000 columns (over the default --max-channels 3000); selecting two of them is fine.
        rng = random.Random(7)
        n = 5000
        rows = [",".join(f"c{i}" for i in range(n))]
        rows += [",".join(f"{rng.gauss(0, 1):.3f}" for _ in range(n)) for _ in range(300)]
        data = ("\n".join(rows) + "\n").encode()
        job = upload(self.stub, data, file_name="wide.csv", format=pb.RECORDING_FORMAT_CSV,
                     spec=pb.AnalysisSpec(rate_hz=100, channels="c1,c4999"), timeout=60)
        done = wait_final(self.stub, job.name, timeout_s=60)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED,
                         f"two selected channels of 5000: {done.error.code} {done.error.message}")
        # Without a selection the limit holds and its hint is one the user can follow.
        job = upload(self.stub, data, file_name="wide.csv", format=pb.RECORDING_FORMAT_CSV,
                     spec=pb.AnalysisSpec(rate_hz=100), timeout=60)
        done = wait_final(self.stub, job.name, timeout_s=60)
        self.assertEqual(done.state, pb.JOB_STATE_FAILED)
        self.assertIn("--max-channels", done.error.message)
        self.assertIn("--channels", done.error.message)

    def test_csv_with_100000_columns_fails_fast_naming_channel_limit(self):
        n = 100000
        rows = [",".join(f"c{i}" for i in range(n))] + [",".join("1" for _ in range(n))] * 3
        data = ("\n".join(rows) + "\n").encode()
        watch = RssWatch(self.server.proc, kill_above_mib=1500)
        t0 = time.monotonic()
        code, msg, job = code_of(lambda: upload(self.stub, data, file_name="wide.csv",
                                                format=pb.RECORDING_FORMAT_CSV,
                                                spec=pb.AnalysisSpec(rate_hz=100), timeout=30))
        try:
            if code == OK:
                done = wait_final(self.stub, job.name, timeout_s=10)
            else:
                done = None
        except grpc.RpcError as e:
            done = None
            code, msg = e.code(), e.details()
        elapsed = time.monotonic() - t0
        time.sleep(0.5)
        growth = watch.stop()
        if job is not None and (done is None or done.state not in
                                (pb.JOB_STATE_FAILED, pb.JOB_STATE_SUCCEEDED)):
            self.cancel(job.name)
        self.assertFalse(watch.killed, "the server passed 1.5 GB RSS and was killed")
        self.assertEqual(code, OK, f"the upload itself: {code} {msg}")
        self.assertIsNotNone(done)
        self.assertEqual(done.state, pb.JOB_STATE_FAILED,
                         f"100 000-column job after {elapsed:.1f} s: state {done.state}")
        self.assertLess(elapsed, 10)
        self.assertIn(done.error.code, ("INVALID_ARGUMENT", "RESOURCE_EXHAUSTED"),
                      done.error.message)
        self.assertTrue(names_limit(done.error.message, CHANNEL_WORDS),
                        f"error {done.error.message!r} does not name the channel limit")
        self.assertLess(growth, 100, f"RSS grew {growth:.0f} MiB")


class HugeNamesTest(unittest.TestCase):
    """Outside tester: a 100 KB label made the client see 'received initial metadata size
    exceeds limit' instead of the refusal; the refusal quoted the whole name."""

    def test_huge_label_keys_and_marker_names_are_refused_with_a_short_message(self):
        s = start_server(workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        huge = "k" * 100_000
        for labels in ({huge: "v"}, {"k": huge}):
            code, msg, job = code_of(lambda: upload(stub, labels=labels, timeout=30))
            self.assertIsNone(job)
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, msg[:300])
            self.assertLess(len(msg), 400, msg[:400])
        for markers in ([huge], ["A", "A" * 1000, "A" * 1000]):
            code, msg, job = code_of(lambda: stub.StreamSamples(iter([
                stream_header(markers=markers), frames(0, [1.0, 2.0, 3.0] * len(markers))]),
                timeout=30))
            self.assertIsNone(job)
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, msg[:300])
            self.assertLess(len(msg), 400, msg[:400])
            self.assertIn("bytes)", msg)


def msgs(total_bytes, per_batch=3 * 2048):
    """A one-marker stream of at least total_bytes of positions, in 48 KiB batches."""
    yield stream_header(rate_hz=100.0, spec=pb.AnalysisSpec(estimators="oadev"))
    for i in range(-(-total_bytes // (per_batch * 8))):
        yield frames(i * (per_batch // 3), [0.5 + 1e-3 * (i % 7)] * per_batch)


class StreamSizeLimitTest(unittest.TestCase):
    def test_stream_beyond_max_stream_mb_is_resource_exhausted(self):
        s = start_server("--max-stream-mb", "1", workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)

        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(512 << 10), timeout=60))
        self.assertEqual(code, OK, f"a 0.5 MiB stream under --max-stream-mb 1: {msg}")
        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(2 << 20), timeout=60))
        if job is not None:
            code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=5))
        self.assertEqual(code, RE, f"a 2 MiB stream under --max-stream-mb 1: {code} {msg}")


class StreamsTogetherLimitTest(unittest.TestCase):
    """Outside tester: six concurrent 400 MB streams from two tokens took the server to 3.3 GB,
    and the idle server kept 1.5 GB after they ended. All open streams share one budget now
    (shown on /metrics), and a closed stream's blocks are unmapped (frame_blocks_test)."""

    def test_streams_share_max_streams_mb_and_credit_it_back_when_they_close(self):
        admin = harness.free_port()
        s = start_server("--max-streams-mb", "24", "--admin-listen", f"127.0.0.1:{admin}",
                         workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)

        def cancel(job):
            if job is not None:
                code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=5))

        def held_mib():
            with urllib.request.urlopen(f"http://127.0.0.1:{admin}/metrics", timeout=10) as r:
                for line in r.read().decode().splitlines():
                    if line.startswith("mocapnoise_stream_memory_bytes "):
                        return float(line.split()[-1]) / (1 << 20)
            return None

        self.assertEqual(held_mib(), 0)
        gate = threading.Event()
        self.addCleanup(gate.set)
        # A holds 12 MiB of positions in two 8 MiB blocks (16 MiB of the 24) and stays open.
        a = IdleCall(stub.StreamSamples, list(msgs(12 << 20)), gate)
        self.assertEqual(harness.eventually(lambda: held_mib() == 16, 30 * TIME_SCALE), True,
                         f"stream A holds {held_mib()} MiB")
        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(12 << 20), timeout=60))
        cancel(job)
        self.assertEqual(code, RE, f"a second 12 MiB stream beside A under 24 MiB: {code} {msg}")
        self.assertIn("--max-streams-mb", msg)
        self.assertEqual(harness.eventually(lambda: held_mib() == 16, 10 * TIME_SCALE), True,
                         f"after the refused stream {held_mib()} MiB are held, not A's 16")
        gate.set()
        code, msg, _ = a.outcome(30 * TIME_SCALE)
        self.assertEqual(code, OK, f"stream A, once it closed: {msg}")
        for j in stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs:
            cancel(j)
        self.assertEqual(harness.eventually(lambda: held_mib() == 0, 10 * TIME_SCALE), True,
                         f"closed streams still hold {held_mib()} MiB")
        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(12 << 20), timeout=60))
        cancel(job)
        self.assertEqual(code, OK, f"a 12 MiB stream after A closed: {msg}")


class ParallelStreamsAtTheLimitTest(unittest.TestCase):
    """Outside tester: after a limit cancel a live stream's job said frames_received 0 (the
    header's count) whatever the server had taken in, and of 3 parallel streams past
    --max-streams-mb one was refused only after the others had let go of memory they no longer
    held. Each is refused with RESOURCE_EXHAUSTED naming the limit and the frames its job took
    in, GetJob shows that count, and the memory is credited back at once."""

    def test_three_streams_past_max_streams_mb_are_all_cancelled_with_their_counts(self):
        admin = harness.free_port()
        s = start_server("--max-streams-mb", "16", "--admin-listen", f"127.0.0.1:{admin}",
                         workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)

        def held_bytes():
            for line in scrape(admin).splitlines():
                if line.startswith("mocapnoise_stream_memory_bytes "):
                    return float(line.split()[-1])
            return None

        def stream(seed, out):
            # 40 MiB of doubles (no float32 holds them) in batches of a seed's size: each
            # stream alone needs more than the 16 MiB all streams may hold.
            per = random.Random(seed).choice((1000, 2048, 3333, 5000))
            rid = uuid.uuid4().hex
            batches = [[0.5 + 1e-3 * ((j + k) % 7) for k in range(3 * per)] for j in range(7)]

            def gen():
                yield stream_header(request_id=rid,
                                    spec=pb.AnalysisSpec(estimators="oadev"))
                for i in range(-(-(40 << 20) // (per * 24))):
                    yield frames(i * per, batches[i % 7])

            out[seed] = (per, rid) + code_of(lambda: stub.StreamSamples(gen(), timeout=120))

        for round_ in range(3):  # several batch sizes and orders
            out = {}
            threads = [threading.Thread(target=stream, args=(10 * round_ + i, out))
                       for i in range(3)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(timeout=180)
            self.assertEqual(len(out), 3, "a stream did not end")
            taken = []
            for seed, (per, rid, code, msg, job) in out.items():
                self.assertIsNone(job, "a 40 MiB stream under --max-streams-mb 16 closed")
                self.assertEqual(code, RE, f"stream {seed}: {code} {msg}")
                self.assertIn("--max-streams-mb", msg)
                m = re.search(r"(jobs/\d+) is cancelled with the (\d+) frames received", msg)
                self.assertIsNotNone(m, msg)
                name, frames_in = m.group(1), int(m.group(2))
                self.assertEqual(frames_in % per, 0, f"not whole batches of {per}: {msg}")
                self.assertLessEqual(frames_in * 24, 16 << 20, msg)
                done = stub.GetJob(pb.GetJobRequest(name=name), timeout=10)
                self.assertEqual(done.state, pb.JOB_STATE_CANCELLED, msg)
                self.assertEqual(done.frames_received, frames_in,
                                 f"GetJob says {done.frames_received} frames, the stream's "
                                 f"status {frames_in}")
                self.assertIn("--max-streams-mb", done.stage)
                taken.append(frames_in)
            self.assertGreater(max(taken), 0, "no stream took any frames in")
            self.assertEqual(harness.eventually(lambda: held_bytes() == 0, 10 * TIME_SCALE),
                             True, f"{held_bytes()} bytes still held after all streams ended")
        # The budget is whole again: a stream that fits closes.
        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(4 << 20), timeout=60))
        self.assertEqual(code, OK, msg)
        code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=5))


class DynamicCostTest(unittest.TestCase):
    """Outside tester: a --dynamic job took 1.72 GB under the default --max-job-memory-mb, whose
    estimate did not count the windows. Their cost is estimated before the analysis now."""

    @staticmethod
    def recording():
        rng = random.Random(11)  # 600 s of 3 white columns at 120 Hz
        rows = ["a,b,c"] + [f"{rng.gauss(0, 1):.4f},{rng.gauss(0, 1):.4f},{rng.gauss(0, 1):.4f}"
                            for _ in range(72000)]
        return ("\n".join(rows) + "\n").encode()

    def run_job(self, *flags, dynamic):
        server = start_server(*flags, workers=1)
        self.addCleanup(server.shutdown)
        ch, stub = stub_for(server.addr)
        self.addCleanup(ch.close)
        t0 = time.monotonic()
        job = upload(stub, self.recording(), file_name="white.csv",
                     format=pb.RECORDING_FORMAT_CSV,
                     spec=pb.AnalysisSpec(rate_hz=120, dynamic=dynamic), timeout=60)
        done = wait_final(stub, job.name, timeout_s=120)
        return stub, done, time.monotonic() - t0

    def test_windows_over_max_result_mb_fail_before_the_analysis(self):
        # 477 windows x 3 channels x 8 octave taus: about 2.6 MB of window curves.
        _, done, elapsed = self.run_job("--max-result-mb", "1", dynamic="5,1.25")
        self.assertEqual(done.state, pb.JOB_STATE_FAILED)
        self.assertEqual(done.error.code, "RESOURCE_EXHAUSTED", done.error.message)
        for word in ("--dynamic", "--max-result-mb", "step"):
            self.assertIn(word, done.error.message)
        self.assertLess(elapsed, 20)

    def test_windows_over_max_job_memory_mb_fail_naming_the_dynamic_share(self):
        _, done, _ = self.run_job("--max-job-memory-mb", "16", dynamic="5,1.25")
        self.assertEqual(done.state, pb.JOB_STATE_FAILED)
        self.assertEqual(done.error.code, "RESOURCE_EXHAUSTED", done.error.message)
        for word in ("--dynamic", "--max-job-memory-mb"):
            self.assertIn(word, done.error.message)

    def test_the_same_job_within_the_limits_succeeds_and_its_result_fits(self):
        stub, done, _ = self.run_job("--max-result-mb", "4", dynamic="5,1.25")
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        result = stub.GetResult(pb.GetResultRequest(name=done.name), timeout=30)
        size = len(result.analysis_json)
        self.assertGreater(size, 1 << 20, "the windows were stored")
        self.assertLess(size, 4 << 20)


class BodyChannelBudgetTest(unittest.TestCase):
    """Rigid-body channels (issue 15) count in --max-channels as the other channels do: a body
    is seven channels, NAME.rx one, and a job with bodies analyses only their channels."""

    def test_body_channels_count_against_max_channels(self):
        s = start_server("--max-channels", "10", workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        # Four markers of a rigid square with noise: 12 marker axes, over the limit of 10.
        rng = random.Random(11)
        shape = [(0, 0, 0), (100, 0, 0), (0, 60, 0), (100, 60, 20)]
        rows = ["t_s," + ",".join(f"M{i}.{a}" for i in range(4) for a in "xyz")]
        for k in range(400):
            rows.append(f"{k / 100:.2f}," + ",".join(
                f"{c + rng.gauss(0, 0.02):.4f}" for p in shape for c in p))
        data = ("\n".join(rows) + "\n").encode()

        def run(**spec):
            job = upload(stub, data, file_name="body.csv", format=pb.RECORDING_FORMAT_CSV,
                         spec=pb.AnalysisSpec(**spec), timeout=60)
            return wait_final(stub, job.name, timeout_s=120)

        one = "B=M0,M1,M2,M3"
        done = run(bodies=[one])
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED,
                         f"one body is 7 channels of 10: {done.error.message}")
        done = run(bodies=[one, "C=M0,M1,M3"])
        self.assertEqual(done.state, pb.JOB_STATE_FAILED, "two bodies are 14 channels of 10")
        self.assertIn("14 channels", done.error.message)
        self.assertIn("--max-channels", done.error.message)
        done = run(bodies=[one, "C=M0,M1,M3"], channels="B.rx,C")
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED,
                         f"B.rx and C's seven are 8 channels: {done.error.message}")
        done = run(bodies=[one], channels="B,M0,M1")
        self.assertEqual(done.state, pb.JOB_STATE_FAILED, "7 + 2 x 3 marker axes are 13")
        self.assertIn("13 channels", done.error.message)


if __name__ == "__main__":
    unittest.main(verbosity=2)
