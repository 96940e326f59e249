#!/usr/bin/env bash
# The main job, end to end: builds mocapnoise, simulates a 4.9 h static two-marker recording
# from the paper's T40 'All' coefficients (Table A1 b, cleaned), analyses it with the noise-model
# fit, prints the table and writes an SVG plot. Pass a recording of your own to analyse that
# instead: scripts/demo.sh capture.c3d [analyze options...]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/build.sh" >/dev/null
cli="$here/build/client/mocapnoise"
out="${DEMO_DIR:-$here/build/demo}"
mkdir -p "$out"
if [[ $# -gt 0 && -f $1 ]]; then
  input=$1
  shift
else
  input="$out/t40_all.c3d"
  "$cli" simulate --h0 1.40e-6 --hm2 4.59e-8 --gm 1.58e-2,0.1 --gm 4.72e-3,1.0 --sin 1.75e-3,0.05 \
    --duration 17476 --rate 120 --markers 2 --storage int16 --seed 1 -o "$input"
fi
"$cli" analyze "$input" --channels 'M1.z,dist(M1,M2)' --fit auto --plot "$out/fit.svg" "$@"
echo "plot: $out/fit.svg"
