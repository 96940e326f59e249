"""Hardening, a full disk: a tmpfs data directory filled past capacity keeps the server up with
clear codes, restarts, keeps earlier results and leaves no stale spool; the reading budget.
Black-box, against the real binaries."""

import random

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)


def mounted_tmpfs(test, size_mib):
    """A fresh tmpfs of size_mib MiB, unmounted and removed when `test` ends."""
    mnt = tempfile.mkdtemp(prefix="mocapnoised-tmpfs-")
    p = subprocess.run(AS_ROOT + ["mount", "-t", "tmpfs", "-o", f"size={size_mib}m", "tmpfs", mnt],
                       capture_output=True, text=True)
    test.assertEqual(p.returncode, 0, f"needs a tmpfs (run as root): {p.stderr}")
    test.addCleanup(shutil.rmtree, mnt, ignore_errors=True)
    test.addCleanup(subprocess.run, AS_ROOT + ["umount", "-l", mnt], capture_output=True)
    return mnt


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
        self.assertIn("--min-free-disk-mb", msg, "the refusal does not name its flag")
        # Space back: uploads work again.
        if os.path.exists(self.filler):
            os.remove(self.filler)
        job = upload(stub, file_name="after.c3d", timeout=30)
        self.assertEqual(wait_final(stub, job.name, timeout_s=60 * TIME_SCALE).state,
                         pb.JOB_STATE_SUCCEEDED)


class UploadThatCannotFitTest(unittest.TestCase):
    """Outside tester: a 40 MiB upload (declared size) on an 18.5 MiB-free tmpfs with
    --min-free-disk-mb 2 was refused after 0.6 s with "1 MiB free" while df showed 19 MiB, and
    the ~17 MiB received were deleted. A declared size that cannot fit is refused at the header,
    naming what df shows; an upload refused part way for disk keeps its bytes for resuming."""

    @classmethod
    def setUpClass(cls):
        cls.mnt = tempfile.mkdtemp(prefix="mocapnoised-tmpfs-")
        p = subprocess.run(AS_ROOT + ["mount", "-t", "tmpfs", "-o", "size=20m", "tmpfs",
                                      cls.mnt], capture_output=True, text=True)
        if p.returncode != 0:
            os.rmdir(cls.mnt)
            raise AssertionError(f"needs a 20 MiB tmpfs (run as root): {p.stderr.strip()}")
        cls.data_dir = os.path.join(cls.mnt, "data")
        os.mkdir(cls.data_dir)
        try:
            cls.server = start_server("--min-free-disk-mb", "2", data_dir=cls.data_dir,
                                      workers=1)
        except BaseException:
            cls.tearDownClass()
            raise

    @classmethod
    def tearDownClass(cls):
        server = getattr(cls, "server", None)
        if server is not None:
            server.shutdown()
        for args in (AS_ROOT + ["umount", cls.mnt], AS_ROOT + ["umount", "-l", cls.mnt]):
            if subprocess.run(args, capture_output=True).returncode == 0:
                break
        shutil.rmtree(cls.mnt, ignore_errors=True)

    def setUp(self):
        self.ch, self.stub = stub_for(self.server.addr)
        self.addCleanup(self.ch.close)

    def free_mib(self):
        st = os.statvfs(self.mnt)  # what df shows as available
        return st.f_bavail * st.f_frsize / (1 << 20)

    def spooled(self):
        d = os.path.join(self.data_dir, "uploads")
        return {f: os.path.getsize(os.path.join(d, f)) for f in os.listdir(d)}

    def test_declared_size_that_cannot_fit_is_refused_at_the_header(self):
        before = self.spooled()
        for mib in (40, 17, 30):
            free = self.free_mib()
            data = os.urandom(mib << 20)
            sent = []

            def messages():
                for m in upload_messages(data, expected_size_bytes=len(data), upload_id=uid):
                    sent.append(m)
                    yield m

            uid = uuid.uuid4().hex
            code, msg, job = code_of(lambda: self.stub.UploadRecording(messages(), timeout=60))
            self.assertIsNone(job, f"{mib} MiB on {free:.1f} MiB free was accepted")
            self.assertEqual(code, RE, f"{mib} MiB: {code} {msg}")
            self.assertIn(f"needs {mib}.0 MiB", msg)
            self.assertIn("keeps 2.0 MiB", msg)
            self.assertIn("--min-free-disk-mb", msg)
            shown = float(msg.split(" MiB free")[0].split()[-1])
            self.assertAlmostEqual(shown, free, delta=0.15,
                                   msg=f"the message says {shown} MiB free, df {free:.1f}: {msg}")
            self.assertEqual(self.spooled(), before, f"{mib} MiB: bytes were spooled")
            c, _, _ = code_of(lambda: self.stub.GetUpload(pb.GetUploadRequest(upload_id=uid),
                                                          timeout=10))
            self.assertEqual(c, grpc.StatusCode.NOT_FOUND, "a refused upload left a record")
        # One that fits (with the reserve kept) is taken.
        data = os.urandom(4 << 20)
        job = upload(self.stub, data, file_name="fits.csv", expected_size_bytes=len(data))
        self.stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=10)

    def settled_free_mib(self):
        """Free space once it stops changing (a cancelled job's worker may still hold its
        deleted recording open, whose space a tmpfs frees only at the close)."""
        last, deadline = self.free_mib(), time.monotonic() + 30 * TIME_SCALE
        while time.monotonic() < deadline:
            time.sleep(0.2)
            now = self.free_mib()
            if now == last:
                return now
            last = now
        self.fail("free space on the data volume did not settle")

    def make_room(self, leave_mib):
        """Removes the recordings of earlier jobs (all final first, so none holds one open)
        and fills the tmpfs with a file of ours up to about leave_mib MiB free."""
        for j in self.stub.ListJobs(pb.ListJobsRequest(), timeout=10).jobs:
            wait_final(self.stub, j.name)
        rec = os.path.join(self.data_dir, "recordings")
        for f in os.listdir(rec):
            os.remove(os.path.join(rec, f))
        with open(self.filler, "wb") as f:
            f.write(b"\0" * (int((self.settled_free_mib() - leave_mib) * (1 << 20)) // 4096 * 4096))
        free = self.settled_free_mib()
        self.assertLess(abs(free - leave_mib), 0.5, f"made room for {leave_mib} MiB, {free:.2f} free")

    def test_upload_refused_part_way_keeps_its_bytes_and_resumes(self):
        self.filler = os.path.join(self.mnt, "filler")
        self.addCleanup(lambda: os.path.exists(self.filler) and os.remove(self.filler))
        for seed in range(3):  # several sizes and cut points
            self.make_room(leave_mib=5 + 0.3 * seed)
            data = random.Random(seed).randbytes((8 << 20) + seed * 123457)
            uid, rid = uuid.uuid4().hex, uuid.uuid4().hex
            code, msg, job = code_of(lambda: upload(self.stub, data, upload_id=uid,
                                                    request_id=rid, file_name="s.csv"))
            self.assertIsNone(job)
            self.assertEqual(code, RE, f"{code} {msg}")
            self.assertIn("--min-free-disk-mb", msg)
            up = self.stub.GetUpload(pb.GetUploadRequest(upload_id=uid), timeout=10)
            kept = up.committed_bytes
            self.assertGreater(kept, 1 << 20, f"the bytes received were not kept: {msg}")
            self.assertLess(kept, len(data))
            self.assertIn(f"the {kept} bytes received are kept", msg)
            self.assertIn(kept, self.spooled().values(), "the spool does not hold them")
            self.assertGreaterEqual(self.free_mib(), 1.0, "the reserve was spooled away")
            # Space freed: resuming from committed_bytes completes the upload, and the job's
            # SHA-256 check covered the kept bytes too.
            os.remove(self.filler)
            msgs = [header(upload_id=uid, request_id=rid, file_name="s.csv")]
            msgs += [chunk(p, data[p:p + (1 << 20)]) for p in range(kept, len(data), 1 << 20)]
            msgs.append(trailer(data))
            job = self.stub.UploadRecording(iter(msgs), timeout=60)
            self.assertEqual(job.size_bytes, len(data))
            self.stub.CancelJob(pb.CancelJobRequest(name=job.name), timeout=10)


class FullDiskRestartTest(unittest.TestCase):
    """A server killed mid-analysis restarts on a disk that filled meanwhile: the interrupted
    job is recovered and ends (SUCCEEDED or FAILED), never left RUNNING with nothing running."""

    def test_interrupted_job_is_recovered_on_a_full_disk(self):
        mnt = mounted_tmpfs(self, 20)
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

class ConcurrentStreamsKeepTheReserveTest(unittest.TestCase):
    """Outside tester (M3): concurrent streams each passed the free-disk check per batch, then
    wrote their 8 MiB blocks into the reserve (2 MiB kept, 1.1 MiB left). A stream now claims
    the bytes it holds for its spool file: free space never falls under the reserve, and the
    streams that do not fit are refused RESOURCE_EXHAUSTED naming the disk."""

    RESERVE_MIB = 4

    def test_concurrent_streams_never_write_into_the_reserve(self):
        mnt = mounted_tmpfs(self, 40)
        data_dir = os.path.join(mnt, "data")
        os.mkdir(data_dir)
        server = start_server("--min-free-disk-mb", str(self.RESERVE_MIB), data_dir=data_dir,
                              workers=1)
        self.addCleanup(server.close)

        def free_bytes():
            st = os.statvfs(mnt)
            return st.f_bavail * st.f_frsize

        # Leave about 16 MiB free: room for one stream's 10 MiB, not for three.
        with open(os.path.join(mnt, "filler"), "wb") as f:
            f.write(b"\0" * max(0, free_bytes() - (16 << 20)))
        lowest = [free_bytes()]
        sampling = threading.Event()

        def sample():
            while not sampling.is_set():
                lowest[0] = min(lowest[0], free_bytes())
                time.sleep(0.001)

        frames_per_batch, batches = 4096, 107  # 438 272 frames x 24 bytes: 10.0 MiB a stream
        values = [float(i % 97) for i in range(3 * frames_per_batch)]

        def messages():
            yield stream_header(rate_hz=120.0)
            for b in range(batches):
                yield frames(b * frames_per_batch, values)

        outcomes = [None] * 3

        def stream(k):
            ch, stub = stub_for(server.addr)
            try:
                outcomes[k] = code_of(lambda: stub.StreamSamples(messages(), timeout=120))
            finally:
                ch.close()

        sampler = threading.Thread(target=sample)
        sampler.start()
        threads = [threading.Thread(target=stream, args=(k,)) for k in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        sampling.set()
        sampler.join()
        codes = [o[0] for o in outcomes]
        refused = [o for o in outcomes if o[0] != grpc.StatusCode.OK]
        self.assertTrue(refused, f"all three 10 MiB streams fitted in 16 MiB: {codes}")
        for code, msg, _ in refused:
            self.assertEqual(code, RE, msg)
            self.assertIn("disk", msg)
        self.assertGreaterEqual(lowest[0], (self.RESERVE_MIB << 20) - (256 << 10),
                                f"free space fell to {lowest[0] / 2**20:.2f} MiB under the "
                                f"{self.RESERVE_MIB} MiB reserve; outcomes {codes}")
        ch, stub = stub_for(server.addr)
        self.addCleanup(ch.close)
        stub.GetServerStatus(pb.GetServerStatusRequest(), timeout=10)


if __name__ == "__main__":
    unittest.main(verbosity=2)
