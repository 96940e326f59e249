#!/usr/bin/env bash
# The service tests against a ThreadSanitizer build of mocapnoised and the CLI (build-tsan/).
# Debian's gRPC is not instrumented, so TSan reports races on gRPC's own call objects (their
# hand-over between gRPC threads goes through atomics TSan cannot see). The tests run with
# reports written to files (exitcode=0: the tests judge behaviour), and
# tests/tools/tsan_reports.py then fails the run on any report that involves our code.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$here/build-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAPNOISE_SANITIZE_THREAD=ON -DMOCAPNOISE_BUILD_BENCHMARKS=OFF "${launcher[@]}"
cmake --build "$here/build-tsan" -j "${JOBS:-2}" --target mocapnoised mocapnoise mocapnoise_python_stubs
reports="$here/build-tsan/tsan-reports"
rm -rf "$reports" && mkdir -p "$reports"
export TSAN_OPTIONS="exitcode=0 log_path=$reports/tsan second_deadlock_stack=1 ${TSAN_OPTIONS:-}"
export MOCAPNOISE_TEST_TIME_SCALE=${MOCAPNOISE_TEST_TIME_SCALE:-10}
status=0
ctest --test-dir "$here/build-tsan" --output-on-failure -j "${JOBS:-2}" --timeout 900 \
  -R "^service_(api|security|bad_input|hardening)$" || status=$?
/usr/bin/python3 "$here/tests/tools/tsan_reports.py" "$reports" || status=1
exit $status
