set -x
cd /tmp/cpuw
( time .venv/bin/python -m irljax run reacher-III --profiles public-code --methods pretrained,proposed --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=20 --out /tmp/clip/reacher-III ) > /tmp/clip/log.txt 2>&1
