"""Issue 14: the web interface's listener (--web-listen): configuration checks as the gRPC
port's, HTTPS with the same certificate flags, the login cookie's attributes, the headers.
The pages themselves are tested in Chromium (tests/web/, ctest web_browser)."""

import http.client
import json
import os
import socket
import ssl
import tempfile
import time
import unittest

import harness
from test_config import print_config
from test_security import make_pki

TOKENS = {"web-a": ("room-a", ["read", "submit"]), "web-b": ("room-b", ["read"])}


def wait_port(port, timeout_s=20):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            import socket
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"nothing listens on {port}")


class WebConfigTest(unittest.TestCase):
    def test_web_listen_off_loopback_needs_tls_and_tokens_like_the_grpc_port(self):
        for extra in ([], ["--tokens", "/t.json"], ["--tls-cert", "/c", "--tls-key", "/k"]):
            rc, v, err = print_config("--data-dir", "/x", "--web-listen", "0.0.0.0:8080", *extra)
            self.assertEqual(rc, 2, f"{extra} was accepted")
            self.assertIn("web_listen (flag): the web interface off loopback needs --tls-cert", err)
        rc, v, err = print_config("--data-dir", "/x", "--web-listen", "0.0.0.0:8080", "--tokens",
                                  "/t.json", "--tls-cert", "/c", "--tls-key", "/k")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["web_listen"], ("0.0.0.0:8080", "flag"))

    def test_web_listen_is_off_by_default_and_read_from_file_and_environment(self):
        rc, v, err = print_config("--data-dir", "/x")
        self.assertEqual((rc, v["web_listen"]), (0, ("", "default")), err)
        with tempfile.TemporaryDirectory() as d:
            cfg = os.path.join(d, "c.json")
            with open(cfg, "w") as f:
                json.dump({"data_dir": "/x", "web_listen": "127.0.0.1:8081"}, f)
            rc, v, err = print_config("--config", cfg)
            self.assertEqual(v["web_listen"], ("127.0.0.1:8081", f"file {cfg}"), err)
        rc, v, err = print_config("--data-dir", "/x", env={"MOCAPNOISED_WEB_LISTEN": "127.0.0.1:8082"})
        self.assertEqual(v["web_listen"], ("127.0.0.1:8082", "env MOCAPNOISED_WEB_LISTEN"), err)
        for port in ("65536", "99999"):
            rc, v, err = print_config("--data-dir", "/x", "--web-listen", f"127.0.0.1:{port}")
            self.assertEqual(rc, 2)
            self.assertIn("--web-listen expects HOST:PORT with a port 0..65535", err)


class WebDnsRebindingTest(unittest.TestCase):
    """An outside tester's find: without --tokens (everyone on this machine is admin) a page of
    any site could reach the loopback port through a name that resolves to 127.0.0.1 and read,
    upload and cancel. Such requests carry that name as Host: only loopback names are answered."""

    def test_only_loopback_host_names_are_answered_without_tokens(self):
        web_port = harness.free_port()
        with harness.Server("--web-listen", f"127.0.0.1:{web_port}") as server:
            wait_port(web_port)

            def get(host, path="/api/jobs"):
                c = http.client.HTTPConnection("127.0.0.1", web_port, timeout=10)
                c.putrequest("GET", path, skip_host=True)
                c.putheader("Host", host)
                c.endheaders()
                r = c.getresponse()
                return r.status, r.read().decode()

            for host in (f"localhost:{web_port}", f"127.0.0.1:{web_port}", "localhost",
                         f"[::1]:{web_port}"):
                self.assertEqual(get(host)[0], 200, host)
            for host in (f"evil.example:{web_port}", "127.0.0.1.nip.io", f"localhost.evil:{web_port}",
                         "127.0.0.1:80x", "", "[::1]x"):
                status, body = get(host)
                self.assertEqual(status, 421, f"{host!r}: {body}")
                self.assertIn("--tokens", body)
            self.assertEqual(get(f"evil.example:{web_port}", "/jobs")[0], 421)
            # Plain HTTP sends no HSTS (browsers ignore it there, RFC 6797 §8.1); without
            # --tokens nobody logs in, so an error page offers no login either.
            c = http.client.HTTPConnection("127.0.0.1", web_port, timeout=10)
            c.request("GET", "/no-such-page")
            r = c.getresponse()
            body = r.read().decode()
            self.assertEqual(r.status, 404)
            self.assertIsNone(r.getheader("Strict-Transport-Security"))
            self.assertNotIn('href="/login"', body)
            self.assertIsNone(server.proc.poll())


class WebHttpsTest(unittest.TestCase):
    """With --tls-cert the web port speaks HTTPS only, with the gRPC port's certificate."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        make_pki(d)
        tokens = os.path.join(d, "tokens.json")
        harness.write_tokens(tokens, TOKENS)
        cls.web_port = harness.free_port()
        cls.server = harness.Server("--tls-cert", os.path.join(d, "server.pem"), "--tls-key",
                                    os.path.join(d, "server.key"), "--tokens", tokens,
                                    "--web-listen", f"127.0.0.1:{cls.web_port}").start()
        wait_port(cls.web_port)
        cls.ctx = ssl.create_default_context(cafile=os.path.join(d, "ca.pem"))

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    def request(self, method, path, body=None, headers=None):
        c = http.client.HTTPSConnection("127.0.0.1", self.web_port, context=self.ctx, timeout=10)
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        return r.status, r.getheaders(), r.read().decode()

    def test_pages_over_https_with_the_security_headers(self):
        for path in ("/", "/jobs", "/jobs/7", "/login", "/assets/job.js"):
            status, headers, body = self.request("GET", path)
            h = {k.lower(): v for k, v in headers}
            self.assertEqual(status, 200, path)
            self.assertIn("frame-ancestors 'none'", h["content-security-policy"], path)
            self.assertIn("script-src 'self';", h["content-security-policy"], path)
            self.assertEqual(h["x-content-type-options"], "nosniff", path)
            # Over TLS the browser keeps to https for this host (a later http:// link cannot
            # strip TLS).
            self.assertEqual(h["strict-transport-security"], "max-age=31536000", path)
        status, headers, body = self.request("GET", "/assets/../../etc/passwd")
        self.assertEqual(status, 404)

    def test_plain_http_gets_no_page(self):
        c = http.client.HTTPConnection("127.0.0.1", self.web_port, timeout=5)
        with self.assertRaises((http.client.HTTPException, ConnectionError, OSError)):
            c.request("GET", "/login")
            c.getresponse().read()

    def test_login_cookie_is_secure_httponly_samesite_strict_and_carries_the_room(self):
        status, headers, body = self.request("POST", "/login", json.dumps({"token": "web-b"}),
                                             {"Content-Type": "application/json"})
        self.assertEqual(status, 200, body)
        cookie = dict(headers)["Set-Cookie"]
        for attribute in ("HttpOnly", "SameSite=Strict", "Secure", "Path=/"):
            self.assertIn(attribute, cookie.split("; "))
        session = cookie.split(";")[0]
        status, _, body = self.request("GET", "/api/session", headers={"Cookie": session})
        self.assertEqual(status, 200, body)
        # A page that does not exist offers the login only to a caller who is not logged in.
        status, _, body = self.request("GET", "/no-such-page", headers={"Cookie": session})
        self.assertEqual(status, 404)
        self.assertIn('href="/jobs"', body)
        self.assertNotIn('href="/login"', body)
        status, _, body = self.request("GET", "/no-such-page")
        self.assertEqual(status, 404)
        self.assertIn('href="/login"', body)
        status, _, body = self.request("GET", "/api/session", headers={"Cookie": session})
        s = json.loads(body)
        self.assertEqual((s["room"], s["roles"]["read"], s["roles"]["submit"]), ("room-b", True, False))
        self.assertEqual(len(s["csrf"]), 64)
        # Logging out ends the session on the server, not only in the browser.
        status, _, body = self.request("POST", "/logout",
                                       headers={"Cookie": session, "X-CSRF-Token": s["csrf"]})
        self.assertEqual(status, 200, body)
        status, _, body = self.request("GET", "/api/session", headers={"Cookie": session})
        self.assertEqual(status, 401)

    def test_login_refuses_unknown_tokens_forms_and_foreign_origins(self):
        status, headers, _ = self.request("POST", "/login", json.dumps({"token": "nope"}),
                                          {"Content-Type": "application/json"})
        self.assertEqual(status, 401)
        self.assertNotIn("Set-Cookie", dict(headers))
        status, _, _ = self.request("POST", "/login", "token=web-a",
                                    {"Content-Type": "application/x-www-form-urlencoded"})
        self.assertEqual(status, 415, "a cross-site form cannot log a browser in")
        status, _, _ = self.request("POST", "/login", json.dumps({"token": "web-a"}),
                                    {"Content-Type": "application/json",
                                     "Origin": "https://evil.example"})
        self.assertEqual(status, 403)
        status, _, body = self.request("GET", "/api/jobs", headers={"Authorization": "Bearer web-a"})
        # A bearer token still works: the room's (empty) first page.
        self.assertEqual((status, json.loads(body)), (200, {"jobs": [], "more": False, "total": 0}))


class WebMtlsTest(unittest.TestCase):
    """--tls-client-ca is required of browsers as of gRPC clients."""

    def test_a_browser_without_a_client_certificate_is_refused(self):
        with tempfile.TemporaryDirectory() as d:
            make_pki(d)
            tokens = os.path.join(d, "tokens.json")
            harness.write_tokens(tokens, TOKENS)
            web_port = harness.free_port()
            p = lambda name: os.path.join(d, name)  # noqa: E731
            with harness.Server("--tls-cert", p("server.pem"), "--tls-key", p("server.key"),
                                "--tls-client-ca", p("ca.pem"), "--tokens", tokens,
                                "--web-listen", f"127.0.0.1:{web_port}"):
                wait_port(web_port)
                bare = ssl.create_default_context(cafile=p("ca.pem"))
                with self.assertRaises((ssl.SSLError, ConnectionError, OSError,
                                        http.client.HTTPException)):
                    c = http.client.HTTPSConnection("127.0.0.1", web_port, context=bare, timeout=5)
                    c.request("GET", "/login")
                    c.getresponse().read()
                with_cert = ssl.create_default_context(cafile=p("ca.pem"))
                with_cert.load_cert_chain(p("client.pem"), p("client.key"))
                c = http.client.HTTPSConnection("127.0.0.1", web_port, context=with_cert, timeout=5)
                c.request("GET", "/login")
                self.assertEqual(c.getresponse().status, 200)


FIXTURE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data",
                       "static_two_markers.c3d")


def raw_request(port, data, timeout_s=10):
    """Sends `data` as it is and returns (status, body) of the reply."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s) as s:
        s.sendall(data)
        reply = b""
        while b"\r\n\r\n" not in reply:
            part = s.recv(65536)
            if not part:
                break
            reply += part
        head, _, body = reply.partition(b"\r\n\r\n")
        length = [int(line.split(b":")[1]) for line in head.split(b"\r\n")
                  if line.lower().startswith(b"content-length:")]
        while length and len(body) < length[0]:
            part = s.recv(65536)
            if not part:
                break
            body += part
        return int(head.split(b" ")[1]), body.decode()


class WebLimitsTest(unittest.TestCase):
    """An outside tester's finds on the plain-HTTP web port with tokens: idle and trickling
    connections stalled everybody, upload refusals had retry codes, bodyless POSTs a bare 400."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        tokens = os.path.join(cls.tmp.name, "tokens.json")
        harness.write_tokens(tokens, TOKENS)
        cls.web_port, cls.admin_port = harness.free_port(), harness.free_port()
        cls.server = harness.Server("--tokens", tokens, "--web-listen", f"127.0.0.1:{cls.web_port}",
                                    "--admin-listen", f"127.0.0.1:{cls.admin_port}",
                                    "--max-upload-mb", "1").start()
        wait_port(cls.web_port)

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    def request(self, method, path, body=None, headers=None, **kw):
        c = http.client.HTTPConnection("127.0.0.1", self.web_port, timeout=20)
        c.request(method, path, body=body, headers=headers or {}, **kw)
        r = c.getresponse()
        return r.status, r.read().decode()

    def test_idle_and_trickling_connections_do_not_stall_a_new_request(self):
        # 16 idle keep-alive connections and 16 sending one header line a second (slowloris):
        # httplib's default pool (8 threads here) had every new request wait for them.
        idle = []
        for _ in range(16):
            c = http.client.HTTPConnection("127.0.0.1", self.web_port, timeout=20)
            c.request("GET", "/api/session", headers={"Authorization": "Bearer web-b"})
            c.getresponse().read()
            idle.append(c)
        slow = []
        for _ in range(16):
            s = socket.create_connection(("127.0.0.1", self.web_port))
            s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            slow.append(s)
        try:
            for k in range(4):
                time.sleep(1)
                for s in slow:
                    s.sendall(f"X-Slow-{k}: a\r\n".encode())
                t = time.monotonic()
                status, _ = self.request("GET", "/login")
                took_s = time.monotonic() - t
                self.assertEqual(status, 200)
                self.assertLess(took_s, 1.0, f"GET /login took {took_s:.2f} s")
            # Trickling header lines does not hold a connection past the 5 s header deadline.
            t = time.monotonic()
            for s in slow:
                s.settimeout(max(0.1, t + 6.0 - time.monotonic()))
                try:
                    s.sendall(b"X-Late: a\r\n")
                    self.assertEqual(s.recv(65536), b"", "the server closed it without a reply")
                except (ConnectionResetError, BrokenPipeError):
                    pass
            self.assertLess(time.monotonic() - t, 6.0)
            # An idle keep-alive connection is closed by the server after 2 s.
            with socket.create_connection(("127.0.0.1", self.web_port), timeout=10) as s:
                s.sendall(b"GET /login HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
                t = time.monotonic()
                while s.recv(65536):
                    pass
                self.assertLess(time.monotonic() - t, 4.0)
        finally:
            for s in slow:
                s.close()
            for c in idle:
                c.close()

    def test_a_slow_upload_body_is_not_cut_by_the_header_deadline(self):
        # Headers at once, then the body in 8 pieces 1 s apart (7 s in all): a request being
        # served is never cut, only one waiting for its headers.
        data = open(FIXTURE, "rb").read()
        piece = -(-len(data) // 8)
        c = http.client.HTTPConnection("127.0.0.1", self.web_port, timeout=30)
        c.putrequest("POST", "/api/upload?file_name=slow.c3d&request_id=limits-slow")
        c.putheader("Authorization", "Bearer web-a")
        c.putheader("Content-Length", str(len(data)))
        c.endheaders()
        for k in range(8):
            if k:
                time.sleep(1)
            c.send(data[k * piece:(k + 1) * piece])
        r = c.getresponse()
        self.assertEqual(r.status, 200, r.read().decode())

    def test_upload_refusals_say_conflict_and_too_large_not_retry_later(self):
        data = open(FIXTURE, "rb").read()
        auth = {"Authorization": "Bearer web-a"}
        q = "/api/upload?file_name=a.c3d&request_id=limits-reused"
        status, body = self.request("POST", q, data, auth)
        self.assertEqual(status, 200, body)
        # The same request_id with another file: 409 with the reason (503 made scripts retry).
        status, body = self.request("POST", q, data[:-512] + bytes(512), auth)
        self.assertEqual(status, 409, body)
        self.assertIn("request_id limits-reused", json.loads(body)["error"])
        # A chunked body over --max-upload-mb 1: 413 (429 said "retry later").
        chunks = (bytes(64 << 10) for _ in range(40))
        status, body = self.request("POST", "/api/upload?file_name=b.c3d&request_id=limits-big",
                                    chunks, auth, encode_chunked=True)
        self.assertEqual(status, 413, body)
        self.assertIn("--max-upload-mb", json.loads(body)["error"])
        # No byte: the web's words, not the service's gRPC message.
        for extra in ({"Content-Length": "0"}, {"Transfer-Encoding": "chunked"}):
            status, body = self.request("POST", "/api/upload?file_name=c.c3d&request_id=limits-0",
                                        iter([]) if "Transfer-Encoding" in extra else b"",
                                        dict(auth, **extra),
                                        encode_chunked="Transfer-Encoding" in extra)
            self.assertEqual(status, 400, f"{extra}: {body}")
            self.assertIn("the upload is empty", body)
            self.assertNotIn("GetUpload", body)

    def metric(self, reason, via="login"):
        c = http.client.HTTPConnection("127.0.0.1", self.admin_port, timeout=10)
        c.request("GET", "/metrics")
        text = c.getresponse().read().decode()
        key = f'mocapnoise_web_login_failures_total{{reason="{reason}",via="{via}"}} '
        lines = [line for line in text.splitlines() if line.startswith(key)]
        return float(lines[0].split()[-1]) if lines else 0.0

    def test_bodyless_and_boundaryless_posts_get_their_real_answers(self):
        host = f"Host: 127.0.0.1:{self.web_port}\r\n".encode()
        status, body = raw_request(self.web_port, b"POST /logout HTTP/1.1\r\n" + host + b"\r\n")
        self.assertEqual(status, 401, body)
        self.assertIn("not logged in", body)
        status, body = raw_request(self.web_port, b"POST /login HTTP/1.1\r\n" + host + b"\r\n")
        self.assertEqual(status, 415, body)
        self.assertIn("application/json", body)
        status, body = raw_request(self.web_port, b"POST /api/upload?file_name=a&request_id=x "
                                   b"HTTP/1.1\r\nAuthorization: Bearer web-a\r\n" + host + b"\r\n")
        self.assertEqual(status, 411, body)
        before = self.metric("malformed")
        status, body = self.request("POST", "/login", "--x--",
                                    {"Content-Type": "multipart/form-data"})
        self.assertEqual(status, 400, body)
        self.assertIn("without its boundary", body)
        self.assertEqual(self.metric("malformed"), before + 1)
        self.assertNotIn('"HTTP 400"', body)

    def test_job_ids_with_leading_zeros_are_accepted_as_the_message_says(self):
        auth = {"Authorization": "Bearer web-a"}
        status, body = self.request("GET", "/api/jobs/" + "0" * 20 + "98765", headers=auth)
        self.assertEqual(status, 404, body)
        self.assertIn("jobs/98765 does not exist", body)
        status, body = self.request("GET", "/api/jobs/" + "9" * 25, headers=auth)
        self.assertEqual(status, 404, body)
        self.assertIn("from 1 to 9223372036854775807 (leading zeros allowed)", body)
        self.assertNotIn("19 digits", body)


class WebThrottleTest(unittest.TestCase):
    def test_a_valid_bearer_token_passes_while_unknown_ones_from_its_address_are_slowed(self):
        with tempfile.TemporaryDirectory() as d:
            tokens = os.path.join(d, "tokens.json")
            harness.write_tokens(tokens, TOKENS)
            web_port = harness.free_port()
            with harness.Server("--tokens", tokens, "--web-listen", f"127.0.0.1:{web_port}"):
                wait_port(web_port)

                def get(token):
                    c = http.client.HTTPConnection("127.0.0.1", web_port, timeout=10)
                    c.request("GET", "/api/session", headers={"Authorization": "Bearer " + token})
                    r = c.getresponse()
                    return r.status, r.read().decode()

                statuses = [get(f"guess-{k}")[0] for k in range(6)]
                self.assertIn(429, statuses, statuses)
                self.assertEqual(get("guess-again")[0], 429)
                status, body = get("web-a")
                self.assertEqual(status, 200, body)
                self.assertEqual(json.loads(body)["room"], "room-a")
                self.assertEqual(get("guess-more")[0], 429, "unknown tokens are still slowed")


if __name__ == "__main__":
    unittest.main()
