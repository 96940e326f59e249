#!/bin/sh
# Post-trial hook for a capture pipeline that runs a command after each trial (Vicon Nexus
# "Run external program", a Shogun post-capture script, a cron job ...) on the machine that
# sees the export folder. Submits the newest export, waits for the analysis and writes it to
# TRIAL.noise.json next to the file. The result is written to a temporary file and renamed
# only when the analysis succeeded, so TRIAL.noise.json holds an analysis or its previous
# content, never a job object or a half-written file. Exit status: that of `mocapnoise submit`
# (3 the analysis failed, 4 the server could not be reached, 5 busy, 2 invalid input, also
# a job the server failed on its input); 6
# when the recording is not static (markers moved more than --static-limit): its analysis is
# written, with static_check.verdict "not_static", but it measures motion, not noise; 9 when
# the room check alerted (the noise is above the room's baseline): its analysis is written,
# with room_check.verdict "alert", and the session is the one to look at before the next.
#   MOCAPNOISE_SERVER=lab-server:50051 MOCAPNOISE_TOKEN_FILE=/etc/mocapnoise/room-a.token \
#   MOCAPNOISE_TLS_CA=/etc/mocapnoise/ca.pem post-trial.sh /data/exports
# MOCAPNOISE names the CLI (default: mocapnoise on PATH).
set -eu
dir=${1:?usage: post-trial.sh EXPORT_DIR}
cli=${MOCAPNOISE:-mocapnoise}
latest=
for f in "$dir"/*.c3d; do
  [ -f "$f" ] || continue
  if [ -z "$latest" ] || [ -n "$(find "$f" -prune -newer "$latest")" ]; then latest=$f; fi
done
[ -n "$latest" ] || { echo "post-trial: no .c3d in $dir" >&2; exit 2; }
out="${latest%.c3d}.noise.json"
tmp="$out.tmp.$$"
trap 'rm -f "$tmp"' EXIT
# Re-running the hook for the same file returns the same job (request ids derive from the
# file), so retries are safe.
status=0
"$cli" submit "$latest" --label trial="$(basename "$latest" .c3d)" --wait --json >"$tmp" ||
  status=$?
# 6 and 9 are analyses that say something is wrong with the session: kept, like a 0.
if [ "$status" -ne 0 ] && [ "$status" -ne 6 ] && [ "$status" -ne 9 ]; then
  # A failed job prints the job (with its error) instead of an analysis: show it, keep $out.
  [ -s "$tmp" ] && cat "$tmp" >&2
  echo "post-trial: $latest: not analysed (exit $status); $out left as it was" >&2
  exit "$status"
fi
if ! grep -q '"schema": *"mocapnoise.analysis/' "$tmp"; then
  echo "post-trial: $latest: the server's answer is not an analysis; $out left as it was" >&2
  exit 1
fi
mv -f "$tmp" "$out"
case $status in
  6) echo "post-trial: $latest: not static (markers moved); analysis written to $out" >&2 ;;
  9) echo "post-trial: $latest: ALERT, the noise is above the room's baseline (see the check" \
       "above); analysis written to $out" >&2 ;;
esac
exit "$status"
