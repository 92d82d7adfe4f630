set -x
cd /tmp/cpuw
# CPU, session 23 (2026-12-20), code of commit ae1a71b (Intel Xeon, AVX-512, as sessions
# 20-22's). One factor against sessions 20-21's Pretrained and the authors' IW under
# `paper` (plain SGD, lr 0.01, no baseline): Pretrained's learning rate. The authors' IW
# multiplies each episode's reward-to-go by zscore(max_j m_j - m_i) shifted to min 0,
# whose batch mean is (max_j m_j - mean_j m_j) / std_j m_j (for 50 normal draws about
# 2.25), with the same loss normaliser as Pretrained on Reacher (fixed-length episodes):
# at the same lr its step is about twice Pretrained's. Does Pretrained at a larger lr
# close IW's +2.84 (I) / +2.95 (II) over Pretrained at 0.01? From the committed
# pretrained policies (restored, loaded, not retrained); lr 0.01 runs again beside them
# (a check: it equals sessions 20-21's Pretrained run for run, same CPU and code path).
# As run: GRID=0.02,0.03 with TYPES="I II" (22:24-23:46 UTC, alone), then GRID=0.05 with
# TYPES="II I" into folders suffixed -lr05 (a second run; the 0.05 cell was needed once
# 0.03, the top of the first grid, came out best on both types).
GRID=${GRID:-0.02,0.03}; SUF=${SUF:-}
for T in ${TYPES:-I II}; do
  mkdir -p /tmp/plr/reacher-$T$SUF
  tar -C /tmp/plr/reacher-$T$SUF -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-$T/pretrain.tar.gz
  ( time .venv/bin/python -m irljax run reacher-$T --profiles paper --methods pretrained --lr-grid $GRID \
      --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/plr/reacher-$T$SUF ) \
    > /tmp/plr/log-reacher-$T$SUF-lr.txt 2>&1
done
