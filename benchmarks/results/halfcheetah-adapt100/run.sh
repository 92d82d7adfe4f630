set -x
# Usage: bash benchmarks/results/halfcheetah-adapt100/run.sh
#   (from a checkout whose .venv is built; writes to /tmp/hc-a100, then copies what is
#   committed into benchmarks/results/halfcheetah-adapt100/).
# CPU, session 28 (2026-12-21), code of commit 6550bb1 (Intel Xeon, AVX-512, as sessions
# 20-27's). One factor: adaptation length on HalfCheetah under `public-code`. Session 13
# ran 30 adaptation iterations (Proposed - Pretrained +0.26 +- 0.19, a tie); the authors'
# own stored HalfCheetah demo gives -0.30 over its first 30 iterations, +2.35 over its first
# 100 and +5.79 over all 2000 (benchmarks/authors_curves.py --windows:
# benchmarks/results/authors-demo-curves/summary.md, last section). Here: the same 10
# changes and 80 pretraining iterations, 100 adaptation iterations; scored over the first
# 30 (--to-iteration 30) and all 100, paired by change.
W=/tmp/hc-a100
mkdir -p $W
( time .venv/bin/python -m irljax run halfcheetah --profiles public-code --methods pretrained,proposed \
    --changes 10 --seeds 1 --iterations 100 --pretrain-iterations 80 --lr-grid none --no-latency \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1
N=benchmarks/results/halfcheetah-adapt100
bash benchmarks/keep_suite.sh $W/halfcheetah $N/halfcheetah  # inline when it ran; the same files
cp $W/log-halfcheetah.txt $N/
for L in 30 100; do
  .venv/bin/python benchmarks/paired.py $W/halfcheetah --profile public-code --to-iteration $L \
    --pairs "proposed:pretrained" --out $N/paired-first$L.md
done
# added after the run (the same /tmp folder, by hand, 14:07 UTC): iterations 30-99 and 90-99
for K in 30 90; do
  .venv/bin/python benchmarks/paired.py $W/halfcheetah --profile public-code --from-iteration $K \
    --pairs "proposed:pretrained" --out $N/paired-from$K.md
done
