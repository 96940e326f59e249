"""Issue 12 acceptance 3 and 5 on the server: `compare --label ... --by` (CompareJobs) builds the
study of a room's finished jobs from their stored results. The same recordings give the same
study JSON and exit status as the local `compare` of the files; a room's token sees only its
room's jobs; failed jobs and jobs without the `by` label are reported as exclusions; bad
requests are INVALID_ARGUMENT with the reason. Real binaries on loopback."""

from hardening_support import *  # noqa: F401,F403 (the suites' shared helpers)

FAMILIES = os.path.join(harness.ROOT, "tests/data/study")
# Short members keep the suite fast; the study is the same code at any length.
DURATION_S = str(16384 / 120)
OPTS = ["--channels", "M1.x,M1.z", "--fit", "auto"]


def simulate_family(json_name, out_dir):
    """The family's files and their FILE:KEY=VALUE words (simulate --family)."""
    rc, out, err = harness.cli("simulate", "--family", os.path.join(FAMILIES, json_name),
                               "--duration", DURATION_S, "--markers", "1", "-o", out_dir)
    assert rc == 0, err
    return out.split()


def labels_of(word):
    return [kv for kv in word.rsplit(":", 1)[1].split(",")]


class JobStudyTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        tokens = os.path.join(cls.tmp.name, "tokens.json")
        write_tokens(tokens)
        cls.server = start_server("--tokens", tokens, workers=2)
        try:
            cls.good = simulate_family("t40_y1.json", os.path.join(cls.tmp.name, "good"))
            cls.bad = simulate_family("t40_y1_failing10.json", os.path.join(cls.tmp.name, "bad"))
            # Room a: the good family (set=good) and the failing one (set=bad); room b: the
            # failing family under the labels of room a's good one, so that a study that leaked
            # across rooms would change (members, values and its anomaly).
            cls.jobs_a = [cls.submit(w, "tok-a", ["set=good"]) for w in cls.good]
            cls.jobs_a += [cls.submit(w, "tok-a", ["set=bad"]) for w in cls.bad]
            cls.jobs_b = [cls.submit(w, "tok-b", ["set=good"]) for w in cls.bad[:3]]
            # A job that fails (not a recording) and one without the `by` label, both set=good.
            junk = os.path.join(cls.tmp.name, "junk.c3d")
            with open(junk, "wb") as f:
                f.write(b"not a c3d file at all" * 100)
            cls.failed = cls.submit(junk + ":cameras=11,type=T40", "tok-a", ["set=good"],
                                    expect=pb.JOB_STATE_FAILED)
            cls.unlabelled = cls.submit(cls.good[0].rsplit(":", 1)[0] + ":type=T40", "tok-a",
                                        ["set=good"])
            # Two members analysed differently (--data-type phase): not comparable.
            cls.submit(cls.good[0], "tok-a", ["set=mixed"])
            cls.submit(cls.good[1], "tok-a", ["set=mixed"],
                       opts=["--channels", "M1.x,M1.z", "--data-type", "phase"])
            # A 1 s member beside a 137 s one: the local compare's notes come through too.
            short = os.path.join(cls.tmp.name, "short.c3d")
            rc, _, err = harness.cli("simulate", "--h0", "2e-6", "--duration", "1", "--markers",
                                     "1", "-o", short)
            assert rc == 0, err
            cls.short_words = [cls.good[0], short + ":cameras=11,type=T40"]
            for w in cls.short_words:
                cls.submit(w, "tok-a", ["set=short"])
            cls.dups = [cls.submit(cls.good[0].rsplit(":", 1)[0] + f":cameras={k}", "tok-a",
                                   ["set=dup"]) for k in (1, 2)]
            # Categorical labels with control characters.
            for k, w in enumerate(cls.good[:2]):
                cls.submit(w.rsplit(":", 1)[0] + f":cameras={k},kind=\x1b[31mred{k}\nx", "tok-a",
                           ["set=weird"])
        except BaseException:
            cls.tearDownClass()
            raise

    @classmethod
    def submit(cls, word, token, extra, expect=pb.JOB_STATE_SUCCEEDED, opts=OPTS):
        """Submits FILE:KEY=VALUE... with the extra labels; the job's name once it is final."""
        path = word.rsplit(":", 1)[0]
        labels = [a for kv in labels_of(word) + extra for a in ("--label", kv)]
        rc, out, err = cls.server.cli("submit", path, *labels, *opts, "--json",
                                      env={"MOCAPNOISE_TOKEN": token})
        assert rc == 0, (word, rc, err)
        name = json.loads(out)["name"]
        ch, stub = stub_for(cls.server.addr)
        with ch:
            job = wait_final(stub, name, token=token)
        assert job.state == expect, (word, job)
        return name

    @classmethod
    def tearDownClass(cls):
        cls.server.shutdown()
        cls.tmp.cleanup()

    def remote(self, *args, token="tok-a"):
        return self.server.cli("compare", *args, env={"MOCAPNOISE_TOKEN": token})

    def local(self, words, *args):
        return harness.cli("compare", *words, *args)

    def test_same_study_as_local_compare(self):
        for name, words in (("good", self.good), ("bad", self.bad)):
            with self.subTest(family=name):
                lrc, lout, lerr = self.local(words, "--by", "cameras", "--json", *OPTS)
                rrc, rout, rerr = self.remote("--label", "set=" + name, "--label", "type=T40",
                                              "--by", "cameras", "--json",
                                              "--channels", "M1.x,M1.z")
                self.assertIn(lrc, (0, 8), lerr)
                self.assertEqual(rrc, lrc, rerr)
                local, remote = json.loads(lout), json.loads(rout)
                # The job's labels are all it was submitted with, set= too.
                for m in remote["members"]:
                    self.assertEqual(m["labels"].pop("set"), name)
                self.assertEqual(remote, local)
        # The planted fault is found through the server as locally.
        self.assertEqual(self.remote("--label", "set=bad", "--by", "cameras")[0], 8)

    def test_room_isolation(self):
        # Room b's token: its three jobs only, although room a has jobs with the same labels.
        rc, out, err = self.remote("--label", "set=good", "--by", "cameras", "--json",
                                   token="tok-b")
        self.assertIn(rc, (0, 8), err)
        study = json.loads(out)
        self.assertEqual([m["value"] for m in study["members"]], [3, 4, 5])  # the failing family starts at 3
        rc, _, err = self.remote("--label", "set=good", "--by", "cameras", "--room", "room-a",
                                 token="tok-b")
        self.assertEqual(rc, 4, err)  # not allowed (README "Exit status for hooks")
        self.assertIn("PERMISSION_DENIED", err)
        self.assertIn("room-a", err)
        # The admin names the room, and sees what the room's token sees.
        admin = self.remote("--label", "set=good", "--by", "cameras", "--json", "--room",
                            "room-b", token="tok-admin")
        self.assertEqual(json.loads(admin[1]), study)
        # A room's read-only token may build its studies.
        self.assertIn(self.remote("--label", "set=good", "--by", "cameras",
                                  token="tok-b-ro")[0], (0, 8))

    def test_rpc_names_member_jobs_and_exclusions(self):
        ch, stub = stub_for(self.server.addr)
        with ch:
            req = pb.CompareJobsRequest(labels=["set=good"], by="cameras", channels=["M1.x"])
            study = stub.CompareJobs(req, metadata=md("tok-a"), timeout=60)
        doc = json.loads(study.study_json)
        self.assertEqual(doc["schema"], "mocapnoise.study/1")
        self.assertEqual([m["value"] for m in doc["members"]], [2, 3, 4, 5, 6, 8, 10])
        # jobs[] in the study's order: room a's first seven jobs were submitted 2..10.
        self.assertEqual(list(study.jobs), self.jobs_a[:7])
        excluded = "\n".join(study.excluded)
        self.assertEqual(len(study.excluded), 2, excluded)
        self.assertIn(self.failed + " (junk.c3d): FAILED", excluded)
        self.assertIn(self.unlabelled + " (t40_2.c3d): no label cameras", excluded)
        # The CLI says so on stderr.
        rc, _, err = self.remote("--label", "set=good", "--by", "cameras")
        self.assertIn("not a member: " + self.failed, err)

    def test_bad_requests(self):
        ch, stub = stub_for(self.server.addr)
        IA = grpc.StatusCode.INVALID_ARGUMENT
        cases = {
            "no label": (dict(labels=["set=none"], by="cameras"), "two or more SUCCEEDED"),
            "no by": (dict(labels=["set=good"]), "by: the label that orders"),
            "label shape": (dict(labels=["set"], by="cameras"), "is not key=value"),
            "label twice": (dict(labels=["set=good", "set=bad"], by="cameras"), "given twice"),
            "estimator": (dict(labels=["set=good"], by="cameras", estimator="xdev"), "xdev"),
            "not computed": (dict(labels=["set=good"], by="cameras", estimator="mdev"), "mdev"),
            "not numeric": (dict(labels=["set=good"], by="type"), "type"),
            "channel": (dict(labels=["set=good"], by="cameras", channels=["M9.q"]), "M9.q"),
            "min ratio": (dict(labels=["set=good"], by="cameras", min_ratio=0.5), "ratio"),
            "too many labels": (dict(labels=[f"k{i}=v" for i in range(17)], by="cameras"),
                                "at most 16"),
        }
        with ch:
            for what, (fields, words) in cases.items():
                with self.subTest(what):
                    code, details, _ = code_of(lambda: stub.CompareJobs(
                        pb.CompareJobsRequest(**fields), metadata=md("tok-a"), timeout=60))
                    self.assertEqual(code, IA, details)
                    self.assertIn(words, details)
            code, _, _ = code_of(lambda: stub.CompareJobs(
                pb.CompareJobsRequest(labels=["set=good"], by="cameras"), timeout=10))
            self.assertEqual(code, grpc.StatusCode.UNAUTHENTICATED)
        # CLI: analysis options that a study of jobs cannot apply, and members with --label.
        rc, _, err = self.remote("--label", "set=good", "--by", "cameras", "--fit", "auto")
        self.assertEqual(rc, 2)
        self.assertIn("--fit", err)
        rc, _, err = self.remote(self.good[0], self.good[1], "--label", "set=good", "--by",
                                 "cameras")
        self.assertEqual(rc, 2)
        self.assertIn("one or the other", err)
        rc, _, err = self.remote("--label", "set=none", "--by", "cameras")
        self.assertEqual(rc, 2, err)
        self.assertIn("found 0", err)

    def test_members_analysed_differently_are_refused(self):
        rc, _, err = self.remote("--label", "set=mixed", "--by", "cameras")
        self.assertEqual(rc, 2, err)
        self.assertIn("--data-type phase", err)
        self.assertIn("--data-type freq", err)
        self.assertIn("computed alike", err)

    def test_notes_as_the_local_compare_prints_them(self):
        _, _, local = self.local(self.short_words, "--by", "cameras", *OPTS)
        rc, _, remote = self.remote("--label", "set=short", "--by", "cameras")
        self.assertIn(rc, (0, 8), remote)
        notes = lambda err: sorted(l.split(": ", 1)[1].rsplit("/", 1)[-1] for l in
                                   err.splitlines() if "warning" in l or "note:" in l)
        self.assertIn("note: the members are 1 to 137 s long", remote)
        self.assertGreater(len(notes(remote)), 1, remote)
        # The same lines, the local ones naming paths where the server names file names.
        self.assertEqual(len(notes(remote)), len(notes(local)), (remote, local))

    def test_table_escapes_labels_and_tells_same_named_jobs_apart(self):
        rc, out, err = self.remote("--label", "set=weird", "--by", "kind", "--categorical")
        self.assertEqual(rc, 0, err)
        self.assertNotIn("\x1b", out)
        self.assertIn("\\x1b[31mred0", out)
        rc, out, err = self.remote("--label", "set=dup", "--by", "cameras", "--json")
        self.assertIn(rc, (0, 8), err)
        names = [m["name"] for m in json.loads(out)["members"]]
        self.assertEqual(names, [f"t40_2.c3d ({n})" for n in self.dups])

    def test_concurrent_studies_are_bounded_and_answered(self):
        ch, stub = stub_for(self.server.addr)
        req = pb.CompareJobsRequest(labels=["set=good"], by="cameras")
        with ch:
            futures = [stub.CompareJobs.future(req, metadata=md("tok-a"), timeout=120)
                       for _ in range(24)]
            codes = [code_of(f.result)[0] for f in futures]
            # The server stays up and answers the next one.
            after = stub.CompareJobs(req, metadata=md("tok-a"), timeout=60)
        self.assertEqual(set(codes) - {OK, RE}, set(), codes)
        self.assertGreaterEqual(codes.count(OK), 8, codes)
        self.assertEqual(len(after.jobs), 7)


if __name__ == "__main__":
    unittest.main(verbosity=2)
