"""Issue 13 acceptance 3 and 4 on the server: a room baseline made from 10 jobs, then a good and
a shifted recording (white level h_0 x 1.5 from `mocapnoise simulate`, seeds of the same family)
through `watch-dir --wait`: the shifted one is flagged (alert) in `list`, `result` (JSON and
text), `/metrics` and the hook's exit code (9), the good one is not. Rooms are isolated as for
jobs, and baselines, checks and the gauges survive SIGKILL and restart. All of it on the SQLite
store and on PostgreSQL (a throw-away cluster, tests/support/pg_cluster.py). Real binaries on
loopback."""

import math
import random
import re

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

sys.path.insert(0, os.path.join(harness.ROOT, "tests", "support"))
import pg_cluster  # noqa: E402

H0 = 4e-6  # mm^2 s: white ADEV at tau0 = 1/120 s of about 0.02 mm
# Between-session spread of the white level (SD of ln h_0): the baseline measures it.
SPREAD_LN_H0 = 0.06
SHIFT = 1.5  # h_0 x 1.5: ADEV x 1.22
DURATION_S = "120"
EXIT_ALERT = 9  # client/exit_codes.h kExitAlert
VERDICT_CODE = {"ok": 0, "warn": 1, "alert": 2}  # mocapnoise_room_check_verdict


def simulate(path, h0, seed):
    rc, _, err = harness.cli("simulate", "--h0", repr(h0), "--duration", DURATION_S,
                             "--markers", "1", "--seed", str(seed), "-o", path)
    assert rc == 0, err


def gauge(text, name, **labels):
    """The value of one series of a scrape, or None."""
    want = ",".join(f'{k}="{v}"' for k, v in sorted(labels.items()))
    for line in text.splitlines():
        m = re.match(r"^(\w+)\{([^}]*)\} (\S+)$", line)
        if m and m.group(1) == name and ",".join(sorted(m.group(2).split(","))) == want:
            return float(m.group(3))
    return None


RULES = os.path.join(harness.ROOT, "deploy", "prometheus", "mocapnoise.rules.yml")


def alerts_of_rules(text, alerted_check):
    """The alerts deploy/prometheus's rules raise on this scrape, evaluated by promtool: the
    scrape's room series held for 10 minutes from the alerted check's time, and as the
    expectation the values of `alerted_check` (a job's check, as `list --json` shows it) whose
    t or EWMA t is at or over its alert_t. Returns the expected alerts; raises when promtool
    disagrees."""
    series = {}
    for line in text.splitlines():
        m = re.match(r"^(mocapnoise_room_\w+)\{([^}]*)\} (\S+)$", line)
        if m:
            labels = dict(kv.split("=", 1) for kv in m.group(2).split(","))
            value = float(m.group(3))
            if m.group(1) == "mocapnoise_room_last_alert_timestamp_seconds":
                value = 0.0  # promtool's clock starts at 0: the check ran as the test starts
            series[(m.group(1), tuple(sorted((k, v.strip('"')) for k, v in labels.items())))] = \
                value
    room = alerted_check["room"]
    exp_alerts = []
    for v in sorted(alerted_check["values"], key=lambda v: v["key"]):
        t = max(v["t"], v["ewma_t"])
        if t < alerted_check["alert_t"]:
            continue
        kind, curve = v["key"].rsplit(" ", 1)
        estimator, tau = curve.split("@")
        exp_alerts.append({
            "exp_labels": {"room": room, "kind": kind, "estimator": estimator, "tau": tau,
                           "severity": "critical"},
            "exp_annotations": {
                "summary": f"Room {room}: {kind} {estimator} at tau {tau} "
                           f"is above the room's baseline (t = {t:.1f})",
                "description": f"A job of room {room} was checked against the room's baseline "
                               "within the last hour and judged \"alert\". `mocapnoise list "
                               f"--room {room}` shows it in the check column; `mocapnoise result "
                               "JOB` shows every checked value."}})
    test = {"rule_files": [RULES], "evaluation_interval": "30s", "tests": [{
        "interval": "30s",
        "input_series": [{"series": n + "{" + ",".join(f'{k}="{v}"' for k, v in l) + "}",
                          "values": f"{v!r}x10"} for (n, l), v in series.items()],
        "alert_rule_test": [{"eval_time": "3m", "alertname": "MocapRoomNoiseAboveBaseline",
                             "exp_alerts": exp_alerts}]}]}
    tool = shutil.which("promtool")
    assert tool, "promtool not found: install Debian's package prometheus"
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "scrape.test.yml")
        with open(path, "w") as f:
            json.dump(test, f)  # JSON is YAML
        p = subprocess.run([tool, "test", "rules", path], capture_output=True, text=True,
                           timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    return exp_alerts


class RoomMonitorTest(unittest.TestCase):
    """On the default SQLite store; RoomMonitorOnPostgresTest runs the same on PostgreSQL."""
    store_flags = ()

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.admin_port = harness.free_port()
        cls.server = start_server("--tokens", cls.tokens, "--admin-listen",
                                  f"127.0.0.1:{cls.admin_port}", *cls.store_flags, workers=2)
        try:
            rng = random.Random(13)
            cls.members = []
            for k in range(10):
                path = os.path.join(cls.tmp.name, f"ref{k}.c3d")
                simulate(path, H0 * math.exp(rng.gauss(0, SPREAD_LN_H0)), 100 + k)
                cls.members.append(cls.submit(path, "tok-a", ["baseline=2026-12"]))
            # Room b has jobs of its own with the same label, and a baseline of the same name
            # from the shifted level: a leak across rooms would change room a's checks.
            for k in range(5):
                path = os.path.join(cls.tmp.name, f"b{k}.c3d")
                simulate(path, SHIFT * H0 * math.exp(rng.gauss(0, SPREAD_LN_H0)), 200 + k)
                cls.submit(path, "tok-b", ["baseline=2026-12"])
            cls.good_h0 = H0 * math.exp(rng.gauss(0, SPREAD_LN_H0))
            cls.shifted_h0 = SHIFT * H0 * math.exp(rng.gauss(0, SPREAD_LN_H0))
        except BaseException:
            cls.tearDownClass()
            raise

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    @classmethod
    def submit(cls, path, token, labels=()):
        """Submits with the CLI and waits; the final Job message."""
        args = [a for kv in labels for a in ("--label", kv)]
        rc, out, err = cls.server.cli("submit", path, *args, "--json",
                                      env={"MOCAPNOISE_TOKEN": token})
        assert rc == 0, (path, rc, err)
        job = cls.server.client(token=token).wait(json.loads(out)["name"])
        assert job.state == pb.JOB_STATE_SUCCEEDED, job
        return job

    def cli(self, token, *args):
        return self.server.cli(*args, env={"MOCAPNOISE_TOKEN": token})

    def jobs(self, token, label):
        rc, out, err = self.cli(token, "list", "--label", label, "--json")
        self.assertEqual(rc, 0, err)
        return json.loads(out)

    def hook(self, name, h0, seed, labels=()):
        """One recording through `watch-dir --once --wait`: (exit code, stdout, the job)."""
        d = os.path.join(self.tmp.name, "export-" + name)
        os.makedirs(d, exist_ok=True)
        simulate(os.path.join(d, name + ".c3d"), h0, seed)
        rc, out, err = self.cli("tok-a", "watch-dir", d, "--once", "--wait", "--settle", "0.2",
                                "--interval", "0.1", "--label", "session=" + name,
                                *[a for kv in labels for a in ("--label", kv)])
        jobs = self.jobs("tok-a", "session=" + name)
        self.assertEqual(len(jobs), 1, (out, err))
        return rc, out + err, jobs[0]

    def test_1_baseline_then_good_and_shifted_sessions(self):
        # The baseline needs the submit role of its room; another room's token cannot name it.
        rc, _, err = self.cli("tok-a-ro", "baseline", "create", "dec", "--label",
                              "baseline=2026-12")
        self.assertEqual(rc, 4, err)
        self.assertIn("submit", err)
        rc, _, err = self.cli("tok-b", "baseline", "create", "dec", "--room", "room-a",
                              "--label", "baseline=2026-12")
        self.assertEqual(rc, 4, err)
        self.assertIn("room-a", err)
        rc, out, err = self.cli("tok-b", "baseline", "create", "dec", "--label",
                                "baseline=2026-12", "--json")
        self.assertEqual(rc, 0, err)
        rc, out, err = self.cli("tok-a", "baseline", "create", "dec", "--label",
                                "baseline=2026-12", "--json")
        self.assertEqual(rc, 0, err)
        b = json.loads(out)
        self.assertEqual(b["room"], "room-a")
        self.assertTrue(b["active"])
        self.assertEqual(len(b["jobs"]), 10)
        members = {j["name"] for j in self.jobs("tok-a", "baseline=2026-12")}
        self.assertEqual(set(b["jobs"]), members, "exactly room a's labelled jobs")
        keys = {v["key"] for v in b["values"]}
        for kind in ("x", "y", "z"):
            self.assertIn(f"{kind} oadev@tau0", keys)
            self.assertIn(f"{kind} oadev@1s", keys)
        # The white ADEV at tau0 of sigma^2 = h_0 / (2 tau0) (docs/method.md §5), the baseline's
        # geometric mean within the sessions' spread of it.
        tau0 = 1 / 120
        for v in b["values"]:
            if v["key"].endswith("adev@tau0"):
                self.assertAlmostEqual(math.log(v["geomean_mm"]),
                                       0.5 * math.log(H0 / (2 * tau0)), delta=0.05)
                self.assertGreater(v["sd_log"], 0.005)
        rc, _, err = self.cli("tok-a", "baseline", "create", "dec", "--label", "baseline=2026-12")
        self.assertEqual(rc, 2, err)
        self.assertIn("already has", err)

        rc, out, job = self.hook("good", self.good_h0, 300)
        self.assertEqual(rc, 0, out)
        self.assertIsNotNone(job["check"], out)
        self.assertNotEqual(job["check"]["verdict"], "alert", job["check"])
        self.assertEqual(job["check"]["baseline"], "dec")

        rc, out, job = self.hook("shifted", self.shifted_h0, 301)
        self.assertEqual(rc, EXIT_ALERT, out)
        self.assertIn("alert", out)
        self.assertEqual(job["check"]["verdict"], "alert", job["check"])
        tau0_values = [v for v in job["check"]["values"] if v["key"].endswith("adev@tau0")]
        self.assertEqual(len(tau0_values), 3)
        for v in tau0_values:  # ADEV x sqrt(1.5) and the spread of one session
            self.assertAlmostEqual(math.log(v["ratio"]), 0.5 * math.log(SHIFT), delta=0.2)
        type(self).shifted = job["name"]

        # list: the check column; result: a room_check key in the JSON, a block in the text.
        rc, out, err = self.cli("tok-a", "list", "--label", "session=shifted")
        self.assertEqual(rc, 0, err)
        self.assertIn("check alert", out)
        rc, out, err = self.cli("tok-a", "list", "--label", "session=good")
        self.assertNotIn("check alert", out)
        rc, out, err = self.cli("tok-a", "result", job["name"], "--json")
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out)["room_check"]["verdict"], "alert")
        rc, out, err = self.cli("tok-a", "result", job["name"])
        self.assertEqual(rc, 0, err)
        self.assertIn("check against baseline dec: alert", out)
        rc, out, err = self.cli("tok-a", "status", job["name"])
        self.assertIn("check alert", out)
        # submit --wait of the same shifted level exits 9 too.
        path = os.path.join(self.tmp.name, "again.c3d")
        simulate(path, self.shifted_h0, 302)
        rc, out, err = self.cli("tok-a", "submit", path, "--wait")
        self.assertEqual(rc, EXIT_ALERT, out + err)
        self.assertIn("alert against baseline dec", err)
        # submit --wait --json carries the check as `result --json` does.
        simulate(path, self.shifted_h0, 305)
        rc, out, err = self.cli("tok-a", "submit", path, "--wait", "--json")
        self.assertEqual(rc, EXIT_ALERT, out + err)
        self.assertEqual(json.loads(out)["room_check"]["verdict"], "alert", out)
        self.assertEqual(json.loads(out)["room_check"]["baseline"], "dec", out)
        newest_alert = json.loads(out)["room_check"]

        text = scrape(self.admin_port)
        self.assertEqual(gauge(text, "mocapnoise_room_check_verdict", room="room-a"), 2.0)
        t = gauge(text, "mocapnoise_room_check_t", room="room-a", kind="x", estimator="oadev",
                  tau="tau0")
        alert_t = gauge(text, "mocapnoise_room_check_alert_t", room="room-a")
        self.assertIsNotNone(t, text)
        self.assertGreater(t, alert_t)
        self.assertIsNotNone(gauge(text, "mocapnoise_room_check_ewma_t", room="room-a", kind="z",
                                   estimator="oadev", tau="1s"))
        fp = gauge(text, "mocapnoise_room_fingerprint_mm", room="room-a", kind="y",
                   estimator="oadev", tau="tau0")
        self.assertAlmostEqual(math.log(fp), 0.5 * math.log(self.shifted_h0 / (2 / 120)),
                               delta=0.05)
        self.assertIsNone(gauge(text, "mocapnoise_room_check_verdict", room="room-b"),
                          "room b has no checked job")
        # The shipped Prometheus rules raise the alert on this very scrape, naming x at tau0.
        fired = alerts_of_rules(text, dict(newest_alert, room="room-a"))
        self.assertIn({"room": "room-a", "kind": "x", "estimator": "oadev", "tau": "tau0",
                       "severity": "critical"}, [a["exp_labels"] for a in fired])

    def test_1b_the_post_trial_hook_files_an_alerted_session(self):
        # An outside tester's find: the shipped hook treated exit 9 as a failure, printed the
        # analysis to the terminal and said "not analysed": the one session worth keeping was
        # dropped. It is written, and the exit status stays 9.
        d = os.path.join(self.tmp.name, "hook-trial")
        os.makedirs(d, exist_ok=True)
        simulate(os.path.join(d, "T07.c3d"), self.shifted_h0, 330)
        env = dict(os.environ, MOCAPNOISE=harness.CLI_BIN, MOCAPNOISE_SERVER=self.server.addr,
                   MOCAPNOISE_TOKEN="tok-a")
        p = subprocess.run(["sh", os.path.join(harness.ROOT, "deploy", "hooks", "post-trial.sh"),
                            d], env=env, capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, EXIT_ALERT, p.stderr)
        self.assertIn("ALERT", p.stderr)
        self.assertNotIn("not analysed", p.stderr)
        self.assertNotIn('"schema"', p.stderr, "the analysis is filed, not dumped")
        with open(os.path.join(d, "T07.noise.json")) as f:
            doc = json.load(f)
        self.assertTrue(doc["schema"].startswith("mocapnoise.analysis/"), doc.keys())
        self.assertEqual(doc["room_check"]["verdict"], "alert")
        self.assertEqual([n for n in os.listdir(d) if ".tmp" in n], [])

    def test_2_rooms_are_isolated(self):
        # Room b's baseline "dec" is its own: room a reads only its own; b cannot read a's.
        rc, out, err = self.cli("tok-a", "baseline", "show", "dec", "--json")
        self.assertEqual(rc, 0, err)
        a = json.loads(out)
        rc, out, err = self.cli("tok-b", "baseline", "show", "dec", "--json")
        b = json.loads(out)
        self.assertTrue(set(a["jobs"]).isdisjoint(b["jobs"]))
        self.assertGreater(b["values"][0]["geomean_mm"], a["values"][0]["geomean_mm"])
        rc, _, err = self.cli("tok-b", "baseline", "show", "dec", "--room", "room-a")
        self.assertEqual(rc, 4, err)
        rc, out, err = self.cli("tok-b", "baseline", "list", "--room", "room-a")
        self.assertEqual(rc, 4, err)
        rc, _, err = self.cli("tok-b", "baseline", "delete", "dec", "--room", "room-a")
        self.assertEqual(rc, 4, err)
        rc, _, err = self.cli("tok-c", "baseline", "show", "dec")
        self.assertEqual(rc, 2, err)
        self.assertIn("no baseline", err)
        rc, out, err = self.cli("tok-admin", "baseline", "list", "--room", "room-a", "--json")
        self.assertEqual(rc, 0, err)
        self.assertEqual([x["name"] for x in json.loads(out)], ["dec"])
        # Without --room an admin's own room would list nothing: refused with the hint.
        rc, out, err = self.cli("tok-admin", "baseline", "list")
        self.assertEqual(rc, 2, out + err)
        self.assertIn("--room ROOM", err)
        # A job analysed with other curve options is not compared, and says why.
        path = os.path.join(self.tmp.name, "other-taus.c3d")
        simulate(path, self.shifted_h0, 303)
        rc, out, err = self.cli("tok-a", "submit", path, "--taus", "m:1,2,4,8", "--json")
        self.assertEqual(rc, 0, err)
        check = self.server.client(token="tok-a").wait(json.loads(out)["name"]).check
        self.assertEqual(check.verdict, "not_checked")
        self.assertIn("--taus m:1,2,4,8 where the baseline has --taus", check.reason)
        # submit --wait says so on stderr, and exits 0 (README "Exit status").
        rc, out, err = self.cli("tok-a", "submit", path, "--taus", "m:1,2,4,8", "--wait")
        self.assertEqual(rc, 0, err)
        self.assertRegex(err, r"check: not_checked \(analysed with --taus m:1,2,4,8 where")
        # --confidence moves no fingerprint value (only the bounds): such a job is checked.
        path = os.path.join(self.tmp.name, "other-confidence.c3d")
        simulate(path, self.good_h0, 306)
        rc, out, err = self.cli("tok-a", "submit", path, "--confidence", "0.95", "--json")
        self.assertEqual(rc, 0, err)
        check = self.server.client(token="tok-a").wait(json.loads(out)["name"]).check
        self.assertIn(check.verdict, ("ok", "warn"), check)
        self.assertEqual(check.baseline, "dec")
        # A recording whose markers moved measures motion, not noise: not compared either.
        path = os.path.join(self.tmp.name, "moving.c3d")
        rc, _, err = harness.cli("simulate", "--h0", repr(H0), "--drift", "5", "--duration",
                                 DURATION_S, "--markers", "1", "--seed", "304", "-o", path)
        self.assertEqual(rc, 0, err)
        check = self.submit(path, "tok-a").check
        self.assertEqual(check.verdict, "not_checked")
        self.assertIn("not static", check.reason)
        # A room-c job is not checked against anyone's baseline.
        self.assertEqual(self.submit(harness.FIXTURE, "tok-c").check.verdict, "")

    def test_2b_a_fixed_room_is_ok_at_once_after_alerts(self):
        # After the alerted sessions of test 1 the EWMA restarts, so the next good sessions are
        # not alerted (they kept alerting on the stale EWMA before: "EWMA t 23.08").
        # One more shifted session amid them (label mix=1 as the good ones: test 3's --last).
        rng = random.Random(14)
        for k in range(6):
            if k == 2:
                rc, out, job = self.hook("mixshift", self.shifted_h0, 320, ["mix=1"])
                self.assertEqual(rc, EXIT_ALERT, out)
                continue
            rc, out, job = self.hook(f"fixed{k}", H0 * math.exp(rng.gauss(0, SPREAD_LN_H0)),
                                     310 + k, ["mix=1"])
            self.assertEqual(rc, 0, out)
            self.assertNotEqual(job["check"]["verdict"], "alert", job["check"])
            for v in job["check"]["values"]:
                self.assertLess(v["ewma_t"], job["check"]["alert_t"], job["check"])
        # The good sessions after mixshift are the room's latest, but the alert stays on
        # /metrics and in the rules for an hour: a batch's good jobs must not hide a bad one.
        text = scrape(self.admin_port)
        self.assertEqual(gauge(text, "mocapnoise_room_check_verdict", room="room-a"),
                         float(VERDICT_CODE[job["check"]["verdict"]]))
        mixshift = self.jobs("tok-a", "session=mixshift")[0]
        fired = alerts_of_rules(text, dict(mixshift["check"], room="room-a"))
        self.assertTrue(fired, mixshift["check"])
        self.assertGreaterEqual(
            gauge(text, "mocapnoise_room_checks_total", room="room-a", verdict="alert"), 1.0)

    def test_3_baselines_checks_and_gauges_survive_sigkill(self):
        before = self.jobs("tok-a", "session=shifted")[0]
        verdict = gauge(scrape(self.admin_port), "mocapnoise_room_check_verdict", room="room-a")
        self.assertIsNotNone(verdict)
        self.server.kill()
        self.server.start()
        rc, out, err = self.cli("tok-a", "baseline", "list", "--json")
        self.assertEqual(rc, 0, err)
        self.assertEqual([x["name"] for x in json.loads(out)], ["dec"])
        after = self.jobs("tok-a", "session=shifted")[0]
        self.assertEqual(after["check"], before["check"])
        text = scrape(self.admin_port)
        self.assertEqual(gauge(text, "mocapnoise_room_check_verdict", room="room-a"), verdict)
        # The newest alert is restored too: the rules still name mixshift's values.
        mixshift = self.jobs("tok-a", "session=mixshift")[0]
        self.assertTrue(alerts_of_rules(text, dict(mixshift["check"], room="room-a")))
        # Deleting the baseline keeps the checks made against it; new jobs are not checked.
        rc, _, err = self.cli("tok-a", "baseline", "delete", "dec")
        self.assertEqual(rc, 0, err)
        self.assertEqual(self.jobs("tok-a", "session=shifted")[0]["check"], before["check"])
        self.assertEqual(self.submit(harness.FIXTURE, "tok-a").check.verdict, "")
        # "The last N accepted static checks": the room's newest SUCCEEDED jobs without the one
        # whose check alerted (test 2b's mixshift, the 5th newest).
        rc, out, err = self.cli("tok-a", "baseline", "create", "recent", "--last", "5", "--json")
        self.assertEqual(rc, 0, err)
        rc, listed, err = self.cli("tok-a", "list", "--json")
        newest = [j for j in json.loads(listed) if j["state"] == "SUCCEEDED"]
        self.assertEqual(newest[4]["check"]["verdict"], "alert", newest[4])
        # The fixture (300 s) just submitted is more than 2x the 120 s sessions: left out for its
        # length, and the next older session takes its place.
        fixture = newest[0]["name"]
        self.assertTrue([x for x in json.loads(out)["left_out"]
                         if x.startswith(fixture + " (300 s long, the members' median is 120 s")],
                        out)
        accepted = [j["name"] for j in newest[1:]
                    if (j["check"] or {}).get("verdict") != "alert"]
        self.assertEqual(json.loads(out)["jobs"], accepted[:5][::-1], "oldest first")
        rc, _, err = self.cli("tok-a", "baseline", "delete", "recent")
        self.assertEqual(rc, 0, err)
        # Members analysed with other fingerprint words are left out, naming the job, the word
        # and both values: 4 alike are too few.
        names = []
        for k in range(5):
            taus = ("--taus", "m:1,2,4,8") if k == 4 else ()
            path = os.path.join(self.tmp.name, f"opts{k}.c3d")
            simulate(path, H0, 330 + k)
            rc, out, err = self.cli("tok-a", "submit", path, "--label", "opts=mixed", *taus,
                                    "--wait", "--json")
            self.assertEqual(rc, 0, err)
            names.append(self.jobs("tok-a", "opts=mixed")[0]["name"])
        rc, _, err = self.cli("tok-a", "baseline", "create", "opts", "--label", "opts=mixed")
        self.assertEqual(rc, 2, err)
        self.assertIn("found 4", err)
        self.assertIn(f"{names[4]} (analysed with --taus m:1,2,4,8 where the members have --taus "
                      "octave", err)
        # --last passes over a session whose own check alerted: the five good ones of mix=1.
        rc, out, err = self.cli("tok-a", "baseline", "create", "mixed", "--last", "5",
                                "--label", "mix=1", "--json")
        self.assertEqual(rc, 0, err)
        good = [j["name"] for j in self.jobs("tok-a", "mix=1") if j["check"]["verdict"] != "alert"]
        self.assertEqual(len(good), 5)
        self.assertEqual(json.loads(out)["jobs"], good[::-1], "oldest first, no alerted job")
        rc, _, err = self.cli("tok-a", "baseline", "delete", "mixed")
        self.assertEqual(rc, 0, err)
        rc, out, err = self.cli("tok-a", "baseline", "create", "recent", "--last", "5",
                                "--label", "baseline=2026-12", "--json")
        self.assertEqual(rc, 0, err)
        newest = [j["name"] for j in self.jobs("tok-a", "baseline=2026-12")][:5]
        self.assertEqual(json.loads(out)["jobs"], newest[::-1], "oldest first")
        rc, _, err = self.cli("tok-a", "baseline", "create", "tiny", "--last", "4")
        self.assertEqual(rc, 2, err)
        self.assertIn("needs 5 or more sessions", err)
        self.assertIn("--last 4", err)
        # Without a selector the create is refused, naming both ways to choose the members.
        rc, _, err = self.cli("tok-a", "baseline", "create", "everything")
        self.assertEqual(rc, 2, err)
        self.assertIn("--label KEY=VALUE", err)
        self.assertIn("--last N, N >= 5", err)
        rc, out, err = self.cli("tok-a", "baseline", "list", "--json")
        self.assertNotIn("everything", [x["name"] for x in json.loads(out)])

    def test_4_the_newest_alert_on_metrics_is_live_restored_and_not_repeated(self):
        # An outside tester's finds: a live alert set mocapnoise_room_last_alert_timestamp_seconds
        # to 0 (the rule's `time() - ts < 3600` never fired); after a restart a newer alert
        # replaced neither it nor last_alert_t; a baseline created after an alert hid it at the
        # next start; a re-analysis of an alerted recording counted as a new alert.
        def shifted_session(name, seed):
            path = os.path.join(self.tmp.name, name + ".c3d")
            simulate(path, self.shifted_h0, seed)
            before_s = time.time()
            rc, out, err = self.cli("tok-a", "submit", path, "--label", "session=" + name,
                                    "--wait", "--json")
            self.assertEqual(rc, EXIT_ALERT, out + err)
            return path, before_s, json.loads(out)["room_check"]

        def newest_alert(text):
            return (gauge(text, "mocapnoise_room_last_alert_timestamp_seconds", room="room-a"),
                    gauge(text, "mocapnoise_room_last_alert_t", room="room-a", kind="x",
                          estimator="oadev", tau="tau0"))

        def expected_t(check):
            v = [v for v in check["values"] if v["key"] == "x oadev@tau0"][0]
            return max(v["t"], v["ewma_t"])

        rc, _, err = self.cli("tok-a", "baseline", "create", "t4a", "--last", "5", "--label",
                              "baseline=2026-12")
        self.assertEqual(rc, 0, err)
        path, before_s, check = shifted_session("t4-first", 340)
        text = scrape(self.admin_port)
        ts, t = newest_alert(text)
        self.assertGreaterEqual(ts, before_s - 1, text)
        self.assertLessEqual(ts, time.time() + 1, text)
        self.assertAlmostEqual(t, expected_t(check), places=6)
        alerts = gauge(text, "mocapnoise_room_checks_total", room="room-a", verdict="alert")

        # The same bytes again: a repeat, shown as the latest check, neither counted nor new.
        rc, out, err = self.cli("tok-a", "submit", path, "--wait", "--json")
        self.assertEqual(rc, EXIT_ALERT, out + err)
        self.assertTrue(json.loads(out)["room_check"]["repeat_of"], out)
        text = scrape(self.admin_port)
        self.assertEqual(newest_alert(text)[0], ts)
        self.assertEqual(gauge(text, "mocapnoise_room_checks_total", room="room-a",
                               verdict="alert"), alerts)

        # A newer baseline (no checks yet), then a restart: the alert is still there.
        rc, _, err = self.cli("tok-a", "baseline", "create", "t4b", "--last", "5", "--label",
                              "baseline=2026-12")
        self.assertEqual(rc, 0, err)
        self.server.kill()
        self.server.start()
        restored_ts, restored_t = newest_alert(scrape(self.admin_port))
        self.assertIsNotNone(restored_ts, "the alert is restored beside a newer baseline")
        self.assertAlmostEqual(restored_ts, ts, delta=5)
        self.assertAlmostEqual(restored_t, t, places=6)

        # A newer alert after the restart replaces the restored one.
        time.sleep(0.05)
        _, before_s, check = shifted_session("t4-second", 341)
        ts2, t2 = newest_alert(scrape(self.admin_port))
        self.assertGreaterEqual(ts2, max(before_s - 1, restored_ts))
        self.assertAlmostEqual(t2, expected_t(check), places=6)
        for name in ("t4b", "t4a"):
            rc, _, err = self.cli("tok-a", "baseline", "delete", name)
            self.assertEqual(rc, 0, err)


@unittest.skipUnless(pg_cluster.available(), "PostgreSQL 15 is not installed")
class RoomMonitorOnPostgresTest(RoomMonitorTest):
    @classmethod
    def setUpClass(cls):
        cls.pg = pg_cluster.PgCluster().start()
        cls.store_flags = ("--store", cls.pg.dsn)
        try:
            super().setUpClass()
        except BaseException:
            cls.pg.stop()
            raise

    @classmethod
    def tearDownClass(cls):
        try:
            super().tearDownClass()
        finally:
            cls.pg.stop()


if __name__ == "__main__":
    unittest.main(verbosity=2)
