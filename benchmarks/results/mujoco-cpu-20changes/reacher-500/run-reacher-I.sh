set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-I --profiles public-code --methods random,pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r1b/out ) > /tmp/r1b/log-reacher-I.txt 2>&1
