"""mocapnoised configuration: defaults < config file < environment < flags, checked at start."""

import json
import os
import subprocess
import tempfile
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

    def test_secrets_are_not_printed(self):
        rc, v, err = print_config("--data-dir", "/x", "--tls-cert", "c.pem", "--tls-key", "k.pem")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["tls_key"][0], "(set; not shown)")

    def test_fixed_stream_header_limits_are_shown_beside_the_others(self):
        rc, v, err = print_config("--data-dir", "/x")
        self.assertEqual(rc, 0, err)
        self.assertEqual(v["stream_max_markers"], ("1000", "fixed"))
        self.assertEqual(v["stream_max_marker_name_chars"], ("64", "fixed"))
        self.assertEqual(v["max_uploads"], ("64", "default"))


if __name__ == "__main__":
    unittest.main(verbosity=2)
