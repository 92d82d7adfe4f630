set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-I --profiles paper --methods random,pretrained,proposed,proposed-ref --changes 10 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r1p/reacher-I ) > /tmp/r1p/log-reacher-I.txt 2>&1
