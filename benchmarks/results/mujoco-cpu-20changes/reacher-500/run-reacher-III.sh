set -x
while pgrep -f "out /tmp/r20/reacher-II" >/dev/null; do sleep 20; done
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-III --profiles public-code --methods random,pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/r30/reacher-III ) > /tmp/r30/log.txt 2>&1
