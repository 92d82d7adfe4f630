set -x
cd /tmp/cpuw
# CPU, session 21 (2026-12-20), code of commit b326e51 (Intel Xeon, AVX-512, as session 20's).
# PRPG with its own Pretrained (one sweep: PRPG starts from the pretrained policy this
# machine computes). As run: Type II from 16:41 UTC; Type III from 17:46 UTC (its first try
# at 16:41 stopped at once: /tmp/pp/reacher-III held session 20's stopped run of older code);
# Proposed and the authors' IW on Type II from 17:32 UTC, on Type III from 18:27 UTC.
mkdir -p /tmp/pp /tmp/pp2/reacher-II /tmp/pp3 /tmp/pp4/reacher-III
A="--profiles paper --methods pretrained,prpg --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500"
( time .venv/bin/python -m irljax run reacher-III $A --out /tmp/pp3/reacher-III ) > /tmp/pp3/log-reacher-III.txt 2>&1 &
( time .venv/bin/python -m irljax run reacher-II $A --out /tmp/pp/reacher-II ) > /tmp/pp/log-reacher-II.txt 2>&1
# Proposed and the authors' IW on Type II from the same pretrained policies: the PRPG
# sweep's pretrain/ copied in, so every method of the row starts from the policies this CPU
# computed (pretraining does not depend on the sweep's method set: RESULTS 3, session 20).
cp -r /tmp/pp/reacher-II/pretrain /tmp/pp2/reacher-II/
( time .venv/bin/python -m irljax run reacher-II --profiles paper --methods proposed,proposed-ref \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/pp2/reacher-II ) \
  > /tmp/pp2/log-reacher-II.txt 2>&1
wait  # Type III's PRPG sweep
cp -r /tmp/pp3/reacher-III/pretrain /tmp/pp4/reacher-III/
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods proposed,proposed-ref \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/pp4/reacher-III ) \
  > /tmp/pp4/log-reacher-III.txt 2>&1
