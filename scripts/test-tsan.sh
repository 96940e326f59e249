#!/usr/bin/env bash
# The service tests against a ThreadSanitizer build of mocapnoised and the CLI (build-tsan/).
# Debian's gRPC is not instrumented: TSan sees its mutexes (pthread interceptors) but not its
# atomics, so reports whose stacks lie wholly inside libgrpc are suppressed
# (tests/tsan.supp); any report with a frame of ours fails the test (halt_on_error).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$here/build-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DMOCAPNOISE_SANITIZE_THREAD=ON -DMOCAPNOISE_BUILD_BENCHMARKS=OFF "${launcher[@]}"
cmake --build "$here/build-tsan" -j "${JOBS:-2}" --target mocapnoised mocapnoise mocapnoise_python_stubs
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$here/tests/tsan.supp ${TSAN_OPTIONS:-}"
ctest --test-dir "$here/build-tsan" --output-on-failure -j "${JOBS:-2}" --timeout 900 \
  -R "^service_(api|security|bad_input|hardening)$"
