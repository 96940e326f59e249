#!/usr/bin/env bash
# The whole job a lab runs: a 9 h two-marker static recording at 120 Hz (7 channels: x, y, z
# of both markers and their distance) through Hampel, OADEV, PSD and the noise-model fit.
# Prints wall time and peak memory of `mocapnoise analyze`. Usage: bench/whole_job.sh [BUILD]
set -euo pipefail
build=${1:-build}
cli="$build/client/mocapnoise"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# T40 y1 'All' row (Table A1 b, cleaned), 9 h = 3 888 000 frames, Vicon's 0.01 mm int16 storage.
"$cli" simulate --h0 1.4e-6 --hm2 4.59e-8 --gm 1.58e-2,0.1 --gm 4.72e-3,1.0 --sin 1.75e-3,0.05 \
  --duration 32400 --rate 120 --markers 2 --storage int16 --seed 9 -o "$tmp/9h.c3d" 2>/dev/null
echo "input: $(du -h "$tmp/9h.c3d" | cut -f1) C3D, 3888000 frames x 2 markers, $(nproc) cores"
for run in 1 2 3; do
  /usr/bin/time -f "run $run: wall %e s, peak RSS %M KiB, user %U s, sys %S s" \
    "$cli" analyze "$tmp/9h.c3d" --fit auto --psd --json -o "$tmp/out.json"
done
/usr/bin/python3 - "$tmp/out.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for ch in j["channels"]:
    f = ch["fit"]
    print(f'{ch["name"]:12} fit {f["gm"]} GM + {f["sin"]} sin, {f["termination"]}, {f["seconds"]:.3f} s, '
          f'h_0 {f["h_0"]:.3g}, lines {[round(p["f_hz"], 4) for p in ch["psd"]["peaks"]][:3]}')
PY
