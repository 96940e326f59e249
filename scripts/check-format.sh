#!/usr/bin/env bash
# Fails if a tracked (or new, not ignored) C++ file (.cc, .h) differs from what clang-format
# (.clang-format) makes of it. Fix: git ls-files '*.cc' '*.h' | xargs clang-format -i
set -euo pipefail
cd "$(dirname "$0")/.."
clang_format=${CLANG_FORMAT:-clang-format}
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- '*.cc' '*.h')
if ((${#files[@]} == 0)); then
  echo "check-format: no C++ files tracked" >&2
  exit 1
fi
if ! printf '%s\0' "${files[@]}" | xargs -0 -n 50 "$clang_format" --dry-run -Werror; then
  echo "check-format: the files above are not formatted (clang-format -i FILE...)" >&2
  exit 1
fi
echo "check-format: ${#files[@]} files formatted ($("$clang_format" --version))"
