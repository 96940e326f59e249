#!/usr/bin/env bash
# The main job: builds mocapnoise, then analyses a real C3D recording that ships in the repository.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/build.sh" >/dev/null
"$here/build/client/mocapnoise" analyze "$here/tests/data/static_two_markers.c3d" "$@"
