set -x
# Usage: bash benchmarks/results/demo-change/run.sh
#   (from a checkout whose .venv is built; writes to /tmp/demo-change, then copies what is
#   committed into benchmarks/results/demo-change/).
# CPU, session 29 (2026-12-21; AMD EPYC, AVX-512: sessions 20-28 had an Intel Xeon; the same
# software). One factor: the
# change. Session 28's halfcheetah-adapt100 / hopper-released-adapt100 drew 10 / 20 changes
# v_goal ~ U[0, 2] -> U[0, 2] and found Proposed - Pretrained a fifth to a half of the
# authors' stored demo (benchmarks/results/authors-demo-curves/summary.md), whose single
# change is v_goal 1.0 -> 0.4 (cheetah) and 1.0 -> 1.6 (hopper). Here every change is the
# demo's (--env-set prev.v_goal / new.v_goal); the rest as those runs: `public-code`, 80
# pretraining and 100 adaptation iterations, the same keys (change index c pretrains and
# adapts with the same keys as change c there), so the pairing by change is common random
# numbers across the two runs too.
W=/tmp/demo-change
N=benchmarks/results/demo-change
mkdir -p $W
run() {  # suite, number of changes, new v_goal, the session-28 folder it sits beside
  ( time .venv/bin/python -m irljax run $1 --profiles public-code --methods pretrained,proposed \
      --changes $2 --seeds 1 --iterations 100 --pretrain-iterations 80 --lr-grid none --no-latency \
      --env-set prev.v_goal=1.0 --env-set new.v_goal=$3 --out $W/$1 ) > $W/log-$1.txt 2>&1
  bash benchmarks/keep_suite.sh $W/$1 $N/$1
  cp $W/log-$1.txt $N/
  for L in 30 100; do
    .venv/bin/python benchmarks/paired.py $W/$1 --profile public-code --to-iteration $L \
      --also $4@u02 --pairs "proposed:pretrained,proposed@u02:pretrained@u02,pretrained:pretrained@u02,proposed:proposed@u02" \
      --out $N/paired-$1-first$L.md
  done
  .venv/bin/python benchmarks/paired.py $W/$1 --profile public-code --from-iteration 90 \
    --pairs "proposed:pretrained" --out $N/paired-$1-from90.md
}
run halfcheetah 10 0.4 benchmarks/results/halfcheetah-adapt100/halfcheetah
run hopper-released 20 1.6 benchmarks/results/hopper-released-adapt100/hopper-released
# added after the run (by hand, 17:50 UTC, from its /tmp folder: the pretrain checkpoints
# are not committed): Hopper's pretraining curves per change (HalfCheetah's:
# ../halfcheetah-demo2000/pretrain-curves-80.md)
.venv/bin/python benchmarks/pretrain_curves.py $W/hopper-released --out $N/pretrain-curves-hopper-released.md
