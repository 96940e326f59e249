#!/usr/bin/env bash
# ctest web_browser: installs playwright-core as package-lock.json pins it (npm ci, from the npm
# registry; never a browser: Debian's chromium from deploy/packages-test.txt is used) into
# WORK in the build tree, then runs web_test.mjs, web_pages_test.mjs, web_fixes_test.mjs and
# web_fixes2_test.mjs from the repository root.
#   tests/web/run.sh WORK   (env: MOCAPNOISED, MOCAPNOISE_CLI, SCREENSHOTS)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=${1:?usage: run.sh WORK_DIR}
for tool in node npm; do
  command -v "$tool" >/dev/null || { echo "web_browser: $tool is missing (Node.js 20 or later)" >&2; exit 1; }
done
[[ -x ${CHROMIUM:-/usr/bin/chromium} ]] || { echo "web_browser: ${CHROMIUM:-/usr/bin/chromium} is missing (scripts/setup.sh installs Debian's chromium)" >&2; exit 1; }
mkdir -p "$work"
cp "$here/package.json" "$here/package-lock.json" "$here/support.mjs" "$here/web_test.mjs" "$here/web_pages_test.mjs" \
  "$here/web_fixes_test.mjs" "$here/web_fixes2_test.mjs" "$work/"
export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
(cd "$work" && npm ci --no-audit --no-fund --loglevel=error)
cd "$here/../.."
# Every suite runs (each with a server of its own); any failing fails the test.
status=0
node "$work/web_test.mjs" || status=1
node "$work/web_pages_test.mjs" || status=1
node "$work/web_fixes_test.mjs" || status=1
node "$work/web_fixes2_test.mjs" || status=1
exit $status
