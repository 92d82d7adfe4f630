set -x
# Usage: bash benchmarks/results/halfcheetah-pretrain400/run.sh
#   (from a checkout whose .venv is built; writes to /tmp/hc-p400, then copies what is
#   committed into benchmarks/results/halfcheetah-pretrain400/).
# CPU, session 28 (2026-12-21), code of commit 6550bb1's library (Intel Xeon, AVX-512).
# One factor: pretraining length on HalfCheetah under `public-code`, beside
# halfcheetah-adapt100 (80 pretraining iterations, the same 100 adaptation iterations):
# 400 pretraining iterations (the authors' 2000: hours here; measured after the run: 2289 s per 400 for 6 policies, so about 3.2 h), the first 6 of its 10
# changes (change c is drawn from its own key, so they are the same changes; the pretrained
# policies differ by their length and, at float level, by the batch of 6 instead of 10).
W=/tmp/hc-p400
mkdir -p $W
( time .venv/bin/python -m irljax run halfcheetah --profiles public-code --methods pretrained,proposed \
    --changes 6 --seeds 1 --iterations 100 --pretrain-iterations 400 --lr-grid none --no-latency \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1
N=benchmarks/results/halfcheetah-pretrain400
bash benchmarks/keep_suite.sh $W/halfcheetah $N/halfcheetah  # inline when it ran; the same files
cp $W/log-halfcheetah.txt $N/
A=benchmarks/results/halfcheetah-adapt100/halfcheetah
for R in "--to-iteration 30" "--to-iteration 100" "--from-iteration 90"; do
  .venv/bin/python benchmarks/paired.py $W/halfcheetah --profile public-code $R --also $A@p80 \
    --pairs "proposed:pretrained,proposed@p80:pretrained@p80,pretrained:pretrained@p80,proposed:proposed@p80"
done > $N/paired.md
# added after the run (by hand, 15:50 UTC, from the two runs' /tmp folders, whose pretrain
# checkpoints are not committed): the pretraining curves per change, 400 and 80 iterations
.venv/bin/python benchmarks/pretrain_curves.py $W/halfcheetah --out $N/pretrain-curves-400.md
.venv/bin/python benchmarks/pretrain_curves.py /tmp/hc-a100/halfcheetah --out $N/pretrain-curves-80.md
