set -x
cd /tmp/cpur
# CPU, session 20 (2026-12-20), code of commit 0e4f5c9; PRPG with its own Pretrained (one
# sweep: PRPG starts from the pretrained policy this machine computes), Types I and III in parallel
A="--profiles paper --methods pretrained,prpg --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500"
for t in I III; do
  ( ( time .venv/bin/python -m irljax run reacher-$t $A --out /tmp/pp/reacher-$t ) > /tmp/pp/log-reacher-$t.txt 2>&1 & )
done
