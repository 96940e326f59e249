#!/usr/bin/env bash
# Fails if a tracked (or new, not ignored) source file is over MAX_LINES (default 600) lines:
# a file that long does several jobs (split it by concept). Function length (120 lines outside
# tests) is clang-tidy's readability-function-size, run by scripts/tidy.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
max_lines=${MAX_LINES:-600}
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- \
  '*.cc' '*.h' '*.py' '*.sh' '*.js' '*.html' '*.proto' '*.cmake' 'CMakeLists.txt' '*/CMakeLists.txt' .ci/run)
if ((${#files[@]} == 0)); then
  echo "check-sizes: no source files tracked" >&2
  exit 1
fi
over=0
for f in "${files[@]}"; do
  [[ -f $f ]] || continue # deleted in the work tree, not yet in the index
  n=$(wc -l <"$f")
  if ((n > max_lines)); then
    echo "check-sizes: $f has $n lines (limit $max_lines)" >&2
    over=$((over + 1))
  fi
done
if ((over)); then
  echo "check-sizes: $over files over $max_lines lines: split them by concept" >&2
  exit 1
fi
echo "check-sizes: ${#files[@]} files, none over $max_lines lines"
