#!/usr/bin/env bash
# Configures and builds mocapnoise into build/ (Release, ccache when present).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# MOCAPNOISE_CMAKE_ARGS: extra cache settings (CI passes -DMOCAPNOISE_REQUIRE_REFDATA=ON).
read -r -a extra <<<"${MOCAPNOISE_CMAKE_ARGS:-}"
# compile_commands.json is for scripts/tidy.sh and editors.
cmake -S "$here" -B "$here/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_EXPORT_COMPILE_COMMANDS=ON \
  "${launcher[@]}" \
  "${extra[@]}" "$@"
cmake --build "$here/build" -j "${JOBS:-2}"
