"""One command's wall and CPU time and peak RSS, for the benchmark scripts (GNU time)."""

import subprocess
import time


def timed(cmd):
    """Wall seconds, CPU seconds (user + sys) and peak RSS (MiB) of one command, via GNU time."""
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-f", "%U %S %M"] + cmd, check=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t0
    user, sys_s, kib = out.stderr.strip().splitlines()[-1].split()
    return dt, float(user) + float(sys_s), int(kib) / 1024.0
