#!/bin/sh
# tools/bench_compare.sh OLD_REV - issue 14's "no slowdown": this tree against OLD_REV, in one
# invocation (the machine is shared: instruction counts for the claim, wall-clock ratios with
# min, median and the load printed).
#
#   tools/bench_compare.sh OLD_REV [REPS]
#
# OLD_REV is built in a temporary git worktree (removed at the end), or taken from OLD_TREE
# (a checkout of it with build/aerotether built, left as it is); the new side is this
# working tree (built with make). Three measurements:
#  1. the JSON contracts: instructions (callgrind, load-independent) of `aerotether validate`
#     on every runnable example, and of `aerotether statics|design` on the "kind" examples,
#     each net of the start-up (validate of "{}");
#  2. the service, load-independent: instructions per request of GET /healthz,
#     GET /v1/runs/{id} (a finished run) and POST /v1/validate (the LAR example): the server
#     under callgrind answering N requests on one keep-alive connection, minus the same server
#     answering none (start, recovery and shutdown), divided by N;
#  3. the service's wall clock: requests/s with wrk (2 threads, 16 connections, SECS s each,
#     default 3) on the same three requests, REPS rounds (default 7), the two builds
#     interleaved and their order alternated each round; per build min, median, max and the
#     new/old ratio of the medians and of the maxima, the load of every round.
# SKIP1=1 leaves measurement 1 out. Exit 0; 2 on a usage or build error. Needs valgrind, wrk
# and curl (Debian packages).
set -eu
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
old_rev=$1
reps=${2:-7}
secs=${SECS:-3}
top=$(git rev-parse --show-toplevel)
cd "$top"
for tool in valgrind wrk curl python3; do
  command -v $tool >/dev/null 2>&1 || { echo "bench_compare: $tool is needed (apt-get install $tool)"; exit 2; }
done
tmp=$(mktemp -d "${TMPDIR:-/tmp}/aerotether-benchcmp.XXXXXX")
pids=""
own_tree=0
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  if [ $own_tree = 1 ]; then git worktree remove --force "$old" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT INT TERM
if [ -n "${OLD_TREE:-}" ]; then
  old=$OLD_TREE
  [ -x "$old/build/aerotether" ] || { echo "bench_compare: $old/build/aerotether is not built"; exit 2; }
else
  old="$tmp/old"
  git worktree add --detach "$old" "$old_rev" >/dev/null 2>&1 || { echo "bench_compare: no revision $old_rev"; exit 2; }
  own_tree=1
  make -C "$old" -j"${JOBS:-2}" build/aerotether >"$tmp/old-build.log" 2>&1 || { echo "bench_compare: old build failed ($tmp/old-build.log)"; exit 2; }
fi
echo "bench_compare: old $(git -C "$old" describe --always 2>/dev/null || echo "$old_rev") vs new $(git describe --always --dirty); load $(cut -d' ' -f1-3 /proc/loadavg)"
make -j"${JOBS:-2}" build/aerotether >"$tmp/new-build.log" 2>&1 || { echo "bench_compare: new build failed"; exit 2; }
OLD_BIN="$old/build/aerotether"
NEW_BIN="$top/build/aerotether"
ratio() { python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); print('%.4f' % (b / a if a else float('nan')))" "$1" "$2"; }

[ "${SKIP1:-0}" = 1 ] || {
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
printf '  %-49s %12s -> %12s  x%s\n' "start-up (validate of {})" "$base_old" "$base_new" "$(ratio "$base_old" "$base_new")"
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
  printf '  %-40s %-8s %12s -> %12s  x%s\n' "$(basename "$f")" "$sub" "$a" "$b" "$(ratio "$a" "$b")"
done
printf '  %-49s %12s -> %12s  x%s\n' "total, net of the start-up" "$tot_old" "$tot_new" "$(ratio "$tot_old" "$tot_new")"
}

# ---- the service ----
# A finished run in a data directory per build (made by that build), copied for each server.
cat >"$tmp/run.json" <<'EOF'
{"name":"bench-run","seed":3,"points":[{"name":"anchor","kind":"fixed","position_m":[0,0,0]},
{"name":"balloon","position_m":[0,0,100],"mass_kg":20,"body":{"diameter_m":3,"net_buoyancy_N":800}}],
"lines":[{"name":"tether","from":"anchor","to":"balloon","length_m":100,"elements":4}],
"environment":{"wind":{"profile":"constant","speed_m_s":5}},
"simulation":{"duration_s":1,"dt_s":0.002,"output_dt_s":0.1,"initial":"as_given"}}
EOF
SPID=""
PORT=""
start_server() { # LOG COMMAND...: starts the server (port 0), waits for its "listening" line
  log=$1
  shift
  : >"$log.err"
  "$@" >/dev/null 2>"$log.err" &
  SPID=$!
  pids="$pids $SPID"
  i=0
  PORT=""
  while [ $i -lt 1200 ] && [ -z "$PORT" ]; do
    PORT=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9]*\).*/\1/p' "$log.err" | head -1)
    [ -n "$PORT" ] || sleep 0.05
    i=$((i + 1))
  done
  [ -n "$PORT" ] || { echo "bench_compare: the server did not start ($log.err)"; cat "$log.err"; exit 2; }
}
stop_server() {
  kill -TERM "$SPID" 2>/dev/null || true
  wait "$SPID" 2>/dev/null || true
}
serve_args() { # BIN DATA
  echo "$1 serve --port 0 --data $2 --workers 1 --log-level info"
}
for side in old new; do
  if [ $side = old ]; then bin=$OLD_BIN; else bin=$NEW_BIN; fi
  d="$tmp/tpl-$side"
  mkdir -p "$d"
  start_server "$tmp/tpl-$side.log" $(serve_args "$bin" "$d")
  id=$(curl -sf -H 'Content-Type: application/json' --data-binary @"$tmp/run.json" \
    "http://127.0.0.1:$PORT/v1/runs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  i=0
  while [ $i -lt 600 ] && ! curl -sf "http://127.0.0.1:$PORT/v1/runs/$id" | grep -q '"status": *"succeeded"'; do
    sleep 0.1
    i=$((i + 1))
  done
  stop_server
  echo "$id" >"$tmp/id-$side"
done

echo "== 2. instructions per request of the service (callgrind on the server: N requests minus none; new/old)"
# requests KIND N PORT ID: N requests of one kind on one keep-alive connection (curl)
requests() {
  [ "$2" -gt 0 ] || return 0
  case $1 in
    healthz) url="http://127.0.0.1:$3/healthz" ;;
    run) url="http://127.0.0.1:$3/v1/runs/$4" ;;
    validate) url="http://127.0.0.1:$3/v1/validate" ;;
  esac
  n=$2
  urls=""
  k=0
  while [ $k -lt "$n" ]; do urls="$urls $url"; k=$((k + 1)); done
  if [ "$1" = validate ]; then
    # shellcheck disable=SC2086
    curl -s -w '\n%{http_code}\n' -H 'Content-Type: application/json' \
      --data-binary @api/examples/lar-spherical.json $urls >"$tmp/req.out" 2>&1 || true
  else
    # shellcheck disable=SC2086
    curl -s -w '\n%{http_code}\n' $urls >"$tmp/req.out" 2>&1 || true
  fi
  ok=$(grep -c '^200$' "$tmp/req.out" || true)
  [ "$ok" = "$n" ] || { echo "bench_compare: $1: $ok of $n requests answered 200"; exit 2; }
}
INSTR=""
svc_instr() { # SIDE KIND N: INSTR = instructions of the whole server run (no subshell: it
  # starts and tracks a server)
  if [ "$1" = old ]; then bin=$OLD_BIN; else bin=$NEW_BIN; fi
  d="$tmp/svc-data"
  rm -rf "$d"
  cp -a "$tmp/tpl-$1" "$d"
  start_server "$tmp/svc.log" valgrind --tool=callgrind --callgrind-out-file=/dev/null $(serve_args "$bin" "$d")
  requests "$2" "$3" "$PORT" "$(cat "$tmp/id-$1")"
  stop_server
  INSTR=$(sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$tmp/svc.log.err")
  [ -n "$INSTR" ] || { echo "bench_compare: no instruction count ($tmp/svc.log.err)"; exit 2; }
}
for spec in "healthz 400" "run 400" "validate 40"; do
  set -- $spec
  kind=$1
  n=$2
  line=""
  for side in old new; do
    svc_instr $side "$kind" 0
    z=$INSTR
    svc_instr $side "$kind" 0
    z2=$INSTR
    svc_instr $side "$kind" "$n"
    a=$INSTR
    per=$(python3 -c "import sys; print(int(round((int(sys.argv[1]) - int(sys.argv[2])) / int(sys.argv[3]))))" "$a" "$z" "$n")
    line="$line $per"
    printf '  %-8s %-3s none %12s and %12s (repeat), %3d requests %12s: %10s per request\n' "$kind" "$side" "$z" "$z2" "$n" "$a" "$per"
  done
  set -- $line
  printf '  %-8s per request %10s -> %10s  x%s\n' "$kind" "$1" "$2" "$(ratio "$1" "$2")"
done

echo "== 3. the service's wall clock: requests/s (wrk, ${secs} s, 2 threads, 16 connections; $reps rounds, builds interleaved, order alternated)"
cat >"$tmp/post.lua" <<EOF
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local f = io.open("$top/api/examples/lar-spherical.json", "rb")
wrk.body = f:read("*a")
f:close()
EOF
rps() { # URL [SCRIPT] -> requests/s
  if [ -n "${2:-}" ]; then wrk -t2 -c16 -d"${secs}"s -s "$2" "$1" 2>/dev/null; else wrk -t2 -c16 -d"${secs}"s "$1" 2>/dev/null; fi |
    sed -n 's/^Requests\/sec: *\([0-9.]*\).*/\1/p'
}
: >"$tmp/rps"
r=1
while [ "$r" -le "$reps" ]; do
  if [ $((r % 2)) = 1 ]; then order="old new"; else order="new old"; fi
  for side in $order; do
    if [ $side = old ]; then bin=$OLD_BIN; else bin=$NEW_BIN; fi
    d="$tmp/wall-data"
    rm -rf "$d"
    cp -a "$tmp/tpl-$side" "$d"
    start_server "$tmp/wall.log" $(serve_args "$bin" "$d")
    id=$(cat "$tmp/id-$side")
    l0=$(cut -d' ' -f1 /proc/loadavg)
    h=$(rps "http://127.0.0.1:$PORT/healthz")
    g=$(rps "http://127.0.0.1:$PORT/v1/runs/$id")
    v=$(rps "http://127.0.0.1:$PORT/v1/validate" "$tmp/post.lua")
    echo "$side $h $g $v $l0" >>"$tmp/rps"
    echo "  round $r $side: healthz $h/s, GET run $g/s, POST validate $v/s (load $l0)"
    stop_server
  done
  r=$((r + 1))
done
python3 - "$tmp/rps" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
loads = [float(r[4]) for r in rows]
print("  load (1 min) over the rounds: min %.2f median %.2f max %.2f" % (min(loads), statistics.median(loads), max(loads)))
for k, name in ((1, "healthz"), (2, "GET run"), (3, "POST validate")):
    o = [float(r[k]) for r in rows if r[0] == "old" and r[k]]
    n = [float(r[k]) for r in rows if r[0] == "new" and r[k]]
    if not o or not n:
        continue
    # per round, the ratio of the two builds measured next to each other
    per = sorted(b / a for a, b in zip(o, n) if a > 0)
    print("  %-14s old min %8.0f median %8.0f max %8.0f | new min %8.0f median %8.0f max %8.0f"
          % (name, min(o), statistics.median(o), max(o), min(n), statistics.median(n), max(n)))
    print("  %-14s new/old: of the medians x%.3f, of the maxima x%.3f; per round min x%.3f median x%.3f max x%.3f"
          % ("", statistics.median(n) / statistics.median(o), max(n) / max(o), per[0],
             statistics.median(per), per[-1]))
PY
echo "bench_compare: load at the end $(cut -d' ' -f1-3 /proc/loadavg)"
