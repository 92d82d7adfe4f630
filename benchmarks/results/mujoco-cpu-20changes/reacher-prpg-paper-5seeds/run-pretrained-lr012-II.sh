set -x
cd /tmp/cpuw
# CPU, session 25 (2026-12-21), code of commit 13143df (Intel Xeon, AVX-512, as sessions
# 20-24's; the computation is that of 16a0a05). Type II's nearest step to the authors' IW
# at lr 0.005 (1.2x Pretrained's at 0.01 by step-ratio-iteration0.txt): Pretrained at lr
# 0.012 beside lr 0.01 (a check: equals session 21's run for run), from the committed
# pretrained policies (restored, loaded, not retrained). From 06:39 UTC, alone.
mkdir -p /tmp/plr012/reacher-II
tar -C /tmp/plr012/reacher-II -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-II/pretrain.tar.gz
( time .venv/bin/python -m irljax run reacher-II --profiles paper --methods pretrained --lr-grid 0.012 \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/plr012/reacher-II ) \
  > /tmp/plr012/log-reacher-II-lr012.txt 2>&1
# analysis (from the project root, after the run; D below, the folder copied as committed)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds; N=$D/reacher-II-lr012
mkdir -p $N && cp /tmp/plr012/reacher-II/{fig9.png,manifest.json,summary.json,tables.md} $N/
gzip -9 -n -c /tmp/plr012/reacher-II/runs.csv > $N/runs.csv.gz; optipng -quiet -o2 -strip all $N/fig9.png
cp /tmp/plr012/log-reacher-II-lr012.txt $D/
P="pretrained@lr=0.012:pretrained,pretrained:pretrained@s21,proposed-ref@iw@lr=0.005:pretrained@lr=0.012,pretrained@g@lr=0.02:pretrained@lr=0.012,proposed-ref@iw:pretrained@lr=0.012"
for BR in "" --by-run; do
  .venv/bin/python benchmarks/paired.py $N --profile paper $BR --also $D/reacher-II-iw-lr@iw \
    --also $D/reacher-II@s21 --also $D/reacher-II-lr@g --pairs "$P" --out $D/paired-II-lr012${BR:+-by-run}.md
done
