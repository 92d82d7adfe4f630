set -x
cd /tmp/cpuw
B=".venv/bin/python -m irljax run"
A="--profiles public-code --methods prpg --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500"
# pretrained policies copied from /tmp/clip2/reacher-II = reacher-500-clip/clip20/reacher-II
# (code 0.1.0+b8b861ecf22a, the same as this run's: /tmp/cpuw at commit 8a128af)
mkdir -p /tmp/prpg/reacher-II-clip20 && cp -r /tmp/clip2/reacher-II/pretrain /tmp/prpg/reacher-II-clip20/
( time $B reacher-II $A --set max_grad_norm=20 --out /tmp/prpg/reacher-II-clip20 ) > /tmp/prpg/log-reacher-II-clip20.txt 2>&1
