set -x
cd /tmp/cpuw
# CPU, session 22 (2026-12-20), code of commit 62357df (Intel Xeon, AVX-512, as sessions
# 20-21's). Type II under `paper` at the authors' 500 / 500 and the paper's 20 changes, one
# seed: does Pretrained - Random, a tie at 4 changes on this CPU's policies (session 21),
# hold over 20? As run: 20:17-21:50 UTC (the fresh-clone test suite beside it for 15 min).
# The pretrained policies (pretrain/, 0.9 MB) are not committed: the tree would leave too
# little of the 64 MiB a MuJoCo GPU call carries.
mkdir -p /tmp/p20
( time .venv/bin/python -m irljax run reacher-II --profiles paper --methods random,pretrained,proposed,proposed-ref \
    --changes 20 --seeds 1 --iterations 500 --pretrain-iterations 500 --out /tmp/p20/reacher-II ) \
  > /tmp/p20/log-reacher-II.txt 2>&1
# analysis (from the project root; pretrain_curves.py reads the pretrain/ left in /tmp)
N=benchmarks/results/mujoco-cpu-20changes/reacher-II-paper-20changes
D=benchmarks/results/mujoco-cpu-20changes
.venv/bin/python benchmarks/paired.py $N/reacher-II --profile paper \
  --pairs proposed:pretrained,proposed-ref:pretrained,proposed-ref:proposed,pretrained:random,proposed:random --out $N/paired.md
.venv/bin/python benchmarks/pretrain_curves.py /tmp/p20/reacher-II --out $N/reacher-II/pretrain_curves.md
.venv/bin/python $D/reacher-prpg-paper-5seeds/iteration0.py $N/reacher-II/runs.csv.gz $D/reacher-prpg-paper-5seeds/reacher-II/runs.csv.gz --seed 0
.venv/bin/python $D/reacher-prpg-paper-5seeds/iteration0.py $N/reacher-II/runs.csv.gz $D/reacher-II-paper-5seeds/reacher-II/runs.csv.gz --seed 0
