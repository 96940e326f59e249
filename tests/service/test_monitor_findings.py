"""Issue 13: an outside tester's findings on room checks, on the real server (docs/method.md §13,
README "Watching a room over time"). Recordings from `mocapnoise simulate` (two markers, white
level h_0 with a between-session spread), real binaries on loopback.

A. A recording analysed again (same upload bytes, other --seed) is one session: its check is a
   repeat of the first job (the EWMA does not advance), and a baseline keeps one job per
   recording (the newest), listing the others as left out.
B. A truncated recording (a 12 s prefix of a 60 s session) is left out of a baseline for its
   length, and of --last for its reader warning; values some members lack are named.
C. A job of fewer channels (--channels M1) is compared with the members' values over M1.
D. Keys and /metrics labels name the estimator (mdev@1s, estimator="mdev").
E. An admin names --room for every baseline command; an unknown room is NOT_FOUND.
G. --last N leaves out a job whose own check was warn (a --label selection keeps it), and a
   job with fewer channels than most members is left out instead of narrowing every value.
F. Deleting a baseline takes its checks' gauges off /metrics at once, as a restart does.
"""

import math
import random
import re

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

H0 = 4e-6  # mm^2 s
SPREAD_LN_H0 = 0.06
LAMBDA = 0.2  # CheckOptions::lambda


def simulate(path, h0, seed, duration_s=60, markers=2):
    rc, _, err = harness.cli("simulate", "--h0", repr(h0), "--duration", str(duration_s),
                             "--markers", str(markers), "--seed", str(seed), "-o", path)
    assert rc == 0, err


def ewma_t(ts, members):
    """The EWMA statistic of docs/method.md §13 over the sessions' t (oldest first), computed
    here from the formula: r = t sqrt(1 + 1/n), e_j = lambda r_j + (1 - lambda) e_{j-1},
    V_j = lambda/(2 - lambda) (1 - (1 - lambda)^{2j}) + (1 - (1 - lambda)^j)^2 / n."""
    e = 0.0
    for t in ts:
        e = LAMBDA * t * math.sqrt(1 + 1 / members) + (1 - LAMBDA) * e
    j = len(ts)
    d = (1 - LAMBDA) ** j
    return e / math.sqrt(LAMBDA / (2 - LAMBDA) * (1 - d * d) + (1 - d) ** 2 / members)


class MonitorFindingsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.admin_port = harness.free_port()
        cls.server = start_server("--tokens", cls.tokens, "--admin-listen",
                                  f"127.0.0.1:{cls.admin_port}", workers=2)
        cls.rng = random.Random(1313)

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    def cli(self, token, *args):
        return self.server.cli(*args, env={"MOCAPNOISE_TOKEN": token})

    def recording(self, name, seed, **kw):
        path = os.path.join(self.tmp.name, name + ".c3d")
        simulate(path, H0 * math.exp(self.rng.gauss(0, SPREAD_LN_H0)), seed, **kw)
        return path

    def submit(self, token, path, *args):
        """Submits and waits; the job as `list --json` shows it."""
        rc, out, err = self.cli(token, "submit", path, *args, "--json")
        self.assertEqual(rc, 0, err)
        name = json.loads(out)["name"]
        job = self.server.client(token=token).wait(name)
        self.assertEqual(job.state, pb.JOB_STATE_SUCCEEDED, job)
        rc, listed, err = self.cli(token, "list", "--json", "--limit", "1000")
        self.assertEqual(rc, 0, err)
        return next(j for j in json.loads(listed) if j["name"] == name)

    def create(self, token, name, *args):
        rc, out, err = self.cli(token, "baseline", "create", name, *args, "--json")
        self.assertEqual(rc, 0, err)
        return json.loads(out)

    def test_a_one_recording_is_one_session(self):
        refs = [self.recording(f"a-ref{k}", 100 + k) for k in range(6)]
        first = [self.submit("tok-a", p, "--label", "ref=a") for p in refs]
        # refs[0] twice more, with other seeds (the bootstrap's: the curves are the same).
        again = [self.submit("tok-a", refs[0], "--label", "ref=a", "--seed", str(s))
                 for s in (11, 12)]
        self.assertTrue(first[0]["recording_sha256"])
        self.assertEqual(again[1]["recording_sha256"], first[0]["recording_sha256"])
        b = self.create("tok-a", "ref", "--label", "ref=a")
        self.assertEqual(b["jobs"], [j["name"] for j in first[1:]] + [again[1]["name"]],
                         "one job per recording, the newest of refs[0], oldest first")
        for j in (first[0], again[0]):
            self.assertTrue([x for x in b["left_out"] if x.startswith(
                f"{j['name']} (the same recording as {again[1]['name']}, whose analysis is kept")],
                b["left_out"])
        self.assertEqual(len(b["left_out"]), 2, b["left_out"])
        rc, out, err = self.cli("tok-a", "baseline", "show", "ref")
        self.assertIn(f"left out: {first[0]['name']} (the same recording as", out)

        # A new recording, then the same bytes five times: repeats that move no EWMA.
        new = self.recording("a-new1", 201)
        j1 = self.submit("tok-a", new)
        self.assertIsNone(j1["check"]["repeat_of"], j1["check"])
        self.assertEqual(j1["check"]["verdict"], "ok", j1["check"])
        for seed in range(11, 16):
            rep = self.submit("tok-a", new, "--seed", str(seed))
            c = rep["check"]
            self.assertEqual(c["repeat_of"], j1["name"], c)
            self.assertTrue(c["reason"].startswith(f"a repeat of {j1['name']} (the same "
                                                   "recording): no new session"), c["reason"])
            for v, v1 in zip(c["values"], j1["check"]["values"]):
                self.assertEqual(v["key"], v1["key"])
                self.assertAlmostEqual(v["t"], v1["t"], places=9)
                self.assertAlmostEqual(v["ewma_t"], v1["ewma_t"], places=9)  # as it stood
        # A member analysed again is a repeat of the member.
        self.assertEqual(self.submit("tok-a", refs[2])["check"]["repeat_of"], first[2]["name"])
        # The next new recording's EWMA runs over the two new sessions only.
        j2 = self.submit("tok-a", self.recording("a-new2", 202))
        self.assertIsNone(j2["check"]["repeat_of"])
        n = len(b["jobs"])
        for v2 in j2["check"]["values"]:
            v1 = next(v for v in j1["check"]["values"] if v["key"] == v2["key"])
            self.assertAlmostEqual(v2["ewma_t"], ewma_t([v1["t"], v2["t"]], n), places=6,
                                   msg=v2["key"])
        # --last N counts recordings: six analyses of one file are one session, not a baseline.
        one = self.recording("a-dup", 203)
        for s in range(6):
            self.submit("tok-a", one, "--label", "dup=1", "--seed", str(20 + s))
        rc, _, err = self.cli("tok-a", "baseline", "create", "dup", "--label", "dup=1", "--last",
                              "6")
        self.assertEqual(rc, 2, err)
        self.assertIn("found 1", err)
        self.assertIn("the same recording as", err)

    def test_b_a_truncated_recording_is_left_out(self):
        good = [self.recording(f"b-ref{k}", 300 + k) for k in range(6)]
        path = self.recording("b-full", 310)
        with open(path, "rb") as f:
            data = f.read()
        cut = os.path.join(self.tmp.name, "b-cut.c3d")
        with open(cut, "wb") as f:  # about the first 12 s of 60 s: the header declares all
            f.write(data[:len(data) // 5])
        jobs = [self.submit("tok-b", p, "--label", "set=b") for p in good]
        truncated = self.submit("tok-b", cut, "--label", "set=b")
        rc, res, err = self.cli("tok-b", "result", truncated["name"], "--json")
        self.assertTrue(any("complete frames but declares" in w
                            for w in json.loads(res)["warnings"]), res)
        b = self.create("tok-b", "len", "--label", "set=b")
        self.assertEqual(b["jobs"], [j["name"] for j in jobs])
        self.assertEqual(len(b["left_out"]), 1, b["left_out"])
        self.assertRegex(b["left_out"][0], re.escape(truncated["name"]) +
                         r" \(1[0-3] s long, the members' median is 60 s")
        rc, _, err = self.cli("tok-b", "baseline", "delete", "len")
        self.assertEqual(rc, 0, err)
        # --last passes over it for its reader warning (and takes the six good ones).
        b = self.create("tok-b", "last", "--last", "6")
        self.assertEqual(b["jobs"], [j["name"] for j in jobs])
        self.assertTrue(any(x.startswith(truncated["name"] + " (the recording is truncated: "
                                         "file holds") for x in b["left_out"]), b["left_out"])
        rc, _, err = self.cli("tok-b", "baseline", "delete", "last")
        self.assertEqual(rc, 0, err)
        # Two members of 32 s reach no 10 s: the 10 s values are named, not dropped in silence.
        short = [self.submit("tok-b", self.recording(f"b-short{k}", 320 + k, duration_s=32),
                             "--label", "set=b") for k in range(2)]
        b = self.create("tok-b", "short", "--label", "set=b")
        self.assertEqual(len(b["jobs"]), 8)
        self.assertIn("x oadev@10s: 6 of 8 members reach 10 s (not in the baseline)", b["notes"])
        self.assertNotIn("x oadev@10s", [v["key"] for v in b["values"]])
        rc, out, err = self.cli("tok-b", "baseline", "create", "short2", "--label", "set=b")
        self.assertIn("note: x oadev@10s: 6 of 8 members reach 10 s", out)
        del short

    def test_c_fewer_channels_are_compared_over_the_same_channels(self):
        refs = [self.recording(f"c-ref{k}", 400 + k) for k in range(6)]
        for p in refs:
            self.submit("tok-c", p, "--label", "ref=c")
        b = self.create("tok-c", "two", "--label", "ref=c")
        self.assertEqual(len(b["jobs"]), 6)
        j = self.submit("tok-c", self.recording("c-one", 410), "--channels", "M1")
        c = j["check"]
        self.assertIn(c["verdict"], ("ok", "warn"), c)
        self.assertIn("x: compared over M1.x with the members' values over the same channels "
                      "(they have M1.x, M2.x)", c["notes"])
        # The value shown is the job's own M1 value; the ratio is against the members' M1.
        rc, res, err = self.cli("tok-c", "result", j["name"], "--json")
        channels = {ch["name"]: ch for ch in json.loads(res)["channels"]}
        self.assertNotIn("M2.x", channels)
        tau0 = next(v for v in c["values"] if v["key"] == "x oadev@tau0")
        self.assertAlmostEqual(tau0["value_mm"], channels["M1.x"]["curves"]["oadev"][0]["dev"],
                               delta=1e-12)
        self.assertLess(abs(math.log(tau0["ratio"])), 0.3)
        rc, out, err = self.cli("tok-c", "result", j["name"])
        self.assertIn("note: x: compared over M1.x", out)

    def test_d_keys_and_labels_name_the_estimator(self):
        refs = [self.recording(f"d-ref{k}", 500 + k, markers=1) for k in range(5)]
        for p in refs:
            self.submit("tok-b", p, "--label", "ref=d", "--estimator", "oadev,mdev")
        b = self.create("tok-b", "md", "--label", "ref=d", "--estimator", "mdev")
        keys = [v["key"] for v in b["values"]]
        self.assertIn("x mdev@1s", keys)
        self.assertFalse([k for k in keys if "adev" in k], keys)
        j = self.submit("tok-b", self.recording("d-new", 510, markers=1), "--estimator",
                        "oadev,mdev")
        self.assertIn("y mdev@tau0", [v["key"] for v in j["check"]["values"]])
        text = scrape(self.admin_port)
        self.assertIn('estimator="mdev"', text)
        self.assertRegex(text, r'mocapnoise_room_check_t\{estimator="mdev",kind="x",'
                               r'room="room-b",tau="1s"\} ')
        self.assertNotIn('estimator="adev"', text)
        rc, _, err = self.cli("tok-b", "baseline", "delete", "md")
        self.assertEqual(rc, 0, err)
        b = self.create("tok-b", "oa", "--label", "ref=d")
        self.assertIn("x oadev@1s", [v["key"] for v in b["values"]])
        rc, _, err = self.cli("tok-b", "baseline", "delete", "oa")
        self.assertEqual(rc, 0, err)

    def test_e_an_admin_names_the_room(self):
        for args in (("list",), ("show", "x"), ("delete", "x"), ("create", "x", "--last", "5")):
            rc, out, err = self.cli("tok-admin", "baseline", *args)
            self.assertEqual(rc, 2, (args, out, err))
            self.assertIn("an admin token acts on one room's baselines: name it (--room ROOM)",
                          err, args)
        for args in (("list",), ("show", "x"), ("delete", "x"), ("create", "x", "--last", "5")):
            rc, out, err = self.cli("tok-admin", "baseline", *args, "--room", "nosuchroom")
            self.assertEqual(rc, 2, (args, out, err))
            self.assertIn("room 'nosuchroom' is unknown", err, args)
        # A room a token names is known, with or without baselines.
        rc, out, err = self.cli("tok-admin", "baseline", "list", "--room", "room-c", "--json")
        self.assertEqual(rc, 0, err)

    def test_f_a_deleted_baselines_gauges_leave_metrics_live_as_at_restart(self):
        # Issue 13 (third tester, 3): the deleted baseline's checks left /metrics only at the
        # next start. Room c: an alert against f1, then a good job against the newer f2.
        def room_c_gauges():
            return sorted(line for line in scrape(self.admin_port).splitlines()
                          if line.startswith("mocapnoise_room_") and 'room="room-c"' in line
                          and not line.startswith("mocapnoise_room_checks_total"))

        for k in range(6):
            self.submit("tok-c", self.recording(f"f-ref{k}", 600 + k, markers=1), "--label",
                        "ref=f")
        self.create("tok-c", "f1", "--label", "ref=f")
        bad = os.path.join(self.tmp.name, "f-bad.c3d")
        simulate(bad, 4 * H0, 610, markers=1)
        self.assertEqual(self.submit("tok-c", bad)["check"]["verdict"], "alert")
        self.assertTrue([g for g in room_c_gauges()
                         if g.startswith("mocapnoise_room_last_alert_t{")])
        self.create("tok-c", "f2", "--label", "ref=f")
        good = self.submit("tok-c", self.recording("f-good", 611, markers=1))
        self.assertEqual(good["check"]["baseline"], "f2")
        rc, _, err = self.cli("tok-c", "baseline", "delete", "f1")
        self.assertEqual(rc, 0, err)
        live = room_c_gauges()
        self.assertFalse([g for g in live if "last_alert" in g], live)
        self.assertIn('mocapnoise_room_check_verdict{room="room-c"} 0', live)
        self.server.kill()
        self.server.start()
        self.assertEqual(room_c_gauges(), live)
        rc, _, err = self.cli("tok-c", "baseline", "delete", "f2")
        self.assertEqual(rc, 0, err)
        live = room_c_gauges()  # test_c's baseline "two" may still be there
        self.assertFalse([g for g in live if "last_alert" in g], live)
        self.server.kill()
        self.server.start()
        self.assertEqual(room_c_gauges(), live)

    def test_g_warned_and_fewer_channel_jobs_are_left_out(self):
        # Issue 13 (third tester, 5): --last N took a job whose own check was warn, and one job
        # analysed with --channels M1 narrowed every value of the baseline to M1.
        for k in range(6):
            self.submit("tok-c", self.recording(f"g-ref{k}", 620 + k), "--label", "ref=g")
        self.create("tok-c", "g1", "--label", "ref=g")
        quiet = os.path.join(self.tmp.name, "g-quiet.c3d")
        simulate(quiet, H0 / 4, 630)  # clearly less noise: warn, never alert
        low = self.submit("tok-c", quiet, "--label", "ref=g")
        self.assertEqual(low["check"]["verdict"], "warn", low["check"])
        m1 = self.submit("tok-c", self.recording("g-m1", 631), "--label", "ref=g",
                         "--channels", "M1")
        lacks = (f"{m1['name']} (3 channels where most members have 7: it lacks M2.x, M2.y, "
                 "M2.z, dist(M1,M2)")
        # Named by its label, the warned job is a member; the M1 job is left out.
        g2 = self.create("tok-c", "g2", "--label", "ref=g")
        self.assertIn(low["name"], g2["jobs"])
        self.assertNotIn(m1["name"], g2["jobs"])
        self.assertTrue([w for w in g2["left_out"] if w.startswith(lacks)], g2["left_out"])
        self.assertFalse([n for n in g2["notes"] if "M2." in n], g2["notes"])
        # --last passes over both.
        g3 = self.create("tok-c", "g3", "--last", "6")
        self.assertEqual(len(g3["jobs"]), 6, g3)
        self.assertNotIn(low["name"], g3["jobs"])
        self.assertNotIn(m1["name"], g3["jobs"])
        self.assertIn(f"{low['name']} (its check was warn: a suspect session is no reference "
                      "for --last", " ".join(g3["left_out"]))
        self.assertTrue([w for w in g3["left_out"] if w.startswith(lacks)], g3["left_out"])
        for name in ("g3", "g2", "g1"):
            rc, _, err = self.cli("tok-c", "baseline", "delete", name)
            self.assertEqual(rc, 0, err)


if __name__ == "__main__":
    unittest.main(verbosity=2)
