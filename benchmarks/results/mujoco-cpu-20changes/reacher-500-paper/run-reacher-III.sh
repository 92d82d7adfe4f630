set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods random,pretrained,proposed,proposed-ref --changes 10 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r3p/reacher-III ) > /tmp/r3p/log-reacher-III.txt 2>&1
