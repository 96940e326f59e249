"""Hardening: per-call identity, bounded uploads and streams, idle timeouts, a full disk,
descriptor exhaustion, amplification limits, upload integrity, reflection and metrics behind
auth, log/terminal escaping, the queue bound under concurrency, start-up address checks,
room-scoped status and WaitJob timeout validation. Black-box, against the real binaries."""

import errno
import hashlib
import json
import os
import resource
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import unittest
import urllib.request
import uuid

import harness
from harness import FIXTURE, grpc, pb, strip_volatile
from mocapnoise_client import pb_grpc

OK = grpc.StatusCode.OK
# Sanitizer runs (scripts/test-sanitize.sh) are several times slower: waits scale by this.
TIME_SCALE = float(os.environ.get("MOCAPNOISE_TEST_TIME_SCALE", "1"))
# tmpfs mounts need root: as another user the tests ask sudo (without a password prompt).
AS_ROOT = [] if os.geteuid() == 0 else ["sudo", "-n"]
RE = grpc.StatusCode.RESOURCE_EXHAUSTED
DE = grpc.StatusCode.DEADLINE_EXCEEDED

DATA = open(FIXTURE, "rb").read()
# Fits long enough (several seconds on one worker) to keep a job RUNNING while a test acts.
LONG = pb.AnalysisSpec(fit="varpro", gm=4, bootstrap=2000)

TOKENS = {
    "tok-a": ("room-a", ["submit", "read"]),
    "tok-a-ro": ("room-a", ["read"]),
    "tok-b": ("room-b", ["submit", "read"]),
    "tok-b-ro": ("room-b", ["read"]),
    "tok-c": ("room-c", ["submit", "read"]),
    "tok-admin": ("ops", ["admin"]),
}

NEW_LIMITS = {  # config key -> (flag, default)
    "max_uploads": ("--max-uploads", 64),
    "max_uploads_per_room": ("--max-uploads-per-room", 16),
    "idle_timeout_s": ("--idle-timeout-s", 60),
    "min_free_disk_mb": ("--min-free-disk-mb", 256),
    "max_rate_hz": ("--max-rate-hz", 100000),
    "max_channels": ("--max-channels", 3000),
    "max_stream_mb": ("--max-stream-mb", 1024),
}


# ---------------------------------------------------------------------------------------------
# helpers


def write_tokens(path):
    entries = [{"name": t, "room": room, "roles": roles,
                "sha256": hashlib.sha256(t.encode()).hexdigest()}
               for t, (room, roles) in TOKENS.items()]
    with open(path, "w") as f:
        json.dump({"tokens": entries}, f)


def md(token):
    return (("authorization", "Bearer " + token),) if token else ()


def local_channel(addr):
    """A channel as the Python client makes one on loopback (local credentials)."""
    return grpc.secure_channel(
        addr, grpc.local_channel_credentials(grpc.LocalConnectionType.LOCAL_TCP),
        options=[("grpc.max_receive_message_length", 256 << 20)])


def stub_for(addr):
    ch = local_channel(addr)
    return ch, pb_grpc.NoiseAnalysisServiceStub(ch)


def header(**kw):
    fields = dict(upload_id=uuid.uuid4().hex, request_id=uuid.uuid4().hex, file_name="x.c3d",
                  format=pb.RECORDING_FORMAT_AUTO)
    fields.update(kw)
    return pb.UploadRecordingRequest(header=pb.UploadHeader(**fields))


def chunk(offset, data):
    return pb.UploadRecordingRequest(chunk=pb.UploadChunk(offset_bytes=offset, data=data))


def trailer(data):
    return pb.UploadRecordingRequest(trailer=pb.UploadTrailer(
        total_size_bytes=len(data), sha256_hex=hashlib.sha256(data).hexdigest()))


def upload_messages(data, chunk_bytes=1 << 20, **hdr):
    yield header(**hdr)
    for pos in range(0, len(data), chunk_bytes):
        yield chunk(pos, data[pos:pos + chunk_bytes])
    yield trailer(data)


def upload(stub, data=DATA, token=None, timeout=60, **hdr):
    """A complete UploadRecording call; returns the Job or raises the RpcError."""
    return stub.UploadRecording(upload_messages(data, **hdr), metadata=md(token), timeout=timeout)


def stream_header(**kw):
    fields = dict(request_id=uuid.uuid4().hex, markers=["A"], rate_hz=100.0, name="s")
    fields.update(kw)
    return pb.StreamSamplesRequest(header=pb.StreamHeader(**fields))


def frames(first, values):
    return pb.StreamSamplesRequest(frames=pb.FrameBatch(first_frame=first, positions_mm=values))


def code_of(fn):
    """(code, details, result) of a call; result is None when it raised."""
    try:
        r = fn()
    except grpc.RpcError as e:
        return e.code(), e.details() or "", None
    return OK, "", r


def wait_final(stub, name, token=None, timeout_s=120):
    deadline = time.monotonic() + timeout_s
    while True:
        job = stub.GetJob(pb.GetJobRequest(name=name), metadata=md(token), timeout=10)
        if job.state in (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED, pb.JOB_STATE_CANCELLED) \
                or time.monotonic() > deadline:
            return job
        time.sleep(0.1)


def wait_state(stub, name, states, token=None, timeout_s=30):
    deadline = time.monotonic() + timeout_s
    while True:
        job = stub.GetJob(pb.GetJobRequest(name=name), metadata=md(token), timeout=10)
        if job.state in states or time.monotonic() > deadline:
            return job
        time.sleep(0.05)


def rss_mib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


class RssWatch:
    """Samples a process's RSS; kills it beyond kill_above_mib (protects the test machine
    from a server that does not bound its memory)."""

    def __init__(self, proc, kill_above_mib):
        self.proc = proc
        self.start_mib = rss_mib(proc.pid)
        self.peak_mib = self.start_mib
        self.kill_above = self.start_mib + kill_above_mib
        self.killed = False
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.is_set():
            r = rss_mib(self.proc.pid)
            self.peak_mib = max(self.peak_mib, r)
            if r > self.kill_above and self.proc.poll() is None:
                self.killed = True
                self.proc.kill()
            time.sleep(0.02)

    def stop(self):
        self._stop.set()
        self._t.join(5)
        return self.peak_mib - self.start_mib


class Server(harness.Server):
    """harness.Server plus an optional RLIMIT_NOFILE soft limit and a log path of choice."""

    def __init__(self, *extra, nofile=None, log_path=None, **kw):
        super().__init__(*extra, **kw)
        self.nofile = nofile
        if log_path:
            self.log_path = log_path

    def start(self, wait=True):
        if self.nofile is None:
            return super().start(wait)
        nofile = self.nofile

        def limit():
            # Soft and hard: an operator's limit the server cannot raise.
            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))

        with open(self.log_path, "a") as log:
            self.proc = subprocess.Popen(
                [harness.SERVER_BIN, "--listen", self.addr, "--data-dir", self.data_dir,
                 "--workers", str(self.workers)] + self.extra,
                stdout=log, stderr=subprocess.STDOUT, env=self.env, preexec_fn=limit)
        if wait:
            self.wait_ready()
        return self

    def shutdown(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.close()


def start_server(*flags, **kw):
    """Starts a server; a refusal (e.g. an unknown flag) fails with the server's own words."""
    s = Server(*flags, **kw)
    try:
        return s.start()
    except RuntimeError as e:
        s.close()
        raise AssertionError(f"mocapnoised {' '.join(flags)} did not start: {e}") from None


class IdleCall:
    """A client-streaming call that sends `messages` and then goes quiet until `gate` is set."""

    def __init__(self, method, messages, gate, token=None):
        self.t_done = None
        self.t0 = time.monotonic()

        def gen():
            for m in messages:
                yield m
            gate.wait()

        self.future = method.future(gen(), metadata=md(token))
        self.future.add_done_callback(self._done)

    def _done(self, _):
        self.t_done = time.monotonic()

    def outcome(self, timeout):
        """(code, details, seconds until it ended); code None when still open."""
        try:
            self.future.result(timeout=timeout)
            code, msg = OK, ""
        except grpc.FutureTimeoutError:
            return None, "still open", None
        except grpc.RpcError as e:
            code, msg = e.code(), e.details() or ""
        t = self.t_done if self.t_done is not None else time.monotonic()
        return code, msg, t - self.t0


def names_limit(msg, words):
    return any(w.lower() in msg.lower() for w in words)


# ---------------------------------------------------------------------------------------------
# The new flags exist, default as documented, and come from --config too.


def print_config(*args):
    e = {k: v for k, v in os.environ.items() if not k.startswith("MOCAPNOISED_")}
    p = subprocess.run([harness.SERVER_BIN, "--print-config", "--data-dir", "/x", *args],
                       capture_output=True, text=True, env=e, timeout=30)
    values = {}
    for line in p.stdout.splitlines():
        if " = " not in line:
            continue
        key, rest = line.split(" = ", 1)
        value, source = rest.rsplit("  (", 1)
        values[key] = (value, source.rstrip(")"))
    return p.returncode, values, p.stderr


class OutsideTesterFindingsTest(unittest.TestCase):
    """Found by an outside tester of the pipelined upload and stream paths."""

    @classmethod
    def setUpClass(cls):
        cls.server = start_server(workers=1)
        cls.ch, cls.stub = stub_for(cls.server.addr)

    @classmethod
    def tearDownClass(cls):
        cls.ch.close()
        cls.server.shutdown()

    def test_a_second_server_on_the_same_port_or_data_dir_refuses_to_start(self):
        for same_port in (True, False):
            d = tempfile.mkdtemp(prefix="mocapnoised-second-")
            self.addCleanup(shutil.rmtree, d, True)
            listen = self.server.addr if same_port else f"127.0.0.1:{harness.free_port()}"
            data = d if same_port else self.server.data_dir
            p = subprocess.run([harness.SERVER_BIN, "--listen", listen, "--data-dir", data],
                               capture_output=True, text=True, timeout=60)
            self.assertNotEqual(p.returncode, 0, "a second server started")
            self.assertIn("cannot listen" if same_port else "uses the data directory", p.stderr)
        self.assertEqual(self.stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs is not None,
                         True, "the first server still answers")

    def test_resuming_right_after_a_cut_upload_is_never_aborted(self):
        for i in range(30):
            h = header(file_name="x.c3d")
            code, _, _ = code_of(lambda: self.stub.UploadRecording(iter([h, chunk(0, DATA[:5000])]),
                                                                   timeout=15))
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT)  # ended before the trailer
            code, msg, job = code_of(lambda: self.stub.UploadRecording(iter(
                [h, chunk(5000, DATA[5000:]), trailer(DATA)]), timeout=30))
            self.assertEqual(code, OK, f"try {i}: {code} {msg}")
            self.assertEqual(job.size_bytes, len(DATA))

    def test_a_cut_stream_cannot_be_retried_silently_under_its_request_id(self):
        rid = uuid.uuid4().hex
        go = threading.Event()
        self.addCleanup(go.set)

        def cut():
            yield stream_header(request_id=rid)
            yield frames(0, [1.0, 2.0, 3.0] * 10)
            go.wait(30)

        f = self.stub.StreamSamples.future(cut(), timeout=60)
        job_name = None
        deadline = time.monotonic() + 10
        while job_name is None and time.monotonic() < deadline:
            for j in self.stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs:
                if j.request_id == rid:
                    job_name = j.name
            time.sleep(0.05)
        self.assertIsNotNone(job_name)
        # While it is open, a second stream with the id is ABORTED.
        code, msg, _ = code_of(lambda: self.stub.StreamSamples(iter(
            [stream_header(request_id=rid), frames(0, [1.0, 2.0, 3.0] * 10)]), timeout=15))
        self.assertEqual(code, grpc.StatusCode.ABORTED, msg)
        f.cancel()
        wait_state(self.stub, job_name, (pb.JOB_STATE_CANCELLED,))
        code, msg, _ = code_of(lambda: self.stub.StreamSamples(iter(
            [stream_header(request_id=rid), frames(0, [1.0, 2.0, 3.0] * 10)]), timeout=15))
        self.assertEqual(code, grpc.StatusCode.ALREADY_EXISTS, msg)
        self.assertIn("new request_id", msg)
        # A stream that closed is the same job when sent again (idempotent, like uploads).
        rid2 = uuid.uuid4().hex
        msgs = [stream_header(request_id=rid2), frames(0, [1.0, 2.0, 3.0] * 10)]
        first = self.stub.StreamSamples(iter(msgs), timeout=30)
        again = self.stub.StreamSamples(iter(msgs), timeout=30)
        self.assertEqual(first.name, again.name)

    def test_stream_marker_names_must_be_unique_and_nameable_and_positions_finite(self):
        for markers in (["A", "A"], [""], ["A,B"], ["dist(A"], ["has space"], ["x" * 65]):
            code, msg, _ = code_of(lambda: self.stub.StreamSamples(iter(
                [stream_header(markers=markers), frames(0, [1.0, 2.0, 3.0] * len(markers))]),
                timeout=15))
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, f"{markers}: {msg}")
            self.assertIn("header.markers[", msg)
        code, msg, _ = code_of(lambda: self.stub.StreamSamples(iter(
            [stream_header(), frames(0, [1.0, 2.0, 3.0, 1.0, float("inf"), 3.0])]), timeout=15))
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, msg)
        self.assertIn("frame 1", msg)
        # NaN stays an occlusion.
        code, msg, job = code_of(lambda: self.stub.StreamSamples(iter(
            [stream_header(), frames(0, [1.0, 2.0, 3.0, float("nan"), 2.0, 3.0] * 200)]),
            timeout=15))
        self.assertEqual(code, OK, msg)

    def test_cli_stream_batch_larger_than_a_message_is_split(self):
        with tempfile.TemporaryDirectory() as d:
            rec = os.path.join(d, "m37.c3d")
            rc, _, err = harness.cli("simulate", "--h0", "1e-4", "--markers", "37", "--duration",
                                     "60", "--rate", "100", "-o", rec)
            self.assertEqual(rc, 0, err)
            rc, out, err = self.server.cli("stream", rec, "--batch", "20000", "--json")
            self.assertEqual(rc, 0, err)
            self.assertEqual(json.loads(out)["frames_received"], 6000)


class NewLimitsConfigTest(unittest.TestCase):
    def test_new_limits_have_documented_defaults_in_print_config(self):
        rc, v, err = print_config()
        self.assertEqual(rc, 0, err)
        for key, (_, default) in NEW_LIMITS.items():
            self.assertIn(key, v, f"--print-config does not show {key}")
            self.assertEqual(float(v[key][0]), default, f"{key} default")
            self.assertEqual(v[key][1], "default", key)

    def test_new_limits_settable_by_flag_and_config_file(self):
        flags = []
        for i, (key, (flag, _)) in enumerate(NEW_LIMITS.items()):
            flags += [flag, str(i + 2)]
        rc, v, err = print_config(*flags)
        self.assertEqual(rc, 0, f"flags refused: {err}")
        for i, key in enumerate(NEW_LIMITS):
            self.assertEqual((float(v[key][0]), v[key][1]), (i + 2, "flag"), key)
        with tempfile.TemporaryDirectory() as d:
            cfg = os.path.join(d, "c.json")
            with open(cfg, "w") as f:
                json.dump({key: i + 5 for i, key in enumerate(NEW_LIMITS)}, f)
            rc, v, err = print_config("--config", cfg)
            self.assertEqual(rc, 0, f"config keys refused: {err}")
            for i, key in enumerate(NEW_LIMITS):
                self.assertEqual((float(v[key][0]), v[key][1]), (i + 5, f"file {cfg}"), key)


# ---------------------------------------------------------------------------------------------
# 1, 2, 8 (room length), 11, 12: one server with tokens and rooms.


class TokenRoomTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.server, cls.channels, cls.cleanup_jobs = None, {}, []
        try:
            cls._setup()
        except BaseException:
            cls.tearDownClass()
            raise

    @classmethod
    def _setup(cls):
        cls.server = start_server("--tokens", cls.tokens, workers=1)
        # Set-up and checks other than behaviour 1/2 use one channel per token, so they do
        # not depend on per-call identity; cls.stub carries only the admin token.
        cls.channels = {t: stub_for(cls.server.addr) for t in TOKENS}
        cls.ch, cls.stub = cls.channels["tok-admin"]
        s = cls.stub
        cls.a_done = upload(cls.own("tok-a"), token="tok-a", file_name="a.c3d").name
        cls.b_done = upload(s, token="tok-admin", room="room-b", file_name="b.c3d").name
        cls.c_done = upload(cls.own("tok-c"), token="tok-c", file_name="c.c3d").name
        for n in (cls.a_done, cls.b_done, cls.c_done):
            job = wait_final(s, n, token="tok-admin")
            assert job.state == pb.JOB_STATE_SUCCEEDED, (n, job)
        # Room b keeps one long job running and more queued behind it (one worker).
        cls.b_long = [upload(s, token="tok-admin", room="room-b", spec=LONG,
                             file_name=f"long{i}.c3d").name for i in range(3)]
        cls.cleanup_jobs += cls.b_long

    @classmethod
    def tearDownClass(cls):
        if cls.channels:
            for n in cls.cleanup_jobs:
                code_of(lambda: cls.stub.CancelJob(pb.CancelJobRequest(name=n),
                                                   metadata=md("tok-admin"), timeout=5))
        for ch, _ in cls.channels.values():
            ch.close()
        if cls.server is not None:
            cls.server.shutdown()
        cls.tmp.cleanup()

    @classmethod
    def own(cls, token):
        """The stub of a channel that only ever carries `token`."""
        return cls.channels[token][1]

    def queued_b_job(self):
        """A room-b job that is not final (for cancel and WaitJob checks): a fresh long one."""
        name = upload(self.stub, token="tok-admin", room="room-b", spec=LONG,
                      file_name="target.c3d").name
        self.cleanup_jobs.append(name)
        return name

    def admin_first(self):
        """A fresh channel whose first call carries the admin token (the old bug's order)."""
        ch, stub = stub_for(self.server.addr)
        self.addCleanup(ch.close)
        jobs = stub.ListJobs(pb.ListJobsRequest(page_size=1000), metadata=md("tok-admin"),
                             timeout=10).jobs
        self.assertIn(self.b_done, [j.name for j in jobs], "admin sees room b")
        return stub

    def assert_room_view(self, stub, token, room):
        jobs = stub.ListJobs(pb.ListJobsRequest(page_size=1000), metadata=md(token),
                             timeout=10).jobs
        rooms = sorted({j.room for j in jobs})
        self.assertEqual(rooms, [room], f"{token} on a shared channel listed rooms {rooms}")

    # 1 -----------------------------------------------------------------------------------
    def test_identity_per_call_admin_first_then_read_token_lists_only_its_room(self):
        stub = self.admin_first()
        self.assert_room_view(stub, "tok-a-ro", "room-a")
        stub.GetServerStatus(pb.GetServerStatusRequest(), metadata=md("tok-admin"), timeout=10)
        self.assert_room_view(stub, "tok-a-ro", "room-a")

    def test_identity_per_call_admin_first_then_read_token_get_and_result_not_found(self):
        stub = self.admin_first()
        code, msg, _ = code_of(lambda: stub.GetJob(pb.GetJobRequest(name=self.b_done),
                                                   metadata=md("tok-a-ro"), timeout=10))
        self.assertEqual(code, grpc.StatusCode.NOT_FOUND,
                         f"room-a token read a room-b job after an admin call on the channel: {msg}")
        stub.GetJob(pb.GetJobRequest(name=self.b_done), metadata=md("tok-admin"), timeout=10)
        code, msg, _ = code_of(lambda: stub.GetResult(pb.GetResultRequest(name=self.b_done),
                                                      metadata=md("tok-a-ro"), timeout=10))
        self.assertEqual(code, grpc.StatusCode.NOT_FOUND,
                         f"room-a token read a room-b result after an admin call: {msg}")

    def test_identity_per_call_admin_first_then_read_token_upload_permission_denied(self):
        stub = self.admin_first()
        code, msg, job = code_of(lambda: upload(stub, token="tok-a-ro", timeout=30))
        if job is not None:
            self.cleanup_jobs.append(job.name)
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED,
                         f"read-only token uploaded after an admin call on the channel: {msg}")

    def test_identity_per_call_admin_first_then_room_a_cancel_of_room_b_not_found(self):
        target = self.queued_b_job()
        stub = self.admin_first()
        code, msg, _ = code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=target),
                                                      metadata=md("tok-a"), timeout=10))
        self.assertEqual(code, grpc.StatusCode.NOT_FOUND,
                         f"room-a submit token cancelled a room-b job: {msg}")
        job = stub.GetJob(pb.GetJobRequest(name=target), metadata=md("tok-admin"), timeout=10)
        self.assertFalse(job.cancel_requested, "the room-b job was marked for cancellation")
        self.assertNotEqual(job.state, pb.JOB_STATE_CANCELLED, "the room-b job was cancelled")

    def test_identity_per_call_read_token_first_then_admin_sees_everything(self):
        ch, stub = stub_for(self.server.addr)
        self.addCleanup(ch.close)
        self.assert_room_view(stub, "tok-a-ro", "room-a")
        jobs = stub.ListJobs(pb.ListJobsRequest(page_size=1000), metadata=md("tok-admin"),
                             timeout=10).jobs
        rooms = {j.room for j in jobs}
        self.assertTrue({"room-a", "room-b", "room-c"} <= rooms,
                        f"admin after a room-a call on the same channel saw only {sorted(rooms)}")
        code, msg, job = code_of(lambda: stub.GetJob(pb.GetJobRequest(name=self.b_done),
                                                     metadata=md("tok-admin"), timeout=10))
        self.assertEqual(code, OK, f"admin GetJob of a room-b job after a room-a call: {msg}")
        code, msg, _ = code_of(lambda: stub.GetResult(pb.GetResultRequest(name=self.b_done),
                                                      metadata=md("tok-admin"), timeout=10))
        self.assertEqual(code, OK, f"admin GetResult after a room-a call: {msg}")
        # ... and the lesser token again is still confined.
        self.assert_room_view(stub, "tok-a-ro", "room-a")
        code, _, _ = code_of(lambda: stub.GetJob(pb.GetJobRequest(name=self.b_done),
                                                 metadata=md("tok-a-ro"), timeout=10))
        self.assertEqual(code, grpc.StatusCode.NOT_FOUND)

    # 2 -----------------------------------------------------------------------------------
    def test_16_threads_one_channel_many_tokens_each_see_own_room(self):
        admin_jobs = self.stub.ListJobs(pb.ListJobsRequest(page_size=1000),
                                        metadata=md("tok-admin"), timeout=10).jobs
        by_room = {}
        for j in admin_jobs:
            by_room.setdefault(j.room, set()).add(j.name)
        own = {"room-a": self.a_done, "room-b": self.b_done, "room-c": self.c_done}
        cycle = ["tok-a", "tok-a-ro", "tok-b", "tok-b-ro", "tok-c", "tok-admin"]
        tokens = [cycle[i % len(cycle)] for i in range(16)]
        calls = 1500
        ch, stub = stub_for(self.server.addr)
        self.addCleanup(ch.close)
        errors, counts = [], [0] * 16
        go = threading.Barrier(16)

        def poll(i, token):
            room = TOKENS[token][0]
            admin = token == "tok-admin"
            mine = own.get(room, self.b_done)
            other = self.a_done if room != "room-a" else self.b_done
            expect_list = {n for s in by_room.values() for n in s} if admin else by_room[room]
            go.wait()
            for k in range(calls):
                try:
                    if k % 4 == 0:
                        resp = stub.ListJobs(pb.ListJobsRequest(page_size=1000),
                                             metadata=md(token), timeout=20)
                        got = {j.name for j in resp.jobs}
                        if admin:
                            ok = expect_list <= got
                        else:
                            ok = got == expect_list
                        if not ok:
                            errors.append(f"{token} ListJobs saw rooms "
                                          f"{sorted({j.room for j in resp.jobs})}")
                    elif k % 4 == 3:
                        code, msg, job = code_of(lambda: stub.GetJob(
                            pb.GetJobRequest(name=other), metadata=md(token), timeout=20))
                        want = OK if admin else grpc.StatusCode.NOT_FOUND
                        if code != want:
                            errors.append(f"{token} GetJob of another room's job: {code} {msg}")
                    else:
                        job = stub.GetJob(pb.GetJobRequest(name=mine), metadata=md(token),
                                          timeout=20)
                        if job.name != mine or (not admin and job.room != room):
                            errors.append(f"{token} GetJob({mine}) got {job.name} in {job.room}")
                except grpc.RpcError as e:
                    errors.append(f"{token} call {k}: {e.code()} {e.details()}")
                counts[i] += 1
                if len(errors) > 50:
                    return

        threads = [threading.Thread(target=poll, args=(i, t)) for i, t in enumerate(tokens)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(300)
        self.assertIsNone(self.server.proc.poll(), "the server died under concurrent polling")
        self.assertEqual(errors[:20], [], f"{len(errors)} wrong views or errors")
        self.assertEqual(sum(counts), 16 * calls)

    # 8 (room names) ----------------------------------------------------------------------
    def test_room_name_over_128_bytes_is_invalid_argument(self):
        long_room = "r" * 129
        code, msg, job = code_of(lambda: upload(self.stub, token="tok-admin", room=long_room,
                                                timeout=30))
        if job is not None:
            self.cleanup_jobs.append(job.name)
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT,
                         f"upload naming a 129-byte room: {code} {msg}")
        code, msg, job = code_of(lambda: self.stub.StreamSamples(iter([
            stream_header(room=long_room), frames(0, [1.0, 2.0, 3.0] * 10)]),
            metadata=md("tok-admin"), timeout=30))
        if job is not None:
            self.cleanup_jobs.append(job.name)
        self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT,
                         f"stream naming a 129-byte room: {code} {msg}")
        # 128 bytes is still a room.
        code, msg, job = code_of(lambda: upload(self.stub, token="tok-admin", room="q" * 128,
                                                timeout=30))
        if job is not None:
            self.cleanup_jobs.append(job.name)
        self.assertEqual(code, OK, f"a 128-byte room was refused: {msg}")

    # 11 ----------------------------------------------------------------------------------
    def test_server_status_with_room_token_counts_only_its_room(self):
        self.queued_b_job()
        self.queued_b_job()

        def room_jobs(room):
            return self.stub.ListJobs(pb.ListJobsRequest(room=room, page_size=1000),
                                      metadata=md("tok-admin"), timeout=10).jobs

        admin = self.stub.GetServerStatus(pb.GetServerStatusRequest(),
                                          metadata=md("tok-admin"), timeout=10)
        self.assertGreater(admin.queue_depth, 0, "test setup: room b should have queued jobs")
        a_jobs = room_jobs("room-a")
        a_queued = sum(1 for j in a_jobs if j.state == pb.JOB_STATE_QUEUED)
        st = self.own("tok-a-ro").GetServerStatus(pb.GetServerStatusRequest(),
                                                  metadata=md("tok-a-ro"), timeout=10)
        self.assertEqual(st.queue_depth, a_queued,
                         f"room-a status queue_depth {st.queue_depth} counts other rooms "
                         f"(admin sees {admin.queue_depth})")
        self.assertEqual(sum(st.jobs_by_state.values()), len(a_jobs),
                         f"room-a jobs_by_state {dict(st.jobs_by_state)} vs {len(a_jobs)} room-a jobs")
        self.assertEqual(st.jobs_by_state.get("QUEUED", 0), a_queued)
        b_jobs = room_jobs("room-b")
        stb = self.own("tok-b-ro").GetServerStatus(pb.GetServerStatusRequest(),
                                                   metadata=md("tok-b-ro"), timeout=10)
        self.assertLessEqual(sum(stb.jobs_by_state.values()), len(b_jobs) + 1,
                             f"room-b jobs_by_state {dict(stb.jobs_by_state)}")
        self.assertGreaterEqual(sum(stb.jobs_by_state.values()), len(b_jobs) - 1)

    # 12 ----------------------------------------------------------------------------------
    def test_wait_job_rejects_out_of_range_timeouts(self):
        target = self.queued_b_job()
        for timeout in ({"nanos": 1_000_000_000}, {"seconds": -1}, {"nanos": -5},
                        {"seconds": -3, "nanos": -1}):
            t0 = time.monotonic()
            code, msg, _ = code_of(lambda: self.stub.WaitJob(
                pb.WaitJobRequest(name=target, timeout=timeout), metadata=md("tok-admin"),
                timeout=8))
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT,
                             f"WaitJob timeout={timeout}: {code} {msg} after "
                             f"{time.monotonic() - t0:.1f} s")
        # The largest valid sub-second timeout is fine.
        code, msg, job = code_of(lambda: self.stub.WaitJob(
            pb.WaitJobRequest(name=target, timeout={"nanos": 999_999_999}),
            metadata=md("tok-admin"), timeout=10))
        self.assertEqual(code, OK, msg)


# ---------------------------------------------------------------------------------------------
# 3: a full disk.


class FullDiskTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mnt = tempfile.mkdtemp(prefix="mocapnoised-tmpfs-")
        p = subprocess.run(AS_ROOT + ["mount", "-t", "tmpfs", "-o", "size=20m", "tmpfs",
                                      cls.mnt],
                           capture_output=True, text=True)
        if p.returncode != 0:
            os.rmdir(cls.mnt)
            raise AssertionError(f"FullDiskTest needs a 20 MiB tmpfs (run as root): "
                                 f"mount failed: {p.stderr.strip()}")
        cls.logdir = tempfile.mkdtemp(prefix="mocapnoised-log-")
        cls.data_dir = os.path.join(cls.mnt, "data")
        os.mkdir(cls.data_dir)
        cls.filler = os.path.join(cls.mnt, "filler")
        cls.server = None
        try:
            cls.server = start_server("--min-free-disk-mb", "1", data_dir=cls.data_dir,
                                      workers=1,
                                      log_path=os.path.join(cls.logdir, "server.log"))
        except BaseException:
            cls._cleanup()
            raise
        cls.state = {}

    @classmethod
    def _cleanup(cls):
        if cls.server is not None and cls.server.proc is not None \
                and cls.server.proc.poll() is None:
            cls.server.proc.kill()
            cls.server.proc.wait(10)
        for args in (AS_ROOT + ["umount", cls.mnt], AS_ROOT + ["umount", "-l", cls.mnt]):
            if subprocess.run(args, capture_output=True).returncode == 0:
                break
        shutil.rmtree(cls.mnt, ignore_errors=True)
        shutil.rmtree(cls.logdir, ignore_errors=True)

    @classmethod
    def tearDownClass(cls):
        cls._cleanup()

    def setUp(self):
        self.ch, self.stub = stub_for(self.server.addr)
        self.addCleanup(self.ch.close)

    def free_bytes(self):
        st = os.statvfs(self.mnt)
        return st.f_bavail * st.f_frsize

    def need(self, key):
        if key not in self.state:
            self.fail(f"an earlier step of FullDiskTest failed (no {key})")
        return self.state[key]

    def assert_disk_error(self, code, msg, what):
        self.assertIn(code, (RE, grpc.StatusCode.UNAVAILABLE),
                      f"{what}: {code} {msg} (want RESOURCE_EXHAUSTED or UNAVAILABLE)")
        self.assertTrue(names_limit(msg, ("disk", "space")), f"{what}: message {msg!r} "
                        "does not mention the disk")

    def assert_reads_work(self, stub):
        job1 = self.need("job1")
        job = stub.GetJob(pb.GetJobRequest(name=job1), timeout=10)
        self.assertEqual(job.state, pb.JOB_STATE_SUCCEEDED)
        self.assertIn(job1, [j.name for j in stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs])
        r = stub.GetResult(pb.GetResultRequest(name=job1), timeout=30)
        self.assertEqual(json.loads(r.analysis_json), self.need("result1"),
                         "the earlier result is intact")
        stub.GetServerStatus(pb.GetServerStatusRequest(), timeout=10)

    def fill(self, leave_bytes=0):
        """Fills the tmpfs with a file of ours, leaving about leave_bytes free."""
        try:
            fd = os.open(self.filler, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        except OSError as e:
            if e.errno != errno.ENOSPC:
                raise
            return  # not even a new file fits: already full
        try:
            for block in (1 << 20, 1 << 12, 1 << 9):
                try:
                    while True:
                        if os.write(fd, b"\0" * block) < block:
                            break
                except OSError as e:
                    if e.errno != errno.ENOSPC:
                        raise
        finally:
            os.close(fd)
        if leave_bytes:
            os.truncate(self.filler, max(0, os.path.getsize(self.filler) - leave_bytes))

    def test_1_job_succeeds_before_the_disk_fills(self):
        job = upload(self.stub, file_name="first.c3d")
        done = wait_final(self.stub, job.name, timeout_s=60)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        r = self.stub.GetResult(pb.GetResultRequest(name=job.name), timeout=30)
        self.state["job1"] = job.name
        self.state["result1"] = json.loads(r.analysis_json)

    def test_2_upload_beyond_free_space_is_resource_exhausted_not_internal(self):
        self.need("job1")
        # A job that runs while the disk fills.
        job2 = upload(self.stub, spec=LONG, file_name="during.c3d").name
        self.state["job2"] = job2
        j = wait_state(self.stub, job2, (pb.JOB_STATE_RUNNING, pb.JOB_STATE_SUCCEEDED,
                                         pb.JOB_STATE_FAILED), timeout_s=20)
        self.assertEqual(j.state, pb.JOB_STATE_RUNNING, "test setup: job 2 should be running")
        big = os.urandom(self.free_bytes() + (4 << 20))
        code, msg, job = code_of(lambda: upload(self.stub, big, file_name="big.c3d",
                                                timeout=60))
        self.assertIsNone(job, "an upload larger than the free disk space was accepted")
        self.assert_disk_error(code, msg, "upload larger than the free space")
        self.assertIsNone(self.server.proc.poll(), "the server died when the disk filled")
        # Announced size too.
        code, msg, job = code_of(lambda: upload(self.stub, big, file_name="big2.c3d",
                                                expected_size_bytes=len(big), timeout=60))
        self.assertIsNone(job)
        self.assert_disk_error(code, msg, "upload announcing more than the free space")
        self.assertIsNone(self.server.proc.poll(), "the server died when the disk filled")

    def test_3_full_disk_reads_work_and_uploads_refused(self):
        self.need("job2")
        self.fill()  # what is left, completely
        self.assertLess(self.free_bytes(), 64 << 10, "test setup: the tmpfs is full")
        j2 = self.stub.GetJob(pb.GetJobRequest(name=self.state["job2"]), timeout=10)
        self.state["job2_state_when_full"] = j2.state
        self.assertIsNone(self.server.proc.poll(), "the server died when the disk filled")
        self.assert_reads_work(self.stub)
        code, msg, job = code_of(lambda: upload(self.stub, file_name="small.c3d", timeout=30))
        self.assertIsNone(job, "an upload was accepted on a full disk")
        self.assert_disk_error(code, msg, "upload on a full disk")
        code, msg, job = code_of(lambda: self.stub.StreamSamples(iter([
            stream_header(), frames(0, [1.0, 2.0, 3.0] * 100)]), timeout=30))
        self.assertIsNone(job, "a stream was accepted on a full disk")
        self.assert_disk_error(code, msg, "stream on a full disk")
        self.assertIsNone(self.server.proc.poll(), "the server died on a full disk")

    def test_4_job_started_before_the_disk_filled_finishes(self):
        self.need("job2_state_when_full")
        self.assertIn(self.state["job2_state_when_full"],
                      (pb.JOB_STATE_RUNNING, pb.JOB_STATE_QUEUED),
                      "test setup: job 2 finished before the disk was full")
        err = ""
        try:
            job = wait_final(self.stub, self.state["job2"], timeout_s=90 * TIME_SCALE)
        except grpc.RpcError as e:
            job = None
            err = f"{e.code()} {e.details()}"
        self.assertIsNone(self.server.proc.poll(),
                          "the server died finishing a job on a full disk:\n"
                          + self.server.log()[-3000:])
        self.assertIsNotNone(job, f"GetJob of job 2 failed: {err}")
        self.assertIn(job.state, (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED),
                      f"job 2 did not finish on a full disk: state {job.state}")
        if job.state == pb.JOB_STATE_FAILED:
            self.assertNotEqual(job.error.code, "INTERNAL",
                                f"full disk reported as INTERNAL: {job.error.message}")
        self.assert_reads_work(self.stub)

    def test_5_restart_on_nearly_full_disk(self):
        self.need("job1")
        if os.path.exists(self.filler):  # < 1 MiB free
            os.truncate(self.filler, max(0, os.path.getsize(self.filler) - (256 << 10)))
        self.server.kill()
        try:
            self.server.start()
        except RuntimeError as e:
            self.fail(f"the server did not start again on a nearly full disk: {e}")
        self.assertIsNone(self.server.proc.poll())
        ch, stub = stub_for(self.server.addr)
        self.addCleanup(ch.close)
        self.assert_reads_work(stub)
        def parts():
            found = []
            for d, _, files in os.walk(os.path.join(self.data_dir, "uploads")):
                found += [os.path.join(d, f) for f in files if f.endswith(".part")]
            return found

        harness.eventually(lambda: not parts(), timeout_s=5)
        self.assertEqual(parts(), [], "spool files of failed uploads remain after start")
        self.fill(leave_bytes=256 << 10)
        code, msg, job = code_of(lambda: upload(stub, file_name="small.c3d", timeout=30))
        self.assertIsNone(job, "an upload was accepted with less than --min-free-disk-mb free")
        self.assertEqual(code, RE, f"upload below --min-free-disk-mb: {code} {msg}")
        self.assertTrue(names_limit(msg, ("disk", "space")), msg)
        # Space back: uploads work again.
        if os.path.exists(self.filler):
            os.remove(self.filler)
        job = upload(stub, file_name="after.c3d", timeout=30)
        self.assertEqual(wait_final(stub, job.name, timeout_s=60 * TIME_SCALE).state,
                         pb.JOB_STATE_SUCCEEDED)


# ---------------------------------------------------------------------------------------------
# 4: idle uploads and streams are bounded and time out.


class IdleUploadTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = start_server("--max-uploads", "8", "--max-uploads-per-room", "4",
                                  "--idle-timeout-s", "2", workers=1)
        cls.ch, cls.stub = stub_for(cls.server.addr)  # nothing after the start can fail

    @classmethod
    def tearDownClass(cls):
        cls.ch.close()
        cls.server.shutdown()

    def open_uploads(self, rooms, gate):
        return [IdleCall(self.stub.UploadRecording,
                         [header(room=r), chunk(0, DATA[:4096])], gate) for r in rooms]

    def open_streams(self, rooms, gate):
        return [IdleCall(self.stub.StreamSamples,
                         [stream_header(room=r), frames(0, [1.0, 2.0, 3.0] * 50)], gate)
                for r in rooms]

    def outcomes(self, calls, timeout=15):
        deadline = time.monotonic() + timeout
        return [c.outcome(max(0.1, deadline - time.monotonic())) for c in calls]

    def assert_idle_ended(self, outcomes, what):
        for code, msg, t in outcomes:
            self.assertEqual(code, DE, f"{what}: an idle call ended {code} {msg} after {t}")
            self.assertTrue(1.5 <= t <= 6.5, f"{what}: idle call ended after {t:.1f} s "
                            "(--idle-timeout-s 2)")

    def test_idle_uploads_capped_at_max_uploads_then_time_out_and_free_their_slots(self):
        gate = threading.Event()
        self.addCleanup(gate.set)
        calls = self.open_uploads([f"r{i % 10}" for i in range(40)], gate)
        res = self.outcomes(calls)
        codes = [c for c, _, _ in res]
        accepted = [r for r in res if r[0] != RE]
        refused = [r for r in res if r[0] == RE]
        self.assertLessEqual(len(accepted), 8,
                             f"{len(accepted)} uploads open at once with --max-uploads 8")
        self.assertNotIn(None, codes, f"{codes.count(None)} idle uploads were never ended")
        self.assertGreaterEqual(len(accepted), 1)
        for code, msg, t in refused:
            self.assertLess(t, 1.8, f"RESOURCE_EXHAUSTED came after {t:.1f} s, not promptly")
        self.assert_idle_ended(accepted, "40 idle uploads")
        # Their slots are free again: 8 new idle uploads are all accepted (end by timeout).
        gate2 = threading.Event()
        self.addCleanup(gate2.set)
        again = self.outcomes(self.open_uploads([f"f{i}" for i in range(8)], gate2))
        self.assert_idle_ended(again, "8 idle uploads after the slots were freed")
        job = upload(self.stub, timeout=10)
        self.assertEqual(wait_final(self.stub, job.name, timeout_s=60).state,
                         pb.JOB_STATE_SUCCEEDED)

    def test_per_room_cap_leaves_other_rooms_alone(self):
        gate = threading.Event()
        self.addCleanup(gate.set)
        calls = self.open_uploads(["solo"] * 6, gate)
        time.sleep(0.3)
        code, msg, job = code_of(lambda: upload(self.stub, room="other", timeout=10))
        self.assertEqual(code, OK, f"upload in another room while 'solo' is at its cap: {msg}")
        res = self.outcomes(calls)
        accepted = [r for r in res if r[0] != RE]
        self.assertLessEqual(len(accepted), 4,
                             f"{len(accepted)} uploads open in one room with "
                             "--max-uploads-per-room 4")
        self.assertGreaterEqual(len(accepted), 1)
        self.assert_idle_ended(accepted, "idle uploads in one room")

    def test_streams_count_toward_max_uploads_and_time_out(self):
        gate = threading.Event()
        self.addCleanup(gate.set)
        calls = self.open_streams([f"s{i}" for i in range(4)], gate)
        calls += self.open_uploads([f"u{i}" for i in range(4)], gate)
        time.sleep(0.5)
        t0 = time.monotonic()
        code, msg, job = code_of(lambda: upload(self.stub, room="x", timeout=10))
        self.assertEqual(code, RE, f"a 9th call with 4 streams + 4 uploads open: {code} {msg}")
        self.assertLess(time.monotonic() - t0, 1.8, "refused promptly")
        res = self.outcomes(calls)
        self.assert_idle_ended(res, "idle streams and uploads")


# ---------------------------------------------------------------------------------------------
# 4: descriptor exhaustion does not stop the listener for good.


class DescriptorExhaustionTest(unittest.TestCase):
    def test_listener_accepts_again_after_emfile(self):
        s = start_server(nofile=128, workers=1)
        self.addCleanup(s.shutdown)
        with open(f"/proc/{s.proc.pid}/maps") as f:
            if any(lib in f.read() for lib in ("libasan", "libtsan")):
                # The sanitizer runtimes need descriptors of their own when they check a call
                # (UBSan's vptr check probes memory through a pipe), so at EMFILE they report
                # errors of their own; the plain build (CI's ctest) runs this test.
                self.skipTest("sanitized build: the sanitizer runtime itself fails at EMFILE")
        with open(f"/proc/{s.proc.pid}/limits") as f:
            lim = [line for line in f if line.startswith("Max open files")][0]
        self.assertEqual(int(lim.split()[3]), 128, f"test setup: RLIMIT_NOFILE not set: {lim}")
        c = s.client()
        c.status()
        socks, failed, peak = [], 0, 0
        for i in range(300):
            sk = socket.socket()
            sk.settimeout(0.5)
            try:
                sk.connect(("127.0.0.1", s.port))
                socks.append(sk)
            except OSError:
                sk.close()
                failed += 1
            if i % 20 == 0:
                peak = max(peak, len(os.listdir(f"/proc/{s.proc.pid}/fd")))
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline:
            peak = max(peak, len(os.listdir(f"/proc/{s.proc.pid}/fd")))
            time.sleep(0.05)
        # The server may restart itself between two samples of its descriptors; its log
        # says so when gRPC's accept failed.
        restarted = "stopped accepting connections" in s.log()
        self.assertTrue(peak >= 100 or restarted, f"test setup: the server peaked at {peak} fds "
                        "of 128 and did not report EMFILE (never reached)")
        for sk in socks:
            sk.close()
        time.sleep(3)
        self.assertIsNone(s.proc.poll(), "the server died on EMFILE:\n" + s.log()[-3000:])
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        t0 = time.monotonic()
        code, msg, _ = code_of(lambda: stub.GetServerStatus(pb.GetServerStatusRequest(),
                                                            timeout=10))
        self.assertEqual(code, OK, f"GetServerStatus on a new channel after EMFILE "
                         f"({len(socks)} sockets held, {failed} failed, peak {peak} fds): "
                         f"{code} {msg}")
        code, msg, job = code_of(lambda: upload(stub, timeout=10))
        self.assertEqual(code, OK, f"upload after EMFILE: {code} {msg}")
        self.assertLess(time.monotonic() - t0, 20)


# ---------------------------------------------------------------------------------------------
# 5: amplification.


RATE_WORDS = ("max-rate-hz", "max_rate_hz", "100000", "1e+05", "100 000", "100 kHz")
CHANNEL_WORDS = ("max-channels", "max_channels", "3000", "3 000")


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
        for rate in (-5.0, float("inf"), float("nan"), 100000.5):
            code, msg, job = code_of(lambda: self.stub.StreamSamples(msgs(rate), timeout=30))
            if job is not None:
                self.cancel(job.name)
            self.assertEqual(code, grpc.StatusCode.INVALID_ARGUMENT, f"rate_hz {rate}: {code}")
        # The limit itself is allowed.
        code, msg, job = code_of(lambda: self.stub.StreamSamples(msgs(100000.0), timeout=30))
        self.assertEqual(code, OK, f"rate_hz = --max-rate-hz was refused: {msg}")
        self.cancel(job.name)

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


class StreamSizeLimitTest(unittest.TestCase):
    def test_stream_beyond_max_stream_mb_is_resource_exhausted(self):
        s = start_server("--max-stream-mb", "1", workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        per_batch = 3 * 2048  # 48 KiB of positions

        def msgs(total_bytes):
            yield stream_header(rate_hz=100.0, spec=pb.AnalysisSpec(estimators="oadev"))
            sent, frame = 0, 0
            while sent < total_bytes:
                yield frames(frame, [0.5] * per_batch)
                sent += per_batch * 8
                frame += per_batch // 3

        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(512 << 10), timeout=60))
        self.assertEqual(code, OK, f"a 0.5 MiB stream under --max-stream-mb 1: {msg}")
        code, msg, job = code_of(lambda: stub.StreamSamples(msgs(2 << 20), timeout=60))
        if job is not None:
            code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=5))
        self.assertEqual(code, RE, f"a 2 MiB stream under --max-stream-mb 1: {code} {msg}")


# ---------------------------------------------------------------------------------------------
# 6: upload integrity.


class UploadIntegrityTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rc, out, err = harness.cli("analyze", FIXTURE, "--json")
        assert rc == 0, err
        cls.local = strip_volatile(json.loads(out))
        cls.server = start_server(workers=2)
        cls.ch, cls.stub = stub_for(cls.server.addr)  # nothing after the start can fail

    @classmethod
    def tearDownClass(cls):
        cls.ch.close()
        cls.server.shutdown()

    def test_second_live_upload_with_same_upload_id_is_aborted(self):
        h = header(file_name=os.path.basename(FIXTURE))
        uid = h.header.upload_id
        cut = 200000
        go = threading.Event()
        self.addCleanup(go.set)

        def first_msgs():
            yield h
            yield chunk(0, DATA[:cut])
            go.wait(30)
            yield chunk(cut, DATA[cut:])
            yield trailer(DATA)

        first = self.stub.UploadRecording.future(first_msgs(), timeout=60)
        deadline = time.monotonic() + 3
        committed = 0
        while time.monotonic() < deadline and committed < cut:
            code, _, up = code_of(lambda: self.stub.GetUpload(
                pb.GetUploadRequest(upload_id=uid), timeout=5))
            committed = up.committed_bytes if up is not None else 0
            time.sleep(0.05)
        time.sleep(0.3)
        garbage = bytes(range(256)) * (300000 // 256)
        code, msg, job = code_of(lambda: self.stub.UploadRecording(iter([
            h, chunk(0, garbage)]), timeout=15))
        first_open = not first.done()
        self.assertTrue(first_open, "test setup: the first upload was still open")
        self.assertEqual(code, grpc.StatusCode.ABORTED,
                         f"a second live upload with the same upload_id: {code} {msg}")
        go.set()
        code, msg, job = code_of(lambda: first.result(timeout=60))
        self.assertEqual(code, OK, f"the first upload after the second was refused: {code} {msg}")
        self.assertEqual(job.size_bytes, len(DATA))
        done = wait_final(self.stub, job.name, timeout_s=60)
        self.assertEqual(done.state, pb.JOB_STATE_SUCCEEDED, done.error.message)
        r = self.stub.GetResult(pb.GetResultRequest(name=job.name), timeout=30)
        self.assertEqual(strip_volatile(json.loads(r.analysis_json)), self.local,
                         "the first upload's result is the fixture's analysis")

    def test_request_id_reused_with_different_file_is_already_exists(self):
        rid = uuid.uuid4().hex
        spec = pb.AnalysisSpec(estimators="oadev")
        c = self.server.client()
        job1 = c.upload(FIXTURE, spec=spec, request_id=rid)
        # A retry of the same request is the same job.
        again = c.upload(FIXTURE, spec=spec, request_id=rid)
        self.assertEqual(again.name, job1.name, "an identical retry returns the same job")
        other = bytearray(DATA)
        for i in range(len(other) - 2000, len(other) - 1000):
            other[i] ^= 0x01
        other = bytes(other)
        code, msg, job = code_of(lambda: upload(self.stub, other, request_id=rid,
                                                file_name=os.path.basename(FIXTURE),
                                                expected_size_bytes=len(other), spec=spec))
        self.assertEqual(code, grpc.StatusCode.ALREADY_EXISTS,
                         f"request_id reused with different bytes: {code} {msg} "
                         f"{'(returned the old job)' if job and job.name == job1.name else ''}")


class FullDiskRestartTest(unittest.TestCase):
    """A server killed mid-analysis restarts on a disk that filled meanwhile: the interrupted
    job is recovered and ends (SUCCEEDED or FAILED), never left RUNNING with nothing running."""

    def test_interrupted_job_is_recovered_on_a_full_disk(self):
        mnt = tempfile.mkdtemp(prefix="mocapnoised-tmpfs-")
        p = subprocess.run(AS_ROOT + ["mount", "-t", "tmpfs", "-o", "size=20m", "tmpfs", mnt],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, f"needs a tmpfs (run as root): {p.stderr}")
        self.addCleanup(shutil.rmtree, mnt, ignore_errors=True)
        self.addCleanup(subprocess.run, AS_ROOT + ["umount", "-l", mnt], capture_output=True)
        logdir = tempfile.mkdtemp(prefix="mocapnoised-log-")
        self.addCleanup(shutil.rmtree, logdir, ignore_errors=True)
        data_dir = os.path.join(mnt, "data")
        os.mkdir(data_dir)
        s = start_server("--min-free-disk-mb", "2", data_dir=data_dir, workers=1,
                         log_path=os.path.join(logdir, "server.log"))
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        job = upload(stub, spec=LONG, request_id="long-1", upload_id="long-1")
        wait_state(stub, job.name, (pb.JOB_STATE_RUNNING,))
        s.proc.kill()
        s.proc.wait(10)
        with open(os.path.join(mnt, "filler"), "wb", buffering=0) as f:  # fills while it is down
            try:
                while True:
                    f.write(b"\0" * (1 << 16))
                    f.flush()
            except OSError:
                pass
        s.start()
        ch2, stub2 = stub_for(s.addr)
        self.addCleanup(ch2.close)
        deadline = time.monotonic() + 120 * TIME_SCALE
        state = None
        while time.monotonic() < deadline:
            got = stub2.GetJob(pb.GetJobRequest(name=job.name), timeout=10)
            state = got.state
            if state in (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED):
                break
            time.sleep(0.5)
        self.assertIn(state, (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED),
                      "the interrupted job never ended on the full disk:\n" + s.log()[-3000:])
        if state == pb.JOB_STATE_FAILED:
            self.assertNotEqual(got.error.code, "INTERNAL", got.error.message)
        self.assertIsNone(s.proc.poll(), "the server is up")


class ReadingBudgetTest(unittest.TestCase):
    """--max-job-memory-mb holds while reading: a dense text file (a series of "0\\n", about 18
    bytes of memory per 2 bytes of file when parsed) is refused before it is read."""

    def test_dense_series_is_refused_before_reading(self):
        s = start_server("--max-job-memory-mb", "200", "--max-upload-mb", "400", workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        def peak_mib():  # the process's high-water mark of resident memory
            with open(f"/proc/{s.proc.pid}/status") as f:
                return next(int(x.split()[1]) / 1024.0 for x in f if x.startswith("VmHWM:"))

        before = peak_mib()
        data = b"0\n" * (40 << 20)  # 80 MiB of file, 40 M values
        job = upload(stub, data=data, file_name="dense.txt", format=pb.RECORDING_FORMAT_SERIES,
                     spec=pb.AnalysisSpec(rate_hz=100), timeout=120)
        done = wait_final(stub, job.name, timeout_s=60)
        peak = peak_mib()
        self.assertEqual(done.state, pb.JOB_STATE_FAILED)
        self.assertEqual(done.error.code, "RESOURCE_EXHAUSTED", done.error.message)
        self.assertIn("max-job-memory-mb", done.error.message)
        # ASan's shadow memory and quarantine add their own (scale 1: a plain build).
        limit = 150 if TIME_SCALE == 1 else 400
        self.assertLess(peak - before, limit, f"peak RSS grew {peak - before:.0f} MiB")
        # A small series within the budget still runs.
        ok = upload(stub, data=b"\n".join(b"%d" % (i % 7) for i in range(20000)) + b"\n",
                    file_name="small.txt", format=pb.RECORDING_FORMAT_SERIES,
                    spec=pb.AnalysisSpec(rate_hz=100), request_id="small", upload_id="small")
        self.assertEqual(wait_final(stub, ok.name, timeout_s=120).state,
                         pb.JOB_STATE_SUCCEEDED)


# ---------------------------------------------------------------------------------------------
# 7: reflection behind tokens; metrics do not grow with made-up method names.


def scrape(port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10) as r:
        return r.read().decode()


class ReflectionMetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.admin_port = harness.free_port()
        try:
            cls.health_port = harness.free_port()
            cls.server = start_server("--tokens", cls.tokens, "--admin-listen",
                                      f"127.0.0.1:{cls.admin_port}", "--health-listen",
                                      f"127.0.0.1:{cls.health_port}", workers=1)
        except BaseException:
            cls.tmp.cleanup()
            raise
        cls.ch = local_channel(cls.server.addr)

    @classmethod
    def tearDownClass(cls):
        cls.ch.close()
        cls.server.shutdown()
        cls.tmp.cleanup()

    def test_health_only_port_serves_no_reflection(self):
        # Plaintext and tokenless for probes: health, and nothing that reveals the API.
        import health_pb2
        import health_pb2_grpc
        import reflection_pb2
        import reflection_pb2_grpc
        ch = grpc.insecure_channel(f"127.0.0.1:{self.health_port}")
        self.addCleanup(ch.close)
        r = health_pb2_grpc.HealthStub(ch).Check(health_pb2.HealthCheckRequest(service=""),
                                                 timeout=10)
        self.assertEqual(r.status, health_pb2.HealthCheckResponse.SERVING)
        stub = reflection_pb2_grpc.ServerReflectionStub(ch)
        for req in (reflection_pb2.ServerReflectionRequest(list_services=""),
                    reflection_pb2.ServerReflectionRequest(
                        file_containing_symbol="mocapnoise.v1.NoiseAnalysisService")):
            code, msg, responses = code_of(lambda: list(stub.ServerReflectionInfo(
                iter([req]), timeout=10)))
            self.assertEqual(code, grpc.StatusCode.UNIMPLEMENTED,
                             f"reflection on the health-only port: {code} {msg} {responses}")

    def test_reflection_needs_a_token_health_does_not(self):
        import health_pb2
        import health_pb2_grpc
        import reflection_pb2
        import reflection_pb2_grpc
        stub = reflection_pb2_grpc.ServerReflectionStub(self.ch)

        def ask(token):
            return list(stub.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(
                list_services="")]), metadata=md(token), timeout=10))

        code, msg, _ = code_of(lambda: ask(None))
        self.assertEqual(code, grpc.StatusCode.UNAUTHENTICATED,
                         f"reflection without a token: {code} {msg}")
        code, msg, responses = code_of(lambda: ask("tok-admin"))
        self.assertEqual(code, OK, f"reflection with the admin token: {msg}")
        names = {s.name for r in responses for s in r.list_services_response.service}
        self.assertIn("mocapnoise.v1.NoiseAnalysisService", names)
        h = health_pb2_grpc.HealthStub(self.ch)
        r = h.Check(health_pb2.HealthCheckRequest(service=""), timeout=10)
        self.assertEqual(r.status, health_pb2.HealthCheckResponse.SERVING,
                         "health needs no token")

    def test_made_up_method_names_do_not_grow_metrics(self):
        before = scrape(self.admin_port)
        unexpected = []
        for i in range(3000):
            call = self.ch.unary_unary(f"/zzfake.Svc{i % 7}/Qqmethod{i}")
            token = "tok-admin" if i % 2 == 0 else None
            code, msg, _ = code_of(lambda: call(b"", metadata=md(token), timeout=5))
            if code not in (grpc.StatusCode.UNIMPLEMENTED, grpc.StatusCode.UNAUTHENTICATED):
                unexpected.append((i, code, msg))
        self.assertEqual(unexpected[:5], [], "made-up methods answered oddly")
        after = scrape(self.admin_port)
        self.assertNotIn("zzfake", after, "a made-up service name reached /metrics")
        self.assertNotIn("Qqmethod", after, "a made-up method name reached /metrics")
        self.assertLess(len(after) - len(before), 20000,
                        f"/metrics grew {len(after) - len(before)} bytes "
                        f"({len(before)} -> {len(after)})")
        self.assertIsNone(self.server.proc.poll())


# ---------------------------------------------------------------------------------------------
# 8: control characters in names and labels reach neither the log nor the terminal.


EVIL_NAME = "a\nFAKE LOG LINE\x1b[31mred.c3d"
EVIL_LABEL = "\x1b[2Jcleared"


class EscapingTest(unittest.TestCase):
    def test_control_characters_reach_neither_log_nor_cli(self):
        s = start_server(workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        names = []
        code, msg, job = code_of(lambda: upload(stub, file_name=EVIL_NAME,
                                                labels={"note": EVIL_LABEL, "k\x1b[1m": "v"}))
        self.assertIn(code, (OK, grpc.StatusCode.INVALID_ARGUMENT), msg)
        if job is not None:
            names.append(job.name)
        # A failing upload (bad checksum) and a stream with the same name.
        code_of(lambda: stub.UploadRecording(iter([
            header(file_name=EVIL_NAME), chunk(0, DATA[:1000]),
            pb.UploadRecordingRequest(trailer=pb.UploadTrailer(total_size_bytes=1000,
                                                               sha256_hex="0" * 64))]),
            timeout=30))
        code, msg, sjob = code_of(lambda: stub.StreamSamples(iter([
            stream_header(name=EVIL_NAME, labels={"note": EVIL_LABEL}),
            frames(0, [1.0, 2.0, 3.0] * 300)]), timeout=30))
        if sjob is not None:
            names.append(sjob.name)
        # A job that fails, whose error names the file.
        code, msg, fjob = code_of(lambda: upload(stub, b"\x00garbage" * 100,
                                                 file_name=EVIL_NAME))
        if fjob is not None:
            names.append(fjob.name)
        for n in names:
            wait_final(stub, n, timeout_s=60)
        time.sleep(1)
        log = s.log()
        self.assertNotIn("\x1b", log, "a raw ESC byte reached the server log")
        fake = [line for line in log.splitlines() if line.startswith("FAKE LOG LINE")]
        self.assertEqual(fake, [], "a file name forged a log line")
        for args in (["list"], ["list", "--json"]) + tuple(["status", n] for n in names):
            rc, out, err = s.cli(*args)
            self.assertEqual(rc if args[0] == "list" else 0, 0, err)
            self.assertNotIn("\x1b", out, f"`mocapnoise {' '.join(args)}` printed a raw ESC")
            self.assertNotIn("\x1b", err, f"`mocapnoise {' '.join(args)}` printed a raw ESC")


# ---------------------------------------------------------------------------------------------
# 9: the queue bound holds under concurrent uploads.


class QueueBoundTest(unittest.TestCase):
    def test_concurrent_uploads_respect_max_queued(self):
        s = start_server("--max-queued", "5", workers=1)
        self.addCleanup(s.shutdown)
        ch, stub = stub_for(s.addr)
        self.addCleanup(ch.close)
        n = 12
        go = threading.Event()
        self.addCleanup(go.set)
        arrived = []
        lock = threading.Lock()

        def msgs(i):
            yield header(file_name=f"q{i}.c3d", spec=LONG)
            yield chunk(0, DATA)
            with lock:
                arrived.append(i)
            go.wait(30)
            yield trailer(DATA)

        futures = [stub.UploadRecording.future(msgs(i), timeout=60) for i in range(n)]
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and \
                len(arrived) + sum(1 for f in futures if f.done()) < n:
            time.sleep(0.02)
        time.sleep(0.5)  # the last chunks reach the server
        go.set()
        results = []
        for f in futures:
            try:
                results.append((OK, f.result(timeout=60)))
            except grpc.RpcError as e:
                results.append((e.code(), e.details()))
        accepted = [r for c, r in results if c == OK]
        others = [(c, r) for c, r in results if c not in (OK, RE)]
        for job in accepted:
            code_of(lambda: stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=5))
        self.assertEqual(others, [], "codes other than OK / RESOURCE_EXHAUSTED")
        self.assertLessEqual(len(accepted), 6,
                             f"{len(accepted)} of {n} concurrent uploads accepted with "
                             "--max-queued 5 and one worker")
        self.assertGreaterEqual(len(accepted), 1)
        jobs = stub.ListJobs(pb.ListJobsRequest(page_size=100), timeout=10).jobs
        self.assertLessEqual(len(jobs), 6, f"{len(jobs)} jobs exist")


# ---------------------------------------------------------------------------------------------
# 10: addresses checked at start-up.


class StartupAddressTest(unittest.TestCase):
    def run_server(self, *args, wait_s=10):
        """(returncode or None when it kept running, stderr)."""
        d = tempfile.mkdtemp(prefix="mocapnoised-test-")
        self.addCleanup(shutil.rmtree, d, True)
        p = subprocess.Popen([harness.SERVER_BIN, "--data-dir", d, *args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            out, err = p.communicate(timeout=wait_s)
            return p.returncode, err
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate(timeout=10)
            return None, err

    def test_admin_listen_off_loopback_without_tls_refuses_to_start(self):
        rc, err = self.run_server("--listen", f"127.0.0.1:{harness.free_port()}",
                                  "--admin-listen", f"0.0.0.0:{harness.free_port()}")
        self.assertIsNotNone(rc, "the server started with a plaintext admin port on 0.0.0.0")
        self.assertEqual(rc, 2, err)
        self.assertIn("loopback", err)

    def test_host_name_starting_with_127_is_not_loopback(self):
        rc, err = self.run_server("--listen", f"127.evil.example:{harness.free_port()}")
        self.assertIsNotNone(rc, "the server started listening on 127.evil.example")
        self.assertEqual(rc, 2, f"exit {rc}: {err}")
        self.assertIn("loopback", err)

    def test_loopback_addresses_start(self):
        for host, family in (("127.0.0.1", socket.AF_INET), ("[::1]", socket.AF_INET6)):
            port = harness.free_port()
            d = tempfile.mkdtemp(prefix="mocapnoised-test-")
            self.addCleanup(shutil.rmtree, d, True)
            p = subprocess.Popen([harness.SERVER_BIN, "--listen", f"{host}:{port}",
                                  "--data-dir", d], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
            up = False
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and p.poll() is None and not up:
                with socket.socket(family) as sk:
                    up = sk.connect_ex((host.strip("[]"), port)) == 0
                time.sleep(0.05)
            rc = p.poll()
            p.terminate()
            try:
                _, err = p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
            self.assertTrue(up, f"--listen {host}:{port} did not come up (exit {rc}): {err}")


if __name__ == "__main__":
    unittest.main(verbosity=2)
