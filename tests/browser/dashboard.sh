#!/bin/sh
# tests/browser/dashboard.sh - the dashboard in headless Chromium, end to end.
#   sh tests/browser/dashboard.sh [build/aerotether] [SCREENSHOT_DIR]
# Starts the server on a free port with a fresh data directory, then
# tests/browser/dashboard.py lists the examples, runs lar-spherical from the page, and
# checks the finished run's four rendered views and the channel plot, then the Statics
# and Stability panels of tcom365-thunderstorm and an invalid scenario's error.
# BROWSER_SCRIPT=batch.py runs tests/browser/batch.py (the batch page) instead.
# Exit 0 pass, 1 fail, 77 skipped (no chromium or python3).
set -u
cd "$(dirname "$0")/../.."
bin=${1:-build/aerotether}
shots=${2:-}
command -v python3 >/dev/null 2>&1 || { echo "dashboard.sh: SKIP: no python3"; exit 77; }
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 ||
  { echo "dashboard.sh: SKIP: no chromium"; exit 77; }
data=$(mktemp -d /tmp/aerotether-browser-XXXXXX)
log="$data/server.log"
"$bin" serve --port 0 --data "$data" --workers 2 --log-level info >"$log" 2>&1 &
pid=$!
cleanup() { kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -rf "$data"; }
trap cleanup EXIT INT TERM
url=""
i=0
while [ $i -lt 100 ]; do
  url=$(sed -n 's/.*listening on \(http:[^ ]*\).*/\1/p' "$log" | head -1)
  [ -n "$url" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.05
  i=$((i + 1))
done
if [ -z "$url" ]; then
  echo "dashboard.sh: the server did not start:"; cat "$log"; exit 1
fi
echo "dashboard.sh: server at $url"
python3 tests/browser/${BROWSER_SCRIPT:-dashboard.py} "$url" $shots
rc=$?
[ $rc -eq 1 ] && { echo "--- server log"; tail -20 "$log"; }
exit $rc
