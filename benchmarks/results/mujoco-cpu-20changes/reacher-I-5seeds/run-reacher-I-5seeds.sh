set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-I --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r1s/reacher-I ) > /tmp/r1s/log-reacher-I-5seeds.txt 2>&1
