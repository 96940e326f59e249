"""Shared by the hardening suites (test_hardening_*.py): servers with tokens, raw upload and
stream messages, waits, RSS watching and the limits' defaults."""

# The standard modules the suites use come with `from hardening_support import *` too.
import errno
import hashlib
import json
import os
import resource
import shutil
import socket
import subprocess
import sys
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
# Fits long enough (several seconds on one worker) to keep a job RUNNING while a test acts: the
# 2000-replicate curve bootstrap of the edf weights (the default gls intervals cost nothing).
LONG = pb.AnalysisSpec(fit="varpro", gm=4, bootstrap=2000, weights="edf")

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
    harness.write_tokens(path, TOKENS)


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


header = harness.upload_header
chunk = harness.upload_chunk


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

RATE_WORDS = ("max-rate-hz", "max_rate_hz", "100000", "1e+05", "100 000", "100 kHz")
CHANNEL_WORDS = ("max-channels", "max_channels", "3000", "3 000")

def scrape(port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10) as r:
        return r.read().decode()

EVIL_NAME = "a\nFAKE LOG LINE\x1b[31mred.c3d"
EVIL_LABEL = "\x1b[2Jcleared"
