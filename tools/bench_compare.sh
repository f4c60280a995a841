#!/bin/sh
# tools/bench_compare.sh OLD_REV - issue 14's "no slowdown": this tree against OLD_REV, in one
# invocation (the machine is shared: ratios new/old, min and median, the load printed).
#
#   tools/bench_compare.sh OLD_REV [REPS]
#
# OLD_REV is built in a temporary git worktree (removed at the end); the new side is this
# working tree (built with make). What items 1 and 3 of issue 14 changed is measured:
#  1. the JSON contracts (api/fields, the split scenario parser): instructions (callgrind,
#     load-independent) of `aerotether validate` on every runnable example, and of
#     `aerotether statics|design` on the single-tether examples, each net of the start-up
#     (validate of "{}": the binary's loading, which other changes moved, apart);
#  2. the service (the route table, the option table, the one pool): wrk on GET /healthz,
#     GET /v1/runs/{id} and POST /v1/validate (the LAR example), 4 s each, 2 threads and 16
#     connections, each build's server in turn, REPS rounds (default 3): requests/s.
# Exit 0; 2 on a usage or build error. Needs valgrind and wrk (Debian packages).
set -eu
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
old_rev=$1
reps=${2:-3}
top=$(git rev-parse --show-toplevel)
cd "$top"
for tool in valgrind wrk; do
  command -v $tool >/dev/null 2>&1 || { echo "bench_compare: $tool is needed (apt-get install $tool)"; exit 2; }
done
tmp=$(mktemp -d "${TMPDIR:-/tmp}/aerotether-benchcmp.XXXXXX")
old="$tmp/old"
pids=""
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  git worktree remove --force "$old" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT INT TERM
git worktree add --detach "$old" "$old_rev" >/dev/null 2>&1 || { echo "bench_compare: no revision $old_rev"; exit 2; }
echo "bench_compare: old $(git -C "$old" describe --always) vs new $(git describe --always --dirty); load $(cut -d' ' -f1-3 /proc/loadavg)"
make -C "$old" -j"${JOBS:-2}" build/aerotether >"$tmp/old-build.log" 2>&1 || { echo "bench_compare: old build failed ($tmp/old-build.log)"; exit 2; }
make -j"${JOBS:-2}" build/aerotether >"$tmp/new-build.log" 2>&1 || { echo "bench_compare: new build failed"; exit 2; }
OLD_BIN="$old/build/aerotether"
NEW_BIN="$top/build/aerotether"

echo "== 1. instructions of validate / statics / design per example, net of the start-up (callgrind; new/old)"
instr() { # BIN SUBCOMMAND FILE -> instructions
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" "$2" "$3" >/dev/null 2>"$tmp/vg.log" || true
  sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$tmp/vg.log"
}
# the start-up (dynamic loading, the option tables) is measured apart: validate of an empty
# file fails right after it; "net" is an example's count minus that
printf '{}' >"$tmp/empty.json"
base_old=$(instr "$OLD_BIN" validate "$tmp/empty.json")
base_new=$(instr "$NEW_BIN" validate "$tmp/empty.json")
printf '  %-49s %12s -> %12s  x%s\n' "start-up (validate of {})" "$base_old" "$base_new" \
  "$(python3 -c "print('%.4f' % ($base_new / $base_old))")"
tot_old=0
tot_new=0
for f in api/examples/*.json; do
  kind=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("kind",""))' "$f" 2>/dev/null || echo "")
  case "$kind" in
    statics) sub=statics ;;
    design) sub=design ;;
    "") sub=validate ;;
    *) continue ;;
  esac
  [ -f "$old/$f" ] || continue
  a=$(instr "$OLD_BIN" "$sub" "$f")
  b=$(instr "$NEW_BIN" "$sub" "$f")
  [ -n "$a" ] && [ -n "$b" ] || continue
  a=$((a - base_old))
  b=$((b - base_new))
  tot_old=$((tot_old + a))
  tot_new=$((tot_new + b))
  printf '  %-40s %-8s %12s -> %12s  x%s\n' "$(basename "$f")" "$sub" "$a" "$b" \
    "$(python3 -c "print('%.4f' % ($b / max(1, $a)))")"
done
printf '  %-49s %12s -> %12s  x%s\n' "total, net of the start-up" "$tot_old" "$tot_new" \
  "$(python3 -c "print('%.4f' % ($tot_new / max(1, $tot_old)))")"

echo "== 2. the service: requests/s (wrk, 4 s, 2 threads, 16 connections; $reps rounds, builds interleaved)"
cat >"$tmp/post.lua" <<EOF
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = io.open("$top/api/examples/lar-spherical.json", "rb")
wrk.body = f:read("*a")
f:close()
EOF
start_server() { # BIN DATA -> sets PORT, SPID
  PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  "$1" serve --port "$PORT" --data "$2" --workers 1 --log-level error >"$2.log" 2>&1 &
  SPID=$!
  pids="$pids $SPID"
  i=0
  while [ $i -lt 100 ] && ! curl -sf "http://127.0.0.1:$PORT/healthz" >/dev/null 2>&1; do sleep 0.1; i=$((i + 1)); done
  curl -sf "http://127.0.0.1:$PORT/healthz" >/dev/null
}
rps() { # URL [SCRIPT] -> requests/s
  if [ -n "${2:-}" ]; then wrk -t2 -c16 -d4s -s "$2" "$1" 2>/dev/null; else wrk -t2 -c16 -d4s "$1" 2>/dev/null; fi |
    sed -n 's/^Requests\/sec: *\([0-9.]*\).*/\1/p'
}
: >"$tmp/rps"
r=1
while [ $r -le "$reps" ]; do
  for side in old new; do
    if [ $side = old ]; then bin=$OLD_BIN; else bin=$NEW_BIN; fi
    data="$tmp/data-$side-$r"
    mkdir -p "$data"
    start_server "$bin" "$data"
    id=$(curl -sf -H 'Content-Type: application/json' --data-binary @api/examples/tcom365-harness.json \
      "http://127.0.0.1:$PORT/v1/runs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
    curl -sf -X POST "http://127.0.0.1:$PORT/v1/runs/$id:cancel" >/dev/null || true
    h=$(rps "http://127.0.0.1:$PORT/healthz")
    g=$(rps "http://127.0.0.1:$PORT/v1/runs/$id")
    v=$(rps "http://127.0.0.1:$PORT/v1/validate" "$tmp/post.lua")
    echo "$side $h $g $v" >>"$tmp/rps"
    echo "  round $r $side: healthz $h/s, GET run $g/s, POST validate $v/s (load $(cut -d' ' -f1 /proc/loadavg))"
    kill "$SPID"
    wait "$SPID" 2>/dev/null || true
  done
  r=$((r + 1))
done
python3 - "$tmp/rps" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
for k, name in ((1, "healthz"), (2, "GET run"), (3, "POST validate")):
    o = [float(r[k]) for r in rows if r[0] == "old" and r[k]]
    n = [float(r[k]) for r in rows if r[0] == "new" and r[k]]
    if not o or not n:
        continue
    print("  %-14s old max %8.0f median %8.0f | new max %8.0f median %8.0f | new/old max x%.3f median x%.3f"
          % (name, max(o), statistics.median(o), max(n), statistics.median(n),
             max(n) / max(o), statistics.median(n) / statistics.median(o)))
PY
echo "bench_compare: load at the end $(cut -d' ' -f1-3 /proc/loadavg)"
