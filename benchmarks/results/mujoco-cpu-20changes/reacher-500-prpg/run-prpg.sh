set -x
cd /tmp/cpuw
B=".venv/bin/python -m irljax run"
A="--profiles public-code --methods prpg --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500"
# the pretrained policies of the folders the PRPG column is paired with (same suite,
# profile, overrides, counts, changes), copied in (20 min each saved), so that PRPG
# reuses the very theta*_{t-1} their Pretrained and Proposed started from:
#   /tmp/r1b/out         = reacher-500/reacher-I           (code 0.1.0+b8b861ecf22a)
#   /tmp/r20/reacher-II  = reacher-500/reacher-II          (code 0.1.0+ea7de3721aff)
#   /tmp/clip/reacher-III = reacher-500-clip/clip20/reacher-III (code 0.1.0+b8b861ecf22a)
# This run: /tmp/cpuw at commit 8a128af (code 0.1.0+b8b861ecf22a).
mkdir -p /tmp/prpg/reacher-I && cp -r /tmp/r1b/out/pretrain /tmp/prpg/reacher-I/
( time $B reacher-I $A --out /tmp/prpg/reacher-I ) > /tmp/prpg/log-reacher-I.txt 2>&1
mkdir -p /tmp/prpg/reacher-II && cp -r /tmp/r20/reacher-II/pretrain /tmp/prpg/reacher-II/
( time $B reacher-II $A --out /tmp/prpg/reacher-II ) > /tmp/prpg/log-reacher-II.txt 2>&1
mkdir -p /tmp/prpg/reacher-III-clip20 && cp -r /tmp/clip/reacher-III/pretrain /tmp/prpg/reacher-III-clip20/
( time $B reacher-III $A --set max_grad_norm=20 --out /tmp/prpg/reacher-III-clip20 ) > /tmp/prpg/log-reacher-III-clip20.txt 2>&1
