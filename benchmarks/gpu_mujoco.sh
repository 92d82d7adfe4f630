#!/usr/bin/env bash
# MuJoCo (Tables IV-V, Figs. 9-10) for the profiles public-code and paper on one GPU
# machine, in calls of at most 10 minutes (plan and arithmetic:
# benchmarks/results/mujoco-plan.md):
#
#   OUT=/some/dir [DEADLINE=530] [RESUME="a.tar.gz b.tar.gz"] [THROUGHPUT=1] \
#     bash benchmarks/gpu_mujoco.sh [suites...]          (default: reacher-I)
#
# Scale (defaults = the plan's): CHANGES (20), SEEDS (1), METHODS
# (random,pretrained,prpg,proposed,proposed-ref), PROFILES (public-code,paper),
# ITERS_<suite> / PRE_<suite> (adaptation / pretraining iterations; default: the suite's
# own, i.e. the authors' counts, except hopper and halfcheetah 100/100), CHUNK (runs per
# compiled call; default all runs of a suite in one), EXTRA (more `irljax run` options).
#
# After each suite, every small result is packed into $OUT/mujoco.tar.gz (tables.md,
# figures, summaries, compact scores and curves, gzipped run tables of finished suites,
# throughput.json), and the checkpoints of unfinished suites (manifest, pretrained
# policies, finished chunks) into $OUT/mujoco-ckpt.tar.gz; a call stopped at DEADLINE
# seconds returns what finished. RESUME: archives from earlier calls (both kinds), unpacked
# first; finished suites are skipped, unfinished ones resume from their chunks (same code
# and options needed: the manifest checks; a mismatch starts the suite afresh).
# THROUGHPUT=1 (default) first measures training vs raw MJX env-steps/s at the sweep's
# batch (benchmarks/train_throughput.py) for THROUGHPUT_ENVS, in that order, for at most
# THROUGHPUT_CAP (150) s; THROUGHPUT_SPLIT envs also time their rollouts alone.
# WORK (default results/gpu-mujoco-work, git-ignored) holds the suites' folders;
# IRLJAX_CACHE_DIR (default results/jax-cache) the compilation cache: both survive
# between calls while the machine stays warm, so RESUME is needed only on a fresh one.
# MIN_START (default 30): a suite starts only with at least that many seconds left before
# the deadline (a suite cut mid-chunk loses that chunk; set it to a suite's expected time).
# RAW=1 (default): with the time left at the end, raw MJX stepping at RAW_BATCH (9000,
# the sweep's runs x m) for RAW_ENVS, written to raw.json and the log, and the training /
# raw ratio of every finished suite (benchmarks/mujoco_ratio.py) to ratio.md.
# SKIP_INSTALL=1: use the installed mujoco/mjx/brax (a CPU dry run); PY: the interpreter.
set -u
T0=$(date +%s)
OUT=${OUT:-results/gpu-mujoco}
DEADLINE=${DEADLINE:-530}
PY=${PY:-python3}
SUITES=${*:-reacher-I}
CHANGES=${CHANGES:-20}
SEEDS=${SEEDS:-1}
METHODS=${METHODS:-random,pretrained,prpg,proposed,proposed-ref}
PROFILES=${PROFILES:-public-code,paper}
export PYTHONUNBUFFERED=1
OUT=$(mkdir -p "$OUT" && cd "$OUT" && pwd)
# Outside $OUT (only the archives come back) and git-ignored (results/): on a machine that
# stays warm between calls the finished chunks and the compilation cache stay too.
R=${WORK:-$PWD/results/gpu-mujoco-work}
export IRLJAX_CACHE_DIR=${IRLJAX_CACHE_DIR:-$PWD/results/jax-cache}
M=$R/mujoco
LOG=$OUT/log.txt
mkdir -p "$M" "$R/report"
left() { echo $(( DEADLINE - ($(date +%s) - T0) )); }

if [ "${SKIP_INSTALL:-0}" != 1 ]; then
  # a warm machine keeps .site (git-ignored) from the previous call; the wheels are
  # benchmarks/gpu_wheels.sh's subset where the call carried it, else all of .whl/
  wheels=.whl-mjx
  [ -d "$wheels" ] || wheels=.whl
  [ -d .site/mujoco ] && [ -d .site/brax ] || $PY -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target .site "$wheels"/*.whl 2>&1 | tail -3 | tee -a "$LOG"
  export PYTHONPATH=$PWD/.site:$PWD${PYTHONPATH:+:$PYTHONPATH}
else
  export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
fi
$PY -c "import jax, mujoco; print('jax', jax.__version__, jax.devices(), 'mujoco', mujoco.__version__)" \
  2>&1 | tee -a "$LOG"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2>/dev/null | tee -a "$LOG"

for a in ${RESUME:-}; do
  echo "resume: unpacking $a" | tee -a "$LOG"
  tar -xzf "$a" -C "$R" || echo "resume: cannot unpack $a" | tee -a "$LOG"
done
rm -f "$R/raw.json" "$R/ratio.md"  # measured by this call's raw step or not at all
for f in "$M"/*/runs.csv.gz; do  # finished suites of earlier calls: for compact/report
  [ -f "$f" ] && [ ! -f "${f%.gz}" ] && gunzip -k "$f"
done

finished() { [ -f "$M/$1/summary.json" ] && { [ -f "$M/$1/runs.csv" ] || [ -f "$M/$1/runs.csv.gz" ]; }; }

pack() {
  $PY benchmarks/compact.py "$M" "$R/compact" >>"$LOG" 2>&1
  $PY -m irljax report "$M" --out "$R/report" >>"$LOG" 2>&1 || echo "report failed" >>"$LOG"
  local done_list="" open_list=""
  for d in "$M"/*/; do
    [ -d "$d" ] || continue
    s=$(basename "$d")
    if finished "$s"; then
      [ -f "$d/runs.csv.gz" ] || gzip -k "$d/runs.csv"
      done_list="$done_list mujoco/$s"
    else
      open_list="$open_list mujoco/$s"
    fi
  done
  local ex=(--exclude='chunks*' --exclude='pretrain*' --exclude='.lock' --exclude='runs.csv'
    --exclude='runs.parquet')
  local extra=""
  [ -f "$R/throughput.json" ] && extra=throughput.json
  [ -f "$R/ratio.md" ] && extra="$extra ratio.md"
  (cd "$R" && tar -czf "$OUT/mujoco.tar.gz.tmp" "${ex[@]}" $done_list compact report $extra)
  if [ "$(stat -c %s "$OUT/mujoco.tar.gz.tmp")" -gt $(( 15 << 20 )) ]; then
    echo "pack: over 15 MiB, leaving the run tables out" | tee -a "$LOG"
    (cd "$R" && tar -czf "$OUT/mujoco.tar.gz.tmp" "${ex[@]}" --exclude='runs.csv.gz' \
      $done_list compact report $extra)
  fi
  mv "$OUT/mujoco.tar.gz.tmp" "$OUT/mujoco.tar.gz"
  if [ -n "$open_list" ]; then
    (cd "$R" && tar -czf "$OUT/mujoco-ckpt.tar.gz.tmp" --exclude='.lock' $open_list \
      && mv "$OUT/mujoco-ckpt.tar.gz.tmp" "$OUT/mujoco-ckpt.tar.gz")
  else
    rm -f "$OUT/mujoco-ckpt.tar.gz"
  fi
  (cd "$R" && tar -czf "$OUT/logs.tar.gz" ./*.log 2>/dev/null)
  ls -la "$OUT" | tee -a "$LOG"
}

if [ "${THROUGHPUT:-1}" = 1 ]; then
  cap=$(( $(left) < ${THROUGHPUT_CAP:-150} ? $(left) : ${THROUGHPUT_CAP:-150} ))
  timeout "$cap" $PY benchmarks/train_throughput.py --sweep-batch --changes "$CHANGES" \
    --seeds "$SEEDS" --methods "$METHODS" --profiles "$PROFILES" \
    --envs "${THROUGHPUT_ENVS:-hopper,reacher-I,halfcheetah,swimmer}" \
    --split-envs "${THROUGHPUT_SPLIT:-hopper}" --trpo-parts \
    --iterations "${THROUGHPUT_ITERS:-3}" --out "$R/throughput.json" 2>&1 | tee -a "$LOG"
fi

opts_for() {
  local s=$1 key it pre
  key=$(echo "$s" | tr -- '-' '_')
  case $s in
    hopper | hopper-released | halfcheetah) it=100; pre=100 ;;
    *) it=""; pre="" ;;
  esac
  it=$(eval echo "\${ITERS_$key:-$it}")
  pre=$(eval echo "\${PRE_$key:-$pre}")
  echo "--changes $CHANGES --seeds $SEEDS --methods $METHODS --profiles $PROFILES" \
    "${it:+--iterations $it} ${pre:+--pretrain-iterations $pre}" \
    "${CHUNK:+--chunk-size $CHUNK} ${EXTRA:-}"
}

for s in $SUITES; do
  if finished "$s"; then
    echo "[$s] finished in an earlier call: skipped" | tee -a "$LOG"
    continue
  fi
  cap=$(( $(left) - 25 ))
  if [ "$cap" -lt "${MIN_START:-30}" ]; then
    echo "[$s] not started: ${cap}s left before the deadline" | tee -a "$LOG"
    continue
  fi
  opts=$(opts_for "$s")
  echo "[$s] $(date -u +%FT%TZ) cap ${cap}s: irljax run $s $opts" | tee -a "$LOG"
  start=$(date +%s)
  timeout "$cap" $PY -m irljax run "$s" --out "$M/$s" --no-latency --quiet $opts \
    >"$R/$s.log" 2>&1
  rc=$?
  if [ $rc = 2 ] && grep -q "holds results of a different run" "$R/$s.log"; then
    echo "[$s] checkpoint from other code/options: starting afresh" | tee -a "$LOG"
    mv "$M/$s" "$R/stale-$s-$(date +%s)"
    cap=$(( $(left) - 25 ))
    [ "$cap" -ge 30 ] && timeout "$cap" $PY -m irljax run "$s" --out "$M/$s" --no-latency \
      --quiet $opts >"$R/$s.log" 2>&1
    rc=$?
  fi
  tail -3 "$R/$s.log" | tee -a "$LOG"
  echo "[$s] rc=$rc $(( $(date +%s) - start ))s" | tee -a "$LOG"
  pack
  packed=1
done
# Raw MJX stepping at the sweep's batch (RAW_BATCH envs = runs x m) with the time left:
# the denominator of training/raw, the numerator being each suite's env-steps/s
# (summary.json; compile included for the first suite of an env). Rows go to the log.
raw_cap=$(( $(left) - 20 ))
if [ "${RAW:-1}" = 1 ] && [ "$raw_cap" -ge 30 ]; then
  echo "[raw] $(date -u +%FT%TZ) cap ${raw_cap}s batch ${RAW_BATCH:-9000}" | tee -a "$LOG"
  timeout "$raw_cap" $PY benchmarks/mjx_throughput.py --batch "${RAW_BATCH:-9000}" \
    --repeats 2 --envs "${RAW_ENVS:-reacher-I,hopper,halfcheetah,swimmer}" \
    --out "$R/raw.json" 2>&1 | tee -a "$LOG"
  cp "$R/raw.json" "$OUT/raw.json" 2>/dev/null
  # training / raw per finished suite (counts the target-evaluation rollouts)
  [ -f "$R/raw.json" ] && $PY benchmarks/mujoco_ratio.py "$M" "$R/raw.json" \
    --out "$R/ratio.md" 2>&1 | tee -a "$LOG"
  packed=0
fi
[ "${packed:-0}" = 1 ] || pack
echo "total $(( $(date +%s) - T0 ))s" | tee -a "$LOG"
