#!/usr/bin/env bash
# The whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/).
# Any report aborts the test that triggered it (-fno-sanitize-recover=all).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$here/build-asan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOCAPNOISE_SANITIZE=ON \
  -DMOCAPNOISE_BUILD_BENCHMARKS=OFF "${launcher[@]}"
cmake --build "$here/build-asan" -j "${JOBS:-2}"
# Sanitized binaries run several times slower: the service tests scale their waits by this.
# The sanitized CLI and server start and answer several times slower than 2.5 s allows.
export MOCAPNOISE_CONNECT_TIMEOUT=${MOCAPNOISE_CONNECT_TIMEOUT:-30}
export MOCAPNOISE_TEST_TIME_SCALE=${MOCAPNOISE_TEST_TIME_SCALE:-5}
# golden_analysis compares JSON to the last bit of the Release build's arithmetic (-O3
# vectorises the sums in another order than this -O2 build); every other numeric test holds
# the sanitized build to its tolerance.
ctest --test-dir "$here/build-asan" --output-on-failure -j "${JOBS:-2}" --timeout 900 -E '^golden_analysis$'
