"""Starts the real mocapnoised and mocapnoise binaries on 127.0.0.1 for the service tests.

Environment (set by ctest): MOCAPNOISED, MOCAPNOISE_CLI (binaries), MOCAPNOISE_PY_STUBS
(generated Python stubs). Run from the repository root.
"""

import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "client", "python"))

# The tests start servers with subprocess while gRPC calls are in flight on other threads; a
# Popen that forks (preexec_fn for a descriptor limit) then runs grpcio's fork handlers, which
# wait for those threads and can hang for good (seen in CI: the main thread in
# __run_prefork_handlers). The tests never use gRPC in a forked child.
os.environ.setdefault("GRPC_ENABLE_FORK_SUPPORT", "false")

import grpc  # noqa: E402
import mocapnoise_client  # noqa: E402
from mocapnoise_client import pb  # noqa: E402

SERVER_BIN = os.environ.get("MOCAPNOISED", os.path.join(ROOT, "build/server/mocapnoised"))
CLI_BIN = os.environ.get("MOCAPNOISE_CLI", os.path.join(ROOT, "build/client/mocapnoise"))
FIXTURE = os.path.join(ROOT, "tests/data/static_two_markers.c3d")


def write_tokens(path, tokens):
    """Writes a --tokens file for {token: (room, roles)}, with the SHA-256 hashes the server keeps."""
    entries = [{"name": t, "room": room, "roles": roles,
                "sha256": hashlib.sha256(t.encode()).hexdigest()}
               for t, (room, roles) in tokens.items()]
    with open(path, "w") as f:
        json.dump({"tokens": entries}, f)


def upload_header(**kw):
    """The first UploadRecording message; fields not given get fresh ids and AUTO format."""
    fields = dict(upload_id=uuid.uuid4().hex, request_id=uuid.uuid4().hex, file_name="x.c3d",
                  format=pb.RECORDING_FORMAT_AUTO)
    fields.update(kw)
    return pb.UploadRecordingRequest(header=pb.UploadHeader(**fields))


def upload_chunk(offset, data):
    return pb.UploadRecordingRequest(chunk=pb.UploadChunk(offset_bytes=offset, data=data))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """One mocapnoised process with its own data directory (kept across restart())."""

    def __init__(self, *extra, data_dir=None, workers=2, env=None, new_session=False):
        self.port = free_port()
        self.addr = f"127.0.0.1:{self.port}"
        self.own_dir = data_dir is None
        self.data_dir = data_dir or tempfile.mkdtemp(prefix="mocapnoised-test-")
        self.extra = list(extra)
        self.workers = workers
        self.env = dict(os.environ, **(env or {}))
        # A session of its own (setsid), as systemd and container runtimes start a service:
        # with the kernel's autogroups the server then shares the CPU as one group against
        # the caller's session instead of thread by thread with the caller's processes.
        self.new_session = new_session
        self.proc = None
        self.log_path = os.path.join(self.data_dir, "server.log")

    def start(self, wait=True):
        log = open(self.log_path, "a")
        self.proc = subprocess.Popen(
            [SERVER_BIN, "--listen", self.addr, "--data-dir", self.data_dir,
             "--workers", str(self.workers)] + self.extra,
            stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=self.new_session)
        if wait:
            self.wait_ready()
        return self

    def wait_ready(self, timeout_s=20):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"mocapnoised exited with {self.proc.returncode}:\n" + self.log())
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.05)
        raise RuntimeError("mocapnoised did not start:\n" + self.log())

    def log(self):
        try:
            return open(self.log_path).read()
        except OSError:
            return ""

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                return self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                raise
        return self.proc.returncode if self.proc else None

    def restart(self):
        self.kill()
        return self.start()

    def close(self):
        self.stop()
        if self.own_dir:
            shutil.rmtree(self.data_dir, ignore_errors=True)

    def __enter__(self):
        return self.start() if self.proc is None else self

    def __exit__(self, *exc):
        self.close()

    def client(self, **kw):
        return mocapnoise_client.Client(self.addr, **kw)

    def cli(self, *args, input=None, env=None, timeout=300):
        """Runs the CLI against this server; returns (rc, stdout, stderr)."""
        e = dict(os.environ, **(env or {}))
        e.setdefault("MOCAPNOISE_SERVER", self.addr)
        p = subprocess.run([CLI_BIN] + list(args), capture_output=True, text=True, input=input,
                           env=e, timeout=timeout)
        return p.returncode, p.stdout, p.stderr


def cli(*args, timeout=300):
    p = subprocess.run([CLI_BIN] + list(args), capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def stream_in_background(stub, messages, timeout_s=60):
    """StreamSamples(messages) on a thread of its own; returns (thread, outcome). Once the
    thread has ended, outcome holds code (grpc.StatusCode), details (when not OK), name (the
    job's, when OK) and at (time.monotonic() when the call ended)."""
    outcome = {}

    def call():
        try:
            job = stub.StreamSamples(messages, timeout=timeout_s)
            outcome["code"], outcome["name"] = grpc.StatusCode.OK, job.name
        except grpc.RpcError as e:
            outcome["code"], outcome["details"] = e.code(), e.details()
        outcome["at"] = time.monotonic()

    t = threading.Thread(target=call)
    t.start()
    return t, outcome


def eventually(predicate, timeout_s=10):
    """Polls predicate() until it holds or timeout_s passes; returns its last value. For log
    lines: a server writes one just after the store change that a waiting client already sees."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.05)


def strip_volatile(doc):
    """The analysis JSON without what legitimately differs between two runs of one analysis:
    the input path and wall-clock timings."""
    if isinstance(doc, dict):
        return {k: strip_volatile(v) for k, v in doc.items() if k not in ("seconds", "path")}
    if isinstance(doc, list):
        return [strip_volatile(v) for v in doc]
    return doc


def rpc_code(fn):
    """The status code an RPC raised (OK when it did not)."""
    try:
        fn()
    except grpc.RpcError as e:
        return e.code(), e.details()
    return grpc.StatusCode.OK, ""
