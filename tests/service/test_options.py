"""Issue 16 item 5 / acceptance 3: one set of options everywhere. Every option that
`mocapnoise analyze --help` lists is accepted by `submit` and `stream` with the same word and
value type, and a remote job given it computes what the local run computes (a real server on
127.0.0.1). The options are read from the help text, so an option added to analyze is covered
without touching this test."""

import json
import os
import re
import tempfile
import unittest

import harness
from harness import FIXTURE, strip_volatile

# Values for options whose help shows no default and whose type alone does not give a
# meaningful one; any other option gets its default, or 1 for a number.
EXAMPLES = {"--channels": "M1.z,dist(M1,M2)", "--rate": "120", "--tau0": "0.00833333333333",
            "--gm": "1", "--sin": "0", "--bootstrap": "20", "--fit": "auto",
            "--dynamic": "60,15"}
OUTPUT_OPTIONS = ("--json", "--csv", "--output", "--plot")
PARSE_ERROR = "Run with --help for more information"


def help_options(command):
    """{long option: value type or None for a flag} from `mocapnoise COMMAND --help`."""
    rc, out, err = harness.cli(command, "--help")
    assert rc == 0, err
    options, defaults = {}, {}
    for line in out.splitlines():
        # "  --taus TEXT=octave   help", "  -o,--output TEXT   help", "  --psd   help"
        # (the type follows the name after one space; the help text comes after two or more)
        m = re.match(r"^\s+(?:-\w,\s*)?(--[\w-]+)(?: ([A-Z][A-Z:]*)(?:=(\S+))?)?(?:\s{2,}|$)",
                     line)
        if m and m.group(1) != "--help":
            options[m.group(1)] = m.group(2)
            if m.group(3) is not None:
                defaults[m.group(1)] = m.group(3)
    return options, defaults


class OptionParity(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = harness.Server().start()
        cls.analyze, cls.defaults = help_options("analyze")
        cls.tmp = tempfile.mkdtemp(prefix="mocapnoise-options-")

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def test_help_lists_every_analyze_option(self):
        self.assertGreater(len(self.analyze), 20, self.analyze)
        for option in ("--tau0", "--rate", "--plot", "--csv", "--output", "--json"):
            self.assertIn(option, self.analyze)
        for command in ("submit", "stream"):
            theirs, _ = help_options(command)
            for option, kind in self.analyze.items():
                self.assertIn(option, theirs, f"{command} lacks analyze's {option}")
                self.assertEqual(theirs[option], kind, f"{command} {option} takes another type")

    def value(self, option, kind, tag):
        if option == "--output":
            return os.path.join(self.tmp, f"{tag}.out")
        if option == "--plot":
            return os.path.join(self.tmp, f"{tag}.svg")
        if option in EXAMPLES:
            return EXAMPLES[option]
        if option in self.defaults and self.defaults[option] != "":
            return self.defaults[option]
        return "1" if kind in ("INT", "UINT", "FLOAT") else "x"

    def run_with(self, command, option, kind):
        """Runs analyze|submit|stream on the fixture with the option; returns (rc, stdout,
        stderr, output file or None)."""
        words = [option] if kind is None else [option, self.value(option, kind, command)]
        base = ["--channels", "M1.z"] if option != "--channels" else []
        if option not in ("--json", "--csv"):
            base.append("--json")
        if command != "analyze":
            base.append("--wait")
        rc, out, err = self.server.cli(command, FIXTURE, *base, *words)
        self.assertNotIn(PARSE_ERROR, err, f"{command} does not take {' '.join(words)}")
        path = words[1] if option in ("--output", "--plot") else None
        return rc, out, err, path

    def test_remote_commands_take_and_honour_each_option(self):
        for option, kind in self.analyze.items():
            with self.subTest(option=option):
                a_rc, a_out, a_err, a_path = self.run_with("analyze", option, kind)
                for command in ("submit", "stream"):
                    rc, out, err, path = self.run_with(command, option, kind)
                    if a_rc != 0:
                        # Refused locally (a bad value): refused remotely too, as the request
                        # (2) or as the job (3).
                        self.assertIn(rc, (2, 3), f"{command} {option}: {err}")
                        continue
                    self.assertEqual(rc, 0, f"{command} {option}: {err}")
                    self.compare(option, command, a_out, out, a_path, path)

    def compare(self, option, command, local, remote, local_path, remote_path):
        if option == "--plot":
            self.assertIn("<svg", open(remote_path).read())
            local, remote = json.loads(local), json.loads(remote)
        elif option == "--output":
            local = json.loads(open(local_path).read())
            remote = json.loads(open(remote_path).read())
        elif option == "--csv":
            self.assertTrue(remote.startswith("channel,estimator,m,tau_s,"), remote[:200])
            if command == "submit":
                self.assertEqual(remote, local)
            return
        else:
            local, remote = json.loads(local), json.loads(remote)
        if command == "submit":  # a stream's job sees NaN frames, not the file: results compared
            self.assertEqual(strip_volatile(remote), strip_volatile(local), option)  # by test_api

    def test_csv_and_plot_imply_waiting(self):
        svg = os.path.join(self.tmp, "implied.svg")
        rc, out, err = self.server.cli("submit", FIXTURE, "--channels", "M1.z", "--csv", "--plot",
                                       svg)
        self.assertEqual(rc, 0, err)
        self.assertTrue(out.startswith("channel,estimator,"), out[:200])
        self.assertIn("<svg", open(svg).read())


if __name__ == "__main__":
    unittest.main(verbosity=2)
