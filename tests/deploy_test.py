"""Issue 5 acceptance 3: deploy files that can be checked without a Docker engine or a cluster.
The unit verifies, the YAML parses into what it claims, the config files are accepted by the
server itself, and there is one package list (Dockerfile, setup script and CI read the same
files; the runtime list covers the binaries' shared libraries)."""

import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEPLOY = os.path.join(ROOT, "deploy")
SERVER_BIN = os.environ.get("MOCAPNOISED", os.path.join(ROOT, "build/server/mocapnoised"))
CLI_BIN = os.environ.get("MOCAPNOISE_CLI", os.path.join(ROOT, "build/client/mocapnoise"))


def packages(name):
    with open(os.path.join(DEPLOY, name)) as f:
        return [l.strip() for l in f if l.strip() and not l.startswith("#")]


class DeployTest(unittest.TestCase):
    def test_systemd_unit_verifies(self):
        if not shutil.which("systemd-analyze"):
            self.skipTest("systemd-analyze is not installed (package systemd)")
        unit = open(os.path.join(DEPLOY, "systemd/mocapnoised.service")).read()
        self.assertIn("ExecStart=/usr/local/bin/mocapnoised", unit)
        with tempfile.TemporaryDirectory() as d:
            # verify checks that ExecStart exists: point it at the binary we built.
            path = os.path.join(d, "mocapnoised.service")
            with open(path, "w") as f:
                f.write(unit.replace("/usr/local/bin/mocapnoised", SERVER_BIN))
            p = subprocess.run(["systemd-analyze", "verify", path], capture_output=True,
                               text=True, timeout=60)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual(p.stderr.strip(), "", "no warnings")
            p = subprocess.run(["systemd-analyze", "security", "--offline=yes", path],
                               capture_output=True, text=True, timeout=60)
            m = re.search(r"Overall exposure level for \S+: ([0-9.]+)", p.stdout + p.stderr)
            self.assertIsNotNone(m, p.stdout + p.stderr)
            self.assertLess(float(m.group(1)), 2.0, "hardened (OK or better)")

    def test_kubernetes_manifests_parse(self):
        kinds = {}
        for path in glob.glob(os.path.join(DEPLOY, "k8s", "*.yaml")):
            for doc in yaml.safe_load_all(open(path)):
                self.assertIn("apiVersion", doc, path)
                self.assertIn("kind", doc, path)
                kinds[doc["kind"]] = doc
        for kind in ("Deployment", "Service", "PersistentVolumeClaim", "ConfigMap", "Secret",
                     "Kustomization"):
            self.assertIn(kind, kinds)
        k = kinds["Kustomization"]
        for res in k["resources"]:
            self.assertTrue(os.path.exists(os.path.join(DEPLOY, "k8s", res)), res)
        c = kinds["Deployment"]["spec"]["template"]["spec"]["containers"][0]
        self.assertEqual(c["livenessProbe"]["grpc"]["port"], 8081)
        self.assertEqual(c["readinessProbe"]["grpc"]["service"],
                         "mocapnoise.v1.NoiseAnalysisService")
        self.assertIn("requests", c["resources"])
        self.assertTrue(c["securityContext"]["readOnlyRootFilesystem"])
        cfg = json.loads(kinds["ConfigMap"]["data"]["mocapnoised.json"])
        self.assertEqual(cfg["health_listen"], "0.0.0.0:8081")
        self.check_config(kinds["ConfigMap"]["data"]["mocapnoised.json"])

    def check_config(self, text, *flags):
        """The server itself accepts the config (unknown keys or bad values would exit 2)."""
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "c.json")
            with open(path, "w") as f:
                f.write(text)
            p = subprocess.run([SERVER_BIN, "--print-config", "--config", path, "--data-dir",
                                d, *flags], capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 0, p.stderr)

    def test_compose_and_config_files(self):
        compose = yaml.safe_load(open(os.path.join(DEPLOY, "compose.yaml")))
        svc = compose["services"]["mocapnoised"]
        self.assertEqual(svc["build"]["dockerfile"], "deploy/Dockerfile")
        self.assertIn("mocapnoise-data:/var/lib/mocapnoised", svc["volumes"])
        self.assertTrue(all(p.startswith("127.0.0.1:") for p in svc["ports"]))
        self.assertNotIn("version", compose, "Compose Specification: no version key")
        # The unit passes the key and the tokens as flags (systemd credentials).
        self.check_config(open(os.path.join(DEPLOY, "mocapnoised.json")).read(),
                          "--tls-key", "k.pem", "--tokens", "t.json")

    def test_replica_variants(self):
        compose = yaml.safe_load(open(os.path.join(DEPLOY, "compose.postgres.yaml")))
        services = compose["services"]
        self.assertIn("db", services)
        for r in ("mocapnoised-a", "mocapnoised-b"):
            self.assertTrue(services[r]["environment"]["MOCAPNOISED_STORE"].startswith(
                "postgres://"))
            self.assertEqual(services[r]["depends_on"]["db"]["condition"], "service_healthy")
        conf = open(os.path.join(DEPLOY, "nginx", "mocapnoised.conf")).read()
        self.assertIn("grpc_pass grpcs://mocapnoised", conf)
        self.assertEqual(conf.count("server mocapnoised-"), 2)
        if shutil.which("nginx"):
            # The upstream names resolve only inside compose: check the syntax with them
            # replaced by loopback addresses.
            with tempfile.TemporaryDirectory() as d:
                for name in ("tls_cert", "tls_key", "ca_cert"):
                    open(os.path.join(d, name), "w").close()
                text = (conf.replace("mocapnoised-a:50051", "127.0.0.1:1")
                        .replace("mocapnoised-b:50051", "127.0.0.1:2")
                        .replace("/run/secrets/", d + "/")
                        .replace("listen 443", "listen 127.0.0.1:1443"))
                text = f"pid {d}/nginx.pid; error_log {d}/e.log;\n" + text.replace(
                    "http {", f"http {{ client_body_temp_path {d}/b; access_log off;", 1)
                path = os.path.join(d, "nginx.conf")
                with open(path, "w") as f:
                    f.write(text)
                p = subprocess.run(["nginx", "-t", "-c", path, "-p", d], capture_output=True,
                                   text=True, timeout=30)
                # Empty certificate files fail loading, after the syntax was accepted.
                self.assertNotIn("unknown directive", p.stderr)
                self.assertNotIn("invalid parameter", p.stderr)
        docs = {}
        for path in glob.glob(os.path.join(DEPLOY, "k8s", "replicas", "*.yaml")):
            for doc in yaml.safe_load_all(open(path)):
                docs[doc["kind"]] = doc
        self.assertEqual(docs["Deployment"]["spec"]["replicas"], 2)
        self.assertEqual(docs["PersistentVolumeClaim"]["spec"]["accessModes"], ["ReadWriteMany"])
        env = {e["name"]: e for e in
               docs["Deployment"]["spec"]["template"]["spec"]["containers"][0]["env"]}
        self.assertIn("MOCAPNOISED_STORE", env)
        self.assertIn("MOCAPNOISED_MAX_CONNECTION_AGE_S", env)
        for res in docs["Kustomization"]["resources"]:
            self.assertTrue(os.path.exists(os.path.join(DEPLOY, "k8s", "replicas", res)), res)

    def test_one_package_list(self):
        docker = open(os.path.join(DEPLOY, "Dockerfile")).read()
        self.assertIn("COPY deploy/packages-build.txt", docker)
        self.assertIn("COPY deploy/packages-runtime.txt", docker)
        self.assertEqual(len(re.findall(r"apt-get install", docker)), 2,
                         "the image installs exactly the two lists, nothing typed inline")
        self.assertRegex(docker, r"FROM debian:bookworm-slim AS build")
        self.assertIn("USER 10001", docker)
        self.assertIn("HEALTHCHECK", docker)
        setup = open(os.path.join(ROOT, "scripts/setup.sh")).read()
        self.assertIn("deploy/packages-build.txt", setup)
        ci = open(os.path.join(ROOT, ".ci/run")).read()
        self.assertIn("scripts/test.sh", ci)
        self.assertIn("scripts/build.sh", open(os.path.join(ROOT, "scripts/test.sh")).read())
        self.assertIn("scripts/setup.sh", open(os.path.join(ROOT, "scripts/build.sh")).read())
        build = packages("packages-build.txt")
        self.assertEqual(len(build), len(set(build)), "no duplicates")
        # Every library the binaries load comes from a package of the runtime list.
        runtime = set(packages("packages-runtime.txt"))
        paths = set()
        for binary in (SERVER_BIN, CLI_BIN):
            out = subprocess.run(["ldd", binary], capture_output=True, text=True).stdout
            for lib in re.findall(r"=> (\S+) \(", out):
                paths.update({lib, os.path.realpath(lib)})
        # One dpkg -S for all paths; those no package owns under that name print errors only.
        out = subprocess.run(["dpkg", "-S", *sorted(paths)], capture_output=True, text=True).stdout
        needed = {line.split(":")[0] for line in out.splitlines() if ": /" in line}
        self.assertTrue(needed, "ldd found the libraries")
        # apt installs dependencies: what the list names plus everything those depend on.
        closure, todo = set(), list(runtime)
        while todo:
            pkg = todo.pop()
            if pkg in closure:
                continue
            closure.add(pkg)
            deps = subprocess.run(["dpkg-query", "-W", "-f=${Depends},${Pre-Depends}", pkg],
                                  capture_output=True, text=True).stdout
            for alt in deps.split(","):
                name = alt.strip().split("|")[0].split()[0].split(":")[0] if alt.strip() else ""
                if name:
                    todo.append(name)
        # In every Debian image; and the sanitizer runtimes of a -DMOCAPNOISE_SANITIZE build.
        needed -= {"libc6", "libgcc-s1", "libasan8", "libubsan1"}
        self.assertEqual(sorted(needed - closure), [], "missing from packages-runtime.txt")


HOOKS = os.path.join(DEPLOY, "hooks")


class PostTrialHook(unittest.TestCase):
    """Issue 16 item 8 / acceptance 4: deploy/hooks/post-trial.sh against a real server on
    127.0.0.1. TRIAL.noise.json holds an analysis or its previous content: a server that is
    down and a job that fails leave the previous result, a job that succeeds replaces it."""

    PREVIOUS = '{"previous": "result"}\n'

    def setUp(self):
        sys.path.insert(0, os.path.join(ROOT, "tests", "service"))
        import harness  # noqa: E402 (needs MOCAPNOISE_PY_STUBS, set by ctest)
        self.harness = harness
        self.dir = tempfile.mkdtemp(prefix="mocapnoise-hook-")
        self.result = os.path.join(self.dir, "T01_static.noise.json")
        with open(self.result, "w") as f:
            f.write(self.PREVIOUS)

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def trial(self, content):
        with open(os.path.join(self.dir, "T01_static.c3d"), "wb") as f:
            f.write(content)

    def hook(self, server):
        env = dict(os.environ, MOCAPNOISE=CLI_BIN, MOCAPNOISE_SERVER=server)
        return subprocess.run(["sh", os.path.join(HOOKS, "post-trial.sh"), self.dir], env=env,
                              capture_output=True, text=True, timeout=300)

    def assert_previous_kept(self):
        self.assertEqual(open(self.result).read(), self.PREVIOUS)
        self.assertEqual([n for n in os.listdir(self.dir) if ".tmp" in n], [], "no temp left")

    def test_server_down_keeps_the_previous_result(self):
        self.trial(open(self.harness.FIXTURE, "rb").read())
        p = self.hook(f"127.0.0.1:{self.harness.free_port()}")
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertIn("left as it was", p.stderr)
        self.assert_previous_kept()

    def test_failed_job_keeps_the_previous_result(self):
        self.trial(b"not a C3D file\n" * 100)  # uploaded, then rejected by the reader
        with self.harness.Server() as server:
            p = self.hook(server.addr)
        self.assertEqual(p.returncode, 2, p.stderr)  # a job failed on its input (INVALID_ARGUMENT)
        self.assertIn("FAILED", p.stderr)  # the job and its error are shown, not filed
        self.assert_previous_kept()

    def test_succeeded_job_replaces_it_with_the_analysis(self):
        self.trial(open(self.harness.FIXTURE, "rb").read())
        with self.harness.Server() as server:
            p = self.hook(server.addr)
        self.assertEqual(p.returncode, 0, p.stderr)
        doc = json.load(open(self.result))
        self.assertEqual(doc["schema"], "mocapnoise.analysis/1")
        self.assertEqual(doc["input"]["path"], "T01_static.c3d")
        self.assertEqual([n for n in os.listdir(self.dir) if ".tmp" in n], [])

    def test_shell_hooks_are_clean(self):
        if not shutil.which("shellcheck"):
            self.skipTest("shellcheck is not installed")
        p = subprocess.run(["shellcheck", os.path.join(HOOKS, "post-trial.sh"),
                            os.path.join(ROOT, "scripts", "demo.sh")], capture_output=True,
                           text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stdout)

    def test_powershell_hook_parses(self):
        path = os.path.join(HOOKS, "post-trial.ps1")
        pwsh = shutil.which("pwsh") or shutil.which("powershell")
        if pwsh:
            check = ("$e = $null; [System.Management.Automation.Language.Parser]::ParseFile("
                     f"'{path}', [ref]$null, [ref]$e) > $null; exit $e.Count")
            p = subprocess.run([pwsh, "-NoProfile", "-Command", check], capture_output=True,
                               text=True, timeout=60)
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            return
        # No PowerShell on this machine: the structure a parser would reject first, checked
        # by hand — brackets balance outside strings and comments, the parameters are declared,
        # every exit path gives a status, and the result is renamed only after a success.
        text = open(path, encoding="utf-8").read()
        self.assertTrue(text.isascii(), "Windows PowerShell 5 reads BOM-less files as ANSI")
        stack, pairs, quote = [], {")": "(", "]": "[", "}": "{"}, None
        for n, line in enumerate(text.splitlines(), 1):
            i = 0
            while i < len(line):
                ch = line[i]
                if quote:
                    if ch == "`" and quote == '"':
                        i += 1
                    elif ch == quote:
                        quote = None
                elif ch == "#":
                    break
                elif ch in "'\"":
                    quote = ch
                elif ch in "([{":
                    stack.append((ch, n))
                elif ch in ")]}":
                    self.assertTrue(stack and stack.pop()[0] == pairs[ch], f"line {n}: {ch}")
                i += 1
            self.assertIsNone(quote, f"line {n}: unterminated string")
        self.assertEqual(stack, [], "unclosed brackets")
        self.assertRegex(text, r"(?m)^param\(")
        self.assertIn("[Parameter(Mandatory = $true)][string]$ExportDir", text)
        self.assertLess(text.index("$analysed = $status -eq 0"), text.index("Move-Item"))


if __name__ == "__main__":
    unittest.main(verbosity=2)
