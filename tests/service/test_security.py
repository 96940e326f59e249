"""Issue 4 acceptance 3: tokens, roles, rooms, TLS and mTLS (certificates made with openssl)."""

import json
import os
import subprocess
import tempfile
import unittest
import urllib.error
import urllib.request

import harness
from harness import FIXTURE, grpc, pb, rpc_code

TOKENS = {
    "tok-a": ("room-a", ["submit", "read"]),
    "tok-a-ro": ("room-a", ["read"]),
    "tok-b": ("room-b", ["submit", "read"]),
    "tok-admin": ("ops", ["admin"]),
}


def write_tokens(path):
    harness.write_tokens(path, TOKENS)


def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def make_pki(d):
    """A throw-away CA, a server certificate for 127.0.0.1 and a client certificate."""
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out",
            "ca.pem", "-days", "2", "-subj", "/CN=test-ca", cwd=d)
    for name, ext in (("server", "subjectAltName=IP:127.0.0.1,DNS:localhost"),
                      ("client", "extendedKeyUsage=clientAuth")):
        openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key", "-out",
                f"{name}.csr", "-subj", f"/CN={name}", cwd=d)
        with open(os.path.join(d, f"{name}.ext"), "w") as f:
            f.write(ext + "\n")
        openssl("x509", "-req", "-in", f"{name}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
                "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile",
                f"{name}.ext", cwd=d)


class TokenTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.server = harness.Server("--tokens", cls.tokens).start()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    def token_file(self, token):
        path = os.path.join(self.tmp.name, token)
        with open(path, "w") as f:
            f.write(token + "\n")
        return path

    def test_no_or_unknown_token_is_unauthenticated(self):
        code, msg = rpc_code(lambda: self.server.client(token=None).list())
        self.assertEqual(code, grpc.StatusCode.UNAUTHENTICATED)
        self.assertIn("Bearer", msg)
        code, _ = rpc_code(lambda: self.server.client(token="nope").list())
        self.assertEqual(code, grpc.StatusCode.UNAUTHENTICATED)
        rc, out, err = self.server.cli("submit", FIXTURE, env={"MOCAPNOISE_TOKEN": ""})
        self.assertEqual(rc, 4, err)
        self.assertIn("UNAUTHENTICATED", err)
        # Health stays open for probes.
        rc, out, err = self.server.cli("health")
        self.assertEqual((rc, out.strip()), (0, "SERVING"), err)

    def test_read_only_token_cannot_submit_or_cancel(self):
        ro = self.server.client(token="tok-a-ro")
        code, msg = rpc_code(lambda: ro.upload(FIXTURE))
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED)
        self.assertIn("submit", msg)
        rc, out, err = self.server.cli("submit", FIXTURE, "--token-file",
                                       self.token_file("tok-a-ro"))
        self.assertEqual(rc, 4, err)
        self.assertIn("PERMISSION_DENIED", err)
        job = self.server.client(token="tok-a").upload(FIXTURE, request_id="ro-target")
        self.assertEqual(ro.get(job.name).room, "room-a", "read works")
        code, _ = rpc_code(lambda: ro.cancel(job.name))
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED)

    def test_uploads_into_a_named_room_resume(self):
        # Issue 17 defect 6: the resume probe (GetUpload) must name the room uploaded into, or
        # an admin's (or --room) upload is probed in the token's own room, misses and is sent
        # again from byte 0.
        admin_file = self.token_file("tok-admin")
        admin = self.server.client(token="tok-admin")
        log_before = len(self.server.log())
        for rid, resume in (("adm-resume-py", "python"), ("adm-resume-cli", "cli")):
            code, _ = rpc_code(lambda: admin.upload(FIXTURE, room="room-b", request_id=rid,
                                                    chunk_bytes=64 << 10,
                                                    stop_after_bytes=200_000))
            self.assertIn(code, (grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN))
            uid = harness.mocapnoise_client.upload_id_for(rid)

            def committed():
                return admin.stub.GetUpload(pb.GetUploadRequest(upload_id=uid, room="room-b"),
                                            metadata=admin._md()).committed_bytes
            # The server writes the chunks it received after the call ends (off the RPC
            # threads): the count reaches what was sent, never more (slow under sanitizers).
            scale = float(os.environ.get("MOCAPNOISE_TEST_TIME_SCALE", "1"))
            harness.eventually(lambda: committed() == 200_000, timeout_s=10 * scale)
            self.assertEqual(committed(), 200_000)
            if resume == "python":
                job = admin.upload(FIXTURE, room="room-b", request_id=rid)
            else:
                rc, out, err = self.server.cli("submit", FIXTURE, "--room", "room-b",
                                               "--request-id", rid, "--json", "--token-file",
                                               admin_file)
                self.assertEqual(rc, 0, err)
                job = admin.get(json.loads(out)["name"])
            self.assertEqual(job.room, "room-b")
            self.assertEqual(job.size_bytes, os.path.getsize(FIXTURE))
        log = self.server.log()[log_before:]
        self.assertEqual(log.count("resuming at byte 200000"), 2, log[-2000:])
        self.assertNotIn("bytes were sent again", log, "the clients resumed at byte 200000")
        # The role is checked before anything is looked up.
        ro = self.server.client(token="tok-a-ro")
        code, _ = rpc_code(lambda: ro.stub.GetUpload(pb.GetUploadRequest(upload_id=uid),
                                                     metadata=ro._md()))
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED)

    def test_rooms_see_only_their_own_jobs(self):
        a = self.server.client(token="tok-a")
        b = self.server.client(token="tok-b")
        admin = self.server.client(token="tok-admin")
        job = a.upload(FIXTURE, request_id="room-a-job")
        self.assertEqual(job.room, "room-a")
        for call in (lambda: b.get(job.name), lambda: b.wait(job.name),
                     lambda: b.cancel(job.name), lambda: b.result(job.name)):
            code, msg = rpc_code(call)
            self.assertEqual(code, grpc.StatusCode.NOT_FOUND, msg)
        self.assertNotIn(job.name, [j.name for j in b.list()])
        # A room filter cannot widen what a room sees: naming another room is refused.
        code, msg = rpc_code(lambda: b.list(room="room-a"))
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED, msg)
        self.assertIn(job.name, [j.name for j in admin.list()])
        self.assertEqual(admin.get(job.name).room, "room-a")
        code, msg = rpc_code(lambda: a.upload(FIXTURE, room="room-b"))
        self.assertEqual(code, grpc.StatusCode.PERMISSION_DENIED)
        self.assertIn("room-b", msg)
        other = admin.upload(FIXTURE, room="room-b", request_id="admin-for-b")
        self.assertEqual(other.room, "room-b")
        self.assertEqual(b.wait(other.name).state, pb.JOB_STATE_SUCCEEDED)
        # The same request id in two rooms is two jobs.
        self.assertNotEqual(b.upload(FIXTURE, request_id="room-a-job").name, job.name)

    def test_bad_token_file_refuses_to_start(self):
        bad = os.path.join(self.tmp.name, "bad.json")
        with open(bad, "w") as f:
            json.dump({"tokens": [{"room": "x", "roles": ["writer"], "sha256": "0" * 64}]}, f)
        s = harness.Server("--tokens", bad)
        p = subprocess.run([harness.SERVER_BIN, "--listen", s.addr, "--data-dir", s.data_dir,
                            "--tokens", bad], capture_output=True, text=True, timeout=30)
        s.close()
        self.assertEqual(p.returncode, 2)
        self.assertIn("tokens[0]", p.stderr)
        self.assertIn("writer", p.stderr)
        # A file without tokens would start a server nobody can call.
        with open(bad, "w") as f:
            json.dump({"tokens": []}, f)
        p = subprocess.run([harness.SERVER_BIN, "--listen", s.addr, "--data-dir", s.data_dir,
                            "--tokens", bad], capture_output=True, text=True, timeout=30)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("no tokens", p.stderr)


class TlsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.d = cls.tmp.name
        make_pki(cls.d)
        cls.tokens = os.path.join(cls.d, "tokens.json")
        write_tokens(cls.tokens)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def p(self, name):
        return os.path.join(self.d, name)

    def test_tls_with_tokens(self):
        with harness.Server("--tls-cert", self.p("server.pem"), "--tls-key", self.p("server.key"),
                            "--tokens", self.tokens) as s:
            c = s.client(token="tok-a", ca=self.p("ca.pem"))
            job = c.upload(FIXTURE)
            self.assertEqual(c.wait(job.name).state, pb.JOB_STATE_SUCCEEDED)
            rc, out, err = s.cli("submit", FIXTURE, "--tls-ca", self.p("ca.pem"), "--wait",
                                 "--json", env={"MOCAPNOISE_TOKEN": "tok-b"})
            self.assertEqual(rc, 0, err)
            self.assertEqual(json.loads(out)["schema"], "mocapnoise.analysis/1")
            # Without the CA the client cannot talk to it.
            rc, out, err = s.cli("list", env={"MOCAPNOISE_TOKEN": "tok-b"})
            self.assertEqual(rc, 4, err)

    def test_mtls_requires_a_client_certificate(self):
        with harness.Server("--tls-cert", self.p("server.pem"), "--tls-key", self.p("server.key"),
                            "--tls-client-ca", self.p("ca.pem"), "--tokens", self.tokens) as s:
            c = s.client(token="tok-a", ca=self.p("ca.pem"), cert=self.p("client.pem"),
                         key=self.p("client.key"))
            self.assertEqual(c.wait(c.upload(FIXTURE).name).state, pb.JOB_STATE_SUCCEEDED)
            rc, out, err = s.cli("server-status", "--tls-ca", self.p("ca.pem"), "--tls-cert",
                                 self.p("client.pem"), "--tls-key", self.p("client.key"),
                                 env={"MOCAPNOISE_TOKEN": "tok-a"})
            self.assertEqual(rc, 0, err)
            no_cert = s.client(token="tok-a", ca=self.p("ca.pem"))
            code, _ = rpc_code(lambda: no_cert.list())
            self.assertEqual(code, grpc.StatusCode.UNAVAILABLE, "handshake refused")

    def test_off_loopback_needs_tls_and_tokens(self):
        port = harness.free_port()
        with tempfile.TemporaryDirectory() as data:
            p = subprocess.run([harness.SERVER_BIN, "--listen", f"0.0.0.0:{port}", "--data-dir",
                                data], capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 2)
            self.assertIn("--tls-cert", p.stderr)
            p = subprocess.run([harness.SERVER_BIN, "--listen", f"0.0.0.0:{port}", "--data-dir",
                                data, "--tls-cert", self.p("server.pem"), "--tls-key",
                                self.p("server.key")], capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 2)
            self.assertIn("--tokens", p.stderr)


class AdminPortTest(unittest.TestCase):
    """Issue 18: with --tls-cert and --tokens, --admin-listen on 0.0.0.0 served /metrics in
    plaintext to anyone. Off loopback it now needs a bearer token file or an explicit opt-in."""

    TOKEN = "0123456789abcdef-metrics"

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.d = cls.tmp.name
        make_pki(cls.d)
        cls.tokens = os.path.join(cls.d, "tokens.json")
        write_tokens(cls.tokens)
        cls.token_file = os.path.join(cls.d, "metrics.token")
        with open(cls.token_file, "w") as f:
            f.write(cls.TOKEN + "\n")  # as `openssl rand -hex 32 > FILE` writes it

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def secured(self, *extra):
        return ["--tls-cert", os.path.join(self.d, "server.pem"), "--tls-key",
                os.path.join(self.d, "server.key"), "--tokens", self.tokens, *extra]

    def refused(self, *args):
        with tempfile.TemporaryDirectory() as data:
            p = subprocess.run([harness.SERVER_BIN, "--listen", f"0.0.0.0:{harness.free_port()}",
                                "--data-dir", data, *args], capture_output=True, text=True,
                               timeout=30)
        self.assertEqual(p.returncode, 2, f"started or failed otherwise: {p.stderr}")
        return p.stderr

    @staticmethod
    def get(port, path, authorization=None):
        req = urllib.request.Request(f"http://127.0.0.1:{port}{path}")
        if authorization is not None:
            req.add_header("Authorization", authorization)
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                return r.status, dict(r.headers), r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, dict(e.headers), e.read().decode()

    def test_off_loopback_without_token_or_opt_in_refuses_to_start(self):
        err = self.refused(*self.secured("--admin-listen", f"0.0.0.0:{harness.free_port()}"))
        self.assertIn("admin_listen (flag)", err)
        self.assertIn("--admin-token-file", err)
        self.assertIn("--admin-without-auth true", err)
        err = self.refused(*self.secured("--admin-listen", f"0.0.0.0:{harness.free_port()}",
                                         "--admin-without-auth", "true", "--admin-token-file",
                                         self.token_file))
        self.assertIn("admin_without_auth", err)

    def test_bad_token_files_refuse_to_start(self):
        for text, words in (("short\n", "at least 16"), ("two words in a token\n", "space"),
                            ("", "0 characters")):
            path = os.path.join(self.d, "bad.token")
            with open(path, "w") as f:
                f.write(text)
            err = self.refused(*self.secured("--admin-listen", f"0.0.0.0:{harness.free_port()}",
                                             "--admin-token-file", path))
            self.assertIn(path, err)
            self.assertIn(words, err)
        err = self.refused(*self.secured("--admin-listen", f"0.0.0.0:{harness.free_port()}",
                                         "--admin-token-file", os.path.join(self.d, "missing")))
        self.assertIn("cannot read", err)

    def test_metrics_need_the_bearer_token(self):
        port = harness.free_port()
        with harness.Server(*self.secured("--admin-listen", f"0.0.0.0:{port}",
                                          "--admin-token-file", self.token_file)):
            for auth in (None, "Bearer wrong-token-of-enough-chars", f"Basic {self.TOKEN}",
                         f"Bearer {self.TOKEN}x", f"Bearer {self.TOKEN[:-1]}", "Bearer "):
                code, headers, body = self.get(port, "/metrics", auth)
                self.assertEqual(code, 401, f"Authorization {auth!r}: {body[:200]}")
                self.assertTrue(headers.get("WWW-Authenticate", "").startswith("Bearer"), headers)
                self.assertNotIn("mocapnoise_", body)
            for auth in (f"Bearer {self.TOKEN}", f"bearer {self.TOKEN}"):
                code, _, body = self.get(port, "/metrics", auth)
                self.assertEqual(code, 200, auth)
                self.assertIn("mocapnoise_queue_depth", body)
            # Probes stay open: they say up and ready, nothing else.
            self.assertEqual(self.get(port, "/healthz")[0], 200)
            self.assertEqual(self.get(port, "/readyz")[0], 200)

    def test_explicit_opt_in_serves_metrics_open(self):
        port = harness.free_port()
        with harness.Server(*self.secured("--admin-listen", f"0.0.0.0:{port}",
                                          "--admin-without-auth", "true")):
            code, _, body = self.get(port, "/metrics")
            self.assertEqual(code, 200)
            self.assertIn("mocapnoise_queue_depth", body)


if __name__ == "__main__":
    unittest.main(verbosity=2)
