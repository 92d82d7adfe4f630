set -x
cd /tmp/cpuw
# CPU, session 19 (2026-12-20), code of commit ca83ee7 (the sweep unchanged since 8a128af); ran beside the gamma / ctrl_cost Type III runs
( time .venv/bin/python -m irljax run reacher-I --profiles paper --methods pretrained,proposed,proposed-ref --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/rp1/reacher-I ) > /tmp/rp1/log-reacher-I-paper-5seeds.txt 2>&1
