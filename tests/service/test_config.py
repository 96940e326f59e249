"""mocapnoised configuration: defaults < config file < environment < flags, checked at start."""

import json
import os
import signal
import socket
import subprocess
import tempfile
import time
import unittest

import harness


def print_config(*args, env=None):
    e = {k: v for k, v in os.environ.items() if not k.startswith("MOCAPNOISED_")}
    e.update(env or {})
    p = subprocess.run([harness.SERVER_BIN, "--print-config", *args], capture_output=True,
                       text=True, env=e, timeout=30)
    values = {}
    for line in p.stdout.splitlines():
        key, rest = line.split(" = ", 1)
        value, source = rest.rsplit("  (", 1)
        values[key] = (value, source.rstrip(")"))
    return p.returncode, values, p.stderr


class ConfigTest(unittest.TestCase):
    def test_version_flag_prints_the_project_version(self):
        cmake = open(os.path.join(harness.ROOT, "CMakeLists.txt")).read()
        version = cmake.split("project(mocapnoise VERSION ", 1)[1].split()[0]
        for binary, name in ((harness.SERVER_BIN, "mocapnoised"), (harness.CLI_BIN, "mocapnoise")):
            p = subprocess.run([binary, "--version"], capture_output=True, text=True, timeout=30)
            self.assertEqual((p.returncode, p.stdout), (0, f"{name} {version}\n"), p.stderr)

    def test_precedence_defaults_file_env_flags(self):
        with tempfile.TemporaryDirectory() as d:
            cfg = os.path.join(d, "c.json")
            with open(cfg, "w") as f:
                json.dump({"data_dir": "/file", "workers": 3, "max_queued": 7, "listen":
                           "127.0.0.1:1"}, f)
            rc, v, err = print_config("--config", cfg, "--workers", "5",
                                      env={"MOCAPNOISED_WORKERS": "4", "MOCAPNOISED_MAX_QUEUED": "8",
                                           "MOCAPNOISED_LISTEN": "127.0.0.1:2"})
            self.assertEqual(rc, 0, err)
            self.assertEqual(v["data_dir"], ("/file", f"file {cfg}"))
            self.assertEqual(v["workers"], ("5", "flag"))
            self.assertEqual(v["max_queued"], ("8", "env MOCAPNOISED_MAX_QUEUED"))
            self.assertEqual(v["listen"], ("127.0.0.1:2", "env MOCAPNOISED_LISTEN"))
            self.assertEqual(v["max_attempts"], ("3", "default"))

    def test_unknown_keys_and_bad_values_are_errors(self):
        with tempfile.TemporaryDirectory() as d:
            cfg = os.path.join(d, "c.json")
            with open(cfg, "w") as f:
                json.dump({"data_dir": "/x", "wrokers": 2}, f)
            rc, v, err = print_config("--config", cfg)
            self.assertEqual(rc, 2)
            self.assertIn("unknown key 'wrokers'", err)
            rc, v, err = print_config("--data-dir", "/x", env={"MOCAPNOISED_WORKERS": "two"})
            self.assertEqual(rc, 2)
            self.assertIn("workers (env MOCAPNOISED_WORKERS): expected a number, got 'two'", err)
            rc, v, err = print_config()
            self.assertEqual(rc, 2)
            self.assertIn("data_dir", err)
            rc, v, err = print_config("--data-dir", "/x", "--tls-cert", "a.pem")
            self.assertEqual(rc, 2)
            self.assertIn("tls_key", err)

    def test_workers_above_64_are_refused_as_help_and_readme_say(self):
        rc, v, err = print_config("--data-dir", "/x", "--workers", "200")
        self.assertEqual(rc, 2, "--workers 200 was accepted")
        self.assertIn("workers (flag): expected 0..64", err)
        rc, v, err = print_config("--data-dir", "/x", "--workers", "64")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["workers"], ("64", "flag"))

    def test_unknown_environment_variables_are_errors_naming_the_closest_key(self):
        rc, v, err = print_config("--data-dir", "/x", env={"MOCAPNOISED_MAX_UPLOADZ": "3"})
        self.assertEqual(rc, 2, "a mistyped MOCAPNOISED_ variable was ignored")
        self.assertIn("MOCAPNOISED_MAX_UPLOADZ", err)
        self.assertIn("did you mean MOCAPNOISED_MAX_UPLOADS?", err)
        rc, v, err = print_config("--data-dir", "/x", env={"MOCAPNOISED_FOO_BAR_BAZ_QUUX": "1"})
        self.assertEqual(rc, 2)
        self.assertIn("unknown environment variable MOCAPNOISED_FOO_BAR_BAZ_QUUX", err)
        # Not configuration: the test hook and the harness's binary path (no '_' after it).
        rc, v, err = print_config("--data-dir", "/x",
                                  env={"MOCAPNOISED_TEST_CRASH_ON_FILE": "none.c3d",
                                       "MOCAPNOISED": harness.SERVER_BIN})
        self.assertEqual(rc, 0, err)

    def test_listen_ports_above_65535_are_refused_not_wrapped(self):
        for flag, key in (("--listen", "listen"), ("--admin-listen", "admin_listen"),
                          ("--health-listen", "health_listen")):
            for port in ("99999", "70000", "123456", "65536"):
                rc, v, err = print_config("--data-dir", "/x", flag, f"127.0.0.1:{port}")
                self.assertEqual(rc, 2, f"{flag} 127.0.0.1:{port} was accepted")
                self.assertIn(f"{key} (flag): {flag} expects HOST:PORT with a port 0..65535", err)
            rc, v, err = print_config("--data-dir", "/x", flag, "127.0.0.1:65535")
            self.assertEqual(rc, 0, err)
        # From the environment too, and the server itself refuses to start (not --print-config).
        rc, v, err = print_config("--data-dir", "/x", env={"MOCAPNOISED_LISTEN": "127.0.0.1:99999"})
        self.assertEqual(rc, 2)
        self.assertIn("listen (env MOCAPNOISED_LISTEN)", err)
        with tempfile.TemporaryDirectory() as d:
            for flag in ("--listen", "--admin-listen", "--health-listen"):
                args = [harness.SERVER_BIN, "--data-dir", d, flag, "127.0.0.1:99999"]
                if flag != "--listen":
                    args += ["--listen", f"127.0.0.1:{harness.free_port()}"]
                try:
                    p = subprocess.run(args, capture_output=True, text=True, timeout=15)
                except subprocess.TimeoutExpired:
                    self.fail(f"mocapnoised {flag} 127.0.0.1:99999 started and kept running")
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertIn("a port 0..65535", p.stderr)

    def test_logs_go_to_stderr_and_print_config_to_stdout(self):
        with tempfile.TemporaryDirectory() as d:
            port = harness.free_port()
            p = subprocess.Popen([harness.SERVER_BIN, "--listen", f"127.0.0.1:{port}",
                                  "--data-dir", d, "--workers", "1"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                deadline = time.monotonic() + 20
                up = False
                while time.monotonic() < deadline and p.poll() is None and not up:
                    with socket.socket() as sk:
                        up = sk.connect_ex(("127.0.0.1", port)) == 0
                    time.sleep(0.05)
                self.assertTrue(up, "the server did not start")
            finally:
                p.send_signal(signal.SIGTERM)
                out, err = p.communicate(timeout=30)
            self.assertEqual(p.returncode, 0, err)
            self.assertIn("mocapnoised listening on", err)
            self.assertIn("stopped cleanly", err)
            self.assertEqual(out, "", "README: logs go to stderr")
        rc, v, err = print_config("--data-dir", "/x")
        self.assertEqual(rc, 0, err)
        self.assertIn("workers", v, "--print-config prints to stdout")

    def test_secrets_are_not_printed(self):
        rc, v, err = print_config("--data-dir", "/x", "--tls-cert", "c.pem", "--tls-key", "k.pem")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["tls_key"][0], "(set; not shown)")

    def test_fixed_stream_header_limits_are_shown_beside_the_others(self):
        rc, v, err = print_config("--data-dir", "/x")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["stream_max_markers"], ("1000", "fixed"))
        self.assertEqual(v["stream_max_marker_name_chars"], ("64", "fixed"))
        self.assertEqual(v["min_rate_hz"], ("0.001", "fixed"))
        self.assertEqual(v["max_uploads"], ("64", "default"))


if __name__ == "__main__":
    unittest.main(verbosity=2)
