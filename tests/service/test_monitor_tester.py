"""Issue 13: the second outside tester's findings on room checks, on the real server
(docs/method.md §13, README "Watching a room over time"). Recordings from `mocapnoise
simulate` (one marker, 60 s at 100 Hz, white level h_0 with a between-session spread), real
binaries on loopback; one room, one baseline of six sessions analysed with oadev and totdev.

2. `--unit mm` / `--rate 100` equal to the file's own values, and `--alpha 0
   --totdev-bias-correction` on a totdev baseline, are checked (the values the analysis used are
   compared, not whether a flag was given).
   A file recorded at another rate is "recorded at 50 Hz; the members are 100 Hz".
4. An `--estimator mdev` job against an oadev baseline: the reason names both estimators.
5. A baseline value the job has none of is named in a note (a 6 s job reaches no 10 s).
6. `list` marks a repeat whatever its verdict.
7. A repeat of an alerted file does not quote the restarted chart's "EWMA t 0.0".
8. `watch-dir` submits a pass's files in recording order (mtime, then name).
   Every command's --help lists the exit statuses it can return.
9. A rejected name or label is escaped once in the CLI's message.
"""

import math
import random
import re

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

H0 = 4e-6  # mm^2 s
SPREAD_LN_H0 = 0.06
TOKEN = "tok-a"


class MonitorTesterTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(cls.tokens)
        cls.server = start_server("--tokens", cls.tokens, workers=2)
        cls.rng = random.Random(1414)
        refs = [cls.recording(f"ref{k}", 700 + k) for k in range(6)]
        cls.members = [cls.submit(p, "--label", "ref=t", "--estimator", "oadev,totdev")
                       for p in refs]
        cls.baseline = cls.create("ref", "--label", "ref=t")

    @classmethod
    def tearDownClass(cls):
        cls.server.close()
        cls.tmp.cleanup()

    @classmethod
    def cli(cls, *args):
        return cls.server.cli(*args, env={"MOCAPNOISE_TOKEN": TOKEN})

    @classmethod
    def recording(cls, name, seed, h0=None, duration_s=60, rate_hz=100):
        path = os.path.join(cls.tmp.name, name + ".c3d")
        h0 = h0 if h0 is not None else H0 * math.exp(cls.rng.gauss(0, SPREAD_LN_H0))
        rc, _, err = harness.cli("simulate", "--h0", repr(h0), "--duration", str(duration_s),
                                 "--rate", str(rate_hz), "--markers", "1", "--seed", str(seed), "-o", path)
        assert rc == 0, err
        return path

    @classmethod
    def submit(cls, path, *args):
        """Submits and waits; the job as `list --json` shows it."""
        rc, out, err = cls.cli("submit", path, *args, "--json")
        assert rc == 0, err
        name = json.loads(out)["name"]
        job = cls.server.client(token=TOKEN).wait(name)
        assert job.state == pb.JOB_STATE_SUCCEEDED, job
        rc, listed, err = cls.cli("list", "--json", "--limit", "1000")
        assert rc == 0, err
        return next(j for j in json.loads(listed) if j["name"] == name)

    @classmethod
    def create(cls, name, *args):
        rc, out, err = cls.cli("baseline", "create", name, *args, "--json")
        assert rc == 0, err
        return json.loads(out)

    def list_line(self, name):
        rc, out, err = self.cli("list", "--limit", "1000")
        self.assertEqual(rc, 0, err)
        return next(line for line in out.splitlines() if line.startswith(name + " "))

    def test_2_flags_equal_to_the_files_values_are_checked(self):
        self.assertEqual(len(self.baseline["jobs"]), 6, self.baseline)
        # Issue 13 (third tester, 4): fewer than 10 members are named with their alert limit.
        k = len(self.baseline["values"])
        self.assertIn("6 members: a session alerts only above t ", " ".join(self.baseline["notes"]))
        self.assertRegex(" ".join(self.baseline["notes"]),
                         rf"above t \d+\.\d\d over these {k} values; 10 or more members are "
                         "recommended")
        path = self.recording("unit-rate", 720)
        for flags in (("--unit", "mm"), ("--rate", "100"), ("--unit", "mm", "--rate", "100")):
            c = self.submit(path, *flags)["check"]
            self.assertIn(c["verdict"], ("ok", "warn"), (flags, c))
        # Another value than the file's still differs, naming both.
        c = self.submit(path, "--rate", "50")["check"]
        self.assertEqual(c["verdict"], "not_checked", c)
        self.assertIn("--rate 50 where the baseline has --rate 100", c["reason"])
        # Issue 13 (third tester, 6): a file recorded at another rate names no flag.
        c = self.submit(self.recording("rate50", 721, rate_hz=50))["check"]
        self.assertEqual(c["verdict"], "not_checked", c)
        self.assertIn("recorded at 50 Hz; the members are 100 Hz", c["reason"])
        self.assertNotIn("--rate", c["reason"])

    def test_4_another_estimator_is_named(self):
        c = self.submit(self.recording("mdev", 730), "--estimator", "mdev")["check"]
        self.assertEqual(c["verdict"], "not_checked", c)
        self.assertIn("the estimator differs: the baseline is of oadev, this job was analysed "
                      "with --estimator mdev", c["reason"])
        self.assertNotIn("channels", c["reason"])

    def test_5_values_not_compared_are_named(self):
        self.assertIn("x oadev@10s", [v["key"] for v in self.baseline["values"]])
        c = self.submit(self.recording("short", 740, duration_s=6))["check"]
        self.assertIn(c["verdict"], ("ok", "warn"), c)
        keys = [v["key"] for v in c["values"]]
        for kind in "xyz":
            self.assertNotIn(f"{kind} oadev@10s", keys)
            self.assertIn(f"{kind} oadev@10s: not compared: the job's curve does not reach 10 s",
                          c["notes"])
        rc, out, err = self.cli("result", self.submit(self.recording("short2", 741,
                                                                     duration_s=6))["name"])
        self.assertIn("note: x oadev@10s: not compared", out)

    def test_6_7_repeats_are_marked_and_quote_no_restarted_chart(self):
        good = self.recording("good", 750)
        j = self.submit(good)
        self.assertEqual(j["check"]["verdict"], "ok", j["check"])
        rep = self.submit(good, "--seed", "31")
        self.assertEqual(rep["check"]["repeat_of"], j["name"])
        self.assertEqual(rep["check"]["verdict"], "ok", rep["check"])
        self.assertIn(f"check ok (repeat of {j['name']})", self.list_line(rep["name"]))
        self.assertNotIn("repeat of", self.list_line(j["name"]))
        rc, out, err = self.cli("status", rep["name"])
        self.assertEqual(rc, 0, err)
        self.assertIn(f"check ok (repeat of {j['name']})", out.splitlines()[0])
        # An alerted file's chart restarts; its repeat does not quote the restarted 0.
        bad = self.recording("bad", 751, h0=4 * H0)
        a = self.submit(bad)
        self.assertEqual(a["check"]["verdict"], "alert", a["check"])
        ra = self.submit(bad, "--seed", "32")["check"]
        self.assertEqual(ra["repeat_of"], a["name"])
        self.assertEqual(ra["verdict"], "alert", ra)
        self.assertNotIn("EWMA t 0.0", ra["reason"])
        self.assertIn("repeat: chart unchanged", ra["reason"])
        rc, out, err = self.cli("result", self.submit(bad, "--seed", "33")["name"])
        self.assertEqual(rc, 0, err)
        self.assertNotIn("EWMA t 0.0", out)
        self.assertIn(f"ewma_t -: a repeat of {a['name']} leaves the EWMA chart unchanged", out)
        self.assertRegex(out, r"x oadev@tau0 +\S+ +\S+ +\S+ +- +alert")

    def test_8_watch_dir_submits_in_recording_order(self):
        # Issue 13 (third tester, 1): names in the reverse of the recording order, two files
        # with one mtime (ordered by name), in room c so room a's chart is left alone.
        d = os.path.join(self.tmp.name, "order")
        os.makedirs(d)
        mtimes = {"e": 100, "d": 200, "b": 300, "c": 300, "a": 400, "f": 50}
        for k, (name, _) in enumerate(sorted(mtimes.items())):
            os.replace(self.recording(f"order-{name}", 770 + k, duration_s=10),
                       os.path.join(d, name + ".c3d"))
        base = 1_700_000_000
        for name, t in mtimes.items():
            os.utime(os.path.join(d, name + ".c3d"), (base + t, base + t))
        rc, out, err = self.server.cli("watch-dir", d, "--once", "--settle", "0.2",
                                       "--interval", "0.1", "--json",
                                       env={"MOCAPNOISE_TOKEN": "tok-c"})
        self.assertEqual(rc, 0, err)
        files = [json.loads(line)["file_name"] for line in out.splitlines()]
        self.assertEqual(files, ["f.c3d", "e.c3d", "d.c3d", "b.c3d", "c.c3d", "a.c3d"], out)
        rc, _, err = self.server.cli("watch-dir", "--help")
        self.assertIn("oldest mtime first, equal mtimes by name", _)

    def test_8b_every_help_lists_its_exit_statuses(self):
        # Issue 13 (third tester, 7): submit's help lacked 6 and 9, the top-level help more.
        def codes(text):
            m = re.search(r"Exit status:(.*?)\.(\s|$)", " ".join(text.split()))
            self.assertIsNotNone(m, text)
            return {int(c) for c in re.findall(r"(?:^|, ) ?(\d) ", m.group(1))}

        rc, top, _ = harness.cli("--help")
        self.assertEqual(codes(top), set(range(10)))
        commands = re.findall(r"^  ([a-z-]+) ", top.split("Subcommands:")[1], re.M)
        self.assertIn("watch-dir", commands)
        want = {"submit": {0, 1, 2, 3, 4, 5, 6, 7, 9}, "stream": {0, 1, 2, 3, 4, 5, 6, 7, 9},
                "watch-dir": {0, 1, 2, 3, 4, 5, 9}, "result": {0, 1, 2, 3, 4, 5, 6, 7},
                "analyze": {0, 1, 2, 6, 7}, "compare": {0, 1, 2, 4, 5, 8}}
        for cmd in commands + ["baseline create"]:
            rc, out, err = harness.cli(*cmd.split(), "--help")
            self.assertEqual(rc, 0, (cmd, err))
            got = codes(out)
            self.assertTrue({0, 1, 2} <= got, (cmd, got))
            if cmd in want:
                self.assertEqual(got, want[cmd], cmd)

    def test_9_rejected_names_are_escaped_once(self):
        rc, _, err = self.cli("baseline", "create", "a\tb\x1b", "--last", "5")
        self.assertEqual(rc, 2, err)
        self.assertIn("got 'a\\tb\\x1b'", err)
        self.assertNotIn("\\\\", err)
        self.assertNotIn("\x1b", err)
        rc, _, err = self.cli("baseline", "create", "lab", "--label", "k\x1b=v\\w")
        self.assertEqual(rc, 2, err)
        self.assertIn("k\\x1b=v\\\\w", err, "one backslash of the label doubled, once")
        self.assertNotIn("\\\\x1b", err)
        self.assertNotIn("\x1b", err)

    def test_z_totdev_bias_correction_at_alpha_zero_is_checked(self):
        rc, _, err = self.cli("baseline", "create", "tot", "--label", "ref=t", "--estimator",
                              "totdev")
        self.assertEqual(rc, 0, err)
        path = self.recording("tot", 760)
        c = self.submit(path, "--estimator", "totdev", "--alpha", "0",
                        "--totdev-bias-correction")["check"]
        self.assertEqual(c["baseline"], "tot")
        self.assertIn(c["verdict"], ("ok", "warn"), c)
        self.assertIn("x totdev@1s", [v["key"] for v in c["values"]])


if __name__ == "__main__":
    unittest.main(verbosity=2)
