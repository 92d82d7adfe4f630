set -x
# Usage: bash benchmarks/results/mujoco-cpu-20changes/run-halfcheetah-paper-iw.sh
#   (from a checkout whose .venv is built; writes to /tmp/hc-iw, then copies what is
#   committed into benchmarks/results/mujoco-cpu-20changes/halfcheetah-paper-iw/).
# CPU, session 27 (2026-12-21), code of commit 21e8276 (Intel Xeon, AVX-512, as sessions
# 20-26's). Table V's one empty cell: the authors' IW (`proposed-ref`) under `paper` on
# HalfCheetah, at session 13's scale (10 changes x 1 seed, 30 adaptation / 80 pretraining
# iterations), beside Pretrained again (a check: equals session 13's `paper` Pretrained
# run for run, its pretrained policies retrained from the same keys).
W=/tmp/hc-iw
mkdir -p $W
( time .venv/bin/python -m irljax run halfcheetah --profiles paper --methods pretrained,proposed-ref \
    --changes 10 --seeds 1 --iterations 30 --pretrain-iterations 80 --lr-grid none --no-latency \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1
D=benchmarks/results/mujoco-cpu-20changes; N=$D/halfcheetah-paper-iw
bash benchmarks/keep_suite.sh $W/halfcheetah $N/halfcheetah  # inline when it ran; the same files
cp $W/log-halfcheetah.txt $N/
# paired by change, beside session 13's four methods (@s13: its folder, both profiles)
.venv/bin/python benchmarks/paired.py $W/halfcheetah --profile paper --also $D/mujoco/halfcheetah@s13 \
  --pairs "proposed-ref:pretrained,pretrained:pretrained@s13,proposed-ref:proposed@s13,proposed-ref:random@s13,pretrained@s13:random@s13" \
  --out $N/paired.md
