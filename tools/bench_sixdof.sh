#!/bin/sh
# tools/bench_sixdof.sh BIN: what the 6-DOF body costs, in callgrind instructions per
# node-step (load-independent): bench (b) the LAR spherical (point-mass aerostat) and (c) the
# LAR streamlined (6-DOF body), both RK4 at 1 ms in a 5 m/s wind, runs of D1 and D2 simulated
# seconds; the differences over (D2 - D1) remove the set-up (model, statics). Also the body's
# own part, sim_rigid_derivative with what it calls, per derivative call (4 per RK4 step).
BIN=$1
D1=${D1:-5}; D2=${D2:-20}
command -v valgrind >/dev/null || { echo "bench-sixdof: valgrind is not installed"; exit 1; }
out=$(mktemp); trap 'rm -f "$out"' EXIT
ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" sixdof "$1" "$2" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'; }
body() { valgrind --tool=callgrind --callgrind-out-file="$out" "$BIN" sixdof c "$1" >/dev/null 2>&1
  callgrind_annotate --inclusive=yes --auto=no "$out" 2>/dev/null | sed -n 's/^ *\([0-9,]*\) .*:sim_rigid_derivative .*/\1/p' | tr -d , | head -1; }
b1=$(ir b "$D1"); b2=$(ir b "$D2"); c1=$(ir c "$D1"); c2=$(ir c "$D2")
r1=$(body "$D1"); r2=$(body "$D2")
nodes=$("$BIN" sixdof b 0.01 | sed -n 's/.*nodes *\([0-9]*\) .*/\1/p')
echo "$b1 $b2 $c1 $c2 $nodes $r1 $r2" | awk -v d1="$D1" -v d2="$D2" '{k=(d2-d1)*1000*$5; b=($2-$1)/k; c=($4-$3)/k;
  printf "instructions per node-step: (b) spherical %.1f, (c) streamlined 6-DOF %.1f: (c)/(b) %.3f (issue 15 goal <= 1.15)\n", b, c, c/b;
  printf "the body (sim_rigid_derivative, inclusive): %.1f instructions per derivative call\n", ($7-$6)/((d2-d1)*4000)}'
