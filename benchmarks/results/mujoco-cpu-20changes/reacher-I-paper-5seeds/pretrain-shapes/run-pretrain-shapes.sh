cd /tmp/cpuw
for n in 4 10; do .venv/bin/python -m irljax run reacher-I --profiles paper --methods pretrained --changes $n --seeds 1 --quiet --iterations 1 --pretrain-iterations 500 --out /tmp/p1c/c$n > /tmp/p1c/log-c$n.txt 2>&1; done
