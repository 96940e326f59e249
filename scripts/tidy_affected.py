#!/usr/bin/python3
"""Prints the translation units of ours whose clang-tidy result can differ from BASE's.

Usage: tidy_affected.py REPO BUILD BASE

A unit is affected when its own source or any file it includes (ninja's dependency log of the
build in BUILD) changed between BASE and the work tree. Units the build lists without building
(no dependency record) are always affected. Prints ALL instead of a list when the change can
reach every unit in ways the dependency log does not show: a .clang-tidy, a CMakeLists.txt or
cmake/ file (flags, generated headers), a .proto, or this script and scripts/tidy.sh (not the
baseline scripts/tidy-clean-at); also when BASE is not an ancestor of HEAD or the log is missing.
"""
import json
import os
import shlex
import subprocess
import sys

EVERYTHING = ("/.clang-tidy", "CMakeLists.txt", ".cmake", ".in", ".proto")
OURS = ("core/", "server/", "client/", "proto/api/", "tests/", "bench/", "fuzz/")


def git(repo, *args):
    return subprocess.run(["git", "-C", repo, *args], check=True, capture_output=True,
                          text=True).stdout


def changed_files(repo, base):
    """Repository paths changed from BASE to the work tree (committed or not, and untracked)."""
    paths = set(git(repo, "diff", "--name-only", base, "--").split())
    paths |= set(git(repo, "ls-files", "--others", "--exclude-standard").split())
    return paths


def dependencies(build):
    """Object file -> the absolute paths it was compiled from (ninja -t deps)."""
    out = subprocess.run(["ninja", "-C", build, "-t", "deps"], check=True, capture_output=True,
                         text=True).stdout
    deps, current = {}, None
    for line in out.splitlines():
        if not line.strip():
            current = None
        elif not line.startswith(" "):
            current = line.split(":", 1)[0]
            deps[current] = set()
        elif current is not None:
            deps[current].add(os.path.normpath(os.path.join(build, line.strip())))
    return deps


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    repo, build, base = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), sys.argv[3]
    if subprocess.run(["git", "-C", repo, "merge-base", "--is-ancestor", base, "HEAD"],
                      capture_output=True).returncode != 0:
        print("ALL")
        return
    changed = changed_files(repo, base)
    tidy_scripts = ("scripts/tidy.sh", "scripts/tidy_affected.py")
    if any(("/" + p).endswith(EVERYTHING) or p.startswith("cmake/") or p in tidy_scripts
           for p in changed):
        print("ALL")
        return
    changed_abs = {os.path.join(repo, p) for p in changed}
    deps = dependencies(build)
    if not deps:
        print("ALL")
        return
    with open(os.path.join(build, "compile_commands.json")) as f:
        units = json.load(f)
    affected = []
    for unit in units:
        source = os.path.normpath(os.path.join(unit["directory"], unit["file"]))
        if not os.path.relpath(source, repo).startswith(OURS):
            continue
        args = shlex.split(unit["command"]) if "command" in unit else unit["arguments"]
        obj = args[args.index("-o") + 1] if "-o" in args else None
        record = deps.get(obj)
        if record is None or source in changed_abs or record & changed_abs:
            affected.append(source)
    print("\n".join(sorted(set(affected))))


if __name__ == "__main__":
    main()
