set -x
# Usage: bash benchmarks/results/hopper-demo500/run.sh
#   (from a checkout whose .venv is built, beside benchmarks/results/demo-change/, which it
#   reads; writes to /tmp/hop-demo500, then copies what is committed into
#   benchmarks/results/hopper-demo500/).
# CPU, session 29 (2026-12-21; AMD EPYC, AVX-512). One factor: the pretraining length on
# the authors' Hopper demo change (v_goal 1.0 -> 1.6, the released reward, `public-code`):
# 500 pretraining iterations (the authors' and `public-code`'s number) against the 80 of
# ../demo-change/hopper-released, on its first 5 changes (the same keys); Random /
# Pretrained / Proposed adapted 100 iterations (the demo 500: its first 100 are the
# like-for-like window, benchmarks/results/authors-demo-curves/summary.md).
W=/tmp/hop-demo500
N=benchmarks/results/hopper-demo500
mkdir -p $W
( time .venv/bin/python -m irljax run hopper-released --profiles public-code \
    --methods random,pretrained,proposed --changes 5 --seeds 1 --iterations 100 \
    --lr-grid none --no-latency --env-set prev.v_goal=1.0 --env-set new.v_goal=1.6 \
    --out $W/hopper-released ) > $W/log-hopper-released.txt 2>&1
bash benchmarks/keep_suite.sh $W/hopper-released $N/hopper-released
cp $W/log-hopper-released.txt $N/
A=benchmarks/results/demo-change/hopper-released
for R in "--to-iteration 30" "--to-iteration 100" "--from-iteration 90"; do
  .venv/bin/python benchmarks/paired.py $W/hopper-released --profile public-code $R --also $A@p80 \
    --pairs "proposed:pretrained,pretrained:random,proposed@p80:pretrained@p80,pretrained:pretrained@p80,proposed:proposed@p80"
done > $N/paired.md
.venv/bin/python benchmarks/pretrain_curves.py $W/hopper-released --out $N/pretrain-curves-500.md
