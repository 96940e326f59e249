#!/usr/bin/env bash
# The main job, end to end: builds mocapnoise, simulates a 4.9 h static two-marker recording
# from the paper's T40 'All' coefficients (Table A1 b, cleaned), analyses it with the noise-model
# fit, prints the table and writes an SVG plot. Pass a recording of your own to analyse that
# instead: scripts/demo.sh capture.c3d [analyze options...]. Its channels are the first
# marker's z axis and, with two or more markers, the distance of the first two (whatever the
# markers are called), unless the options name --channels. With --json, standard output is
# the analysis JSON alone (the plot's path goes to standard error). MOCAPNOISE_CLI names an
# already built CLI to use instead of building (the README test sets it).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
if [[ -n ${MOCAPNOISE_CLI:-} ]]; then
  cli=$MOCAPNOISE_CLI
else
  "$here/scripts/build.sh" >/dev/null
  cli="$here/build/client/mocapnoise"
fi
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
channels=()
if [[ " $* " != *" --channels"* ]]; then
  # The marker labels as `inspect` lists them (one per line after "labels").
  mapfile -t markers < <("$cli" inspect "$input" --json |
    sed -n '/"labels": \[$/,/\]/p' | sed -n 's/^ *"\(.*\)",\{0,1\}$/\1/p')
  if [[ ${#markers[@]} -ge 2 ]]; then
    channels=(--channels "${markers[0]}.z,dist(${markers[0]},${markers[1]})")
  elif [[ ${#markers[@]} -eq 1 ]]; then
    channels=(--channels "${markers[0]}.z")
  fi
fi
"$cli" analyze "$input" "${channels[@]}" --fit auto --plot "$out/fit.svg" "$@"
echo "plot: $out/fit.svg" >&2
