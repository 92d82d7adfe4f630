set -x
cd /tmp/cpuw
# CPU, session 25 (2026-12-21), code of commit 6d6a65e (Intel Xeon, AVX-512, as sessions
# 20-24's; the computation is that of 16a0a05). Type I's nearest step to the authors' IW
# at lr 0.005 (1.6x Pretrained's at 0.01 by step-ratio-iteration0.txt): Pretrained at lr
# 0.015 beside lr 0.01 (a check: equals session 20's run for run), from the committed
# pretrained policies (restored, loaded, not retrained). 05:58-06:25 UTC, alone.
mkdir -p /tmp/plr015-II/reacher-I
tar -C /tmp/plr015-II/reacher-I -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-I/pretrain.tar.gz
( time .venv/bin/python -m irljax run reacher-I --profiles paper --methods pretrained --lr-grid 0.015 \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/plr015-II/reacher-I ) \
  > /tmp/plr015-II/log-reacher-I-lr015-I.txt 2>&1
# analysis (from the project root, after the run; D below, the folder copied as committed)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds; N=$D/reacher-I-lr015
mkdir -p $N && cp /tmp/plr015-II/reacher-I/{fig9.png,manifest.json,summary.json,tables.md} $N/
gzip -9 -n -c /tmp/plr015-II/reacher-I/runs.csv > $N/runs.csv.gz; optipng -quiet -o2 -strip all $N/fig9.png
cp /tmp/plr015-II/log-reacher-I-lr015-I.txt $D/log-reacher-I-lr015.txt
P="pretrained@lr=0.015:pretrained,pretrained:pretrained@s20,proposed-ref@iw@lr=0.005:pretrained@lr=0.015,pretrained@g@lr=0.02:pretrained@lr=0.015,proposed-ref@iw:pretrained@lr=0.015"
for BR in "" --by-run; do
  .venv/bin/python benchmarks/paired.py $N --profile paper $BR --also $D/reacher-I-iw-lr@iw \
    --also $D/reacher-I@s20 --also $D/reacher-I-lr@g --pairs "$P" --out $D/paired-I-lr015${BR:+-by-run}.md
done
