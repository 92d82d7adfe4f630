set -x
cd /tmp/cpuw-old
( time nice -n 19 .venv/bin/python -m irljax run reacher-II --profiles public-code --methods random,pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r20/reacher-II ) > /tmp/r20/log.txt 2>&1
