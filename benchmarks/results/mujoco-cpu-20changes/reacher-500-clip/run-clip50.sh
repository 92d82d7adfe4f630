set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-III --profiles public-code --methods pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=50 --out /tmp/clip50/reacher-III ) > /tmp/clip50/log.txt 2>&1
