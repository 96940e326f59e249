#!/usr/bin/python3
"""Golden output: the analysis JSON of the committed fixture, to the last bit.

`mocapnoise analyze tests/data/static_two_markers.c3d --json` three ways (plain, `--psd`,
`--fit auto --bootstrap 0`) must equal tests/data/golden/<case>.json exactly: every number
as the same double (Python's float repr is the shortest string that round-trips, so two
doubles that differ in the last bit print differently), every string and every list length.
Wall-clock fields ("seconds") are removed, and input.path is reduced to the file's name so
the test does not depend on how the fixture's path is spelled. A failure names the first
differing field (a JSON path such as channels[3].curves.oadev[7].dev) with both values.

The expected files were written by this build before any numeric change, on x86-64 with
AVX2 and FMA (the estimators take a vector path there; another path may round differently).
After a deliberate numeric change, regenerate them and say why in the commit:

    tests/golden_test.py --regenerate
"""

import json
import os
import subprocess
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.environ.get("MOCAPNOISE_CLI", os.path.join(ROOT, "build/client/mocapnoise"))
FIXTURE = os.path.join(ROOT, "tests/data/static_two_markers.c3d")
GOLDEN = os.path.join(ROOT, "tests/data/golden")
CASES = {
    "analyze": [],
    "analyze_psd": ["--psd"],
    "analyze_fit": ["--fit", "auto", "--bootstrap", "0"],
}
VOLATILE = {"seconds"}  # wall-clock time of a fit


def canonical(value):
    """The analysis without its wall-clock fields and with input.path as a bare file name."""
    if isinstance(value, dict):
        out = {k: canonical(v) for k, v in value.items() if k not in VOLATILE}
        if isinstance(out.get("input"), dict) and "path" in out["input"]:
            out["input"]["path"] = os.path.basename(out["input"]["path"])
        return out
    if isinstance(value, list):
        return [canonical(v) for v in value]
    return value


def first_difference(expected, actual, path="$"):
    """(path, expected, actual) of the first difference in document order, or None."""
    if type(expected) is not type(actual):
        return path, expected, actual
    if isinstance(expected, dict):
        for key in list(expected) + [k for k in actual if k not in expected]:
            if key not in actual or key not in expected:
                return (f"{path}.{key}", expected.get(key, "<absent>"),
                        actual.get(key, "<absent>"))
            found = first_difference(expected[key], actual[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(expected, list):
        for i, (e, a) in enumerate(zip(expected, actual)):
            found = first_difference(e, a, f"{path}[{i}]")
            if found:
                return found
        if len(expected) != len(actual):
            return f"{path} (length)", len(expected), len(actual)
        return None
    # repr: 0.1 and 0.1 + 1 ulp print differently, and so do 0.0 and -0.0.
    if repr(expected) != repr(actual):
        return path, expected, actual
    return None


def analyze(args):
    run = subprocess.run([CLI, "analyze", FIXTURE, "--json", *args], capture_output=True,
                         text=True, timeout=600, check=False)
    if run.returncode != 0:
        raise AssertionError(f"mocapnoise analyze {' '.join(args)} exited {run.returncode}: "
                             f"{run.stderr}")
    return canonical(json.loads(run.stdout))


def golden_path(case):
    return os.path.join(GOLDEN, case + ".json")


def cpu_note():
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            flags = next((line.split() for line in f if line.startswith("flags")), [])
    except OSError:
        return ""
    if "avx2" in flags and "fma" in flags:
        return ""
    return (" (note: the expected files come from a CPU with AVX2 and FMA; this one lacks "
            "them, and its scalar path may round differently)")


class GoldenAnalysis(unittest.TestCase):
    def check(self, case):
        with open(golden_path(case), encoding="utf-8") as f:
            expected = json.load(f)
        actual = analyze(CASES[case])
        found = first_difference(expected, actual)
        if found:
            path, want, got = found
            self.fail(f"{case}: first difference at {path}: expected {want!r}, got {got!r}"
                      f"{cpu_note()}. After a deliberate numeric change: "
                      f"tests/golden_test.py --regenerate")

    def test_analyze(self):
        self.check("analyze")

    def test_analyze_psd(self):
        self.check("analyze_psd")

    def test_analyze_fit(self):
        self.check("analyze_fit")


class FirstDifference(unittest.TestCase):
    """The comparison itself: it must see a last-bit change and name where it is."""

    def test_one_ulp_is_a_difference(self):
        a = {"channels": [{"dev": 0.1}, {"dev": 0.2}]}
        b = {"channels": [{"dev": 0.1}, {"dev": 0.2 + 2.8e-17}]}
        self.assertNotEqual(0.2, 0.2 + 2.8e-17)
        self.assertEqual(first_difference(a, b)[0], "$.channels[1].dev")
        self.assertIsNone(first_difference(a, json.loads(json.dumps(a))))

    def test_signed_zero_type_and_length(self):
        self.assertEqual(first_difference({"x": 0.0}, {"x": -0.0})[0], "$.x")
        self.assertEqual(first_difference({"x": 1}, {"x": 1.0})[0], "$.x")
        self.assertEqual(first_difference({"x": [1]}, {"x": [1, 2]})[0], "$.x (length)")
        self.assertEqual(first_difference({"x": 1}, {"x": 1, "y": 2})[0], "$.y")

    def test_wall_clock_fields_are_ignored(self):
        self.assertEqual(canonical({"fit": {"seconds": 0.3, "bic": 1.5}}), {"fit": {"bic": 1.5}})
        self.assertEqual(canonical({"input": {"path": "/a/b/c.c3d"}}), {"input": {"path": "c.c3d"}})


def regenerate():
    os.makedirs(GOLDEN, exist_ok=True)
    for case, args in CASES.items():
        with open(golden_path(case), "w", encoding="utf-8") as f:
            json.dump(analyze(args), f, indent=1, sort_keys=True)
            f.write("\n")
        print("wrote", golden_path(case))


if __name__ == "__main__":
    if sys.argv[1:] == ["--regenerate"]:
        regenerate()
    else:
        unittest.main()
