#!/usr/bin/env bash
# The test command: installs, builds, runs every test (ctest), then a short fuzz run of each reader.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/build.sh"
ctest --test-dir "$here/build" --output-on-failure -j "${JOBS:-2}"
"$here/scripts/fuzz.sh" "${FUZZ_SECONDS:-10}"
