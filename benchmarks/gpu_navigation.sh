#!/usr/bin/env bash
# Paper-scale navigation (Tables I-III, ablation, step-size control; all four profiles)
# and the parity demos, on one GPU machine, packed for the trip back:
#   OUT=/some/dir [PARITY=0] bash benchmarks/gpu_navigation.sh [suites...]
# After each suite the report is rewritten and everything small is packed into
# $OUT/navigation.tar.gz (tables.md, figures, summaries, compact scores and curves),
# so a run stopped at its time limit still returns what finished.
set -u
OUT=${OUT:-results/gpu}
SUITES=${*:-nav-I nav-III nav-II}
export PYTHONUNBUFFERED=1
R=$OUT/work
mkdir -p "$R/navigation"
python3 -c "import jax; print(jax.__version__, jax.devices())" | tee -a "$OUT/log.txt"

pack() {
  python3 benchmarks/compact.py "$R/navigation" "$R/compact" >>"$OUT/log.txt" 2>&1
  tar -czf "$OUT/navigation.tar.gz" -C "$R" \
    --exclude='runs.csv' --exclude='runs.parquet' --exclude='chunks*' --exclude='pretrain' \
    --exclude='.lock' navigation compact $( [ -d "$R/parity" ] && echo parity )
}

for s in $SUITES; do
  python3 -m irljax run "$s" --out "$R/navigation/$s" --report-parent 2>&1 \
    | grep -v 'chunks:' | tee -a "$OUT/log.txt"
  pack
done
if [ "${PARITY:-1}" = 1 ]; then
  python3 benchmarks/parity.py --out "$R/parity" --seeds 8 2>&1 | tee -a "$OUT/log.txt"
  pack
fi
ls -la "$OUT"
