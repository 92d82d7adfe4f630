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
# analysis (from the project root, after both runs; D below, folders copied as committed)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds
for F in I II I-lr05 II-lr05; do
  N=$D/reacher-${F%-lr05}-lr; [ "$F" != "${F%-lr05}" ] && N=$D/reacher-$F
  mkdir -p $N && cp /tmp/plr/reacher-$F/{fig9.png,manifest.json,summary.json,tables.md} $N/
  gzip -9 -n -c /tmp/plr/reacher-$F/runs.csv > $N/runs.csv.gz; optipng -quiet -o2 -strip all $N/fig9.png
done
P="pretrained@lr=0.02:pretrained,pretrained@lr=0.03:pretrained,pretrained@05@lr=0.05:pretrained,pretrained@05@lr=0.05:pretrained@lr=0.03,proposed-ref@p:pretrained,proposed-ref@p:pretrained@lr=0.02,proposed-ref@p:pretrained@lr=0.03,proposed-ref@p:pretrained@05@lr=0.05,pretrained@05:pretrained"
for T in I II; do S=s20; [ $T = II ] && S=s21
  for BR in "" --by-run; do
    .venv/bin/python benchmarks/paired.py $D/reacher-$T-lr --profile paper $BR --also $D/reacher-$T-lr05@05 \
      --also $D/reacher-$T-proposed@p --also $D/reacher-$T@$S --pairs "$P,pretrained:pretrained@$S" \
      --out $D/paired-$T-lr${BR:+-by-run}.md
  done
done
# the diverged runs: first non-finite return, largest finite gradient norm before it
.venv/bin/python - > $D/diverged-lr.txt <<'PY'
import pandas as pd
D = "benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds"
for f in ["reacher-I-lr05", "reacher-II-lr05", "reacher-I-proposed"]:
    x = pd.read_csv(f"{D}/{f}/runs.csv.gz")
    for (m, c, s), g in x[x.diverged_run].groupby(["method", "change", "seed"]):
        print(f, m, f"change {c} seed {s}: first non-finite iteration", g[~g.finite].iteration.min(),
              f"largest finite grad norm {g[g.finite].grad_norm.max():.3g}")
PY
