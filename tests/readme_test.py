#!/usr/bin/python3
"""Issue 5 acceptance 5: the README's "A server and a first remote job" commands, run as written.

The block is read from README.md itself, so the test breaks when the README drifts from what
works. Its first line (`scripts/build.sh`) is what the test command has just done and is not
repeated; `build/…` paths map to the binaries ctest built. $HOME is a fresh directory, as on a
new machine. The submitted result must equal a local `mocapnoise analyze` of the same file.
"""

import os
import re
import shlex
import socket
import subprocess
import sys
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SERVER = os.environ.get("MOCAPNOISED", os.path.join(ROOT, "build/server/mocapnoised"))
CLI = os.environ.get("MOCAPNOISE_CLI", os.path.join(ROOT, "build/client/mocapnoise"))


def readme_block(heading):
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    at = text.index(heading)
    block = re.search(r"```sh\n(.*?)```", text[at:], re.S)
    lines = []
    for line in block.group(1).splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()  # the README's trailing comments
        if line:
            lines.append(line)
    return lines


def port_free(port):
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


class ReadmeServerQuickStart(unittest.TestCase):
    def test_three_commands_reach_a_result(self):
        lines = readme_block("### A server and a first remote job")
        self.assertEqual(len(lines), 3, lines)
        build, serve, submit = lines
        self.assertEqual(build, "scripts/build.sh")
        self.assertTrue(serve.endswith("&"), serve)
        port = int(re.search(r"--listen 127\.0\.0\.1:(\d+)", serve).group(1))
        if not port_free(port):
            self.skipTest(f"127.0.0.1:{port} (the README's address) is in use on this machine")

        home = tempfile.mkdtemp(prefix="mocapnoise-readme-")
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("MOCAPNOISE_", "MOCAPNOISED_"))}
        env["HOME"] = home

        def argv(line):
            line = line.replace("$HOME", home)
            self.assertNotIn("$", line, "the test knows only $HOME")  # nothing from this shell
            words = shlex.split(line.rstrip("& "))
            words[0] = {"build/server/mocapnoised": SERVER,
                        "build/client/mocapnoise": CLI}[words[0]]
            return words

        log = open(os.path.join(home, "server.log"), "w")
        server = subprocess.Popen(argv(serve), cwd=ROOT, env=env, stdout=log, stderr=log)
        try:
            # Typed right after the server line, as a user would: the CLI retries while the
            # server is still starting.
            got = subprocess.run(argv(submit), cwd=ROOT, env=env, capture_output=True, text=True,
                                 timeout=300)
            self.assertEqual(got.returncode, 0, got.stderr)
            self.assertTrue(os.path.isdir(os.path.join(home, "mocapnoise-data")))
        finally:
            server.terminate()
            server.wait(timeout=60)
            log.close()
        self.assertEqual(server.returncode, 0, open(os.path.join(home, "server.log")).read())
        self.assertIn("development", open(os.path.join(home, "server.log")).read().lower())

        recording = shlex.split(submit)[2]
        local = subprocess.run([CLI, "analyze", recording], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout

        def curves(text):
            # From the input summary on, without it: it names the file as each side saw it
            # (the server keeps the uploaded file's name, not the client's path).
            lines = text.strip().splitlines()
            start = next(i for i, l in enumerate(lines) if l.endswith("marker(s)"))
            return lines[start + 1:]

        self.assertGreater(len(curves(local)), 20)
        self.assertEqual(curves(got.stdout), curves(local))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
