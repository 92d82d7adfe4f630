set -x
cd /tmp/cpuw
# CPU, session 19 (2026-12-20), code of commit ca83ee7 (the sweep unchanged since 8a128af); ran beside the ctrl_cost=1 Type III run
( time .venv/bin/python -m irljax run reacher-II --profiles paper --methods pretrained,proposed,proposed-ref --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/rp2/reacher-II ) > /tmp/rp2/log-reacher-II-paper-5seeds.txt 2>&1
