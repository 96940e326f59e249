#!/usr/bin/python3
"""Issue 12 acceptance 1, 4 and 5 through the CLI: `simulate --family` writes a family of known
truth; `compare` reproduces each member's curve exactly as `analyze` gives it and its
coefficient series equal the members' fits; exit 0 / 8 / 2; the SVG parses, its legend is in
label order and it has log-log axes with units. Short members (2^14 samples) keep it fast
(MOCAPNOISE_STUDY_SAMPLES=1048576 for the issue's 2^20); the acceptance rates on 20 seeds are
tests/compare_study_test.cc."""

import json
import os
import shutil
import subprocess
import tempfile
import unittest
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.environ.get("MOCAPNOISE_CLI", os.path.join(ROOT, "build/client/mocapnoise"))
FAMILY = os.path.join(ROOT, "tests/data/study/t40_y1.json")
# Members of 2^14 samples at 120 Hz; MOCAPNOISE_STUDY_SAMPLES=1048576 runs it on 2^20.
DURATION = str(int(os.environ.get("MOCAPNOISE_STUDY_SAMPLES", "16384")) / 120)


def run(*args, check=True):
    p = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=600)
    if check and p.returncode not in (0, 8):
        raise AssertionError(f"{args}: exit {p.returncode}\n{p.stderr}")
    return p


class OutputToSpecialFiles(unittest.TestCase):
    """-o onto a FIFO or a device writes into it: the temporary file and rename that protect a
    regular file would replace the device (as root: /dev/null itself became a regular file)."""

    def test_fifo_is_written_not_replaced(self):
        d = tempfile.mkdtemp(prefix="mocapnoise-fifo-")
        try:
            fifo = os.path.join(d, "out")
            os.mkfifo(fifo)
            got = []
            reader = __import__("threading").Thread(
                target=lambda: got.append(open(fifo, encoding="utf-8").read()))
            reader.start()
            fixture = os.path.join(ROOT, "tests/data/static_two_markers.c3d")
            run("analyze", fixture, "--channels", "M1.x", "--json", "-o", fifo)
            reader.join(timeout=60)
            self.assertTrue(__import__("stat").S_ISFIFO(os.stat(fifo).st_mode))
            self.assertEqual(json.loads(got[0])["schema"], "mocapnoise.analysis/1")
            self.assertEqual(os.listdir(d), ["out"])  # no temporary file left beside it
        finally:
            shutil.rmtree(d, ignore_errors=True)


class StudyCli(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="mocapnoise-study-")
        words = run("simulate", "--family", FAMILY, "--duration", DURATION, "--markers", "1",
                    "-o", os.path.join(cls.dir, "fam")).stdout.split()
        cls.words = words
        cls.members = [w.rsplit(":", 1)[0] for w in words]

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_family_files_and_words(self):
        self.assertEqual(len(self.words), 7)
        self.assertTrue(self.words[0].endswith("fam/t40_2.c3d:cameras=2,type=T40"), self.words[0])
        for f in self.members:
            self.assertTrue(os.path.getsize(f) > 0)

    def test_compare_reproduces_analyze_curves_and_fits(self):
        opts = ["--channels", "M1.x,M1.z", "--fit", "auto"]
        p = run("compare", *self.words, "--by", "cameras", "--json", *opts)
        study = json.loads(p.stdout)
        self.assertEqual(study["schema"], "mocapnoise.study/1")
        self.assertEqual([m["value"] for m in study["members"]], [2, 3, 4, 5, 6, 8, 10])
        self.assertEqual(study["members"][0]["labels"], {"cameras": "2", "type": "T40"})
        self.assertEqual(p.returncode, 8 if study["anomalies"] else 0)
        for k, path in enumerate(self.members):
            a = json.loads(run("analyze", path, "--json", *opts).stdout)
            for ch in study["channels"]:
                mine = next(c for c in a["channels"] if c["name"] == ch["name"])
                self.assertEqual(ch["curves"][k]["member"], os.path.basename(path))
                self.assertEqual(ch["curves"][k]["points"], mine["curves"]["oadev"])
                for key in ("h_m2", "h_m1", "h_0", "h_1", "h_2", "drift"):
                    self.assertEqual(ch["coefficients"][key]["value"][k], mine["fit"][key])
                    self.assertEqual(ch["coefficients"][key]["ci95"][k], mine["fit"]["ci95"][key])
                self.assertEqual(ch["coefficients"]["gauss_markov"][k], mine["fit"]["gauss_markov"])
                # Every fitted GM term is in exactly one track, at its member's place.
                tracked = sorted((t["tc_s"][k], t["qc"][k])
                                 for t in ch["coefficients"]["gauss_markov_tracks"]
                                 if t["tc_s"][k] is not None)
                self.assertEqual(tracked, sorted((g["tc_s"], g["qc"])
                                                 for g in mine["fit"]["gauss_markov"]))
            self.assertIsNone(a["pair"])  # one marker: no pair statistics
        self.assertIsNone(study["pair"])
        # A track holds terms whose T_c differ by at most a factor 3 from one member to the next.
        for ch in study["channels"]:
            for t in ch["coefficients"]["gauss_markov_tracks"]:
                tcs = [v for v in t["tc_s"] if v is not None]
                for a_tc, b_tc in zip(tcs, tcs[1:]):
                    self.assertLessEqual(max(a_tc / b_tc, b_tc / a_tc), 3.0, t)

    def test_pair_statistics_against_the_label(self):
        # Two markers: the Table-1 statistics of each member as analyze gives them (Fig. 5).
        d = os.path.join(self.dir, "pairs")
        words = run("simulate", "--family", FAMILY, "--duration", "30", "--markers", "2",
                    "-o", d).stdout.split()[:3]
        study = json.loads(run("compare", *words, "--by", "cameras", "--channels", "M1.x",
                               "--json").stdout)
        for k, w in enumerate(words):
            a = json.loads(run("analyze", w.rsplit(":", 1)[0], "--channels", "M1.x",
                               "--json").stdout)
            for key in ("sigma1", "sigma2", "rho12", "mu_L", "sigma_L", "sigma_A1", "sigma_C"):
                self.assertEqual(study["pair"][key][k], a["pair"][key], key)
            self.assertEqual(study["pair"]["markers"][k], ["M1", "M2"])

    def test_planted_fault_exit_8_and_clean_exit_0(self):
        with open(FAMILY, encoding="utf-8") as f:
            fam = json.load(f)[1:]  # 3..10 cameras
        fam[2]["h_0"] *= 1.69  # 5 cameras: white deviation x 1.3
        path = os.path.join(self.dir, "faulty.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(fam, f)
        words = run("simulate", "--family", path, "--duration", DURATION, "--markers", "1",
                    "--seed", "7", "-o", os.path.join(self.dir, "faulty")).stdout.split()
        p = run("compare", *words, "--by", "cameras", "--channels", "M1.x", "--json")
        self.assertEqual(p.returncode, 8, p.stderr)
        a = json.loads(p.stdout)["anomalies"]
        self.assertEqual({(x["from"], x["to"], x["channel"]) for x in a},
                         {("t40_4.c3d", "t40_5.c3d", "M1.x")})
        self.assertEqual(a[0]["kind"], "more_is_worse")
        self.assertGreater(a[0]["ratio"], 1.1)
        table = run("compare", *words, "--by", "cameras", "--channels", "M1.x").stdout
        self.assertIn("ANOMALY M1.x: t40_4.c3d -> t40_5.c3d", table)
        clean = run("compare", *self.words[1:], "--by", "cameras", "--channels", "M1.x")
        self.assertEqual(clean.returncode, 0, clean.stdout)
        self.assertIn("no anomaly", clean.stdout)

    def test_paper_vantage_rows_find_the_failing_camera(self):
        # Table A3 c) (Vantage, z1), 'All' taken as 10 cameras: its white level 1.96e-4 beside
        # 1.01e-4 for 9 (the paper's Fig. 11, 10 cameras noisier than 9). The model ADEV of
        # these rows rises x1.5-1.6 at 9 -> 10, x1.9 at 8 -> 9 and 4 -> 5, and falls at every
        # tau at 3 -> 4 and 6 -> 8.
        family = os.path.join(ROOT, "tests/data/study/vantage_z1.json")
        words = run("simulate", "--family", family, "--duration", str(32768 / 120), "--markers",
                    "1", "-o", os.path.join(self.dir, "vantage")).stdout.split()
        p = run("compare", *words, "--by", "cameras", "--channels", "M1.z", "--json")
        self.assertEqual(p.returncode, 8)
        steps = {(a["from_value"], a["to_value"]) for a in json.loads(p.stdout)["anomalies"]}
        self.assertLessEqual({(9, 10), (8, 9), (4, 5)}, steps)
        self.assertFalse(steps & {(3, 4), (6, 8)}, steps)

    def test_bad_input_exits_2_with_a_reason(self):
        odd = os.path.join(self.dir, "odd100.c3d")
        run("simulate", "--h0", "1e-6", "--duration", "60", "--rate", "100", "--markers", "1",
            "-o", odd)
        cases = [
            ([*self.words[:2], odd + ":cameras=9"], "different sample rates"),
            ([*self.words[:2]], "no label 'room'", "room"),
            ([self.members[0] + ":cameras=two", self.words[1]], "'two' is not a number"),
            ([self.members[0] + ":cameras=3", self.words[1]], "both have cameras=3"),
            ([self.words[0]], "at least two members"),
            ([self.members[0]] + self.words[1:2], "FILE:KEY=VALUE"),
            # Outside tester: the last of two values won, and '=3' named a --label option.
            ([self.members[0] + ":cameras=3,cameras=4", self.words[1]], "given twice"),
            ([self.members[0] + ":=3", self.words[1]], "a label is KEY=VALUE (got '=3')"),
            ([self.members[0] + ":cameras=3,,x=1", self.words[1]], "a label is KEY=VALUE"),
        ]
        for words, expect, *by in cases:
            p = run("compare", *words, "--by", by[0] if by else "cameras", "--channels", "M1.x",
                    check=False)
            self.assertEqual(p.returncode, 2, (words, p.stderr))
            self.assertIn(expect, p.stderr)
            self.assertEqual(p.stdout, "")

    def test_members_warnings_and_frozen_channels_are_reported(self):
        # Outside tester: a truncated member went through with exit 0 and nothing on stderr.
        with open(self.members[2], "rb") as f:
            head = f.read(30000)
        cut = os.path.join(self.dir, "cut.c3d")
        with open(cut, "wb") as f:
            f.write(head)
        p = run("compare", self.words[0], self.words[1], cut + ":cameras=99", "--by", "cameras",
                "--channels", "M1.x")
        self.assertIn("cut.c3d: warning: file holds", p.stderr)
        self.assertIn("s long; a step is tested only at the tau both", p.stderr)
        frozen = os.path.join(self.dir, "frozen.csv")
        with open(frozen, "w") as f:
            f.write("M1.x,M1.y,M1.z\n" + "1.5,2.5,3.5\n" * 16384)
        p = run("compare", self.words[0], frozen + ":cameras=99", "--by", "cameras",
                "--channels", "M1.x", "--rate", "120", "--unit", "mm")
        self.assertIn("frozen.csv: channel M1.x has no non-zero deviation", p.stderr)

    def test_what_the_test_covers_is_said(self):
        # Outside tester: --categorical printed a "0 comparisons" test line, and --taus decade
        # narrowed the test without a word.
        p = run("compare", *self.words[:3], "--by", "cameras", "--channels", "M1.x",
                "--categorical")
        self.assertIn("no more-is-worse test (--categorical", p.stdout)
        self.assertNotIn("comparisons", p.stdout)
        p = run("compare", *self.words[:3], "--by", "cameras", "--channels", "M1.x",
                "--taus", "decade")
        self.assertIn("uses the octave tau among the analysed ones (--taus decade)", p.stderr)

    def test_simulate_family_refuses_a_name_twice(self):
        path = os.path.join(self.dir, "twice.json")
        with open(path, "w") as f:
            json.dump([{"name": "x", "h_0": 1e-6}, {"name": "x", "h_0": 2e-6}], f)
        p = run("simulate", "--family", path, "--duration", "10", "-o",
                os.path.join(self.dir, "twice"), check=False)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("'x' is taken by an earlier member", p.stderr)

    def test_svg_legend_in_label_order_with_units(self):
        svg = os.path.join(self.dir, "study.svg")
        run("compare", *self.words, "--by", "cameras", "--channels", "M1.x", "--plot", svg)
        root = ET.parse(svg).getroot()
        ns = "{http://www.w3.org/2000/svg}"
        texts = ["".join(t.itertext()) for t in root.iter(ns + "text")]
        legend = [t for t in texts if t.startswith("cameras = ")]
        # The family's legend, then the q_c-T_c panel's: both in label order.
        self.assertEqual(legend, [f"cameras = {n}" for n in (2, 3, 4, 5, 6, 8, 10)] * 2)
        self.assertIn("T_c (s)", texts)
        self.assertIn("τ (s)", texts)
        self.assertIn("oadev (mm)", texts)
        self.assertEqual(len([p for p in root.iter(ns + "polygon") if p.get("class") == "band"]), 7)
        # DIR: one SVG per channel.
        out = os.path.join(self.dir, "plots")
        run("compare", *self.words[:3], "--by", "cameras", "--channels", "M1.x,M1.y",
            "--plot", out)
        self.assertEqual(sorted(os.listdir(out)), ["study-M1.x.svg", "study-M1.y.svg"])


if __name__ == "__main__":
    unittest.main()
