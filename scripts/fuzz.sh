#!/usr/bin/env bash
# Builds the reader fuzz targets with clang (build-fuzz/) and runs each for SECONDS (default
# 10; the reliability suite uses minutes). Seeds: the repository's fixture and, when present,
# ../shared/refdata. Findings are written to build-fuzz/findings/ and make this script fail.
set -euo pipefail
seconds=${1:-10}
here=$(cd "$(dirname "$0")/.." && pwd)
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
CXX=clang++ cmake -S "$here" -B "$here/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAPNOISE_BUILD_FUZZERS=ON -DBUILD_TESTING=OFF -DMOCAPNOISE_BUILD_CLIENT=OFF -DMOCAPNOISE_BUILD_SERVICE=OFF \
  -DMOCAPNOISE_BUILD_BENCHMARKS=OFF "${launcher[@]}" >/dev/null
cmake --build "$here/build-fuzz" -j "${JOBS:-2}" >/dev/null
ref="$here/../shared/refdata"
mkdir -p "$here/build-fuzz/findings"
status=0
for reader in c3d csv trc series; do
  corpus="$here/build-fuzz/corpus/$reader"
  mkdir -p "$corpus"
  case $reader in
    c3d) # Small real files only: a 0.5 MB seed slows ASan-instrumented runs tenfold.
         [[ -d $ref/c3d ]] && for f in Eb015pi Eb015vi Eb015si TESTDPI MACsample; do
           cp -n "$ref/c3d/$f.c3d" "$corpus/" 2>/dev/null || true; done
         head -c 4096 "$here/tests/data/static_two_markers.c3d" > "$corpus/fixture_head.c3d" ;;
    csv) printf 'Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2,3\n2,0,,,\n' > "$corpus/vicon.csv"
         printf 't,A.x,A.y,A.z\n0,1,2,3\n0.01,1,2,3\n' > "$corpus/plain.csv" ;;
    trc) printf 'PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tUnits\n100\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n' > "$corpus/a.trc" ;;
    series) [[ -d $ref/frequency-stability ]] && head -c 20000 "$ref/frequency-stability/phasedat/PHASE.DAT" > "$corpus/phase.dat"
            printf '# c\n1\n2\nnan\n3\n' > "$corpus/s.txt" ;;
  esac
  log="$here/build-fuzz/fuzz_$reader.log"
  if ! "$here/build-fuzz/fuzz/fuzz_$reader" "$corpus" -max_total_time="$seconds" -rss_limit_mb=2048 \
      -max_len=262144 -artifact_prefix="$here/build-fuzz/findings/$reader-" -print_final_stats=1 >"$log" 2>&1; then
    echo "fuzz_$reader: FINDING (see $log and build-fuzz/findings/)"
    tail -30 "$log"
    status=1
  fi
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
  echo "fuzz_$reader: ${seconds}s, $execs executions, corpus $(ls "$corpus" | wc -l) inputs"
done
exit $status
