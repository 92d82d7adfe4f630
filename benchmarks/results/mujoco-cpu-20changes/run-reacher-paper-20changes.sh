set -x
# Usage: bash benchmarks/results/mujoco-cpu-20changes/run-reacher-paper-20changes.sh T
#   (T = I, II or III; run from a checkout whose
# .venv is built; writes to /tmp/p20-T, then copies what is committed into
# benchmarks/results/mujoco-cpu-20changes/reacher-T-paper-20changes/).
# CPU, session 26 (2026-12-21), code of commit eda748a (Intel Xeon, AVX-512, as sessions
# 20-25's). Session 22's command (Type II, 20 changes x 1 seed under `paper`, 500 / 500)
# on another type: one factor against the 4 x 5 runs of sessions 20-21, the number of
# changes (4 -> 20; one seed instead of five). Type III first (its Pretrained - Random was
# -0.09 +- 2.02 at 4 x 5), then Type I. As run: III 07:37-08:45 UTC, alone; I 08:51-10:07 UTC
# (the fresh-clone test suite beside it for 15 min).
T=${1:?type: I, II or III}
W=/tmp/p20-$T
mkdir -p $W
( time .venv/bin/python -m irljax run reacher-$T --profiles paper --methods random,pretrained,proposed,proposed-ref \
    --changes 20 --seeds 1 --iterations 500 --pretrain-iterations 500 --out $W/reacher-$T ) \
  > $W/log-reacher-$T.txt 2>&1
# analysis (pretrain_curves.py reads the pretrain/ left in /tmp; the pretrained policies are
# not committed: the tree would leave too little of what a MuJoCo GPU call carries)
D=benchmarks/results/mujoco-cpu-20changes; N=$D/reacher-$T-paper-20changes
mkdir -p $N/reacher-$T && cp $W/reacher-$T/{fig9.png,manifest.json,summary.json,tables.md} $N/reacher-$T/
gzip -9 -n -c $W/reacher-$T/runs.csv > $N/reacher-$T/runs.csv.gz; optipng -quiet -o2 -strip all $N/reacher-$T/fig9.png
cp $W/log-reacher-$T.txt $N/
.venv/bin/python benchmarks/paired.py $W/reacher-$T --profile paper \
  --pairs proposed:pretrained,proposed-ref:pretrained,proposed-ref:proposed,pretrained:random,proposed:random --out $N/paired.md
.venv/bin/python benchmarks/pretrain_curves.py $W/reacher-$T --out $N/reacher-$T/pretrain_curves.md
# the same pretrained policies as the 4 x 5 run's (seed 0, changes 0-3)?
.venv/bin/python $D/reacher-prpg-paper-5seeds/iteration0.py $N/reacher-$T/runs.csv.gz \
  $D/reacher-prpg-paper-5seeds/reacher-$T/runs.csv.gz --seed 0 > $N/iteration0.txt
