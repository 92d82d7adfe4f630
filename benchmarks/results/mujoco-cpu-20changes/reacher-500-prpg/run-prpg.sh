set -x
cd /tmp/cpuw
B=".venv/bin/python -m irljax run"
A="--profiles public-code --methods prpg --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500"
# the pretrained policies of the folders the PRPG column is paired with (same suite,
# profile, overrides, counts: what this run would compute), copied to skip 20 min each
mkdir -p /tmp/prpg/reacher-I && cp -r /tmp/r1b/out/pretrain /tmp/prpg/reacher-I/
( time $B reacher-I $A --out /tmp/prpg/reacher-I ) > /tmp/prpg/log-reacher-I.txt 2>&1
mkdir -p /tmp/prpg/reacher-II && cp -r /tmp/r20/reacher-II/pretrain /tmp/prpg/reacher-II/
( time $B reacher-II $A --out /tmp/prpg/reacher-II ) > /tmp/prpg/log-reacher-II.txt 2>&1
mkdir -p /tmp/prpg/reacher-III-clip20 && cp -r /tmp/clip/reacher-III/pretrain /tmp/prpg/reacher-III-clip20/
( time $B reacher-III $A --set max_grad_norm=20 --out /tmp/prpg/reacher-III-clip20 ) > /tmp/prpg/log-reacher-III-clip20.txt 2>&1
