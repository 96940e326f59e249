"""A throw-away PostgreSQL 15 cluster on 127.0.0.1 for tests (Debian's postgresql-15).

As a module: `with PgCluster() as pg: pg.dsn`. As a program:
  pg_cluster.py -- CMD ARGS...   starts a cluster, runs CMD with MOCAPNOISE_TEST_PG_DSN set, stops it.
initdb refuses to run as root, so under root the cluster belongs to the postgres user.
"""

import os
import shutil
import socket
import subprocess
import sys
import tempfile

BIN = "/usr/lib/postgresql/15/bin"


def available():
    return os.path.exists(os.path.join(BIN, "initdb"))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PgCluster:
    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="mocapnoise-pg-")
        self.port = _free_port()
        self.dsn = f"postgres://noise@127.0.0.1:{self.port}/postgres"
        self.as_root = os.geteuid() == 0

    def _run(self, *cmd):
        if self.as_root:
            cmd = ("runuser", "-u", "postgres", "--") + cmd
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)

    def start(self):
        if self.as_root:
            shutil.chown(self.dir, "postgres")
        data = os.path.join(self.dir, "data")
        self._run(f"{BIN}/initdb", "-D", data, "-A", "trust", "-U", "noise")
        self._run(f"{BIN}/pg_ctl", "-D", data, "-l", os.path.join(self.dir, "log"), "-w", "-o",
                  f"-c listen_addresses=127.0.0.1 -p {self.port} -k {self.dir} -c fsync=off "
                  f"-c max_connections=200", "start")
        return self

    def stop(self):
        try:
            self._run(f"{BIN}/pg_ctl", "-D", os.path.join(self.dir, "data"), "-m", "fast", "-w",
                      "stop")
        finally:
            shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


if __name__ == "__main__":
    if "--" not in sys.argv:
        sys.exit("usage: pg_cluster.py -- CMD ARGS...")
    cmd = sys.argv[sys.argv.index("--") + 1:]
    if not available():
        print("pg_cluster: PostgreSQL 15 is not installed; running without it", file=sys.stderr)
        sys.exit(subprocess.run(cmd).returncode)
    with PgCluster() as pg:
        sys.exit(subprocess.run(cmd, env=dict(os.environ, MOCAPNOISE_TEST_PG_DSN=pg.dsn)).returncode)
