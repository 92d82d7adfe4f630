#!/usr/bin/env bash
# Issue 12 at scale on one GPU, in ONE call of at most 9 minutes:
#   OUT=/some/dir bash benchmarks/gpu_sequence.sh
# 1. sequences of N changes (default 50) of each navigation type, every navigation method
#    of the public-code and corrected profiles, SEEDS seeds x SEQS sequences, each method
#    adapting J iterations per change from its own previous policy (J = ITERS, default
#    100 for every type; the paper's Type II uses 500);
# 2. a stream of N unannounced goal changes (nav-I, a switch every J iterations) under the
#    three trigger modes (announced, blind, Page-Hinkley detection), same methods;
# 3. a drifting stream (nav-III: goal and puddles move linearly between consecutive
#    layouts), same trigger modes.
# After each step the report (tables.md, one figure per run) is rewritten and everything
# small is packed into $OUT/sequence.tar.gz, so a run stopped at its time limit still
# returns what finished. Steps start only while the deadline leaves them room; each is
# killed at the deadline (its finished chunks stay on disk; rerun the same command to
# resume). Sizes are environment variables (the CPU record uses the same script):
#   N SEEDS SEQS ITERS TYPES PROFILES METHODS EXTRA (more `irljax sequence` options)
#   STREAM_EXTRA (options of the stream steps only, e.g. "--ph ph_lambda=8")
#   DEADLINE (seconds from the start, default 520) STREAM DRIFT (1 = run that step)
set -u
OUT=${OUT:-results/gpu-sequence}
N=${N:-50}
SEEDS=${SEEDS:-5}
SEQS=${SEQS:-2}
ITERS=${ITERS:-100}
TYPES=${TYPES:-nav-I nav-III nav-II}
PROFILES=${PROFILES:-public-code,corrected}
METHODS=${METHODS:-random,pretrained,prpg,proposed,pr,iw,rwr1,rwr2,rwr3}
EXTRA=${EXTRA:-}
STREAM_EXTRA=${STREAM_EXTRA:-}
DEADLINE=${DEADLINE:-520}
STREAM=${STREAM:-1}
DRIFT=${DRIFT:-1}
export PYTHONUNBUFFERED=1
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
R=$OUT/work
mkdir -p "$R"
LOG=$R/log.txt
START=$(date +%s)
python3 -c "import jax; print('jax', jax.__version__, jax.devices())" 2>&1 | tee -a "$LOG"
echo "start $(date -u +%FT%TZ) N=$N SEEDS=$SEEDS SEQS=$SEQS ITERS=$ITERS TYPES='$TYPES'" \
  "PROFILES=$PROFILES METHODS=$METHODS EXTRA='$EXTRA'" | tee -a "$LOG"

pack() {
  local ex=(--exclude=chunks --exclude=pretrain --exclude=.lock --exclude='*.parquet' \
    --exclude='*.tmp')
  tar -czf "$OUT/sequence.tar.gz" -C "$R" "${ex[@]}" .
  # at most 16 MiB a file comes back: drop the per-iteration mean curves if too big
  if [ "$(stat -c %s "$OUT/sequence.tar.gz")" -gt 15000000 ]; then
    tar -czf "$OUT/sequence.tar.gz" -C "$R" "${ex[@]}" --exclude=curves.csv .
  fi
}

step() {  # step NAME ARGS...: run `irljax sequence ARGS` if the deadline leaves room
  local name=$1
  shift
  local left=$((DEADLINE - ($(date +%s) - START)))
  if [ "$left" -lt 30 ]; then
    echo "skip $name: ${left}s left" | tee -a "$LOG"
    return
  fi
  local t0=$(date +%s)
  timeout -s INT -k 10 "$left" python3 -m irljax sequence "$@" --report-root "$R" --quiet $EXTRA 2>&1 | tee -a "$LOG"
  echo "step $name: $(($(date +%s) - t0)) s (elapsed $(($(date +%s) - START)) s)" | tee -a "$LOG"
  pack
}

COMMON=(--n-changes "$N" --seeds "$SEEDS" --iterations "$ITERS" --profiles "$PROFILES"
  --methods "$METHODS")
for t in $TYPES; do
  step "sequence $t" "$t" --changes "$SEQS" "${COMMON[@]}" --out "$R/sequence/$t"
done
if [ "$STREAM" = 1 ]; then
  step "stream nav-I" nav-I --stream --changes 1 "${COMMON[@]}" --out "$R/stream/nav-I" \
    $STREAM_EXTRA
fi
if [ "$DRIFT" = 1 ]; then
  step "drift nav-III" nav-III --stream --drift --changes 1 "${COMMON[@]}" \
    --out "$R/stream/nav-III-drift" $STREAM_EXTRA
fi
echo "done $(date -u +%FT%TZ), $(($(date +%s) - START)) s" | tee -a "$LOG"
pack
ls -la "$OUT"
