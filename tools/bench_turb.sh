#!/bin/sh
# tools/bench_turb.sh BIN [DT...]: what the turbulence costs on seed 000's LAR spherical
# turbulent example, in callgrind instructions per simulated second (load-independent), at
# each step DT (s, or "auto"): runs of D1 and D2 simulated seconds with and without the
# turbulence; the differences over (D2 - D1) remove the set-up (statics, tables).
BIN=$1; shift
[ $# -gt 0 ] || set -- 0.001 auto
D1=${D1:-10}; D2=${D2:-40}
command -v valgrind >/dev/null || { echo "bench-turb: valgrind is not installed"; exit 1; }
ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" "$1" "$2" "$3" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'; }
for dt in "$@"; do
  a1=$(ir "$dt" 1 "$D1"); a2=$(ir "$dt" 1 "$D2")
  b1=$(ir "$dt" 0 "$D1"); b2=$(ir "$dt" 0 "$D2")
  step=$("$BIN" "$dt" 0 1 | sed -n 's/^dt \(.*\) s$/\1/p')
  echo "$dt $a1 $a2 $b1 $b2 $step" | awk -v d1="$D1" -v d2="$D2" '{w=($3-$2)/(d2-d1); n=($5-$4)/(d2-d1);
    printf "LAR turbulent, dt %-6s (%.4g ms): %.4g instr per simulated s with turbulence, %.4g without: turbulence %+.1f%%\n", $1, 1e3*$6, w, n, 100*(w/n-1)}'
done
