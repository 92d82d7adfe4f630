set -x
# Usage: bash benchmarks/results/mujoco-cpu-20changes/run-halfcheetah-two-profiles.sh
#   (after run-halfcheetah-paper-iw.sh, from the project root; writes to /tmp/hc-2p, then
#   copies what is committed into halfcheetah-paper-iw/two-profiles/).
# CPU, session 27 (2026-12-21), code of commit 21e8276, this Intel Xeon. One factor after
# run-halfcheetah-mujoco41.sh (MuJoCo 4.1.0 gives 4.2.0's numbers bit for bit, so the
# version is not why Pretrained differs from session 13's): session 13 pretrained both
# profiles in one program (20 policies, in calls of 16 and 4 padded to 16),
# run-halfcheetah-paper-iw.sh `paper` alone (10 in one call). Here session 13's profiles
# and chunk size, Pretrained only. Only the pretraining is compared (session 13's
# summary.json keeps the mean of the last 10 pretraining returns per profile), so the run
# is stopped once pretraining has ended. As run: 11:37-12:15 UTC (2201 s of pretraining),
# alone; the command was stopped by hand when its adaptation began, as the loop below does.
W=/tmp/hc-2p
mkdir -p $W
( time .venv/bin/python -m irljax run halfcheetah --profiles public-code,paper --methods pretrained \
    --changes 10 --seeds 1 --iterations 30 --pretrain-iterations 80 --lr-grid none --no-latency --chunk-size 16 \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1 &
pid=$!
while kill -0 $pid 2>/dev/null && ! grep -q "halfcheetah\] chunks" $W/log-halfcheetah.txt; do sleep 20; done
sleep 5; pkill -f "irljax run halfcheetah --profiles public-code,paper --methods pretrained" || true
D=benchmarks/results/mujoco-cpu-20changes; N=$D/halfcheetah-paper-iw/two-profiles
mkdir -p $N && cp $W/halfcheetah/manifest.json $W/log-halfcheetah.txt $N/
.venv/bin/python $D/halfcheetah-paper-iw/pretrain_means.py $W/halfcheetah /tmp/hc-iw/halfcheetah \
  > $N/pretrain-means.txt
