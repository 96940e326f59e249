"""Issue 16 item 9: errors a user can act on. A directory, a missing or unreadable file and a
file of the wrong format are named with the reason (the OS's own words, the byte in hex); an
unreachable server is reported within 3 s by default (--connect-timeout); the Python client
gives job states by name and raises typed errors carrying the server's message."""

import errno
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
import unittest
import uuid

import harness
import mocapnoise_client
from harness import FIXTURE, pb


class FileErrors(unittest.TestCase):
    def test_directory_is_named_not_bad_alloc(self):
        with tempfile.TemporaryDirectory() as d:
            rc, out, err = harness.cli("analyze", d)
        self.assertEqual(rc, 2, err)
        self.assertIn(f"{d}: expected a recording file, found a directory", err)
        self.assertNotIn("bad_alloc", err)
        self.assertEqual(out, "")

    def test_missing_file_gives_the_os_reason(self):
        rc, out, err = harness.cli("analyze", "/nonexistent/trial.c3d")
        self.assertEqual(rc, 2, err)
        self.assertIn("/nonexistent/trial.c3d: expected a readable file, found open ("
                      + os.strerror(errno.ENOENT) + ")", err)

    def test_unopenable_path_gives_the_os_reason(self):
        # A file used as a directory: refused by the OS even for root (ENOTDIR).
        rc, out, err = harness.cli("analyze", FIXTURE + "/x.c3d")
        self.assertEqual(rc, 2, err)
        self.assertIn(os.strerror(errno.ENOTDIR), err)

    @unittest.skipIf(os.geteuid() == 0, "root reads a file of mode 000")
    def test_unreadable_file_gives_the_os_reason(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "locked.c3d")
            open(path, "wb").write(open(FIXTURE, "rb").read(4096))
            os.chmod(path, 0)
            rc, out, err = harness.cli("analyze", path)
        self.assertEqual(rc, 2, err)
        self.assertIn(os.strerror(errno.EACCES), err)

    def test_wrong_format_shows_the_byte_in_hex(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "notes.c3d")
            open(path, "w").write("Mx is a text file, not a C3D\n" * 40)
            rc, out, err = harness.cli("analyze", path)
        self.assertEqual(rc, 2, err)
        # Byte 1 is 'x' = 120 = 0x78: printed as hex, never as "0x120".
        self.assertIn("byte 1: expected the C3D key byte 0x50 ('P'), found 0x78", err)

    def test_submit_of_a_directory_is_refused_before_any_upload(self):
        with tempfile.TemporaryDirectory() as d:
            rc, out, err = harness.cli("submit", d, "--server",
                                       f"127.0.0.1:{harness.free_port()}")
        self.assertEqual(rc, 2, err)
        self.assertIn("directory", err)


# Sanitized builds start and run several times slower (scripts/test-sanitize.sh sets this); the
# slack for the process's own start scales with it, the connection wait itself does not.
TIME_SCALE = float(os.environ.get("MOCAPNOISE_TEST_TIME_SCALE", "1"))


class Unreachable(unittest.TestCase):
    def setUp(self):
        # The sanitizer scripts raise the default through the environment; these tests are
        # about the default itself.
        saved = os.environ.pop("MOCAPNOISE_CONNECT_TIMEOUT", None)
        if saved is not None:
            self.addCleanup(os.environ.__setitem__, "MOCAPNOISE_CONNECT_TIMEOUT", saved)

    def timed(self, *args):
        start = time.monotonic()
        rc, out, err = harness.cli(*args)
        return rc, err, time.monotonic() - start

    def test_reported_within_three_seconds_by_default(self):
        addr = f"127.0.0.1:{harness.free_port()}"
        for command in (["submit", FIXTURE, "--wait"], ["status", "jobs/1"], ["list"]):
            rc, err, seconds = self.timed(*command, "--server", addr)
            self.assertEqual(rc, 4, err)
            self.assertIn(f"server {addr}: UNAVAILABLE", err)
            self.assertIn("no connection within 2.5 s", err)
            # 2.5 s of connection attempts plus the process's start: within 3 s (0.5 s of
            # slack for a loaded test machine, more for a sanitized build).
            self.assertLess(seconds, 3.0 + 0.5 * TIME_SCALE, f"{command[0]}: {seconds:.1f} s")

    def test_connect_timeout_sets_the_wait(self):
        addr = f"127.0.0.1:{harness.free_port()}"
        rc, err, seconds = self.timed("submit", FIXTURE, "--server", addr, "--connect-timeout",
                                      "0.5")
        self.assertEqual(rc, 4, err)
        self.assertIn("within 0.5 s", err)
        self.assertLess(seconds, 1.0 + 0.5 * TIME_SCALE)

    def test_the_environment_sets_the_default_and_the_flag_wins(self):
        addr = f"127.0.0.1:{harness.free_port()}"
        env = dict(os.environ, MOCAPNOISE_CONNECT_TIMEOUT="0.5")
        p = subprocess.run([harness.CLI_BIN, "list", "--server", addr], env=env,
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertIn("within 0.5 s", p.stderr)
        p = subprocess.run([harness.CLI_BIN, "list", "--server", addr, "--connect-timeout", "0.3"],
                           env=env, capture_output=True, text=True, timeout=60)
        self.assertIn("within 0.3 s", p.stderr)

    def test_a_server_port_above_65535_is_a_usage_error_not_wrapped(self):
        # gRPC takes port 99999 as 34463 (99999 - 65536): a server listening there was reached.
        for addr in ("127.0.0.1:99999", "127.0.0.1:65536", "127.0.0.1:0"):
            rc, out, err = harness.cli("list", "--server", addr)
            self.assertEqual(rc, 2, f"{addr}: {err}")
            self.assertIn(f"--server {addr}", err)
            self.assertIn("a port 1..65535", err)

    def test_a_bad_timeout_is_a_usage_error_that_says_what_was_expected(self):
        for value in ("-1", "0", "abc", "inf"):
            rc, out, err = harness.cli("list", "--connect-timeout", value)
            self.assertEqual(rc, 2, err)
            self.assertIn(f"expected a number of seconds > 0, found {value}", err)
            self.assertLess(len(err), 200, "no range printed in full (DBL_MAX): " + err)

    def test_a_server_that_comes_up_within_the_timeout_is_reached(self):
        with harness.Server() as s:
            rc, out, err = s.cli("health")
            self.assertEqual(rc, 0, err)


class PythonClient(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server().start()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def test_states_by_name(self):
        c = self.server.client()
        job = c.wait(c.upload(FIXTURE, spec={"channels": "M1.z"}).name)
        self.assertEqual(str(job.state), "SUCCEEDED")
        self.assertEqual(f"{job.state}", "SUCCEEDED")
        self.assertEqual(job.state, pb.JOB_STATE_SUCCEEDED)  # still the API's number
        self.assertIs(job.state, mocapnoise_client.JobState.SUCCEEDED)
        self.assertTrue(job.state.final)
        self.assertEqual([j.state.name for j in c.list() if j.name == job.name], ["SUCCEEDED"])

    def test_typed_errors_with_the_servers_message(self):
        c = self.server.client()
        with self.assertRaises(mocapnoise_client.NotFound) as e:
            c.get("jobs/999999")
        self.assertIn("jobs/999999", e.exception.message)
        self.assertTrue(str(e.exception).startswith("NOT_FOUND: "), str(e.exception))
        with self.assertRaises(mocapnoise_client.InvalidArgument) as e:
            c.get("job-1")
        self.assertIn("jobs/{id}", e.exception.message)
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "two.txt")
            open(bad, "w").write("1.0\n2.0\n")
            job = c.wait(c.upload(bad, fmt="series", spec={"rate_hz": 10}).name)
        self.assertEqual(str(job.state), "FAILED")
        with self.assertRaises(mocapnoise_client.FailedPrecondition) as e:
            c.result(job.name)
        self.assertIsInstance(e.exception, mocapnoise_client.MocapnoiseError)

    def test_cli_result_of_a_failed_job_exits_3_with_its_error(self):
        c = self.server.client()
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "two.txt")
            open(bad, "w").write("1.0\n2.0\n")
            job = c.wait(c.upload(bad, fmt="series", spec={"rate_hz": 10}).name)
        self.assertEqual(str(job.state), "FAILED")
        rc, out, err = self.server.cli("result", job.name)
        self.assertEqual(rc, 3, f"README: 3 = the job failed or was cancelled; {err}")
        self.assertIn(job.name, err)
        self.assertIn("FAILED", err)
        self.assertIn(job.error.message[:40], err)
        self.assertEqual(out, "")
        rc, out, err = self.server.cli("result", job.name, "--json")
        self.assertEqual(rc, 3, err)
        self.assertEqual(json.loads(out)["state"], "FAILED")
        # A job still without a result for another reason, or none at all, stays exit 2.
        rc, out, err = self.server.cli("result", "jobs/999999")
        self.assertEqual(rc, 2, err)

    def test_cli_text_output_escapes_names_from_the_file(self):
        evil = "a\x1b[31mred\x07.c3d"
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, evil)
            shutil.copy(FIXTURE, path)
            for args in (("analyze", path, "--channels", "M1.z"),
                         ("submit", path, "--wait", "--channels", "M1.z")):
                rc, out, err = self.server.cli(*args)
                self.assertEqual(rc, 0, f"{args[0]}: {err}")
                self.assertNotIn("\x1b", out + err, f"{args[0]}: an escape reached the terminal")
                self.assertNotIn("\x07", out + err, f"{args[0]}: a BEL reached the terminal")
                self.assertIn("a\\x1b[31mred\\x07.c3d", out, f"{args[0]}: {out[:300]}")
            rc, out, err = self.server.cli("submit", path, "--json", "--channels", "M1.z")
            self.assertEqual(rc, 0, err)
            rc, out, err = self.server.cli("result", json.loads(out)["name"])
            self.assertEqual(rc, 0, err)
            self.assertNotIn("\x1b", out)
            self.assertIn("a\\x1b[31mred\\x07.c3d", out)

    def test_cli_request_id_reused_with_another_file_speaks_of_request_id(self):
        rid = "reused-" + uuid.uuid4().hex[:8]
        rc, out, err = self.server.cli("submit", FIXTURE, "--json", "--request-id", rid)
        self.assertEqual(rc, 0, err)
        with tempfile.TemporaryDirectory() as d:
            other = os.path.join(d, "other.c3d")
            data = bytearray(open(FIXTURE, "rb").read())
            data[-1500] ^= 1
            open(other, "wb").write(bytes(data))
            rc, out, err = self.server.cli("submit", other, "--json", "--request-id", rid)
        self.assertEqual(rc, 2, err)
        self.assertIn("ALREADY_EXISTS", err)
        self.assertIn(f"--request-id {rid} was used for a different request", err)
        self.assertIn("new --request-id", err)
        self.assertNotIn("upload_id", err)

    def test_cli_request_id_reused_with_another_file_of_the_same_name(self):
        rid = "samename-" + uuid.uuid4().hex[:8]
        rc, out, err = self.server.cli("submit", FIXTURE, "--json", "--request-id", rid)
        self.assertEqual(rc, 0, err)
        first = json.loads(out)["name"]
        with tempfile.TemporaryDirectory() as d:
            other = os.path.join(d, os.path.basename(FIXTURE))
            data = bytearray(open(FIXTURE, "rb").read())
            data[-1500] ^= 1
            open(other, "wb").write(bytes(data))
            rc, out, err = self.server.cli("submit", other, "--json", "--request-id", rid)
        self.assertEqual(rc, 2, out + err + f" (the first job was {first})")
        self.assertIn(f"--request-id {rid} was used for a different request", err)

    def test_unreachable_is_unavailable(self):
        c = mocapnoise_client.Client(f"127.0.0.1:{harness.free_port()}")
        with self.assertRaises(mocapnoise_client.Unavailable) as e:
            c.get("jobs/1")
        self.assertTrue(re.match(r"UNAVAILABLE: ", str(e.exception)), str(e.exception))


if __name__ == "__main__":
    unittest.main(verbosity=2)
