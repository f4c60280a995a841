#!/bin/sh
# tools/bench_instr.sh BIN [N_ELEMENTS...]: callgrind instructions per node-step of the line
# kernel (tests/bench/bench_instr.c). Two runs per size (S1 and S2 steps); the difference of
# the instruction counts over (S2 - S1) x nodes removes the set-up. Load-independent.
BIN=$1; shift
[ $# -gt 0 ] || set -- 10 30 100
S1=${S1:-2000}; S2=${S2:-12000}
command -v valgrind >/dev/null || { echo "bench-instr: valgrind is not installed (apt-get install valgrind)"; exit 1; }
for ne in "$@"; do
  i1=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" "$ne" "$S1" 2>&1 | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
  out=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" "$ne" "$S2" 2>&1)
  i2=$(echo "$out" | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
  nodes=$(echo "$out" | sed -n 's/^nodes \([0-9]*\).*/\1/p')
  echo "$ne $i1 $i2 $nodes" | awk -v s1="$S1" -v s2="$S2" '{printf "line %3d elements (%d nodes incl. fixed): %7.1f instructions per node-step (RK4, callgrind, %d-%d steps)\n", $1, $4, ($3-$2)/((s2-s1)*$4), s2, s1}'
done
