set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-II --profiles paper --methods random,pretrained,proposed,proposed-ref --changes 10 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r2p/reacher-II ) > /tmp/r2p/log.txt 2>&1
