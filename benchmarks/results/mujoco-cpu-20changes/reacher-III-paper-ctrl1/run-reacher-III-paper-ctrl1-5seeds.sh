set -x
cd /tmp/cpuw
# CPU, session 19 (2026-12-20), code of commit ca83ee7: the one-factor run of the paper Type III five-seed block (ctrl_cost 0.01 -> 1.0)
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained,proposed,proposed-ref --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --env-set ctrl_cost=1 --out /tmp/rpc/reacher-III ) > /tmp/rpc/log-reacher-III-paper-ctrl1-5seeds.txt 2>&1
