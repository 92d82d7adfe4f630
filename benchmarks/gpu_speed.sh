#!/usr/bin/env bash
# Issue 13's targets measured side by side in ONE call on one GPU machine (at most 10 min):
#
#   OUT=/some/dir [DEADLINE=540] [PASSES="..."] bash benchmarks/gpu_speed.sh
#
# Each pass is `irljax bench` (every navigation table: Types I, II, III; nav-I and nav-III
# fused) at the paper's scale into a fresh folder, timed as a whole (the `wall` column:
# process start, jax import, compiles, pretraining, chunks, report), with its own
# compilation cache state:
#   one-cold     --profiles public-code, empty cache          (target <= 30 s)
#   one-warm     the same, the cache one-cold filled           (target <= 10 s)
#   four-cold    all four profiles, empty cache                (target <= 60 s)
#   four-warm    the same, the cache four-cold filled
#   one-cold-lazy one-cold with --compile-workers 0 (each program compiled at its first
#                call, one after another: what irljax.precompile's threads save)
#   one-cold-tf  one-cold with JAX_THREEFRY_GPU_KERNEL_LOWERING=1 (one GPU kernel per
#                threefry call instead of the inlined hash: the largest compile lever
#                found on CPU, benchmarks/results/speed/compile-cpu.md; same bits)
# Knobs, each nav-II alone (public-code; the suite whose 500 iterations are most of the
# compute) from an empty cache of its own, so its compile and its suite both show:
#   II-base      no knob                                   II-tf     threefry kernel (above)
#   II-cboff     XLA_FLAGS=--xla_gpu_enable_command_buffer= (no CUDA graphs)
#   II-cbwhile   command buffers also for WHILE / CONDITIONAL (loops as one CUDA graph)
#   II-f32       JAX_DEFAULT_MATMUL_PRECISION=highest (true f32 matmuls: is TF32 the speed?)
#   II-unroll10  --config unroll=10 (the rollout's time loop, 10 steps a body)
#   II-logp0     --config rollout_logp=False (the behaviour density by a second forward
#                pass over the batch, as before 2026-12-22; II-base takes the rollout's)
#   II-draws0    --config draws_ahead=False (the rollout's random draws inside its time
#                loop, as before 2026-12-22; II-base draws them ahead of it)
# their runs.csv md5 goes to the log (the same bits as II-base or not).
# PASSES picks and orders them (default: the six, in that order); a pass starts only
# with at least MIN_START (60) s left and is cut at the deadline. After every pass the
# per-suite rows (summary.json: wall, pretraining, adaptation compute, the host's seconds in
# argument building, dispatch, fetches and checkpoint writes) and the pass's own
# wall are appended to $OUT/passes.csv, the pass's timing.json (its wall by phase) to the
# log, and the small files (tables.md, timing.json, summary.json, manifest.json of every
# suite) are packed into $OUT/speed.tar.gz.
# BENCH_ARGS: more `irljax bench` options (a CPU dry run: "--changes 1 --seeds 1
# --iterations 2 --pretrain-iterations 2 --methods random,proposed --lr-grid none").
# PY: the interpreter (default python3).
set -u
T0=$(date +%s)
OUT=${OUT:-results/gpu-speed}
DEADLINE=${DEADLINE:-540}
PASSES=${PASSES:-one-cold one-warm four-cold four-warm one-cold-lazy one-cold-tf}
PY=${PY:-python3}
BENCH_ARGS=${BENCH_ARGS:-}
export PYTHONUNBUFFERED=1
# the passes set their own cache folder (IRLJAX_CACHE_DIR), which these would override
unset JAX_COMPILATION_CACHE_DIR IRLJAX_NO_CACHE
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
OUT=$(mkdir -p "$OUT" && cd "$OUT" && pwd)
W=${WORK:-$(mktemp -d)}
mkdir -p "$W"
LOG=$OUT/log.txt
CSV=$OUT/passes.csv
left() { echo $((DEADLINE - ($(date +%s) - T0))); }
$PY -c "import jax; print('jax', jax.__version__, jax.devices())" 2>&1 | tee -a "$LOG"
nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | tee -a "$LOG"
[ -f "$CSV" ] || echo "pass,suite,runs,suite_wall_s,pretrain_s,adapt_compute_s,host_args_s,host_dispatch_s,host_fetch_s,host_write_s,pass_wall_s,rc" >"$CSV"

for p in $PASSES; do
  case $p in
    one-cold | four-cold | one-cold-tf | one-cold-lazy)
      cache=$W/cache-$p
      rm -rf "$cache" ;;  # cold means an empty cache, also on a warm machine
    II-*)
      cache=$W/cache-$p
      rm -rf "$cache" ;;
    one-warm | four-warm)
      cache=$W/cache-${p%-warm}-cold
      [ -d "$cache" ] || echo "[$p] warning: $(basename "$cache") is empty (run its cold pass first)" | tee -a "$LOG" ;;
    *) echo "unknown pass $p" | tee -a "$LOG"; continue ;;
  esac
  prof=""
  [ "${p%%-*}" = one ] && prof="--profiles public-code"
  xla=${XLA_FLAGS:-}
  prec=${JAX_DEFAULT_MATMUL_PRECISION:-}
  knob=""
  case $p in
    II-*) prof="--profiles public-code --suites nav-II" ;;
  esac
  case $p in
    II-cboff) xla="$xla --xla_gpu_enable_command_buffer=" ;;
    II-cbwhile) xla="$xla --xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL" ;;
    II-f32) prec=highest ;;
    II-unroll10) knob="--config unroll=10" ;;
    II-logp0) knob="--config rollout_logp=False" ;;
    II-draws0) knob="--config draws_ahead=False" ;;
  esac
  rm -rf "${W:?}/$p"  # a fresh folder: a finished one would resume and compute nothing
  tf=0
  case $p in one-cold-tf | II-tf) tf=1 ;; esac
  lazy=""
  [ "$p" = one-cold-lazy ] && lazy="--compile-workers 0"
  l=$(left)
  if [ "$l" -lt "${MIN_START:-60}" ]; then
    echo "[$p] not started: ${l}s left" | tee -a "$LOG"
    continue
  fi
  echo "[$p] $(date -u +%FT%TZ) cache $(basename "$cache") threefry-kernel $tf xla '$xla' precision '$prec' $knob cap ${l}s" | tee -a "$LOG"
  s=$(date +%s)
  # shellcheck disable=SC2086
  penv=(XLA_FLAGS="$xla")
  [ -n "$prec" ] && penv+=(JAX_DEFAULT_MATMUL_PRECISION="$prec")
  env "${penv[@]}" IRLJAX_CACHE_DIR="$cache" JAX_THREEFRY_GPU_KERNEL_LOWERING=$tf timeout "$l" \
    $PY -m irljax bench --scale paper $prof $lazy $knob --out "$W/$p" --no-latency --quiet $BENCH_ARGS >"$W/$p.log" 2>&1
  rc=$?
  for f in "$W/$p"/*/runs.csv; do [ -f "$f" ] && echo "[$p] md5 $(basename "$(dirname "$f")") $(md5sum <"$f" | cut -c1-32)" | tee -a "$LOG"; done
  wall=$(($(date +%s) - s))
  tail -2 "$W/$p.log" | tee -a "$LOG"
  echo "[$p] rc=$rc wall ${wall}s" | tee -a "$LOG"
  # the pass's own split of its wall (irljax bench's timing.json: imports, init, prepare,
  # compile_ahead, each suite and its writes, the report's load / tables / figures)
  [ -f "$W/$p/timing.json" ] && echo "[$p] timing $(tr -s ' \n' ' ' <"$W/$p/timing.json")" | tee -a "$LOG"
  $PY - "$W/$p" "$p" "$wall" "$rc" >>"$CSV" <<'EOF'
import json, pathlib, sys
root, name, wall, rc = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
rows = 0
for f in sorted(root.glob("*/summary.json")):
    s = json.loads(f.read_text())
    host = s.get("host_seconds", {}).values()  # summed over pretraining and adaptation
    h = [sum(p.get(k, 0.0) for p in host) for k in ("args", "dispatch", "fetch", "write")]
    print(f"{name},{s['suite']},{s['runs']},{s['wall_seconds']:.1f},"
          f"{s['pretrain_seconds_this_session']:.1f},{s['compute_seconds_this_session']:.1f},"
          + ",".join(f"{x:.2f}" for x in h) + f",{wall},{rc}")
    rows += 1
if not rows:
    print(f"{name},,,,,,,,,,{wall},{rc}")
EOF
  (cd "$W" && tar -czf "$OUT/speed.tar.gz" --exclude='chunks*' --exclude='pretrain*' \
    --exclude='.lock' --exclude='runs.*' --exclude='cache-*' ./*.log \
    $(for d in $PASSES; do [ -d "$d" ] && echo "$d"; done))
done
cat "$CSV" | tee -a "$LOG"
echo "total $(($(date +%s) - T0))s" | tee -a "$LOG"
