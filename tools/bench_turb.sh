#!/bin/sh
# tools/bench_turb.sh BIN [DT[:INTEGRATOR]...]: what the turbulence costs on seed 000's LAR
# spherical turbulent example, in callgrind instructions per simulated second
# (load-independent), at each step DT (s, or "auto"; with the example's RK4 or the integrator
# named, e.g. 0.02:ros2): runs of D1 and D2 simulated seconds with and without the
# turbulence; the differences over (D2 - D1) remove the set-up (statics, tables).
# CALLS="DT:STAGES ..." (default 0.01:2 0.02:2): the same for the derivative calls
# alone (bench_turb calls: prescribed node motion, STAGES calls per step), for steps at which
# no explicit integrator is stable; it prints the turbulence's instructions per node and call
# and their ratio to the rest of the derivative call (the motion's own cost, a run without
# calls, subtracted).
BIN=$1; shift
[ $# -gt 0 ] || set -- 0.001 auto
D1=${D1:-10}; D2=${D2:-40}
CALLS=${CALLS-0.01:2 0.02:2}
command -v valgrind >/dev/null || { echo "bench-turb: valgrind is not installed"; exit 1; }
ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" "$@" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'; }
for arg in "$@"; do
  dt=${arg%%:*}; integ=; [ "$dt" != "$arg" ] && integ=${arg#*:}
  a1=$(ir "$dt" 1 "$D1" $integ); a2=$(ir "$dt" 1 "$D2" $integ)
  b1=$(ir "$dt" 0 "$D1" $integ); b2=$(ir "$dt" 0 "$D2" $integ)
  step=$("$BIN" "$dt" 0 1 $integ | sed -n 's/^dt \(.*\) s$/\1/p')
  echo "$dt $a1 $a2 $b1 $b2 $step ${integ:-rk4}" | awk -v d1="$D1" -v d2="$D2" '{w=($3-$2)/(d2-d1); n=($5-$4)/(d2-d1);
    printf "LAR turbulent, %s, dt %-6s (%.4g ms): %.4g instr per simulated s with turbulence, %.4g without: turbulence %+.1f%%\n", $7, $1, 1e3*$6, w, n, 100*(w/n-1)}'
done
for c in $CALLS; do
  dt=${c%:*}; st=${c#*:}
  a1=$(ir calls "$dt" "$st" 1 "$D1"); a2=$(ir calls "$dt" "$st" 1 "$D2")
  b1=$(ir calls "$dt" "$st" 0 "$D1"); b2=$(ir calls "$dt" "$st" 0 "$D2")
  c1=$(ir calls "$dt" "$st" -1 "$D1"); c2=$(ir calls "$dt" "$st" -1 "$D2")
  nodes=$("$BIN" calls "$dt" "$st" 0 0.1 | sed -n 's/.*nodes \([0-9]*\),.*/\1/p')
  echo "$dt $st $a1 $a2 $b1 $b2 $nodes $c1 $c2" | awk -v d1="$D1" -v d2="$D2" '{k=(d2-d1)/$1*$2; o=($9-$8)/k; w=($4-$3)/k-o; n=($6-$5)/k-o;
    printf "derivative calls, dt %-8s %d stages: %.0f instr per call without turbulence (%.1f per node), turbulence %+.1f per node and call: %+.1f%%\n", $1, $2, n, n/$7, (w-n)/$7, 100*(w/n-1)}'
done
