set -x
cd /tmp/cpuw
# CPU, session 25 (2026-12-21), code of commit 18da293 (Intel Xeon, AVX-512, as sessions
# 20-24's; the computation is that of 16a0a05, which ran run-pretrained-lr02-III.sh).
# After lr 0.02 (a 2x step) tied with the authors' IW at lr 0.005 (1.4x Pretrained's step
# at 0.01 by step-ratio-iteration0.txt), Pretrained at the nearest step, lr 0.015, beside
# lr 0.01 (a check: equals session 21's run for run), from the committed pretrained
# policies (restored, loaded, not retrained). 05:32-05:57 UTC, alone on the machine.
mkdir -p /tmp/plr015/reacher-III
tar -C /tmp/plr015/reacher-III -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-III/pretrain.tar.gz
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained --lr-grid 0.015 \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/plr015/reacher-III ) \
  > /tmp/plr015/log-reacher-III-lr015.txt 2>&1
# analysis (from the project root, after the run; D below, the folder copied as committed)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds; N=$D/reacher-III-lr015
mkdir -p $N && cp /tmp/plr015/reacher-III/{fig9.png,manifest.json,summary.json,tables.md} $N/
gzip -9 -n -c /tmp/plr015/reacher-III/runs.csv > $N/runs.csv.gz; optipng -quiet -o2 -strip all $N/fig9.png
cp /tmp/plr015/log-reacher-III-lr015.txt $D/
P="pretrained@lr=0.015:pretrained,pretrained:pretrained@s21,proposed-ref@iw@lr=0.005:pretrained@lr=0.015,pretrained@b@lr=0.02:pretrained@lr=0.015,proposed-ref@iw:pretrained@lr=0.015"
for BR in "" --by-run; do
  .venv/bin/python benchmarks/paired.py $N --profile paper $BR --also $D/reacher-III-iw-lr@iw \
    --also $D/reacher-III@s21 --also $D/reacher-III-lr02@b --pairs "$P" --out $D/paired-III-lr015${BR:+-by-run}.md
done
