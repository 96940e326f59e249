#!/usr/bin/env bash
# clang-tidy (.clang-tidy: bugprone, performance, modernize subsets) over the project's own
# sources in build/compile_commands.json (generated protobuf/gRPC code is not checked); fails
# on any finding. Needs a configured and built build/ (scripts/build.sh: the generated headers
# must exist). Optional arguments: regexes of the files to check (default: all of ours, with
# fuzz/reader_fuzz.cc and tests/consumer/consumer.cc, which the build lists in its database
# without building them: CMakeLists.txt, mocapnoise_tidy_fuzz and mocapnoise_tidy_consumer).
# Measured on 2 shared cores: 63 files, 8.5 min (7 min of CPU); JOBS (default 2) instances.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${TIDY_BUILD_DIR:-$here/build}
if [[ ! -f $build/compile_commands.json ]]; then
  echo "tidy: $build/compile_commands.json is missing: run scripts/build.sh first" >&2
  exit 2
fi
files=("$@")
if ((${#files[@]} == 0)); then
  # Ours, minus scripts/tidy-pending.txt (known findings in code being moved elsewhere).
  skip=$(sed -e 's/#.*//' -e 's/[[:space:]]*$//' -e '/^$/d' -e 's/\./\\./g' "$here/scripts/tidy-pending.txt" |
         paste -sd '|' -)
  files=("^$here/(?!(${skip:-^})\$)(core|server|client|proto/api|tests|bench|fuzz)/.*\.cc\$")
fi
log=$build/tidy.log
start=$SECONDS
# -Wno-unknown-warning-option: the database holds GCC's flags (e.g. -Wno-restrict).
status=0
run-clang-tidy -p "$build" -j "${JOBS:-2}" -quiet -extra-arg=-Wno-unknown-warning-option \
  "${files[@]}" 2>&1 | sed -E 's/\x1b\[[0-9;]*m//g' >"$log" || status=$?
findings=$(grep -cE '^[^ ]+:[0-9]+:[0-9]+: (warning|error):' "$log" || true)
if ((status != 0 || findings != 0)); then
  grep -E -A3 '^[^ ]+:[0-9]+:[0-9]+: (warning|error):' "$log" || tail -40 "$log"
  echo "tidy: $findings findings (exit $status) in $((SECONDS - start)) s; full log $log" >&2
  exit 1
fi
echo "tidy: clean ($(grep -cE '^[^ ]*clang-tidy[-0-9]* ' "$log" || true) files) in $((SECONDS - start)) s"
