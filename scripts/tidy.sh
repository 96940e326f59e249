#!/usr/bin/env bash
# clang-tidy (.clang-tidy: bugprone, performance, modernize subsets) over the project's own
# sources in build/compile_commands.json (generated protobuf/gRPC code is not checked); fails
# on any finding. Needs a configured and built build/ (scripts/build.sh: the generated headers
# must exist). Optional arguments: regexes of the files to check (default: all of ours, with
# fuzz/reader_fuzz.cc and tests/consumer/consumer.cc, which the build lists in its database
# without building them: CMakeLists.txt, mocapnoise_tidy_fuzz and mocapnoise_tidy_consumer).
# Measured on 2 shared cores: 63 files, 8.5 min (7 min of CPU); JOBS (default 2) instances.
# The whole tree (about 280 units) took 20 min on CI's machine, so CI passes --since COMMIT
# with scripts/tidy-clean-at: only the units whose source or included files changed since a
# commit on which the whole tree was clean (scripts/tidy_affected.py; everything when a
# .clang-tidy, CMake file or .proto changed). After a clean whole-tree run, put its commit there.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${TIDY_BUILD_DIR:-$here/build}
if [[ ! -f $build/compile_commands.json ]]; then
  echo "tidy: $build/compile_commands.json is missing: run scripts/build.sh first" >&2
  exit 2
fi
since=
if [[ ${1:-} == --since ]]; then
  since=${2:?--since needs a commit}
  shift 2
fi
files=("$@")
if [[ -n $since ]]; then
  affected=$(/usr/bin/python3 "$here/scripts/tidy_affected.py" "$here" "$build" "$since")
  if [[ $affected == ALL ]]; then
    echo "tidy: the change since $since can reach every unit: checking the whole tree"
  elif [[ -z $affected ]]; then
    echo "tidy: no unit of ours changed since $since (clean there)"
    exit 0
  else
    echo "tidy: $(wc -l <<<"$affected") unit(s) changed since $since (clean there)"
    files=("^($(sed -e 's/[][\.^$*+?(){}|]/\\&/g' <<<"$affected" | paste -sd '|' -))\$")
  fi
fi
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
