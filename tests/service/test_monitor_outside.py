"""Issue 13: the outside tester's findings of the last round on room checks, on the real server
(docs/method.md §13, README "Watching a room over time"). Recordings from `mocapnoise simulate`
(one marker at 100 Hz, white level h_0 with a between-session spread), real binaries on
loopback.

1. The EWMA chart runs in job-id order: with two workers a short recording submitted after a
   long one is checked first, and the later-stored check of the earlier job is charted at its
   place (its EWMA starts from the baseline), the next job's EWMA as if checked in order.
2. Replicas on one PostgreSQL: each replica's /metrics shows the room checks of the store, also
   those another replica ran.
3. `watch-dir --once` with a server that is down exits 4 after one pass.
4. `watch-dir --once --wait` exits as `submit --wait` does: 2 for a job FAILED on its input, 9
   (first) when some check alerted.
6. `baseline create --last` leaves out a job recorded at another rate in those words.
7. A series file with `--unit mm` against members without a unit: the reason says so plainly.
"""

import math
import random
import sys

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

sys.path.insert(0, os.path.join(harness.ROOT, "tests", "support"))
import pg_cluster  # noqa: E402

H0 = 4e-6  # mm^2 s
SPREAD_LN_H0 = 0.06


def simulate(path, h0, seed, duration_s=60, rate_hz=100):
    rc, _, err = harness.cli("simulate", "--h0", repr(h0), "--duration", str(duration_s),
                             "--rate", str(rate_hz), "--markers", "1", "--seed", str(seed),
                             "-o", path)
    assert rc == 0, err
    return path


class MonitorOutsideTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.server = start_server("--tokens", cls.tokens, workers=2)
        cls.rng = random.Random(1515)
        # One set of member recordings, a baseline of it in room a and in room b.
        cls.refs = [cls.recording(f"ref{k}", 900 + k) for k in range(6)]
        for token in ("tok-a", "tok-b"):
            for p in cls.refs:
                cls.submit(token, p, "--label", "ref=o")
            rc, out, err = cls.cli(token, "baseline", "create", "o", "--label", "ref=o")
            assert rc == 0, err

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    @classmethod
    def cli(cls, token, *args, **kw):
        return cls.server.cli(*args, env={"MOCAPNOISE_TOKEN": token}, **kw)

    @classmethod
    def recording(cls, name, seed, h0=None, **kw):
        h0 = h0 if h0 is not None else H0 * math.exp(cls.rng.gauss(0, SPREAD_LN_H0))
        return simulate(os.path.join(cls.tmp.name, name + ".c3d"), h0, seed, **kw)

    @classmethod
    def submit(cls, token, path, *args, wait=True):
        rc, out, err = cls.cli(token, "submit", path, *args, "--json")
        assert rc == 0, err
        name = json.loads(out)["name"]
        return cls.server.client(token=token).wait(name) if wait else name

    def values(self, job):
        return {v.key: v for v in job.check.values}

    def test_1_the_chart_runs_in_job_id_order(self):
        # A long recording (a slow fit) submitted first, a short one while it runs: the short
        # one is checked first. Room b gets the same recordings one after the other.
        long = self.recording("long", 950, duration_s=3600)
        short = self.recording("short", 951)
        third = self.recording("third", 952)
        in_order = {}
        for name, path in (("long", long), ("short", short), ("third", third)):
            in_order[name] = self.submit("tok-b", path, "--fit", "auto")
        c = self.server.client(token="tok-a")
        first = self.submit("tok-a", long, "--fit", "auto", wait=False)
        self.assertTrue(harness.eventually(lambda: c.get(first).state == pb.JOB_STATE_RUNNING, 60))
        second = self.submit("tok-a", short, "--fit", "auto", wait=False)
        a_short = c.wait(second)
        a_long = c.wait(first)
        self.assertLess(a_short.check.check_time.ToNanoseconds(),
                        a_long.check.check_time.ToNanoseconds(),
                        "the race did not happen: the long job finished first")
        a_third = self.submit("tok-a", third, "--fit", "auto")
        for job in (a_short, a_long, a_third):
            self.assertIn(job.check.verdict, ("ok", "warn"), job.check)
        # The long job is the first session after the baseline: its chart starts there, not
        # from the short job checked before it.
        for key, v in self.values(a_long).items():
            self.assertAlmostEqual(v.ewma_t, v.t, places=9, msg=key)
            self.assertAlmostEqual(v.ewma_t, self.values(in_order["long"])[key].ewma_t,
                                   places=9, msg=key)
        # The third job's EWMA is that of the sessions in id order, as in room b.
        for key, v in self.values(a_third).items():
            self.assertAlmostEqual(v.ewma_t, self.values(in_order["third"])[key].ewma_t,
                                   places=9, msg=key)

    def test_3_watch_dir_once_with_the_server_down_exits_4(self):
        d = os.path.join(self.tmp.name, "down")
        os.makedirs(d)
        os.replace(self.recording("down", 960, duration_s=10), os.path.join(d, "a.c3d"))
        rc, out, err = harness.cli("watch-dir", d, "--once", "--settle", "0.1", "--interval",
                                   "0.1", "--server", f"127.0.0.1:{harness.free_port()}",
                                   timeout=60)
        self.assertEqual(rc, 4, err)
        self.assertIn("--once: not submitted", err)
        self.assertEqual(err.count("a.c3d"), 1, err)
        rc, out, _ = harness.cli("watch-dir", "--help")
        self.assertIn("3 the job failed or was cancelled", " ".join(out.split()))
        self.assertIn("4 server unreachable", " ".join(out.split()))

    def test_4_watch_dir_wait_exits_as_submit_wait(self):
        d = os.path.join(self.tmp.name, "failed")
        os.makedirs(d)
        os.replace(self.recording("failed", 961, duration_s=10), os.path.join(d, "a.c3d"))
        # The unknown marker X: the job FAILs with INVALID_ARGUMENT, as submit --wait exits 2.
        args = ("--once", "--wait", "--settle", "0.1", "--interval", "0.1", "--body", "W=M1,M2,X")
        rc, out, err = self.cli("tok-c", "watch-dir", d, *args)
        self.assertEqual(rc, 2, (out, err))
        self.assertIn("FAILED", out + err)
        # With an alerted file in the pass the alert decides: 9, also over a job that FAILED
        # on its input (a C3D cut inside its parameter section).
        d = os.path.join(self.tmp.name, "failed-and-alert")
        os.makedirs(d)
        bad = self.recording("bad", 962, h0=6 * H0)
        os.replace(bad, os.path.join(d, "a.c3d"))
        with open(os.path.join(d, "a.c3d"), "rb") as f, open(os.path.join(d, "b.c3d"), "wb") as g:
            g.write(f.read()[:700])
        rc, out, err = self.cli("tok-a", "watch-dir", d, "--once", "--wait", "--settle", "0.1",
                                "--interval", "0.1")
        self.assertEqual(rc, 9, (out, err))
        self.assertIn("FAILED", out + err)

    def test_6_a_job_recorded_at_another_rate_is_left_out_in_those_words(self):
        for k in range(6):
            self.submit("tok-c", self.recording(f"r{k}", 970 + k), "--label", "rate=1")
        odd = self.submit("tok-c", self.recording("r120", 979, rate_hz=120), "--label", "rate=1")
        rc, out, err = self.cli("tok-c", "baseline", "create", "rate", "--last", "6", "--json")
        self.assertEqual(rc, 0, err)
        left = json.loads(out)["left_out"]
        self.assertIn(f"{odd.name} (recorded at 120 Hz; the members are 100 Hz (a check compares "
                      "sessions of one rate))", left)
        self.assertFalse([w for w in left if "--rate" in w], left)

    def test_7_a_unit_against_members_without_one_is_said_plainly(self):
        rng = random.Random(7)
        paths = []
        for k in range(7):
            p = os.path.join(self.tmp.name, f"s{k}.txt")
            with open(p, "w") as f:
                f.write("".join(f"{rng.gauss(0, 0.02):.6f}\n" for _ in range(6000)))
            paths.append(p)
        for p in paths[:6]:
            self.submit("tok-b", p, "--format", "series", "--rate", "100", "--label", "series=1")
        rc, _, err = self.cli("tok-b", "baseline", "create", "series", "--label", "series=1")
        self.assertEqual(rc, 0, err)
        job = self.submit("tok-b", paths[6], "--format", "series", "--rate", "100", "--unit", "mm")
        self.assertEqual(job.check.verdict, "not_checked", job.check)
        self.assertIn("the members name no unit", job.check.reason)
        self.assertIn("this job is in mm", job.check.reason)
        self.assertNotIn("(from the file)", job.check.reason)
        rc, _, err = self.cli("tok-b", "baseline", "delete", "series")
        self.assertEqual(rc, 0, err)


@unittest.skipUnless(pg_cluster.available(), "PostgreSQL 15 is not installed")
class ReplicaGaugesTest(unittest.TestCase):
    def test_2_each_replica_shows_the_stores_room_checks(self):
        pg = pg_cluster.PgCluster().start()
        data = tempfile.mkdtemp(prefix="mocapnoise-shared-")
        tmp = tempfile.TemporaryDirectory()
        tokens = os.path.join(tmp.name, "tokens.json")
        write_tokens(tokens)
        servers = []
        try:
            for _ in range(2):
                admin = harness.free_port()
                s = harness.Server("--store", pg.dsn, "--tokens", tokens, "--admin-listen",
                                   f"127.0.0.1:{admin}", data_dir=data, workers=1)
                s.log_path = os.path.join(data, f"server-{s.port}.log")
                s.admin_port = admin
                servers.append(s.start())
            one, two = servers
            env = {"MOCAPNOISE_TOKEN": "tok-a"}
            rng = random.Random(22)
            for k in range(5):
                p = simulate(os.path.join(tmp.name, f"m{k}.c3d"),
                             H0 * math.exp(rng.gauss(0, SPREAD_LN_H0)), 990 + k, duration_s=20)
                rc, out, err = one.cli("submit", p, "--label", "ref=r", "--wait", "--json",
                                       env=env)
                self.assertEqual(rc, 0, err)
            rc, _, err = one.cli("baseline", "create", "r", "--label", "ref=r", env=env)
            self.assertEqual(rc, 0, err)
            bad = simulate(os.path.join(tmp.name, "bad.c3d"), 8 * H0, 999, duration_s=20)
            rc, out, err = one.cli("submit", bad, "--wait", env=env)
            self.assertEqual(rc, 9, (out, err))

            def room_a(server):
                return sorted(line for line in scrape(server.admin_port).splitlines()
                              if line.startswith("mocapnoise_room_") and 'room="room-a"' in line
                              and not line.startswith("mocapnoise_room_checks_total"))

            # Whichever replica ran the job, both show its check (and its alert).
            self.assertIn('mocapnoise_room_check_verdict{room="room-a"} 2', room_a(one))
            self.assertEqual(room_a(one), room_a(two))
            self.assertTrue([g for g in room_a(two) if g.startswith("mocapnoise_room_last_alert_t")])
            # A baseline deleted through one replica leaves the other's /metrics too.
            rc, _, err = two.cli("baseline", "delete", "r", env=env)
            self.assertEqual(rc, 0, err)
            self.assertEqual(room_a(one), [])
            self.assertEqual(room_a(two), [])
        finally:
            for s in servers:
                try:
                    s.stop()
                except Exception:
                    pass
            pg.stop()
            shutil.rmtree(data, ignore_errors=True)
            tmp.cleanup()


if __name__ == "__main__":
    unittest.main()
