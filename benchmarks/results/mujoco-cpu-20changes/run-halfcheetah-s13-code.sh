set -x
# Usage: bash benchmarks/results/mujoco-cpu-20changes/run-halfcheetah-s13-code.sh
#   (from the project root of a checkout whose .venv is built; makes a worktree of
#   commit 2551677 in /tmp/s13w and runs there, writing to /tmp/hc-s13).
# CPU, session 27 (2026-12-21), this Intel Xeon. One factor after
# run-halfcheetah-two-profiles.sh: session 13's code (commit 2551677) with session 13's
# profiles and chunk size, Pretrained only, against the same with this session's code.
# Only the pretraining is compared (session 13's summary.json keeps the mean of the last
# 10 pretraining returns per profile); the run is stopped once pretraining has ended.
# As run: 12:16-12:56 UTC (pretraining 38:57), beside the fresh-clone test suite for 11 min.
git worktree add -f /tmp/s13w 2551677 --detach 2>/dev/null || true
ln -sfn "$PWD/.venv" /tmp/s13w/.venv
W=/tmp/hc-s13
mkdir -p $W
cd /tmp/s13w
( time .venv/bin/python -m irljax run halfcheetah --profiles public-code,paper --methods pretrained \
    --changes 10 --seeds 1 --iterations 30 --pretrain-iterations 80 --no-latency --chunk-size 16 \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1 &
pid=$!
# pretraining ends when its last policies are written; then the run is stopped
while kill -0 $pid 2>/dev/null && ! grep -q "halfcheetah\] chunks" $W/log-halfcheetah.txt; do sleep 20; done
sleep 5; pkill -f "irljax run halfcheetah --profiles public-code,paper --methods pretrained" || true
cd - >/dev/null
D=benchmarks/results/mujoco-cpu-20changes; N=$D/halfcheetah-paper-iw
cp $W/log-halfcheetah.txt $N/log-halfcheetah-s13-code.txt
.venv/bin/python $N/pretrain_means.py /tmp/hc-s13/halfcheetah /tmp/hc-2p/halfcheetah /tmp/hc-iw/halfcheetah \
  > $N/pretrain-means.txt
