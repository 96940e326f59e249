"""A small Python client of the mocapnoise v1 API.

Run with Debian's interpreter (/usr/bin/python3, packages python3-grpcio and
python3-protobuf). Generate the stubs first:  client/python/generate.sh [OUT]
(default OUT is client/python/gen; MOCAPNOISE_PY_STUBS points elsewhere).

    from mocapnoise_client import Client
    c = Client("127.0.0.1:50051", token="...")
    job = c.upload("trial.c3d", spec={"estimator": "oadev", "taus": "octave", "alpha": 0,
                                      "static_limit": 10})   # the words of `analyze` flags
    job = c.wait(job.name)
    print(job.state)                   # SUCCEEDED (a JobState: compares equal to pb.JOB_STATE_*)
    analysis = c.result(job.name)      # dict in the `mocapnoise analyze --json` schema

Jobs come back as Job (the v1 Job message with `state` as a JobState name); a refused call
raises a MocapnoiseError subclass named after its status (NotFound, InvalidArgument,
Unavailable, ...) whose message is the server's. They are grpc.RpcError too (code(),
details()), so code written against the raw stubs keeps working.
"""

import copy
import enum
import functools
import hashlib
import json
import os
import sys
import time
import uuid

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("MOCAPNOISE_PY_STUBS", os.path.join(_HERE, "gen")))

import grpc  # noqa: E402

from mocapnoise.v1 import noise_analysis_service_pb2 as pb  # noqa: E402
from mocapnoise.v1 import noise_analysis_service_pb2_grpc as pb_grpc  # noqa: E402

CHUNK_BYTES = 1 << 20  # the API's largest chunk
FINAL_STATES = (pb.JOB_STATE_SUCCEEDED, pb.JOB_STATE_FAILED, pb.JOB_STATE_CANCELLED)
_FORMATS = {
    "auto": pb.RECORDING_FORMAT_AUTO,
    "c3d": pb.RECORDING_FORMAT_C3D,
    "csv": pb.RECORDING_FORMAT_CSV,
    "trc": pb.RECORDING_FORMAT_TRC,
    "series": pb.RECORDING_FORMAT_SERIES,
}


# AnalysisSpec fields by the `mocapnoise analyze` flag they stand for (README "CLI"): each
# flag's name with dashes as underscores, or the proto field's own name. Lists are joined with
# commas ("channels": ["M1.x", "dist(M1,M2)"]). Fields left out take the flag's default.
_SPEC_FIELDS = {
    "channels": "channels",                    # --channels
    "estimator": "estimators",                 # --estimator oadev,mdev
    "estimators": "estimators",
    "taus": "taus",                            # --taus octave | decade | all | m:1,2,...
    "data_type": "data_type",                  # --data-type freq | phase
    "hampel": "hampel",                        # --hampel off | WINDOW_S,NSIGMA
    "confidence": "confidence",                # --confidence 0.683
    "psd": "psd",                              # --psd
    "totdev_bias_correction": "totdev_bias_correction",
    "edf": "edf",                              # --edf sampled | stable32
    "fit": "fit",                              # --fit none | auto | varpro | sa-aco | lm
    "weights": "weights",                      # --weights edf | paper | ols
    "gm": "gm",
    "sin": "sin",
    "bootstrap": "bootstrap",
    "seed": "seed",
    "rate": "rate_hz",                         # --rate HZ (plain CSV, series)
    "rate_hz": "rate_hz",
    "alpha": "alpha",                          # --alpha: noise type of the bounds, -4..2
    "allow_motion": "allow_motion",            # --allow-motion
    "static_limit": "static_limit_mm",         # --static-limit MM (default 5)
    "static_limit_mm": "static_limit_mm",
    "static_limit_mrad": "static_limit_mrad",  # --static-limit-mrad MRAD (default 20)
    "unit": "unit",                            # --unit where the file names none
    "model_outputs": "model_outputs",          # --model-outputs (C3D angles, forces, ...)
    "resample": "resample_hz",                 # --resample HZ (irregular time columns)
    "resample_hz": "resample_hz",
    "max_gap": "max_gap_s",                    # --max-gap S (default 0.05)
    "max_gap_s": "max_gap_s",
    "dynamic": "dynamic",                      # --dynamic WINDOW_S[,STEP_S]
    "body": "bodies",                          # --body NAME=M1,M2,M3 (a list: one per body)
    "bodies": "bodies",
    "body_min_markers": "body_min_markers",    # --body-min-markers N | all (default 3)
}


def analysis_spec(**words):
    """An AnalysisSpec from the words of `mocapnoise analyze` flags, e.g.
    analysis_spec(estimator="oadev,mdev", alpha=0, static_limit=10, resample=100).
    Unknown names raise TypeError (listing the known ones); the server checks the values."""
    fields = {}
    for name, value in words.items():
        field = _SPEC_FIELDS.get(name.replace("-", "_"))
        if field is None:
            raise TypeError(f"unknown AnalysisSpec word {name!r}; known: "
                            + ", ".join(sorted(_SPEC_FIELDS)))
        if field in fields:
            raise TypeError(f"{name!r} repeats AnalysisSpec field {field!r}")
        if value is None:
            continue  # the flag's default
        if field == "bodies":  # repeated: one NAME=M1,M2,M3 text per body
            value = [value] if isinstance(value, str) else [str(v) for v in value]
        elif isinstance(value, (list, tuple)):
            value = ",".join(str(v) for v in value)
        fields[field] = value
    return pb.AnalysisSpec(**fields)


class JobState(enum.IntEnum):
    """A job's state by its API name; equal to the pb.JOB_STATE_* number it stands for."""

    UNSPECIFIED = pb.JOB_STATE_UNSPECIFIED
    QUEUED = pb.JOB_STATE_QUEUED
    RUNNING = pb.JOB_STATE_RUNNING
    SUCCEEDED = pb.JOB_STATE_SUCCEEDED
    FAILED = pb.JOB_STATE_FAILED
    CANCELLED = pb.JOB_STATE_CANCELLED
    RECEIVING = pb.JOB_STATE_RECEIVING

    def __str__(self):
        return self.name

    def __format__(self, spec):  # f"{state}" shows the name, as str() and print() do
        return format(self.name, spec)

    @property
    def final(self):
        return self in (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)


class Job:
    """A v1 Job whose `state` is a JobState; every other field reads through to the message
    (`proto` is the message itself)."""

    def __init__(self, proto):
        self.proto = proto

    @property
    def state(self):
        return JobState(self.proto.state)

    def __getattr__(self, name):
        return getattr(self.proto, name)

    def __repr__(self):
        return f"Job({self.proto.name}, {self.state})"


class MocapnoiseError(grpc.RpcError):
    """A call the server refused (or could not be made): `code` is the grpc.StatusCode,
    `message` the server's own text. str() is "CODE: message"."""

    def __init__(self, code, message):
        super().__init__(f"{code.name}: {message}")
        self._code = code
        self.message = message

    def code(self):
        return self._code

    def details(self):
        return self.message

    def __str__(self):
        return f"{self._code.name}: {self.message}"


class InvalidArgument(MocapnoiseError):
    pass


class NotFound(MocapnoiseError):
    pass


class AlreadyExists(MocapnoiseError):
    pass


class FailedPrecondition(MocapnoiseError):
    pass


class Unauthenticated(MocapnoiseError):
    pass


class PermissionDenied(MocapnoiseError):
    pass


class ResourceExhausted(MocapnoiseError):
    pass


class Unavailable(MocapnoiseError):
    pass


class DeadlineExceeded(MocapnoiseError):
    pass


_ERRORS = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.OUT_OF_RANGE: InvalidArgument,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.ALREADY_EXISTS: AlreadyExists,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDenied,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
}


def _typed(e):
    """The MocapnoiseError for a raw grpc.RpcError (already typed ones pass through)."""
    if isinstance(e, MocapnoiseError) or not hasattr(e, "code"):
        return e
    code = e.code()
    return _ERRORS.get(code, MocapnoiseError)(code, e.details() or "")


def _raises_typed(method):
    @functools.wraps(method)
    def call(*args, **kw):
        try:
            return method(*args, **kw)
        except grpc.RpcError as e:
            raise _typed(e) from None

    return call


def _is_loopback(target):
    host = target.rsplit(":", 1)[0]
    return host in ("localhost", "[::1]") or host.startswith("127.")


def upload_id_for(request_id):
    """The upload id the CLI uses for a request id (so either can resume the other's upload)."""
    return hashlib.sha256(("upload:" + request_id).encode()).hexdigest()[:32]


class Client:
    def __init__(self, server=None, token=None, ca=None, cert=None, key=None):
        self.server = server or os.environ.get("MOCAPNOISE_SERVER", "127.0.0.1:50051")
        self.token = token if token is not None else os.environ.get("MOCAPNOISE_TOKEN")
        if ca:
            creds = grpc.ssl_channel_credentials(
                root_certificates=open(ca, "rb").read(),
                private_key=open(key, "rb").read() if key else None,
                certificate_chain=open(cert, "rb").read() if cert else None,
            )
        elif _is_loopback(self.server):
            # The server speaks "local" credentials on loopback (plaintext, this machine only).
            creds = grpc.local_channel_credentials(grpc.LocalConnectionType.LOCAL_TCP)
        else:
            raise ValueError(f"{self.server} is not on this machine: pass ca= for TLS")
        self.channel = grpc.secure_channel(
            self.server, creds, options=[("grpc.max_receive_message_length", 256 << 20)]
        )
        self.stub = pb_grpc.NoiseAnalysisServiceStub(self.channel)

    def with_token(self, token):
        """This client's connection with another token: one channel, several rooms (a
        gateway's pool). The server decides room and role per call, from the call's token."""
        other = copy.copy(self)
        other.token = token
        return other

    def _md(self):
        return [("authorization", "Bearer " + self.token)] if self.token else []

    def spec(self, **words):
        """An AnalysisSpec from the words of `mocapnoise analyze` (see analysis_spec)."""
        return analysis_spec(**words)

    @_raises_typed
    def upload(self, path, spec=None, fmt="auto", room="", labels=None, request_id=None,
               chunk_bytes=CHUNK_BYTES, stop_after_bytes=None):
        """Uploads a file and returns the queued Job. Resumes a broken upload of the same
        request id. stop_after_bytes cuts the stream on purpose (tests of resumption)."""
        data = open(path, "rb").read()
        request_id = request_id or uuid.uuid4().hex
        header = pb.UploadHeader(
            upload_id=upload_id_for(request_id),
            request_id=request_id,
            room=room,
            file_name=os.path.basename(path),
            format=_FORMATS[fmt],
            spec=spec if isinstance(spec, pb.AnalysisSpec) else analysis_spec(**(spec or {})),
            labels=labels or {},
            expected_size_bytes=len(data),
        )
        offset = 0
        try:
            offset = self.stub.GetUpload(
                pb.GetUploadRequest(upload_id=header.upload_id, room=room), metadata=self._md(),
                timeout=30
            ).committed_bytes
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.NOT_FOUND:
                raise
        end = len(data) if stop_after_bytes is None else min(len(data), stop_after_bytes)

        def messages():
            yield pb.UploadRecordingRequest(header=header)
            pos = offset
            while pos < end:
                n = min(chunk_bytes, end - pos)
                yield pb.UploadRecordingRequest(
                    chunk=pb.UploadChunk(offset_bytes=pos, data=data[pos:pos + n])
                )
                pos += n
            if stop_after_bytes is not None:
                time.sleep(0.5)  # let the server take the chunks in, then break the call
                raise _CutStream()
            yield pb.UploadRecordingRequest(
                trailer=pb.UploadTrailer(
                    total_size_bytes=len(data), sha256_hex=hashlib.sha256(data).hexdigest()
                )
            )

        return Job(self.stub.UploadRecording(messages(), metadata=self._md()))

    @_raises_typed
    def get(self, name):
        return Job(self.stub.GetJob(pb.GetJobRequest(name=name), metadata=self._md(), timeout=30))

    @_raises_typed
    def wait(self, name, timeout_s=600):
        deadline = time.monotonic() + timeout_s
        while True:
            job = self.stub.WaitJob(
                pb.WaitJobRequest(name=name, timeout={"seconds": 30}),
                metadata=self._md(),
                timeout=60,
            )
            if job.state in FINAL_STATES or time.monotonic() > deadline:
                return Job(job)

    @_raises_typed
    def result(self, name):
        r = self.stub.GetResult(pb.GetResultRequest(name=name), metadata=self._md(), timeout=60)
        return json.loads(r.analysis_json)

    @_raises_typed
    def list(self, room="", state=pb.JOB_STATE_UNSPECIFIED, label="", page_size=100):
        jobs, token = [], ""
        while True:
            resp = self.stub.ListJobs(
                pb.ListJobsRequest(room=room, state=state, label=label, page_size=page_size,
                                   page_token=token),
                metadata=self._md(),
                timeout=30,
            )
            jobs.extend(Job(j) for j in resp.jobs)
            token = resp.next_page_token
            if not token:
                return jobs

    @_raises_typed
    def cancel(self, name):
        return Job(self.stub.CancelJob(pb.CancelJobRequest(name=name), metadata=self._md(),
                                       timeout=30))

    @_raises_typed
    def compare(self, by, labels=None, room="", estimator="", channels=None, categorical=False,
                false_alarm=0.0, min_ratio=0.0, timeout=300):
        """A study of the room's finished jobs that carry every label (CompareJobs), as
        `mocapnoise compare --label ... --by BY` prints it: (study dict in the
        mocapnoise.study/1 schema, member job names in its order, excluded jobs with why)."""
        r = self.stub.CompareJobs(
            pb.CompareJobsRequest(room=room, labels=[f"{k}={v}" for k, v in (labels or {}).items()],
                                  by=by, categorical=categorical, estimator=estimator,
                                  channels=channels or [], false_alarm=false_alarm,
                                  min_ratio=min_ratio),
            metadata=self._md(), timeout=timeout)
        return json.loads(r.study_json), list(r.jobs), list(r.excluded)

    @_raises_typed
    def check(self, name):
        """The job's check against its room's baseline: a mocapnoise.v1.RoomCheck protobuf
        message (verdict ok | warn | alert | not_checked, reason, values, repeat_of, notes;
        json_format.MessageToDict for a dict), or None when the room had no baseline."""
        job = self.stub.GetJob(pb.GetJobRequest(name=name), metadata=self._md(), timeout=30)
        return job.check if job.check.verdict else None

    @_raises_typed
    def create_baseline(self, name, labels=None, last_n=0, room="", estimator="", timeout=300):
        """A baseline of the room from its SUCCEEDED jobs carrying every label (the newest
        last_n of them when > 0), as `mocapnoise baseline create`; the Baseline message, its
        `left_out` listing the selected jobs that are no member with why. Labels or last_n >= 5 are
        required (INVALID_ARGUMENT without either)."""
        return self.stub.CreateBaseline(
            pb.CreateBaselineRequest(room=room, name=name,
                                     labels=[f"{k}={v}" for k, v in (labels or {}).items()],
                                     last_n=last_n, estimator=estimator),
            metadata=self._md(), timeout=timeout)

    @_raises_typed
    def get_baseline(self, name, room=""):
        return self.stub.GetBaseline(pb.GetBaselineRequest(room=room, name=name),
                                     metadata=self._md(), timeout=30)

    @_raises_typed
    def list_baselines(self, room=""):
        """The room's baselines, newest (the active one) first."""
        return list(self.stub.ListBaselines(pb.ListBaselinesRequest(room=room),
                                            metadata=self._md(), timeout=30).baselines)

    @_raises_typed
    def delete_baseline(self, name, room=""):
        self.stub.DeleteBaseline(pb.DeleteBaselineRequest(room=room, name=name),
                                 metadata=self._md(), timeout=30)

    @_raises_typed
    def status(self):
        return self.stub.GetServerStatus(pb.GetServerStatusRequest(), metadata=self._md(),
                                         timeout=30)


class _CutStream(Exception):
    pass
