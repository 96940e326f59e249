"""Issue 4 acceptance 5: 16 clients upload a 20 MB recording each while the workers fit; every
upload becomes a job that succeeds and GetJob answers throughout without an error. Its latency
is measured by bench/service_latency.py (figures, not a timed assertion in a test)."""

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import harness
from harness import grpc, pb

CLIENTS = 16
POLLER = """
import json, select, sys, time
import mocapnoise_client
c = mocapnoise_client.Client(sys.argv[1])
calls, errors = 0, []
while not select.select([sys.stdin], [], [], 0)[0]:
    try:
        c.get(sys.argv[2])
    except Exception as e:
        errors.append(repr(e)[:200])
    calls += 1
    time.sleep(0.005)
print(json.dumps({"calls": calls, "errors": errors}))
"""


class LoadTest(unittest.TestCase):
    def test_sixteen_concurrent_uploads_while_fitting(self):
        with tempfile.TemporaryDirectory() as d:
            rec = os.path.join(d, "load.c3d")
            # 2 markers x 16 bytes x 655 360 frames + header = about 21 MB of float C3D.
            rc, out, err = harness.cli("simulate", "--h0", "4e-4", "--gm", "0.01,5", "--duration",
                                       "5461.34", "--rate", "120", "--markers", "2", "--seed",
                                       "9", "-o", rec)
            self.assertEqual(rc, 0, err)
            size_mb = os.path.getsize(rec) / 1e6
            self.assertGreater(size_mb, 20)
            with harness.Server(workers=2) as server:
                errors, names = [], []
                # Keep both workers fitting during the uploads.
                c0 = server.client()
                busy = [c0.upload(rec, spec={"fit": "auto", "bootstrap": 100},
                                  request_id=f"busy-{i}").name for i in range(2)]

                def uploader(i):
                    c = server.client()
                    for attempt in range(20):
                        try:
                            names.append(c.upload(rec, spec={"fit": "auto", "bootstrap": 50},
                                                  request_id=f"load-{i}").name)
                            return
                        except grpc.RpcError as e:
                            if e.code() != grpc.StatusCode.RESOURCE_EXHAUSTED:
                                errors.append((i, e.code(), e.details()))
                                return
                            time.sleep(0.5)  # documented back-off

                # The poller is its own process, so the latencies are the server's and not
                # this process's lock contention among 16 upload threads.
                poller = subprocess.Popen(
                    [sys.executable, "-c", POLLER, server.addr, busy[0]],
                    stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True,
                    env=dict(os.environ, PYTHONPATH=os.path.join(harness.ROOT, "client/python")))
                time.sleep(0.5)
                t0 = time.perf_counter()
                threads = [threading.Thread(target=uploader, args=(i,)) for i in range(CLIENTS)]
                for t in threads:
                    t.start()
                for t in threads:
                    t.join(600)
                upload_s = time.perf_counter() - t0
                jobs = [c0.wait(n, timeout_s=600) for n in names + busy]
                polled = json.loads(poller.communicate("stop\n", timeout=60)[0])
                self.assertEqual(errors, [])
                self.assertEqual(len(names), CLIENTS)
                self.assertTrue(all(j.state == pb.JOB_STATE_SUCCEEDED for j in jobs),
                                [j.error.message for j in jobs if j.error.message])
                self.assertEqual(polled["errors"], [])
                # A call every 5 ms plus its latency: the poller kept getting answers throughout.
                self.assertGreater(polled["calls"], upload_s / 0.05)
                print(f"\n{CLIENTS} clients x {size_mb:.1f} MB uploaded in {upload_s:.1f} s "
                      f"({CLIENTS * size_mb / upload_s:.0f} MB/s aggregate) while 2 workers fit; "
                      f"{polled['calls']} GetJob calls answered meanwhile")

if __name__ == "__main__":
    unittest.main(verbosity=2)
