set -x
cd /tmp/cpur
# CPU, session 20 (2026-12-20), code of commit 191201e (the sweep's numerics unchanged since 8a128af);
# Random alone pretrains nothing, so its runs do not depend on this machine's pretraining floats
for t in I II III; do
  ( time .venv/bin/python -m irljax run reacher-$t --profiles paper --methods random --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/rr/reacher-$t ) > /tmp/rr/log-reacher-$t.txt 2>&1
done
