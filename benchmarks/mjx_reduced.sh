#!/usr/bin/env bash
# Reduced MJX sweeps (Tables IV-V, Figs. 9-10), each suite under a time cap so that
# finished suites survive a lease that ends. Usage:
#   benchmarks/mjx_reduced.sh OUT_DIR [CAP_S]
# Scale via REACHER_OPTS / LOCO_OPTS (irljax run options); PY selects the interpreter.
set -u
out=${1:-results/mjx}; cap=${2:-600}
PY=${PY:-python3}
REACHER_OPTS=${REACHER_OPTS:-"--changes 3 --seeds 2 --iterations 100 --pretrain-iterations 150"}
LOCO_OPTS=${LOCO_OPTS:-"--changes 3 --seeds 2 --iterations 50 --pretrain-iterations 100"}
SUITES=${SUITES:-"reacher-I hopper halfcheetah reacher-II reacher-III swimmer"}
mkdir -p "$out"
for s in $SUITES; do
  case $s in reacher-*) opts=$REACHER_OPTS ;; *) opts=$LOCO_OPTS ;; esac
  start=$(date +%s)
  timeout "$cap" $PY -m irljax run "$s" --out "$out/$s" --no-latency --quiet $opts \
    > "$out/$s.log" 2>&1
  echo "$s rc=$? $(( $(date +%s) - start ))s: $(tail -1 "$out/$s.log")"
done
$PY -m irljax report "$out" > "$out/report.log" 2>&1; tail -3 "$out/report.log"
