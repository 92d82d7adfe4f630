set -x
while pgrep -f "out /tmp/clip50/reacher-III" >/dev/null; do sleep 20; done
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-II --profiles public-code --methods pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=20 --out /tmp/clip2/reacher-II ) > /tmp/clip2/log.txt 2>&1
