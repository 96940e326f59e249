#!/bin/sh
# Post-trial hook for a capture pipeline that runs a command after each trial (Vicon Nexus
# "Run external program", a Shogun post-capture script, a cron job ...). Submits the newest
# export, waits for the analysis, writes the result next to the file, and exits non-zero when
# the analysis failed (3), the server could not be reached (4) or was busy (5), or when the
# recording is not static (6: markers moved more than --static-limit; the result is written,
# with static_check.verdict "not_static", but it measures motion, not noise).
#   MOCAPNOISE_SERVER=lab-server:50051 MOCAPNOISE_TOKEN_FILE=/etc/mocapnoise/room-a.token \
#   MOCAPNOISE_TLS_CA=/etc/mocapnoise/ca.pem post-trial.sh /data/exports
set -eu
dir=${1:?usage: post-trial.sh EXPORT_DIR}
latest=$(ls -t "$dir"/*.c3d 2>/dev/null | head -n 1)
[ -n "$latest" ] || { echo "post-trial: no .c3d in $dir" >&2; exit 2; }
# Re-running the hook for the same file returns the same job (request ids derive from the
# file), so retries are safe.
exec mocapnoise submit "$latest" --label trial="$(basename "$latest" .c3d)" \
  --wait --json > "${latest%.c3d}.noise.json"
