set -x
# Usage: bash benchmarks/results/hopper-released-adapt100/run.sh
#   (from a checkout whose .venv is built; writes to /tmp/hop-a100, then copies what is
#   committed into benchmarks/results/hopper-released-adapt100/).
# CPU, session 28 (2026-12-21), code of commit 6550bb1 (Intel Xeon, AVX-512, as sessions
# 20-27's). One factor: adaptation length on Hopper with the released reward (the reward
# the authors' code runs; its IW direction, iw_invert 0, the profile's default there) under
# `public-code`. Session 12 ran 30 adaptation iterations (Proposed - Pretrained +1.85 +- 0.56
# over 20 changes); the authors' own stored Hopper demo gives +5.63 over its first 30
# iterations, +13.60 over its first 100 and +12.40 over all 500
# (benchmarks/results/authors-demo-curves/summary.md, last section). Here: the same 20
# changes and 80 pretraining iterations, 100 adaptation iterations; scored over the first
# 30 (--to-iteration 30) and all 100, paired by change, beside session 12's run.
W=/tmp/hop-a100
mkdir -p $W
( time .venv/bin/python -m irljax run hopper-released --profiles public-code --methods pretrained,proposed \
    --changes 20 --seeds 1 --iterations 100 --pretrain-iterations 80 --lr-grid none --no-latency \
    --out $W/hopper-released ) > $W/log-hopper-released.txt 2>&1
N=benchmarks/results/hopper-released-adapt100
bash benchmarks/keep_suite.sh $W/hopper-released $N/hopper-released  # inline when it ran; the same files
cp $W/log-hopper-released.txt $N/
S12=benchmarks/results/mujoco-cpu-20changes/ablation-public-code-hopper/hopper-released-iwinv0
for L in 30 100; do
  .venv/bin/python benchmarks/paired.py $W/hopper-released --profile public-code --to-iteration $L \
    --also $S12@s12 --pairs "proposed:pretrained,proposed@s12:pretrained@s12,pretrained:pretrained@s12" \
    --out $N/paired-first$L.md
done
# added after the run (the same /tmp folder, by hand, 14:43 UTC): paired-first100.md again
# without the @s12 pairs (session 12's run has 30 iterations, so "--to-iteration 100" scored
# it over 30 against 100 here: not a pair), and iterations 30-99 and 90-99
.venv/bin/python benchmarks/paired.py $W/hopper-released --profile public-code --to-iteration 100 \
  --pairs "proposed:pretrained" --out $N/paired-first100.md
for K in 30 90; do
  .venv/bin/python benchmarks/paired.py $W/hopper-released --profile public-code --from-iteration $K \
    --pairs "proposed:pretrained" --out $N/paired-from$K.md
done
